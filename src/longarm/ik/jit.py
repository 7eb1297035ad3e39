"""The Pieper IK compiled with numba: one pose and a batch, the arithmetic of the references.

The pure-Python one-pose kernel (:mod:`longarm.ik.scalar`) and the batched numpy kernel
(``PieperIK._closed_form`` with :func:`longarm.ik.residual.fk_residual`) are the references;
this module repeats the scalar kernel's operations in the same order, compiled
(``@njit(cache=True)``, no ``fastmath``, no ``parallel``): the same slots, NaN where a slot holds
no solution, the same reasons and singularity flags, the free angles locked from the reference
q, wrapped angles, and the FK residual of every returned solution. The tests compare it with
the references over random, singular and unreachable poses.

numba is optional at run time: without it (or with ``LONGARM_NO_JIT=1`` in the environment, or
:data:`ENABLED` set False) :func:`kernels` returns None and the references run. numba is
imported on the first IK call, not with longarm; the compiled code is cached on disk (next to
this file, or in numba's user cache directory when the package directory is read-only, or in
``NUMBA_CACHE_DIR``); when no cache location is writable it is compiled in memory instead.

Outputs of one pose are three arrays: ``q`` (8, 7), ``f`` (3, 8) float64 rows residual_m,
residual_rad, reach_excess_m, and ``u`` (4, 8) uint8 rows valid, reason, singularity,
within_limits; a batch has a leading N on each.
"""

from __future__ import annotations

import os
from typing import Any

import numpy as np

from longarm._util.checks import ORTHONORMAL_TOL

__all__ = ["ENABLED", "batch", "constants", "kernels", "one"]

#: Use the compiled kernels when numba is importable (False: always the references).
ENABLED = os.environ.get("LONGARM_NO_JIT", "").strip() not in ("1", "true", "yes")

_state: dict[str, Any] = {}


def constants(ik) -> np.ndarray:
    """The arm's numbers the kernels read, one float64 array (see ``_pose`` for the layout)."""
    lo = np.asarray(ik.q_lower, dtype=np.float64) - 1e-12
    hi = np.asarray(ik.q_upper, dtype=np.float64) + 1e-12
    head = [ik.d1, ik.L2, ik.L3, ik.L4, ik.d7, ik.reach_tol_m, ik.shoulder_tol_m]
    head.append(ik.shoulder_lock_m)
    return np.concatenate([np.asarray(ik.offsets, dtype=np.float64), head, lo, hi])


def kernels() -> tuple | None:
    """(one, batch), the compiled kernels, or None (numba missing or disabled)."""
    if not ENABLED:
        return None
    got = _state.get("kernels", False)
    if got is False:
        got = _state["kernels"] = _build()
    return got


def _build() -> tuple | None:
    try:
        from longarm.ik import _jitcode
    except ImportError:  # no numba: the references run
        return None
    return _jitcode.one, _jitcode.batch


def one(jk, c, T, q2, ref0, ref4, enforce, residual):
    """One pose T (4, 4) float64: (number of valid slots, (q, f, u)); the number is -1 if the
    kernel did not accept T as certainly a valid pose (the caller then takes the checked path)."""
    q = np.empty((8, 7))
    f = np.empty((3, 8))
    u = np.empty((4, 8), dtype=np.uint8)
    return jk[0](T, ORTHONORMAL_TOL, c, q2, ref0, ref4, enforce, residual, q, f, u), (q, f, u)


def batch(jk, c, T, q2, ref, no_ref, enforce, residual):
    """A checked batch T (N, 4, 4), references ref (N, 7) (unused if no_ref): (q, f, u)."""
    n = T.shape[0]
    if no_ref:
        ref0 = ref4 = np.zeros(1)
    else:
        ref0, ref4 = np.ascontiguousarray(ref[:, 0]), np.ascontiguousarray(ref[:, 4])
    q = np.empty((n, 8, 7))
    f = np.empty((n, 3, 8))
    u = np.empty((n, 4, 8), dtype=np.uint8)
    jk[1](np.ascontiguousarray(T), c, q2, ref0, ref4, enforce, residual, q, f, u)
    return q, f, u
