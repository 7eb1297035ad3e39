"""longarm's dynamics layer: a flexible model of the long arm, its simulation under the drives,
and the vibration study of path profiles.

* :mod:`~longarm.dynamics.beams`: box sections and the hinge stiffness from the tip load;
* :mod:`~longarm.dynamics.flexible`: the arm with bending hinges, modes, modal damping;
* :mod:`~longarm.dynamics.simulation`: rigid feedforward + PD at 1 kHz, RK4 on ``pin.aba``;
* :mod:`~longarm.dynamics.profiles`: the profiles and their timings (equal time, equal limits,
  time-optimal);
* :mod:`~longarm.dynamics.metrics`: deviation metrics; :mod:`~longarm.dynamics.study`: the
  runner and its table; :mod:`~longarm.dynamics.figures`: the plots.
"""

from longarm.dynamics.beams import E_STEEL, BeamSection, TipBody
from longarm.dynamics.flexible import DEFAULT_DAMPING_RATIO, FLEXIBLE_LINKS, FlexibleArm, Modes
from longarm.dynamics.metrics import SETTLING_THRESHOLD, VibrationMetrics, deviation_metrics
from longarm.dynamics.profiles import COMPARISONS, PROFILES, TimedProfile, make_path
from longarm.dynamics.simulation import Gains, JointReference, Simulation, simulate, simulate_free
from longarm.dynamics.study import ProfileResult, VibrationTable, format_table, run_comparison

__all__ = [
    "COMPARISONS",
    "DEFAULT_DAMPING_RATIO",
    "E_STEEL",
    "FLEXIBLE_LINKS",
    "PROFILES",
    "SETTLING_THRESHOLD",
    "BeamSection",
    "FlexibleArm",
    "Gains",
    "JointReference",
    "Modes",
    "ProfileResult",
    "Simulation",
    "TimedProfile",
    "TipBody",
    "VibrationMetrics",
    "VibrationTable",
    "deviation_metrics",
    "format_table",
    "make_path",
    "run_comparison",
    "simulate",
    "simulate_free",
]
