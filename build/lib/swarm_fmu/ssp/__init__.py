"""The SSP 1.0 export of a swarm (archive, ssd, read, compare) and running it with fmpy's
simulate_ssp (fmpy_host: ``fmpy_parameters``, ``fmpy_arguments``)."""
from .fmpy_host import fmpy_arguments, fmpy_parameters

__all__ = ["fmpy_arguments", "fmpy_parameters"]
