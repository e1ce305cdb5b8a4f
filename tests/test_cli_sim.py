"""`egrctl simulate` / `egrctl paper` outputs and their one-line errors."""

import csv
import json
import subprocess
import sys

import pytest


def run(*args):
    return subprocess.run([sys.executable, "-m", "egrctl.cli", *args], capture_output=True, text=True)


def test_simulate_writes_json_plot_csv_and_mdf(tmp_path):
    j, png, log, mf4 = tmp_path / "m.json", tmp_path / "p.png", tmp_path / "l.csv", tmp_path / "l.mf4"
    r = run(
        "simulate",
        "--controller",
        "proposed",
        "--setpoint",
        "80",
        "--duration",
        "1",
        "--json",
        str(j),
        "--plot",
        str(png),
        "--log",
        str(log),
        "--log-every",
        "10",
    )
    assert r.returncode == 0, r.stderr
    m = json.loads(j.read_text())
    for key in (
        "final_pct",
        "steady_error_pct",
        "pp_last_1s_pct",
        "hunting",
        "settling_time_s",
        "overshoot_pct",
        "slips_per_s",
        "controller",
        "setpoint_pct",
        "sim_seconds",
        "wall_seconds",
    ):
        assert key in m, key
    assert m["controller"] == "proposed" and m["setpoint_pct"] == 80.0 and m["sim_seconds"] == pytest.approx(1.0)
    assert png.stat().st_size > 10_000
    rows = list(csv.DictReader(log.open()))
    assert len(rows) == 2000 and {"time_s", "current_A", "position_pct", "duty", "vbat_V", "speed_rpm"} <= set(rows[0])
    r = run("simulate", "--setpoint", "30", "--duration", "0.2", "--log", str(mf4))
    assert r.returncode == 0, r.stderr
    from asammdf import MDF

    with MDF(mf4) as mdf:
        sig = mdf.get("position_pct")
        assert sig.samples.size == 4000 and sig.unit == "%"


BAD = [
    (["simulate", "--controller", "pid", "--setpoint", "50"], "unknown controller"),
    (["simulate", "--setpoint", "120"], "0..100"),
    (["simulate", "--setpoint", "-5"], "0..100"),
    (["simulate", "--setpoint", "50", "--duration", "-1"], "duration"),
    (["simulate", "--setpoint", "nan"], "finite"),
    (["simulate", "--setpoint", "50", "--from", "nan"], "finite"),
    (["simulate", "--setpoint", "50", "--set", "proposed.kp=3"], "unknown controller option"),
    (["simulate", "--setpoint", "50", "--log", "x.txt"], ".csv or .mf4"),
    (["simulate"], "--setpoint"),
    (["simulate", "--setpoint", "50", "--valve", "/nonexistent.toml"], "not found"),
]


@pytest.mark.parametrize("args,words", BAD, ids=[" ".join(a) for a, _ in BAD])
def test_bad_input_one_line(tmp_path, args, words):
    r = subprocess.run([sys.executable, "-m", "egrctl.cli", *args], capture_output=True, text=True, cwd=tmp_path)
    assert r.returncode == 2
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1, r.stderr
    assert words in lines[0] and "Traceback" not in r.stderr
    assert not (tmp_path / "x.txt").exists()


def test_paper_command_writes_everything(tmp_path):
    r = run("paper", "--out", str(tmp_path))
    assert r.returncode == 0, r.stderr
    m = json.loads((tmp_path / "metrics.json").read_text())
    assert {"fig4", "fig9_10", "fig9_100", "fig10_conventional", "fig10_proposed"} <= set(m)
    assert {"breakaway_current_A", "static_friction_A"} <= set(m["fig4"])
    for f in ("fig4.png", "fig9.png", "fig10.png", "report.md"):
        assert (tmp_path / f).stat().st_size > 1000, f
    report = (tmp_path / "report.md").read_text()
    assert "| Fig. 10: proposed 0 -> 80 % | 83.4 %" in report
