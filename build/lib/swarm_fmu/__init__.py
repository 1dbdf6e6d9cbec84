"""swarm-fmu: attitude coordination of satellite swarms, co-simulated with FMI 2.0.

Importing this package is cheap: heavy modules (pandas, mcap) load on first use.
"""
__version__ = "0.1.0"

__all__ = ["__version__", "read_mcap"]


def __getattr__(name):
    if name == "read_mcap":
        from .mcaplog.reader import read_mcap
        return read_mcap
    raise AttributeError(name)
