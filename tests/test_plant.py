"""Physics of the C plant: stick-slip, breakaway, motor, stops, spring, determinism."""

import math

import numpy as np
import pytest

import egrctl
from egrctl._native import ffi, lib
from egrctl.plant import PERIOD_S, c_model, c_state, derived, new_record
from egrctl.valve import default_valve


@pytest.fixture(scope="module")
def valve():
    return default_valve()


def hold_duty(valve, current_A, seconds):
    """Duty that holds a constant current at standstill (no back-EMF)."""
    p = valve.params
    return np.full(int(seconds / PERIOD_S), current_A * p["R_ohm"] / p["vbat_V"])


@pytest.mark.parametrize("sign", [+1, -1])
def test_stuck_valve_below_breakaway_does_not_creep(valve, sign):
    d = derived(valve)
    spring = d["spring_A"][50]
    cap = d["static_friction_with_spring_coulomb_A"][50]
    out = egrctl.simulate_open_loop(valve, hold_duty(valve, spring + sign * 0.9 * cap, 1.0), position_pct=50.0)
    assert out["stuck"].all()
    assert np.ptp(out["theta_rad"]) == 0.0  # exactly: no creep at all
    assert np.all(out["speed_rpm"] == 0.0)
    # the current really did reach 90 % of the breakaway level
    assert out["current_A"][-1] == pytest.approx(spring + sign * 0.9 * cap, rel=1e-3)


def test_just_above_breakaway_moves(valve):
    d = derived(valve)
    i = d["spring_A"][50] + 1.01 * d["static_friction_with_spring_coulomb_A"][50]
    out = egrctl.simulate_open_loop(valve, hold_duty(valve, i, 0.05), position_pct=50.0)
    assert not out["stuck"][-1]
    assert out["position_pct"][-1] > 50.5


def test_breakaway_mid_stroke_is_static_plus_spring_coulomb(valve):
    d = derived(valve)
    ramp = egrctl.current_ramp(valve, position_pct=50.0, rate_A_per_s=10.0)
    res = egrctl.breakaway(ramp, valve)
    expected = d["static_friction_with_spring_coulomb_A"][50]  # Ts + Tcol sin(phi), about 10.7 A
    assert 10.5 < expected < 10.9
    assert res["static_friction_A"] == pytest.approx(expected, rel=0.02)
    assert res["breakaway_current_A"] == pytest.approx(expected + d["spring_A"][50], rel=0.02)


def test_breakaway_from_closed_stop_adds_spring_preload(valve):
    d = derived(valve)
    ramp = egrctl.current_ramp(valve, position_pct=0.0, rate_A_per_s=10.0)
    res = egrctl.breakaway(ramp, valve)
    preload = d["spring_A"][0]
    assert preload == pytest.approx(1.0, abs=0.05)
    assert res["breakaway_current_A"] == pytest.approx(
        preload + d["static_friction_with_spring_coulomb_A"][0], rel=0.02
    )
    # and the static friction part alone is Ts plus the spring Coulomb part
    assert res["static_friction_A"] == pytest.approx(d["static_friction_with_spring_coulomb_A"][0], rel=0.02)


def test_closing_breakaway_is_negative_and_symmetric(valve):
    d = derived(valve)
    ramp = egrctl.current_ramp(valve, position_pct=50.0, rate_A_per_s=-10.0)
    res = egrctl.breakaway(ramp, valve)
    assert res["static_friction_A"] == pytest.approx(d["static_friction_with_spring_coulomb_A"][50], rel=0.02)
    assert res["breakaway_current_A"] < 0


def frictionless(valve):
    return valve.with_params(
        Ts_Nm=0.0,
        Tc_Nm=0.0,
        B_Nm_s_per_rad=0.0,
        spring_stiffness_N_per_mm=0.0,
        spring_preload_mm=0.0,
        spring_coulomb_Nm=0.0,
        current_noise_A=0.0,
    )


