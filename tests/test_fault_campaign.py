"""The fault campaign (egrctl.campaign, `egrctl faults`): its verdict on a run, a small real
subset through the SIL, the false-alarm runs' bookkeeping, the CLI's errors; and the energy
the SIL counts into the motor (energy_J), against a hand computation."""

import json

import pytest

import egrctl
from egrctl import campaign as cp
from egrctl.faults import FAULT_KINDS


@pytest.fixture(scope="module")
def valve():
    return egrctl.default_valve()


# ------------------------------------------------------------------ energy_J


def test_energy_into_a_locked_motor_is_R_I2_T(valve):
    """Jammed from t = 0 (no back-EMF) at a constant current I for T: the bridge's energy is
    R I^2 T (plus the 1/2 L I^2 of the start, 0.1 mJ here); from the fault at 0 on, all of it."""
    p = valve.params
    current, duration = 5.0, 1.0
    m = egrctl.simulate(valve, "current", 30.0, duration, from_pct=30.0, current_ref_A=current, faults=["jam"])[
        "metrics"
    ]
    hand = p["R_ohm"] * current**2 * duration
    assert m["energy_J"] == pytest.approx(hand, rel=2e-3)
    assert m["energy_after_fault_J"] == m["energy_J"]


def test_energy_counts_without_a_fault_too(valve):
    """The plain loop (no fault) counts it as well: a 0.2 s hold at 4 A is R I^2 T."""
    m = egrctl.simulate(valve, "current", 30.0, 0.2, from_pct=0.0, current_ref_A=-4.0)["metrics"]
    assert m["energy_J"] == pytest.approx(valve.params["R_ohm"] * 16.0 * 0.2, rel=2e-2)
    assert m["energy_after_fault_J"] is None


# ------------------------------------------------------------------ the verdict


def _metrics(**kw):
    m = {
        "dtcs": [],
        "safe_state_s": None,
        "peak_true_current_after_fault_A": 10.0,
        "peak_short_current_A": None,
        "over_current_longest_s": 0.0,
        "energy_after_fault_J": 1.0,
        "duty_nonfinite_ticks": 0,
    }
    m.update(kw)
    return m


def _final(pct=30.0, off=False):
    return {
        "final_pct": pct,
        "final_setpoint_pct": 30.0,
        "switched_off": off,
        "reference_final_pct": 30.0,
        "over_current_driving_s": 0.0,
        "over_current_bridge_off_s": 0.0,
    }


def _dtc(code, t):
    return {"code": code, "first_failed_s": t, "status": 39}


POS_OPEN = cp.CASE_BY_NAME["pos_open"]


def test_a_fault_detected_in_time_passes_and_one_not_detected_shows_as_such():
    ok = cp.judge(
        POS_OPEN, "hold", 3.2, _metrics(dtcs=[_dtc("P0406", 3.205)], safe_state_s=3.205), _final(0.0, True), 20
    )
    assert ok["detected"] and ok["pass"] and ok["detection_s"] == pytest.approx(0.005)
    assert ok["safe_state_after_s"] == pytest.approx(0.005) and ok["dtcs"][0]["code"] == "P0406"
    none = cp.judge(POS_OPEN, "hold", 3.2, _metrics(), _final(), 20)
    assert none["detected"] is False and none["detection_s"] is None and not none["pass"]
    late = cp.judge(POS_OPEN, "hold", 3.2, _metrics(dtcs=[_dtc("P0406", 3.25)], safe_state_s=3.25), _final(), 20)
    assert late["detected"] and not late["pass_detection"] and not late["pass"]
    wrong = cp.judge(POS_OPEN, "hold", 3.2, _metrics(dtcs=[_dtc("P0405", 3.201)], safe_state_s=3.201), _final(), 20)
    assert wrong["detected"] is False and wrong["other_dtcs"] == ["P0405"] and not wrong["pass"]


def test_over_current_dtcs_before_the_fault_and_a_jams_direction():
    long_oc = _metrics(dtcs=[_dtc("P0406", 3.201)], safe_state_s=3.201, over_current_longest_s=1.5e-3)
    assert not cp.judge(POS_OPEN, "hold", 3.2, long_oc, _final(), 20)["pass_current"]
    early = _metrics(dtcs=[_dtc("P0404", 1.0), _dtc("P0406", 3.201)], safe_state_s=3.201)
    r = cp.judge(POS_OPEN, "hold", 3.2, early, _final(), 20)
    assert r["dtcs_before_fault"] == ["P0404"] and not r["pass"]
    jam = cp.CASE_BY_NAME["jam"]
    hold = cp.judge(jam, "hold", 3.2, _metrics(dtcs=[_dtc("P042F", 3.8)], safe_state_s=3.9), _final(60.0, True), 20)
    assert hold["intended"] == ["P042F", "P042E"] and hold["reference_s"] == cp.STEP2_AT_S  # the next move closes
    assert hold["detection_s"] == pytest.approx(0.3) and hold["pass"]
    move = cp.judge(jam, "move", 2.52, _metrics(dtcs=[_dtc("P042F", 2.8)], safe_state_s=2.9), _final(), 20)
    assert move["intended"] == ["P042E"] and not move["detected"]


