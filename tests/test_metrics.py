"""The metric definitions: steps are judged from the true position at their start."""

import numpy as np
import pytest

from egrctl.metrics import (
    TARGET_SMALL_SETTLE_S,
    Segment,
    segments_from_setpoint,
    step_metrics,
    target_hold_metrics,
)

DT = 1e-3


def run(levels, hold_s=1.0):
    """A setpoint staircase sampled at 1 kHz: each level held hold_s."""
    n = int(round(hold_s / DT))
    sp = np.repeat(np.asarray(levels[1:], dtype=float), n)
    return np.arange(sp.size) * DT, sp


def test_segments_without_position_assume_each_target_was_reached():
    t, sp = run((0, 30, 80, 50))
    segs = segments_from_setpoint(t, sp, 0.0)
    assert [s.setpoint_pct for s in segs] == [30, 80, 50]
    assert [s.start_pct for s in segs] == [0, 30, 80]
    assert [s.commanded_from_pct for s in segs] == [0, 30, 80]
    assert segs[1].t0 == pytest.approx(1.0) and segs[1].t1 == pytest.approx(2.0)


def test_segments_with_position_start_where_the_valve_really_is():
    t, sp = run((0, 30, 80, 50))
    x = np.where(t < 0.05, 600 * t, 29.95)  # reaches 30, then never moves again
    segs = segments_from_setpoint(t, sp, 0.0, x)
    assert [s.start_pct for s in segs] == pytest.approx([0.0, 29.95, 29.95])
    assert [s.commanded_from_pct for s in segs] == [0, 30, 80]  # the commanded steps stay available
    assert segs[2].from_setpoint_pct == 80


def test_a_valve_that_does_not_move_has_no_overshoot():
    t, sp = run((0, 30, 80, 50))
    x = np.where(t < 0.05, 600 * t, 29.95)
    stuck = (t >= 0.05).astype(np.uint8)
    segs = segments_from_setpoint(t, sp, 0.0, x)
    m = [step_metrics(t, x, stuck, s, 0.5) for s in segs]
    assert m[2]["overshoot_pct"] == 0.0  # stuck at 29.95 below 50: not 20 % past it
    assert m[2]["start_pct"] == pytest.approx(29.95)
    assert m[2]["steady_error_pct"] == pytest.approx(-20.05)
    # the old assumption (the valve was at 80) measures the gap as a downward overshoot
    old = segments_from_setpoint(t, sp, 0.0)
    assert step_metrics(t, x, stuck, old[2], 0.5)["overshoot_pct"] == pytest.approx(20.05)


def test_overshoot_is_past_the_setpoint_in_the_direction_of_the_actual_move():
    # commanded 80 -> 50 (down), but the valve stopped at 30: it moves up and overshoots 50 by 2
    t = np.arange(1000) * DT
    x = np.interp(t, [0.0, 0.05, 0.1, 0.3], [30.0, 52.0, 50.0, 50.0])
    seg = Segment(0.0, 1.0, 50.0, 30.0, 80.0)
    m = step_metrics(t, x, np.zeros(t.size, dtype=np.uint8), seg, 0.5)
    assert m["overshoot_pct"] == pytest.approx(2.0)
    # a real downward move from 80 that dips to 49 overshoots by 1
    x = np.interp(t, [0.0, 0.05, 0.1, 0.3], [80.0, 49.0, 50.0, 50.0])
    m = step_metrics(t, x, np.zeros(t.size, dtype=np.uint8), Segment(0.0, 1.0, 50.0, 80.0, 80.0), 0.5)
    assert m["overshoot_pct"] == pytest.approx(1.0)


def test_segment_keeps_its_four_field_form():
    seg = Segment(0.0, 1.0, 50.0, 40.0)  # as sil.segment() builds it
    assert seg.from_setpoint_pct is None and seg.commanded_from_pct == 40.0


def test_settle_limit_follows_the_commanded_step():
    t = np.arange(1000) * DT
    x = np.full(t.size, 30.0)
    still = np.ones(t.size, dtype=np.uint8)
    # commanded 50 -> 51 (a small step, 100 ms) although the valve is stuck at 30
    h = target_hold_metrics(t, x, still, Segment(0.0, 1.0, 51.0, 30.0, 50.0), bound_s=0.05)
    assert h["settle_limit_s"] == pytest.approx(TARGET_SMALL_SETTLE_S)
    assert h["overshoot_pct"] == 0.0 and h["ok_overshoot"]
    assert not h["ok_error"] and not h["ok_settling"] and not h["pass"]
    # a large commanded step: 1.3x its bound
    h = target_hold_metrics(t, x, still, Segment(0.0, 1.0, 80.0, 30.0, 30.0), bound_s=0.05)
    assert h["settle_limit_s"] == pytest.approx(0.065)
