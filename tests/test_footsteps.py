"""Footholds and timing of the walk."""

import numpy as np
import pytest

from antislip.footsteps import DOUBLE, LEFT, RIGHT, build_timeline

KW = dict(
    step_length=0.44,
    step_width=0.172,
    steps=6,
    cycle=0.528,
    double_support_ratio=0.1,
    ankle_height=0.08,
    dt=0.001,
    t_stand=1.8,
    t_start_shift=0.6,
    t_final_ds=1.0,
    t_end_stand=1.0,
)


def test_footholds_strides_and_closing_step():
    tl = build_timeline(**KW)
    assert len(tl.swings) == 7  # six strides + closing step
    d = [sw.distance for sw in tl.swings]
    assert d[0] == pytest.approx(0.44) and d[-1] == pytest.approx(0.44)
    assert all(x == pytest.approx(0.88) for x in d[1:-1])  # D = 2S (NOTES.md)
    assert [sw.leg for sw in tl.swings] == [1, 0, 1, 0, 1, 0, 1]  # right foot first
    last = tl.swings[-1]
    assert last.p_to[0] == pytest.approx(6 * 0.44)
    assert all(abs(sw.dy) == pytest.approx(0.172) for sw in tl.swings)


def test_phase_durations_and_support_labels():
    tl = build_timeline(**KW)
    assert tl.t_ss == pytest.approx(0.475) and tl.t_ds == pytest.approx(0.053)
    for sw in tl.swings:
        sup = RIGHT if sw.leg == 0 else LEFT
        assert np.all(tl.support[sw.k0 : sw.k0 + sw.n] == sup)
        assert tl.support[sw.k0 + sw.n] == DOUBLE
    assert np.all(tl.support[: int(1.8 / 0.001)] == DOUBLE)
    # the standing phase is longer than the preview horizon before the weight shift
    assert tl.zmp_knots[1, 0] == pytest.approx(1.8)


def test_without_closing_step():
    tl = build_timeline(**KW, closing_step=False)
    assert len(tl.swings) == 6