def test_a_ride_through_fault_passes_on_the_setpoint_without_a_dtc():
    spike = cp.CASE_BY_NAME["cur_spike"]
    assert cp.judge(spike, "hold", 3.2, _metrics(), _final(30.3), 20)["pass"]
    assert not cp.judge(spike, "hold", 3.2, _metrics(), _final(35.0), 20)["pass_reaction"]
    assert not cp.judge(spike, "hold", 3.2, _metrics(dtcs=[_dtc("P0409", 3.2)]), _final(), 20)["pass"]
    assert not cp.judge(spike, "hold", 3.2, _metrics(), _final(30.0, off=True), 20)["pass"]  # switched off


def test_every_fault_kind_is_in_the_campaign_with_the_firmwares_codes():
    cp.check_cases()
    assert {c.kind for c in cp.CASES} == set(FAULT_KINDS)
    names = cp.dtc_names()
    assert names["P0405"].endswith("circuit low") and names["U0401"].startswith("Invalid data")


# ------------------------------------------------------------------ a small campaign through the SIL


def _assert_run_records(runs) -> None:
    for r in runs:
        for key in ("detected", "dtcs", "detection_s", "safe_state_after_s", "peak_true_current_after_fault_A",
                    "energy_after_fault_J", "final_pct", "pass"):  # fmt: skip
            assert key in r
        assert r["energy_after_fault_J"] >= 0.0


def _assert_detected_in_time(runs) -> None:
    for r in runs:
        assert r["detected"] and r["detection_s"] <= 0.010 and r["safe_state_after_s"] is not None


def _assert_not_detected(runs) -> None:
    for r in runs:
        assert r["detected"] is False and not r["pass"]


def test_a_small_campaign_detects_what_it_can_and_reports_what_it_cannot(valve):
    """pos_open (the range check: P0406 within 10 ms) and an offset of 0.3 % of stroke, which no
    monitor can see (the valve simply holds 0.3 % off): it must show as not detected."""
    tiny = cp.Case("pos_offset_tiny", "pos_offset", 0.3, "position", ("P1409",), "off", "0.3 % offset")
    res = cp.run_campaign([valve], ["precision"], [POS_OPEN, tiny], ["move", "hold"])
    assert [r["case"] for r in res["runs"]] == ["pos_open", "pos_open", "pos_offset_tiny", "pos_offset_tiny"]
    _assert_run_records(res["runs"])
    _assert_detected_in_time(r for r in res["runs"] if r["case"] == "pos_open")
    _assert_not_detected(r for r in res["runs"] if r["case"] == "pos_offset_tiny")
    s = res["summary"]
    assert s["runs"] == 4 and s["detected"] == 2 and s["by_case"]["pos_offset_tiny"]["detection_rate"] == 0.0
    table = cp.markdown(res)
    assert "| pos_offset_tiny |" in table and "FAIL: detection" in table and "P0406" in table


def test_the_false_alarm_runs_count_dtcs_and_stopped_control(valve, tmp_path):
    tol = tmp_path / "tol.toml"
    tol.write_text('name = "t"\n[tolerances]\nTs_Nm = { rel = 0.05 }\n')
    h = cp.run_healthy([valve], ["precision"], tol, variants=2, trace_s=6.0)
    assert h["runs"] == 3 and len(h["sweep"]["runs"]) == 2 and len(h["trace"]["runs"]) == 1
    assert h["false_dtc_runs"] == sum(bool(r["dtcs"]) for r in h["trace"]["runs"]) + sum(
        bool(v["controllers"]["precision"]["dtcs"]) for v in h["sweep"]["runs"]
    )
    assert h["trace"]["runs"][0]["vbat_min_V"] < 7.0  # the engine start's dip is in the trace


# ------------------------------------------------------------------ the command line


def test_egrctl_faults_writes_the_table_and_json_with_provenance(tmp_path):
    from cli_runner import egrctl as run_cli

    r = run_cli(
        "faults", "--out", str(tmp_path), "--valves", "valves/default.toml", "--controllers", "precision",
        "--cases", "pos_short", "--phases", "hold", "--skip-healthy", "--jobs", "1", "--quiet",
    )  # fmt: skip
    assert r.returncode == 0, r.stderr
    doc = json.loads((tmp_path / "faults.json").read_text())
    assert doc["provenance"]["command"].startswith("egrctl faults") and doc["false_alarm"] is None
    (run,) = doc["campaign"]["runs"]
    assert run["case"] == "pos_short" and run["intended"] == ["P0405"]
    assert "| pos_short |" in (tmp_path / "faults.md").read_text()
    assert "1 runs" in r.stdout


