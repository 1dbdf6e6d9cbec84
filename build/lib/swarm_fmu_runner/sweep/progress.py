"""The sweep's one progress bar (runs done, failed, workers connected) and its messages, which
are printed above the bar (tqdm.write), never into it."""
from __future__ import annotations

import sys


class Progress:
    def __init__(self, total: int, desc: str, quiet: bool = False, stream=None):
        from tqdm import tqdm
        self.stream = stream or sys.stderr
        self.quiet = quiet
        self.bar = tqdm(total=total, unit="run", desc=desc, file=self.stream, dynamic_ncols=True,
                        disable=True if quiet else None)
        self.failed = 0
        self.workers = None

    def _postfix(self):
        parts = [f"failed {self.failed}"]
        if self.workers is not None:
            parts.append(f"workers {self.workers}")
        self.bar.set_postfix_str(", ".join(parts), refresh=False)

    def run_done(self, row: dict):
        if row.get("status") != "ok":
            self.failed += 1
        self._postfix()
        self.bar.update(1)

    def set_workers(self, n: int):
        if n != self.workers:
            self.workers = n
            self._postfix()
            self.bar.refresh()

    def write(self, message: str, info: bool = False):
        """A line above the bar; ``info`` lines are left out with --quiet."""
        if info and self.quiet:
            return
        self.bar.write(message, file=self.stream)

    def close(self):
        self.bar.close()
