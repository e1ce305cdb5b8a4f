"""precision's online adaptation of the friction over the valve's life: the sticking DTC sets
before the aged valve can no longer open at i_max, the valve keeps its demands until then,
and the adapted breakaways show in the telemetry."""

import numpy as np
import pytest

import egrctl
from egrctl.cycles import no_open_factor, run_cycle, standard_cycle
from egrctl.sil import simulate


@pytest.fixture(scope="module")
def valve():
    return egrctl.default_valve()


def _time_at_factor(cyc, factor: float) -> float:
    a = cyc.conditions.ageing
    return float(np.interp(factor, a.value, a.t_s))


def test_life_run_sets_the_sticking_dtc_before_the_valve_cannot_open(valve):
    cyc = standard_cycle("life", valve, 1200.0, 0)
    r = run_cycle(valve, "precision", cyc, tuned_for=valve)
    codes = {d["code"]: d for d in r["dtcs"]}
    assert set(codes) == {"P1413"}  # sticking, nothing else
    t_no_open = _time_at_factor(cyc, no_open_factor(valve))
    assert codes["P1413"]["first_failed_s"] < t_no_open - 60.0  # well before the valve stops opening
    assert r["holds_within_0.25_pct"] == 1.0 and r["hunting_holds"] == 0  # and it keeps working


def test_adapted_breakaway_rises_with_the_friction_and_shows_in_the_telemetry(valve):
    cyc = standard_cycle("life", valve, 400.0, 0)  # the same ageing, three times faster
    steps = [(float(t), float(x)) for t, x in zip(cyc.setpoint.t_s, cyc.setpoint.value, strict=True)]
    r = simulate(valve, "precision", steps, 400.0, seed=0, record_every=2000, conditions=cyc.conditions)
    a = r["arrays"]
    cal = float(a["prec_adapt_open_A"][0])
    assert a["prec_adapt_close_A"][0] == pytest.approx(cal)  # starts at the calibration
    top = np.maximum(a["prec_adapt_open_A"], a["prec_adapt_close_A"])
    late = top[a["t"] > 300.0]
    assert late.min() > 1.05 * cal and late.max() <= 1.15 * cal * (1 + 1e-6)  # up, within its bound
