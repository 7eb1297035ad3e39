"""longarm's path layer: the 6-DoF tool path from waypoints to sampled poses and rates.

Modules, in import order (each imports only the ones above it):

* :mod:`~longarm.path.samples`: :class:`PathSamples` and the :class:`ToolPath` protocol.
* :mod:`~longarm.path.waypoints`: :class:`Waypoint`, their times, the YAML waypoints file.
* :mod:`~longarm.path.bspline`: the paper's matrix form; the general form through scipy.
* :mod:`~longarm.path.orientation`: the paper's angle/axis orientation (Eqs. 14-17).
* :mod:`~longarm.path.so3`: the cumulative B-spline on SO(3) and its through-targets solve.
* :mod:`~longarm.path.tool_path`: :class:`BSplinePath`.
* :mod:`~longarm.path.lspb`: :class:`LSPBPath`, the C1 baseline.
* :mod:`~longarm.path.compose`: :class:`PathSequence` (paths one after another, stopping at each
  join) and :class:`PathWindow` (a part of a path).
"""

from longarm.path.compose import PathSequence, PathWindow
from longarm.path.lspb import LSPBPath
from longarm.path.samples import PathSamples, ToolPath
from longarm.path.tool_path import BSplinePath
from longarm.path.waypoints import (
    Waypoint,
    WaypointsFile,
    load_waypoints,
    paper_waypoints,
    save_waypoints,
)

__all__ = [
    "BSplinePath",
    "LSPBPath",
    "PathSamples",
    "PathSequence",
    "PathWindow",
    "ToolPath",
    "Waypoint",
    "WaypointsFile",
    "load_waypoints",
    "paper_waypoints",
    "save_waypoints",
]
