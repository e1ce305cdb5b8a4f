"""Closed-loop SIL speed (firmware + plant in C, one call per run) for both paper
controllers, against a python-control discrete-time `nlsys` of the same plant and
proposed controller at the same 50 us step, measured in the same run.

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

from bench_plant import PyPlant

SIM_S = 5.0
PY_SIM_S = 0.2


def sil_rate(valve, controller: str, record_every: int = 1) -> tuple[float, float]:
    best_c, best_total = math.inf, math.inf
    for _ in range(5):
        t0 = time.perf_counter()
        r = simulate(valve, controller, 80.0, SIM_S, record_every=record_every)
        best_total = min(best_total, time.perf_counter() - t0)
        best_c = min(best_c, r["metrics"]["wall_seconds"])
    return SIM_S / best_c, SIM_S / best_total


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
    rates = {}
    for ctl in ("conventional", "proposed"):
        c_rate, total = sil_rate(valve, ctl)
        at_2k, _ = sil_rate(valve, ctl, record_every=10)
        bare, _ = sil_rate(valve, ctl, record_every=1000)
        rates[ctl] = c_rate
        print(
            f"  {ctl:<13} C loop: {c_rate:>6,.0f} x recording all 19 channels at 20 kHz, "
            f"{at_2k:>6,.0f} x at 2 kHz, {bare:>6,.0f} x every 1000th period; "
            f"{total:>6,.0f} x including Python set-up and metrics"
        )
    sys = python_control_model(valve)
    t = np.arange(int(PY_SIM_S / PERIOD_S)) * PERIOD_S
    t0 = time.perf_counter()
    resp = control.input_output_response(sys, t, np.full(t.size, 80.0), X0=[0, 0, 0, 0, 0])
    py = PY_SIM_S / (time.perf_counter() - t0)
    print(
        f"  python-control nlsys + input_output_response, proposed: {py:,.2f} x real time "
        f"(position after {PY_SIM_S:g} s: {resp.outputs[-1]:.2f} %)"
    )
    print(f"ratio SIL C / python-control (proposed): {rates['proposed'] / py:,.0f}")
    for ctl, r in rates.items():
        print(f"target >= 2,000 x real time, {ctl}: {'met' if r >= 2000 else 'NOT met'} ({r:,.0f} x)")


if __name__ == "__main__":
    main()
