"""Shared fixtures and tolerance constants.

Tolerances are scaled to the arm (lengths of metres, reach about 15 m): 1e-12 m is about 70
ulps of 15 m, the floor of double-precision chains of seven transforms.
"""

from __future__ import annotations

import numpy as np
import pytest

from longarm import LongArm

#: Agreement of two forward kinematics [m] and [rad].
FK_TOL_M = 1e-12
FK_TOL_RAD = 1e-12
#: Analytic derivative vs central finite differences with step 1e-6 (error ~ h^2 * |d3f|).
FD_TOL = 1e-6
#: Two implementations of the same analytic formula (rounding only).
SAME_FORMULA_TOL = 1e-10


@pytest.fixture(scope="session")
def arm() -> LongArm:
    return LongArm.load()


@pytest.fixture
def rng() -> np.random.Generator:
    return np.random.default_rng(20261213)
