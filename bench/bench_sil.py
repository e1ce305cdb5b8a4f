"""Closed-loop SIL speed (firmware + plant in C, one call per run) for both paper
controllers, against a python-control discrete-time `nlsys` of the same plant and
proposed controller at the same 50 us step, measured in the same run.

The >= 2,000x target is judged on the C loop recording at 2 kHz and every 1000th
period (computing, not storing); the C loop recording all 19 channels at 20 kHz
(13 MB per 5 s: memory traffic) and the whole simulate() call (Python set-up and
metrics included) are checked against it too, for reference.

    .venv/bin/python bench/bench_sil.py
"""

from __future__ import annotations

import math
import time

import control
import numpy as np

from egrctl.calibration import from_valve
from egrctl.plant import PERIOD_S
from egrctl.sil import simulate
from egrctl.valve import default_valve

from bench_plant import PyPlant, print_targets

SIM_S = 5.0
PY_SIM_S = 0.2


ROUNDS = 5
RECORDINGS = {"20 kHz": 1, "2 kHz": 10, "every 1000th": 1000}


def sil_rates(valve) -> dict[tuple[str, str], tuple[float, float]]:
    """(controller, recording) -> (C-loop rate, whole-call rate), the best of ROUNDS rounds
    in which all runs take turns (the same slow and fast spells of the machine for all)."""
    best: dict[tuple[str, str], list[float]] = {}
    for _ in range(ROUNDS):
        for ctl in ("conventional", "proposed"):
            for rec, every in RECORDINGS.items():
                t0 = time.perf_counter()
                r = simulate(valve, ctl, 80.0, SIM_S, record_every=every)
                total = time.perf_counter() - t0
                b = best.setdefault((ctl, rec), [math.inf, math.inf])
                b[0], b[1] = min(b[0], r["metrics"]["wall_seconds"]), min(b[1], total)
    return {k: (SIM_S / c, SIM_S / w) for k, (c, w) in best.items()}


def python_control_model(valve) -> control.NonlinearIOSystem:
    """Plant (the same Karnopp model, in Python) + the proposed controller (PI, spring
    feed-forward, Ki band/dwell) + the current PI, as one discrete-time nlsys at 50 us."""
    p = valve.params
    cal = from_valve(valve)
    plant = PyPlant(valve, 0.0)
    wc = 2 * math.pi * 500
    kp_c, ki_c = p["L_H"] * wc, p["R_ohm"] * wc
    kp, ki, band_rel, floor, dwell = 3.0, 5.0, 0.05, 0.5, 0.2
    ts_pos = 10 * PERIOD_S

    def upd(t, x, u, params):
        i_ref, integ, dwell_s, v_int, tick = x
        ref = u[0]
        pos = plant.position_pct()
        if int(tick) % 10 == 0:
            e = ref - pos
            dwell_s = dwell_s + ts_pos if abs(e) <= max(band_rel * abs(ref), floor) else 0.0
            k_i = 0.0 if dwell_s >= dwell else ki
            ff = float(np.interp(ref, cal.position_pct, cal.spring_opening_A))
            integ = integ + k_i * e * ts_pos
            i_ref = max(-p["i_max_A"], min(p["i_max_A"], ff + kp * e + integ))
        e_i = i_ref - plant.i
        v_int = max(-p["vbat_V"], min(p["vbat_V"], v_int + ki_c * e_i * PERIOD_S))
        v = max(-p["vbat_V"], min(p["vbat_V"], kp_c * e_i + v_int))
        plant.step(v / p["vbat_V"])
        return [i_ref, integ, dwell_s, v_int, tick + 1]

    def out(t, x, u, params):
        return [plant.position_pct()]

    return control.nlsys(upd, out, inputs=["ref"], outputs=["pos"], states=5, dt=PERIOD_S, name="egr")


def main() -> None:
    valve = default_valve()
    print(f"SIL closed loop, 0 -> 80 %, {SIM_S:g} simulated s, 20 kHz firmware tick, 4 plant sub-steps")
    got = sil_rates(valve)
    for ctl in ("conventional", "proposed"):
        loop = ", ".join(f"{got[(ctl, rec)][0]:>6,.0f} x recording {rec}" for rec in RECORDINGS)
        print(f"  {ctl:<13} C loop: {loop}; {got[(ctl, '20 kHz')][1]:>5,.0f} x including Python set-up and metrics")
    sys = python_control_model(valve)
    t = np.arange(int(PY_SIM_S / PERIOD_S)) * PERIOD_S
    t0 = time.perf_counter()
    resp = control.input_output_response(sys, t, np.full(t.size, 80.0), X0=[0, 0, 0, 0, 0])
    py = PY_SIM_S / (time.perf_counter() - t0)
    print(
        f"  python-control nlsys + input_output_response, proposed: {py:,.2f} x real time "
        f"(position after {PY_SIM_S:g} s: {resp.outputs[-1]:.2f} %)"
    )
    print(f"ratio SIL C / python-control (proposed, C loop recording 2 kHz): {got[('proposed', '2 kHz')][0] / py:,.0f}")
    judged = {
        f"{ctl}, C loop recording {rec}": got[(ctl, rec)][0]
        for rec in ("2 kHz", "every 1000th")
        for ctl in ("conventional", "proposed")
    }
    print_targets(judged, 2000)
    print("for reference (not what the target judges):")
    print_targets(
        {f"{ctl}, C loop recording 20 kHz": got[(ctl, "20 kHz")][0] for ctl in ("conventional", "proposed")}, 2000
    )
    print_targets(
        {
            f"{ctl}, whole simulate() call recording 20 kHz": got[(ctl, "20 kHz")][1]
            for ctl in ("conventional", "proposed")
        },
        2000,
    )


if __name__ == "__main__":
    main()
