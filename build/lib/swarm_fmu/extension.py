"""A compiled extension module loaded from the file the build cache holds it in (the runner's
Cython modules: the log's step encoder, the network's rows), once per process and path."""
from __future__ import annotations

import importlib.util
import sys

_LOADED = {}                #: path -> the module loaded from it (None: it cannot be)


def load(path, name: str, fallback: str):
    """The extension module ``name`` at ``path`` (None: none), loaded once per process; None,
    after one line on stderr saying ``fallback`` (what runs instead), if it cannot be loaded
    there (another interpreter's build, say)."""
    if path is None:
        return None
    path = str(path)
    if path not in _LOADED:
        try:
            spec = importlib.util.spec_from_file_location(name, path)
            mod = importlib.util.module_from_spec(spec)
            spec.loader.exec_module(mod)
            _LOADED[path] = mod
        except (ImportError, OSError, AttributeError) as e:
            print(f"swarm-fmu: the compiled module {path} could not be loaded ({e}): {fallback}", file=sys.stderr)
            _LOADED[path] = None
    return _LOADED[path]
