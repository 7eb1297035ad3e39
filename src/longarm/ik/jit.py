"""The Pieper IK compiled with numba: one pose and a batch, the arithmetic of the references.

The pure-Python one-pose kernel (:mod:`longarm.ik.scalar`) and the batched numpy kernel
(``PieperIK._closed_form`` with :func:`longarm.ik.residual.fk_residual`) are the references;
this module repeats the scalar kernel's operations in the same order, compiled
(``@njit(cache=True)``, no ``fastmath``, no ``parallel``): the same slots, NaN where a slot holds
no solution, the same reasons and singularity flags, the free angles locked from the reference
q, wrapped angles, and the FK residual of every returned solution. The tests compare it with
the references over random, singular and unreachable poses.

When: loading numba and the cached code takes 0.3-0.5 s in a fresh process (seconds on a cold
cache, when it compiles), while the references take about 25 us per single pose and 2 us per
pose of a batch, against 3 us and 1 us compiled. So numba is loaded only once it pays: when the
references have spent (by those estimates) :data:`LOAD_AFTER_S` in this process -- about 8,000
single-pose calls, or 100,000 poses in batches -- or when :func:`load` is called (the benchmark
does). A short run (``longarm plan``: a few calls and batches of 12,001 poses) never loads it.
``LONGARM_JIT_AFTER`` (seconds; 0: at the first call) overrides the threshold; with
``LONGARM_NO_JIT=1`` in the environment, :data:`ENABLED` False, or numba not installed, the
references always run. The compiled code is cached on disk (``NUMBA_CACHE_DIR`` if set and
writable, else next to this file, else numba's user cache directory); when no cache location
is writable it is compiled in memory instead.

Outputs of one pose are three arrays: ``q`` (8, 7), ``f`` (3, 8) float64 rows residual_m,
residual_rad, reach_excess_m, and ``u`` (4, 8) uint8 rows valid, reason, singularity,
within_limits; a batch has a leading N on each.
"""

from __future__ import annotations

import os
from typing import Any

import numpy as np

from longarm._util.checks import ORTHONORMAL_TOL

__all__ = ["ENABLED", "LOAD_AFTER_S", "batch", "charge", "constants", "kernels", "load", "one"]

#: Use the compiled kernels when numba is importable (False: always the references).
ENABLED = os.environ.get("LONGARM_NO_JIT", "").strip().lower() not in ("1", "true", "yes")
#: Estimated time in the reference kernels [s] after which numba is loaded (see above).
LOAD_AFTER_S = float(os.environ.get("LONGARM_JIT_AFTER", "0.2"))
#: The estimates [s]: one single-pose call, one pose of a batch (by the references).
SINGLE_S = 25e-6
BATCH_POSE_S = 2e-6

_state: dict[str, Any] = {"spent": 0.0}
_loaded: tuple | None = None


def constants(ik) -> np.ndarray:
    """The arm's numbers the kernels read, one float64 array (see ``_pose`` for the layout)."""
    lo = np.asarray(ik.q_lower, dtype=np.float64) - 1e-12
    hi = np.asarray(ik.q_upper, dtype=np.float64) + 1e-12
    head = [ik.d1, ik.L2, ik.L3, ik.L4, ik.d7, ik.reach_tol_m, ik.shoulder_tol_m]
    head.append(ik.shoulder_lock_m)
    tail = [ik.wrist_lock_sin]
    return np.concatenate([np.asarray(ik.offsets, dtype=np.float64), head, lo, hi, tail])


def kernels() -> tuple | None:
    """(one, batch), the compiled kernels once loaded (see :func:`load`), else None."""
    if _loaded is not None:
        return _loaded if ENABLED else None
    if ENABLED and _state["spent"] >= LOAD_AFTER_S and "tried" not in _state:
        return load()
    return None


def charge(seconds: float) -> None:
    """Count an estimated time spent in the reference kernels [s] towards loading numba."""
    _state["spent"] += seconds


def load() -> tuple | None:
    """Load numba and the compiled kernels now (compiling them on a cold cache); None if numba
    is not installed or :data:`ENABLED` is False."""
    global _loaded
    if ENABLED and _loaded is None and "tried" not in _state:
        _state["tried"] = True
        _loaded = _build()
    return _loaded if ENABLED else None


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
