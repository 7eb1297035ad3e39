"""Input validation at the public boundary (shapes, finite values), shared by every module.

Private: the functions here raise :class:`longarm.errors.InputError` with a message that names
the argument, the value's shape or content, and what was expected.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from longarm.errors import InputError

__all__ = ["as_batch", "as_finite_array", "as_rotation", "as_transform"]

#: A rotation matrix is orthonormal when |R^T R - I| and |det R - 1| are below this.
ORTHONORMAL_TOL = 1e-9
_ORTHONORMAL_TOL = ORTHONORMAL_TOL


def as_finite_array(
    value: Any, name: str, *, shape: tuple[int | None, ...] | None = None
) -> np.ndarray:
    """``value`` as a float64 array, checked for shape (``None`` = any size) and finiteness."""
    try:
        arr = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise InputError(
            f"{name} must be an array of numbers, got {type(value).__name__}: {exc}",
            value=value,
            field=name,
        ) from None
    if shape is not None:
        ok = arr.ndim == len(shape) and all(
            want is None or want == got for want, got in zip(shape, arr.shape, strict=False)
        )
        if not ok:
            want = _shape_text(tuple("N" if s is None else s for s in shape))
            raise InputError(
                f"{name} must have shape {want}, got shape {arr.shape}", value=value, field=name
            )
    if not np.all(np.isfinite(arr)):
        bad = np.argwhere(~np.isfinite(arr))[0]
        raise InputError(
            f"{name} must be finite, got {arr[tuple(bad)]} at index {tuple(int(i) for i in bad)}",
            value=value,
            field=name,
        )
    return arr


def _shape_text(shape: tuple[int | str, ...]) -> str:
    return "(" + ", ".join(str(s) for s in shape) + ("," if len(shape) == 1 else "") + ")"


def as_batch(value: Any, name: str, tail: tuple[int, ...]) -> tuple[np.ndarray, bool]:
    """Accept a single item of shape ``tail`` or a batch ``(N, *tail)``.

    Returns the batch ``(N, *tail)`` (float64, finite) and whether the input was a single item.
    """
    try:
        arr = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError):
        arr = None
    if arr is not None and arr.shape == tail:
        return as_finite_array(arr, name)[None], True
    if arr is not None and arr.ndim == len(tail) + 1 and arr.shape[1:] == tail:
        return as_finite_array(arr, name), False
    got = f"shape {arr.shape}" if arr is not None else f"{type(value).__name__} {value!r:.40}"
    raise InputError(
        f"{name} must have shape {_shape_text(tail)} or {_shape_text(('N', *tail))} of numbers, got {got}",
        value=value,
        field=name,
    )


def as_rotation(value: Any, name: str, *, tol: float = _ORTHONORMAL_TOL) -> np.ndarray:
    """A (3, 3) or (N, 3, 3) rotation matrix, checked orthonormal with det +1 to ``tol``."""
    arr = as_finite_array(value, name)
    if arr.shape[-2:] != (3, 3):
        raise InputError(
            f"{name} must be (3, 3) rotation(s), got shape {arr.shape}", value=value, field=name
        )
    _check_rotation(arr, name, tol, value)
    return arr


def as_transform(
    value: Any, name: str, *, tol: float = _ORTHONORMAL_TOL
) -> tuple[np.ndarray, bool]:
    """A homogeneous transform (4, 4) or a batch (N, 4, 4), validated.

    Checks finiteness, an orthonormal rotation block with det +1 (to ``tol``), and a last row of
    ``[0, 0, 0, 1]``. Returns the batch ``(N, 4, 4)`` and whether the input was a single pose.
    """
    if isinstance(value, np.ndarray) and value.shape == (4, 4) and value.dtype == np.float64:
        _check_single_transform(value, name, tol)  # fast path for one pose: floats, no temporaries
        return value[None], True
    T, single = as_batch(value, name, (4, 4))
    bottom = T[:, 3, :]
    bad = np.flatnonzero(np.any(np.abs(bottom - np.array([0.0, 0.0, 0.0, 1.0])) > tol, axis=1))
    if bad.size:
        i = int(bad[0])
        raise InputError(
            f"{name}{'' if single else f'[{i}]'} must have last row [0, 0, 0, 1], got {T[i, 3].tolist()}",
            value=value,
            field=name,
        )
    _check_rotation(T[:, :3, :3], name, tol, value, single=single)
    return T, single


def _check_single_transform(T: np.ndarray, name: str, tol: float) -> None:
    rows = T.tolist()
    if not all(math.isfinite(x) for row in rows for x in row):
        as_finite_array(T, name)  # raises with the index of the bad value
    (a, b, c, _), (d, e, f, _), (g, h, i, _), bottom = rows
    if any(abs(x - y) > tol for x, y in zip(bottom, (0.0, 0.0, 0.0, 1.0), strict=True)):
        raise InputError(
            f"{name} must have last row [0, 0, 0, 1], got {bottom}", value=T, field=name
        )
    err = max(
        abs(a * a + d * d + g * g - 1.0),
        abs(b * b + e * e + h * h - 1.0),
        abs(c * c + f * f + i * i - 1.0),
        abs(a * b + d * e + g * h),
        abs(a * c + d * f + g * i),
        abs(b * c + e * f + h * i),
    )
    det = a * (e * i - f * h) - b * (d * i - f * g) + c * (d * h - e * g)
    if err > tol or det < 0:
        raise InputError(
            f"{name} rotation is not orthonormal with det +1 "
            f"(max |R^T R - I| = {err:.3g}, det = {det:.6g}, tolerance {tol:g})",
            value=T,
            field=name,
        )


def _check_rotation(R: np.ndarray, name: str, tol: float, value: Any, single: bool = False) -> None:
    # elementwise on contiguous rows of the nine entries: much faster than batched 3x3 products
    Rb = R.reshape(-1, 3, 3)
    (a, b, c), (d, e, f), (g, h, i) = np.ascontiguousarray(Rb.transpose(1, 2, 0))
    err = np.abs(a * a + d * d + g * g - 1.0)
    for dev in (
        np.abs(b * b + e * e + h * h - 1.0),
        np.abs(c * c + f * f + i * i - 1.0),
        np.abs(a * b + d * e + g * h),
        np.abs(a * c + d * f + g * i),
        np.abs(b * c + e * f + h * i),
    ):
        np.maximum(err, dev, out=err)
    det = a * (e * i - f * h) - b * (d * i - f * g) + c * (d * h - e * g)
    bad = (err > tol) | (det < 0)
    if bad.any():
        k = int(np.flatnonzero(bad)[0])
        where = "" if (single or Rb.shape[0] == 1) else f"[{k}]"
        raise InputError(
            f"{name}{where} rotation is not orthonormal with det +1 "
            f"(max |R^T R - I| = {err[k]:.3g}, det = {det[k]:.6g}, tolerance {tol:g})",
            value=value,
            field=name,
        )