def test_voltage_step_matches_analytic_dc_motor(valve):
    v0 = frictionless(valve)
    p = v0.params
    duty = 0.25
    n = int(0.006 / PERIOD_S)  # stays well inside the stroke
    out = egrctl.simulate_open_loop(v0, np.full(n, duty), position_pct=10.0)
    R, L, J, k = p["R_ohm"], p["L_H"], p["J_kgm2"], p["kt_Nm_per_A"]
    A = np.array([[-R / L, -k / L], [k / J, 0.0]])
    b = np.array([1.0 / L, 0.0]) * duty * p["vbat_V"]
    lam, V = np.linalg.eig(A)
    Vi = np.linalg.inv(V)
    t = out["t"]
    # x(t) = A^-1 (e^{At} - I) b
    E = np.einsum("ij,tj,jk->tik", V, np.exp(np.outer(t, lam)), Vi).real
    x = np.einsum("ij,tjk,k->ti", np.linalg.inv(A), E - np.eye(2), b)
    i_an, w_an = x[:, 0], x[:, 1]
    assert np.max(np.abs(out["current_A"] - i_an)) <= 0.01 * np.max(np.abs(i_an))
    w_sim = out["speed_rpm"] * math.pi / 30
    assert np.max(np.abs(w_sim - w_an)) <= 0.01 * np.max(np.abs(w_an))
    assert w_an[-1] > 0.9 * duty * p["vbat_V"] / k  # ran long enough to approach no-load speed


def stick_slip_duty(valve):
    """Current pulses that break the valve away and let it re-stick several times."""
    p = valve.params
    k = np.arange(int(1.2 / PERIOD_S))
    t = k * PERIOD_S
    pulse = (t % 0.2) < 0.015
    i = np.where(t < 0.6, np.where(pulse, 17.0, 5.0), np.where(pulse, -8.0, 5.0))
    return i * p["R_ohm"] / p["vbat_V"]


def test_substeps_4_vs_8_agree(valve):
    duty = stick_slip_duty(valve)
    runs = {ns: egrctl.simulate_open_loop(valve, duty, substeps=ns, position_pct=20.0) for ns in (4, 8)}
    for ns, out in runs.items():
        slips = np.count_nonzero(np.diff(out["stuck"].astype(int)) == -1)
        assert slips >= 4, f"{ns} substeps: scenario must stick and slip repeatedly"
    a, b = runs[4]["position_pct"][-1], runs[8]["position_pct"][-1]
    assert abs(a - b) <= 0.2
    assert np.max(np.abs(runs[4]["position_pct"] - runs[8]["position_pct"])) <= 0.5
    assert 0.0 < a < 100.0


def run_with_fast_paths(valve, duty, fast_paths):
    m = c_model(valve)
    m.fast_paths = fast_paths
    s = c_state(m, 20.0, 0)
    rec = new_record(duty.size)
    d = np.ascontiguousarray(duty, dtype=float)
    lib.egr_plant_run_open_loop(m, s, d.size, ffi.cast("double *", ffi.from_buffer(d)), ffi.NULL, rec.c)
    return rec.arrays


def test_whole_period_shortcuts_match_every_substep(valve):
    """The stuck and the fast-sliding whole-period paths give what stepping every sub-step gives."""
    t = np.arange(int(1.0 / PERIOD_S)) * PERIOD_S
    duty = np.concatenate([stick_slip_duty(valve), 0.6 * np.sign(np.sin(2 * math.pi * t / 0.25))])
    fast, slow = (run_with_fast_paths(valve, duty, f) for f in (1, 0))
    moving = np.abs(slow["speed_rpm"]) > 100.0
    assert np.count_nonzero(moving) > 5000 and np.count_nonzero(slow["stuck"]) > 5000
    assert np.max(np.abs(fast["position_pct"] - slow["position_pct"])) <= 1e-5
    assert np.max(np.abs(fast["current_A"] - slow["current_A"])) <= 1e-4  # A, of a 20 A range
    assert np.array_equal(fast["stuck"], slow["stuck"])


