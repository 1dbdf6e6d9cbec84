"""The error of a failing FMI call, apart from fmi.py so that what only reports it (the direct
engine, the run assembly) does not import fmpy (about 40 ms of a run's start)."""

STATUS = {0: "ok", 1: "warning", 2: "discard", 3: "error", 4: "fatal", 5: "pending"}
FATAL = 4


class FmuError(RuntimeError):
    """An FMI call returned discard/error/fatal. Carries the instance, call, time and its log."""

    def __init__(self, instance: str, function: str, status: int, time: float | None, log: list[str]):
        self.instance, self.function, self.status, self.time, self.log = instance, function, status, time, log
        at = f" at t = {time:.6g} s" if time is not None else ""
        msg = f"FMU instance '{instance}' failed in {function}{at} (status {STATUS.get(status, status)})"
        if log:
            msg += ":\n  " + "\n  ".join(log[-10:])
        super().__init__(msg)
