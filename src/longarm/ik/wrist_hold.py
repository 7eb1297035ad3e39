"""q5 held on a smooth continuation next to an end of a path that rests on the wrist singularity.

Near theta6 = 0 the IK knows q5 only to the rounding of the wrist rotation's entries divided by
sin(theta6): about 1e-16 / sin(theta6) [rad], independently at every sample. A path that comes
to rest on the singularity (a stop mid-path, or its start or end) samples it ever closer, and
that jitter, seen by a 1 kHz jerk check as ``~5 * noise / dt^3``, is above the joint's jerk limit
within sin(theta6) ~ 1e-6 of it, however slowly the arm moves there.

So within a band ``sin(theta6) < H`` next to such an end, q5 follows a polynomial in path
time that continues it with its value and first two derivatives at the band's edge (central
differences of the IK, Richardson-extrapolated: the joint path is C2 across the edge), of second
order, or of fourth where the path comes to rest at that end, the hold then at rest there too;
q6, q7 are solved for the pose with that q5 (q6 signed: the tilt along q5, see
:mod:`longarm.ik.pieper`). The hold costs an orientation error of ``sin(theta6)
|sin(q5_exact - q5_held)|`` [rad]: q5 is a smooth function of path time up to the end, so that
error is tiny. The band is the widest of :data:`HOLD_BANDS` whose error, measured on probes
log-spaced towards the end, stays within :data:`HOLD_POSE_TOL`; none is taken when even the
narrowest fails (the end is then left to the plain IK).
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import TYPE_CHECKING

import numpy as np
from numpy.polynomial import polynomial as P

from longarm.ik.branches import wrap_angle
from longarm.ik.path_following import FAMILY_SWITCH_STEP, IKPathResult, _moves, solve_path

if TYPE_CHECKING:
    from collections.abc import Callable

    from longarm.ik.pieper import PieperIK

__all__ = ["HOLD_BANDS", "HOLD_POSE_TOL", "WristHold", "apply_wrist_holds", "find_wrist_hold"]

#: Candidate bands, widest first [sin theta6]: from 1e-3 (the rounding of q5 at the edge,
#: ~1e-13 rad, is far below what a 1 kHz jerk check resolves) down to 1e-5 (~1e-11 rad: its
#: jerk by finite differences is about 1 % of the wrist's limits).
HOLD_BANDS = tuple(float(x) for x in np.logspace(-3.0, -5.0, 9))
#: Largest orientation error [rad] a hold may cost (1.5e-10 m at the tool centre point).
HOLD_POSE_TOL = 1e-10
#: Probes of the approach, log-spaced in path time from the band's outside to the end.
_PROBES = 257
#: The probes come within this fraction of the approach's path time of the end.
_DEEPEST = 1e-13
#: Step of the differences for q5's derivatives at the edge, as a share of the band's path time.
_DIFF_SHARE = 1.0 / 32.0
#: Any |sin theta6| holds q5 at its reference with a lock above 1.
_ALWAYS = 2.0


@dataclass(frozen=True)
class WristHold:
    """q5 held on a polynomial in ``x = s - s_edge`` (coefficients ``coef``, lowest first) from
    path time ``s_edge`` [s] to the path's end ``s_end`` (``at_end``) or from its start
    ``s_end`` to there; ``band`` is sin(theta6) at the edge, ``error_rad`` the worst orientation
    error of the hold on the probes [rad]."""

    at_end: bool
    s_edge: float
    s_end: float
    coef: tuple[float, ...]
    band: float
    error_rad: float

    def covers(self, s: np.ndarray) -> np.ndarray:
        """Which path times ``s`` [s] lie in the band (the edge included)."""
        return s >= self.s_edge if self.at_end else s <= self.s_edge

    def angle(self, s: np.ndarray | float) -> np.ndarray:
        """The held q5 at path times ``s`` [rad], and :meth:`rates` its derivatives."""
        return P.polyval(np.asarray(s, dtype=np.float64) - self.s_edge, self.coef)

    def rates(self, s: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """dq5/ds [rad/s] and d2q5/ds2 [rad/s^2] of the held q5 at path times ``s``."""
        x = np.asarray(s, dtype=np.float64) - self.s_edge
        d1 = P.polyder(self.coef)
        return P.polyval(x, d1), P.polyval(x, P.polyder(d1))

    def shifted(self, q5_at_end: float) -> WristHold:
        """This hold moved by a constant so that it is ``q5_at_end`` at ``s_end``."""
        c0 = self.coef[0] + (q5_at_end - float(self.angle(self.s_end)))
        return replace(self, coef=(c0, *self.coef[1:]))


def _expansion(a0: float, a1: float, a2: float, length: float, rest: bool) -> tuple[float, ...]:
    """Coefficients of q5's hold from its value and derivatives at the edge: second order, or,
    where the path comes to rest at the end ``length`` [s] away, the quartic that also has
    zero first and second derivatives there (so the joint path is at rest there too)."""
    if not rest:
        return (a0, a1, 0.5 * a2)
    L = length
    m = np.array([[3.0 * L**2, 4.0 * L**3], [6.0 * L, 12.0 * L**2]])
    c3, c4 = np.linalg.solve(m, [-a1 - a2 * L, -a2])
    return (a0, a1, 0.5 * a2, float(c3), float(c4))


def find_wrist_hold(
    solver: PieperIK,
    poses_at: Callable[[np.ndarray], np.ndarray],
    grid: np.ndarray,
    path: IKPathResult,
    q2: float,
    *,
    at_end: bool,
    rest: bool = False,
) -> WristHold | None:
    """The hold next to the end (``at_end``) or the start of the IK ``path`` at the sorted path
    times ``grid`` [s] (``poses_at(times) -> (M, 4, 4)``), or None when that end is not within
    the widest band of the wrist singularity or no band meets :data:`HOLD_POSE_TOL`. ``rest``:
    the path is at rest at that end (the hold then comes to rest there too)."""
    off6 = float(solver.offsets[5])
    sb = np.abs(np.sin(path.q[:, 5] + off6))
    order = np.arange(sb.shape[0])[::-1] if at_end else np.arange(sb.shape[0])
    if not sb[order[0]] < HOLD_BANDS[0]:
        return None
    outside = order[sb[order] >= HOLD_BANDS[0]]
    if outside.size == 0:  # near the singularity throughout: the IK's own locks hold q5
        return None
    k = int(outside[0])
    end, edge = float(grid[order[0]]), float(grid[k])
    times = end + (edge - end) * np.concatenate(
        [np.logspace(0.0, np.log10(_DEEPEST), _PROBES), [0]]
    )
    chain = solve_path(solver, poses_at(times), q2, path.q[k], max_step=FAMILY_SWITCH_STEP).q
    sbc = np.abs(np.sin(chain[:, 5] + off6))
    for band in HOLD_BANDS:
        out = np.flatnonzero(sbc >= band)
        first = int(out[-1]) + 1  # the first probe of the band: all later ones are in it
        if first >= times.shape[0] - 1:
            continue
        s_e = float(times[first])
        h = _DIFF_SHARE * (s_e - end)
        x = s_e + h * np.array([0.0, 1.0, -1.0, 2.0, -2.0])
        q5 = solve_path(solver, poses_at(x), q2, chain[first], max_step=FAMILY_SWITCH_STEP).q[:, 4]
        # central differences of steps h and 2h, Richardson-extrapolated (error ~ h^4)
        d1 = ((q5[1] - q5[2]) / (2.0 * h), (q5[3] - q5[4]) / (4.0 * h))
        d2 = ((q5[1] + q5[2] - 2.0 * q5[0]) / h**2, (q5[3] + q5[4] - 2.0 * q5[0]) / (4.0 * h**2))
        dq5, ddq5 = (4.0 * d1[0] - d1[1]) / 3.0, (4.0 * d2[0] - d2[1]) / 3.0
        coef = _expansion(float(q5[0]), float(dq5), float(ddq5), end - s_e, rest)
        hold = WristHold(at_end, s_e, end, coef, float(sbc[first]), 0.0)
        miss = hold.angle(times[first:]) - chain[first:, 4]
        error = float(np.max(sbc[first:] * np.abs(np.sin(miss))))
        if error <= HOLD_POSE_TOL:
            return replace(hold, error_rad=error)
    return None


def apply_wrist_holds(
    solver: PieperIK,
    holds: tuple[WristHold, ...],
    grid: np.ndarray,
    T_world_tool: np.ndarray,
    path: IKPathResult,
    q2: float,
) -> tuple[IKPathResult, np.ndarray, tuple[np.ndarray, np.ndarray] | None]:
    """The IK ``path`` at the path times ``grid`` (poses ``T_world_tool`` (N, 4, 4)) with q5 held
    in each hold's band (q6, q7 solved for the pose with it), the mask (N,) of the held samples
    and q5's path-time derivatives there (N,) [rad/s], (N,) [rad/s^2] (zero elsewhere)."""
    held = np.zeros(grid.shape[0], dtype=bool)
    if not holds:
        return path, held, None
    ref = path.q.copy()
    dq5, ddq5 = np.zeros(grid.shape[0]), np.zeros(grid.shape[0])
    for hold in holds:
        band = hold.covers(grid)
        ref[band, 4] += wrap_angle(hold.angle(grid[band]) - ref[band, 4])  # nearest the path's
        dq5[band], ddq5[band] = hold.rates(grid[band])
        held |= band
    rows = np.flatnonzero(held)
    if rows.size == 0:
        return path, held, None
    always = solver.holding(_ALWAYS)
    sols = always.solve(
        T_world_tool[rows], q2, q_ref=wrap_angle(ref[rows]), residual=False, on_unreachable="nan"
    ).q
    pick = np.argmin(_moves(ref[rows][:, None, :], sols), axis=1)
    q = path.q.copy()
    q[rows] = ref[rows] + wrap_angle(sols[np.arange(rows.size), pick] - ref[rows])
    return replace(path, q=q), held, (dq5, ddq5)