@pytest.mark.parametrize(
    "args, words",
    [
        (("--cases", "pos_nothing"), "unknown case"),
        (("--phases", "sideways"), "unknown phase"),
        (("--healthy", "--skip-healthy"), "give one"),
        (("--trace-s", "1"), "--trace-s"),
        (("--valves", "nope.toml"), "nope.toml"),
        (("--controllers", "fuzzy"), "unknown controller"),
    ],
)
def test_bad_campaign_options_are_one_line_exit_2(tmp_path, capsys, args, words):
    from egrctl.cli import main

    try:  # in this process: argparse's errors exit, egrctl's return 2
        rc = main(["faults", "--out", str(tmp_path / "o"), "--skip-healthy", *args])
    except SystemExit as e:
        rc = e.code
    err = capsys.readouterr().err
    assert rc == 2 and err.count("\n") == 1 and words in err, err
    assert not (tmp_path / "o").exists()


# ------------------------------------------------------------------ DTCs in the log and on the plot


def test_dtcs_are_log_channels_with_their_codes_and_plot_markers(valve, tmp_path):
    from asammdf import MDF

    from egrctl.plots import plot_response
    from egrctl.sil_log import write_sil_log

    r = egrctl.simulate(valve, "precision", [(0.05, 40.0)], 0.12, from_pct=20.0, faults=["pos_open@0.08"])
    (dtc,) = r["metrics"]["dtcs"]
    assert dtc["code"] == "P0406" and 0.08 <= dtc["first_failed_s"] <= 0.09
    path = write_sil_log(tmp_path / "run.mf4", r["arrays"], valve.params["vbat_V"])
    with MDF(path) as mdf:
        failed = mdf.get("dtc_failed").samples
        reaction = mdf.get("reaction").samples
    assert failed[0] == b"" or failed[0] in (0, b"0")  # nothing failed at the start
    assert failed[-1].startswith(b"P0406 EGR position sensor A circuit high") and reaction[-1] == b"off"
    import matplotlib.pyplot as plt

    from egrctl.plots import mark_dtcs

    fig, ax = plt.subplots(2, 1)
    assert mark_dtcs(ax, r["metrics"]["dtcs"]) == 1
    assert [t.get_text() for t in ax[0].texts] == ["P0406"]
    plt.close(fig)
    assert plot_response(r["arrays"], tmp_path / "run.png", "t", None, dtcs=r["metrics"]["dtcs"]).stat().st_size > 1000


def test_over_current_runs_are_split_by_what_the_bridge_did_before():
    import numpy as np

    i = np.zeros(100)
    enable = np.ones(100, dtype=np.uint8)
    i[11:15] = 30.0  # driven: 4 periods over, after enabled periods
    enable[50:70] = 0
    i[51:61] = -40.0  # braking with the bridge off: 10 periods
    a = {"current_A": i, "enable": enable}
    driving, off = cp.over_current_runs(a, 0.0, 22.0)
    assert driving == pytest.approx(4 * 50e-6) and off == pytest.approx(10 * 50e-6)
    assert cp.over_current_runs(a, 40 * 50e-6, 22.0) == (0.0, pytest.approx(10 * 50e-6))  # from the fault on


def test_a_coasting_bridge_carries_no_current_once_off_a_braking_one_does(valve):
    """The position signal opens in mid-move: the bridge goes off at 600 rpm. Braking (both low
    sides on) the back-EMF drives nearly twice i_max through the motor; coasting, it is below 0.1 A
    two periods on and stays so (the back-EMF is below the supply), and the valve rolls on."""
    import numpy as np

    out = {}
    for bridge in ("brake", "coast"):
        r = egrctl.simulate(
            valve, "precision", [(0.05, 60.0)], 0.1, from_pct=20.0, faults=["pos_open@0.065"], bridge_off=bridge
        )
        a, m = r["arrays"], r["metrics"]
        k = int(np.argmax(a["enable"][int(0.065 / 50e-6) :] == 0)) + int(0.065 / 50e-6)
        out[bridge] = (np.abs(a["current_A"][k + 2 :]).max(), a["position_pct"][-1] - a["position_pct"][k], m)
    assert out["brake"][0] > 1.5 * valve.params["i_max_A"] and out["coast"][0] < 0.1
    assert out["coast"][1] > out["brake"][1]  # it rolls further without the braking torque
    assert out["coast"][2]["over_current_longest_s"] == 0.0
    with pytest.raises(egrctl.EgrctlError, match="bridge_off"):
        egrctl.simulate(valve, "precision", 30.0, 0.01, bridge_off="float")