@pytest.mark.parametrize("duty,stop", [(1.0, 100.0), (-1.0, 0.0)])
def test_hard_stops_hold(valve, duty, stop):
    start = 50.0
    n = int(0.5 / PERIOD_S)
    out = egrctl.simulate_open_loop(valve, np.full(n, duty), position_pct=start)
    m = c_model(valve)
    assert np.all(out["theta_rad"] >= 0.0) and np.all(out["theta_rad"] <= m.theta_max)
    assert np.all((out["position_pct"] >= -1e-9) & (out["position_pct"] <= 100.0 + 1e-9))
    assert out["position_pct"][-1] == pytest.approx(stop, abs=1e-9)
    last = out["position_pct"][n // 2 :]
    assert np.ptp(last) == 0.0 and np.all(out["stuck"][n // 2 :] == 1)


def test_spring_hysteresis_between_directions(valve):
    """Quasi-static sweep up then down: the spring torque seen from the motor side
    (motor torque - inertia - gear friction) differs by 2 Tcol sin(phi)."""
    p = valve.params
    v0 = valve.with_params(current_noise_A=0.0)
    n = int(2.5 / PERIOD_S)
    # a low voltage sweeps slowly; the direction flips at mid-run
    duty = np.where(np.arange(2 * n) < n, 0.22, -0.05)
    out = egrctl.simulate_open_loop(v0, duty, position_pct=2.0)
    w = out["speed_rpm"] * math.pi / 30
    torque_spring = p["kt_Nm_per_A"] * out["current_A"] - p["J_kgm2"] * np.gradient(w, PERIOD_S) - out["friction_Nm"]
    pos = out["position_pct"]
    up = (np.arange(2 * n) < n) & (w > 1.0)
    down = (np.arange(2 * n) >= n) & (w < -1.0)
    grid = np.linspace(25, 75, 11)
    assert pos[up].min() < 25 and pos[up].max() > 75, "the opening sweep must cover the grid"
    assert pos[down].min() < 25 and pos[down].max() > 75, "the closing sweep must cover the grid"
    o_up = np.argsort(pos[up])
    o_dn = np.argsort(pos[down])
    t_up = np.interp(grid, pos[up][o_up], torque_spring[up][o_up])
    t_dn = np.interp(grid, pos[down][o_dn], torque_spring[down][o_dn])
    m = c_model(valve)
    from egrctl._native import lib

    expected = np.array([2 * lib.egr_plant_spring_coulomb_Nm(m, lib.egr_plant_theta_from_pct(m, g)) for g in grid])
    assert np.allclose(t_up - t_dn, expected, atol=0.05 * expected.max())
    assert expected.min() > 0.08  # 2 * 0.06 * sin(>40 deg)


def test_same_seed_is_bit_identical(valve):
    duty = stick_slip_duty(valve)
    a = egrctl.simulate_open_loop(valve, duty, seed=7, position_pct=20.0)
    b = egrctl.simulate_open_loop(valve, duty, seed=7, position_pct=20.0)
    c = egrctl.simulate_open_loop(valve, duty, seed=8, position_pct=20.0)
    for k in a:
        assert np.array_equal(a[k], b[k]), k
    assert not np.array_equal(a["current_meas_A"], c["current_meas_A"])
    noise = a["current_meas_A"] - a["current_A"]
    assert np.std(noise) == pytest.approx(valve.params["current_noise_A"], rel=0.05)
    assert abs(np.mean(noise)) < 0.005


def test_position_sensor_lag_and_quantisation(valve):
    out = egrctl.simulate_open_loop(valve, np.full(int(0.3 / PERIOD_S), 0.5), position_pct=10.0)
    meas = out["position_meas_pct"]
    steps = np.unique(np.round(np.diff(np.unique(meas)), 9))
    assert np.allclose(steps, 0.1)  # 1000 counts over the stroke
    moving = np.abs(np.gradient(out["position_pct"])) > 1e-4
    lagging = (meas[moving] < out["position_pct"][moving] - 0.05).mean()
    assert lagging > 0.9  # a lagging sensor reads behind while opening


def test_lugre_option_holds_and_breaks_away(valve):
    lug = valve.with_params(current_noise_A=0.0)
    lug.friction_model = "lugre"
    d = derived(valve)
    cap = d["static_friction_with_spring_coulomb_A"][50]
    spring = d["spring_A"][50]
    held = egrctl.simulate_open_loop(lug, hold_duty(valve, spring + 0.8 * cap, 0.5), position_pct=50.0)
    assert abs(held["position_pct"][-1] - 50.0) < 0.05  # only bristle pre-sliding
    ramp = egrctl.current_ramp(lug, position_pct=50.0, rate_A_per_s=10.0)
    peak = float(np.max(ramp["current_A"]))
    assert peak - spring == pytest.approx(cap, rel=0.05)
    # the breakaway test sees through pre-sliding (its first micro-motion is not breakaway)
    res = egrctl.breakaway(ramp, lug)
    assert res["static_friction_A"] == pytest.approx(cap, rel=0.05)
    assert res["breakaway_time_s"] > 0.5


@pytest.mark.parametrize("friction_model", ["karnopp", "lugre"])
def test_friction_record_at_an_end_stop_is_the_static_reaction(valve, friction_model):
    """Against a stop the stop takes the motor torque: the recorded friction is not a stale sliding value."""
    v = valve.with_params(current_noise_A=0.0)
    v.friction_model = friction_model
    out = egrctl.simulate_open_loop(v, np.full(int(0.5 / PERIOD_S), 1.0), position_pct=50.0)
    at_stop = out["position_pct"] >= 100.0 - 1e-9
    assert np.count_nonzero(at_stop) > 1000
    fr = out["friction_Nm"][at_stop][20:]  # from 1 ms after the impact
    if friction_model == "lugre":
        assert np.all(fr == 0.0)
    else:  # full duty pushes far past the capacity: the friction holds at it, the stop takes the rest
        m = c_model(v)
        cap = v.params["Ts_Nm"] + lib.egr_plant_spring_coulomb_Nm(m, m.theta_max)
        assert np.allclose(fr, cap, rtol=1e-12)


def test_stribeck_curve_is_the_exponential_to_rounding(valve):
    """The plant's inline exp (egr_plant.c: exp_neg) against libm's, over the whole Stribeck
    region: with Tc = B = 0 and Ts = 1 the curve is the exp term alone, so the error shows
    in ulps of exp(-(w/ws)^2) itself; beyond the cut at 6.1 ws the level is Tc."""
    bare = valve.with_params(Tc_Nm=0.0, B_Nm_s_per_rad=0.0, Ts_Nm=1.0)
    m = c_model(bare)
    worst = 0.0
    for w in np.concatenate((np.linspace(1e-9, m.ws_cut * (1 - 1e-12), 50001), [0.5, 1.0, 2.0])):
        w = float(w)
        q = w * m.inv_ws  # the plant's own operations, with libm's exp
        want = math.exp(-q * q)
        got = lib.egr_plant_stribeck_Nm(m, w)
        assert lib.egr_plant_stribeck_Nm(m, -w) == -got
        worst = max(worst, abs(got - want) / math.ulp(want))
    assert worst <= 3, worst
    assert lib.egr_plant_stribeck_Nm(m, m.ws_cut) == 0.0  # Tc = 0 beyond the cut
    # the default valve: the same curve with its Tc and B
    d = c_model(valve)
    p = valve.params
    w = 0.7 * d.ws_radps
    q = w * d.inv_ws
    want = p["Tc_Nm"] + (p["Ts_Nm"] - p["Tc_Nm"]) * math.exp(-q * q) + p["B_Nm_s_per_rad"] * w
    assert lib.egr_plant_stribeck_Nm(d, w) == pytest.approx(want, rel=1e-15)


def test_geometry_models_are_shared_per_parameter_set(valve):
    from egrctl.plant import geometry_model

    a, b = geometry_model(valve), geometry_model(valve.with_params())
    assert a is b  # equal parameters: one set-up
    other = geometry_model(valve.with_params(spring_preload_mm=valve.params["spring_preload_mm"] * 1.1))
    assert other is not a
    th = lib.egr_plant_theta_from_pct(a, 50.0)
    assert lib.egr_plant_spring_elastic_Nm(other, th) > lib.egr_plant_spring_elastic_Nm(a, th)
    lugre = valve.with_params()
    lugre.friction_model = "lugre"
    assert geometry_model(lugre) is not a and geometry_model(lugre).p.friction_model == lib.EGR_FRICTION_LUGRE
