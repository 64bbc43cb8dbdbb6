"""gyrocal: MEMS gyroscope calibration and compensation, from Python.

Logs, plateau means, model fits, compensation, Allan deviation, simulation and the export to
firmware, with numpy arrays in and out, computed by the same C++ library as the gyrocal program
(docs/python.md). Rates are deg/s, specific force m/s^2, temperature deg C, time s.
"""
from ._gyrocal import (  # noqa: F401
    Allan,
    Error,
    Log,
    Means,
    Model,
    ProcedureFit,
    __version__,
    allan,
    allan_log,
    fit,
    fit_procedure,
    fit_thermal,
    read_log,
    read_means,
    segment,
    simulate,
)

__all__ = [
    "Allan", "Error", "Log", "Means", "Model", "ProcedureFit", "allan", "allan_log", "fit",
    "fit_procedure", "fit_thermal", "read_log", "read_means", "segment", "simulate",
]
