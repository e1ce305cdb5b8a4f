"""The paper's claims on the default valve, through the float32 firmware in SIL."""

import numpy as np
import pytest

from egrctl.cmd_sim import run_paper
from egrctl.plant import derived
from egrctl.sil import simulate
from egrctl.valve import default_valve


@pytest.fixture(scope="module")
def valve():
    return default_valve()


@pytest.fixture(scope="module")
def paper(valve):
    metrics, arrays = run_paper(valve)
    return metrics, arrays


def test_conventional_hunts_and_keeps_hunting(paper):
    m, a = paper
    c = m["fig10_conventional"]
    assert c["hunting"] and c["pp_last_1s_pct"] > 2.0
    assert c["settling_time_s"] is None
    # persists over 5 s: every 1 s window from 1 s on has a pp above 2 %
    t, x = a["fig10_conventional"]["t"], a["fig10_conventional"]["position_pct"]
    for t0 in np.arange(1.0, 5.0, 1.0):
        sel = (t >= t0) & (t < t0 + 1.0)
        assert np.ptp(x[sel]) > 2.0, t0
    assert c["slips_per_s"] >= 2


def test_proposed_80_does_not_hunt_and_stops_in_band(paper):
    p = paper[0]["fig10_proposed"]
    assert not p["hunting"] and p["pp_last_1s_pct"] <= 0.2
    assert abs(p["steady_error_pct"]) <= 0.05 * 80
    # the error is the friction-limited residual the paper reports (3.4 %), not zero
    assert 0.5 < abs(p["steady_error_pct"]) < 80 * 0.05
    # it may sit right at breakaway (current noise gives micro-slips), but it does not move


def test_proposed_100_settles_fast(paper):
    p = paper[0]["fig9_100"]
    assert p["settling_time_s"] is not None and p["settling_time_s"] < 0.3
    assert not p["hunting"]


def test_proposed_10_takes_clearly_longer(paper):
    m = paper[0]
    p10, p100 = m["fig9_10"], m["fig9_100"]
    assert p10["rest_time_s"] is not None, "the 10 % step must come to rest within the run"
    assert p10["rest_time_s"] > 5 * p100["rest_time_s"]
    assert p10["rest_time_s"] > 1.0  # seconds of stick-slip ratcheting
    assert not p10["hunting"]


@pytest.mark.parametrize("key,pos", [("fig4", 0), ("fig4_mid_stroke", 50)])
def test_fig4_static_friction(paper, valve, key, pos):
    f = paper[0][key]
    expected = derived(valve)["static_friction_with_spring_coulomb_A"][pos]
    assert f["static_friction_A"] == pytest.approx(expected, rel=0.03)
    assert 10.4 <= f["static_friction_A"] <= 10.8


def test_fig4_speed_jumps_after_breakaway(paper):
    a = paper[1]["fig4"]
    k = np.flatnonzero(a["stuck"] == 0)[0]
    assert np.all(a["speed_rpm"][:k] == 0)
    assert np.max(a["speed_rpm"][k : k + 200]) > 20  # within 10 ms


def test_sil_is_deterministic_and_seed_matters(valve):
    a = simulate(valve, "proposed", 50.0, 0.5, seed=3)["arrays"]
    b = simulate(valve, "proposed", 50.0, 0.5, seed=3)["arrays"]
    c = simulate(valve, "proposed", 50.0, 0.5, seed=4)["arrays"]
    assert np.array_equal(a["position_pct"], b["position_pct"])
    assert not np.array_equal(a["current_meas_A"], c["current_meas_A"])


def test_setpoint_forms_and_overrides(valve):
    steps = simulate(valve, "proposed", [(0.0, 20.0), (0.5, 60.0)], 1.0)
    assert len(steps["segments"]) == 2 and steps["segments"][1]["setpoint_pct"] == 60.0
    n = 20000
    arr = simulate(valve, "proposed", np.full(n, 60.0), 1.0)
    assert arr["metrics"]["setpoint_pct"] == 60.0
    soft = simulate(valve, "proposed", 80.0, 1.0, options={"proposed.kp_A_per_pct": 1.0})
    assert soft["metrics"]["final_pct"] != pytest.approx(arr["metrics"]["final_pct"])


def test_sensor_fault_puts_output_in_safe_state(valve):
    r = simulate(valve, "proposed", 60.0, 0.6, adc_fault_at_s=0.3, adc_fault_value=1023)
    a = r["arrays"]
    after = a["t"] >= 0.3 + 1e-3
    assert np.all(a["duty"][after] == 0.0)
    assert np.all(a["flags"][after] & 1)  # EGRFW_FLAG_POS_SENSOR_FAULT, latched
    assert not np.any(a["flags"][a["t"] < 0.29] & 1)
