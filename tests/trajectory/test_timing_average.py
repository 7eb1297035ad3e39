"""The centred moving average with a time-varying half-width: closed form vs differences."""

from __future__ import annotations

import numpy as np

from longarm.trajectory.timing_average import Backbone, EndWindow, moving_average


def test_varying_window_derivatives_match_differences():
    s = np.linspace(0.0, 2.0, 201)
    x = np.minimum(np.minimum(2.0 * s, 0.8), 2.0 * (2.0 - s)) * (1.0 + 0.3 * np.sin(5.0 * s))
    x[0] = x[-1] = 0.0
    bb = Backbone(s, x)
    win = EndWindow(0.1, 0.25, 0.12, 0.0, bb.T, 0.8)
    h = 1e-4
    t = np.arange(-0.1, bb.T + 0.12 + h / 2, h)
    out = moving_average(bb, t, win)
    sv, sd, sdd, sddd = out[:4]
    assert sv[0] == 0.0 and abs(sv[-1] - 2.0) < 1e-12
    assert np.all(np.diff(sv) >= 0.0)
    # central differences of each closed-form quantity against the next one: s and sd are
    # smooth (max error), sddd jumps where the window's ends cross the backbone's stages
    for f, df, q in ((sv, sd, 100), (sd, sdd, 100), (sdd, sddd, 90)):
        num = (f[2:] - f[:-2]) / (2 * h)
        err = np.percentile(np.abs(num - df[1:-1]), q)
        assert err < 1e-4 * float(np.max(np.abs(df))), (q, err)
    # a constant window of the same width: the derivatives of a plain moving average
    const = EndWindow(0.25, 0.25, 0.25, 0.0, bb.T, 0.8)
    c = moving_average(bb, t, const)
    _, sh, vh, ah = bb.eval(t + 0.25)
    _, sl, vl, al = bb.eval(t - 0.25)
    assert np.allclose(c[1], np.asarray(sh - sl, dtype=float) / 0.5, atol=1e-12)
    assert np.allclose(c[2], (vh - vl) / 0.5, atol=1e-10)
    assert np.allclose(c[3], (ah - al) / 0.5, atol=1e-9)
