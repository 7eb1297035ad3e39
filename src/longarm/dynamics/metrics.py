"""Vibration metrics of a simulated run, on the dynamic TCP deviation.

The deviation is the distance between the simulated TCP and the TCP of the arm at static
equilibrium on the reference (the rigid path plus the static gravity sag, which a
deflection-compensating controller would remove and which is the same for every timing of a
path): :attr:`longarm.dynamics.simulation.Simulation.deviation`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from longarm.errors import InputError

__all__ = ["SETTLING_THRESHOLD", "VibrationMetrics", "deviation_metrics"]

#: [m] the deviation a settled arm stays below.
SETTLING_THRESHOLD = 1e-3


@dataclass(frozen=True)
class VibrationMetrics:
    """Vibration metrics of one run; deviations are the dynamic TCP deviation.

    Attributes:
        peak_motion, rms_motion: during the motion, ``t <= t_stop`` [m].
        residual: the residual vibration amplitude, the peak deviation after the stop [m].
        rms_after: RMS deviation over the settling window after the stop [m].
        settling_time: time after the stop until the deviation stays below ``threshold`` [s]
            (0 if it already is at the stop; ``inf`` if not within the window).
        threshold: [m].
    """

    peak_motion: float
    rms_motion: float
    residual: float
    rms_after: float
    settling_time: float
    threshold: float


def deviation_metrics(
    t: np.ndarray, deviation: np.ndarray, t_stop: float, threshold: float = SETTLING_THRESHOLD
) -> VibrationMetrics:
    """Peak and RMS of ``deviation`` (N,) [m] at times ``t`` (N,) [s] before and after
    ``t_stop`` [s], and the settling time to ``threshold`` [m] (see :class:`VibrationMetrics`).

    Raises:
        InputError: ``t`` and ``deviation`` not of one shape (N,), or ``t_stop`` not inside.
    """
    t = np.asarray(t, dtype=float)
    d = np.asarray(deviation, dtype=float)
    if t.shape != d.shape or t.ndim != 1:
        raise InputError(
            f"t and deviation must be (N,) arrays of one shape, got {t.shape} and {d.shape}",
            value=d.shape,
            field="deviation",
        )
    during, after = t <= t_stop, t > t_stop
    if not during.any() or not after.any():
        raise InputError(
            f"t_stop = {t_stop:g} s must lie inside the samples ({t[0]:g} to {t[-1]:g} s)",
            value=t_stop,
            field="t_stop",
        )
    above = np.flatnonzero(after & (d > threshold))
    if above.size == 0:
        settling = 0.0
    elif above[-1] == t.size - 1:
        settling = float("inf")
    else:
        settling = float(t[above[-1] + 1] - t_stop)
    return VibrationMetrics(
        peak_motion=float(d[during].max()),
        rms_motion=float(np.sqrt(np.mean(d[during] ** 2))),
        residual=float(d[after].max()),
        rms_after=float(np.sqrt(np.mean(d[after] ** 2))),
        settling_time=settling,
        threshold=float(threshold),
    )
