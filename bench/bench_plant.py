"""Plant speed: simulated seconds per wall second of the C plant (20 kHz, 4 sub-steps),
and of a straightforward pure-Python step of the same model, measured in one run.

    .venv/bin/python bench/bench_plant.py

Timing is noisy on a shared machine: the ratio measured in the same run is the figure.
"""

from __future__ import annotations

import math
import time

import numpy as np

import egrctl
from egrctl.plant import PERIOD_S, c_model
from egrctl.valve import default_valve


def scenarios(valve: egrctl.Valve, seconds: float) -> dict[str, np.ndarray]:
    p = valve.params
    n = int(seconds / PERIOD_S)
    t = np.arange(n) * PERIOD_S
    to_duty = p["R_ohm"] / p["vbat_V"]
    pulse = (t % 0.2) < 0.015
    stick_slip = np.where((t % 2.0) < 1.0, np.where(pulse, 17.0, 5.0), np.where(pulse, -8.0, 5.0)) * to_duty
    moving = 0.6 * np.sign(np.sin(2 * math.pi * t / 0.25))  # never stops: worst case
    holding = np.full(n, 6.0 * to_duty)
    return {"stick-slip pulses": stick_slip, "always moving": moving, "holding": holding}


def python_plant(valve: egrctl.Valve, duty: np.ndarray, position_pct: float) -> np.ndarray:
    """The same Karnopp plant, one sub-step at a time in plain Python."""
    m = c_model(valve)
    p = valve.params
    Ad = [[m.Ad[r][k] for k in range(3)] for r in range(3)]
    Bd = [[m.Bd[r][k] for k in range(2)] for r in range(3)]
    kt, Ts, Tc, tcol, n_g = (
        p["kt_Nm_per_A"],
        p["Ts_Nm"],
        p["Tc_Nm"],
        p["spring_coulomb_Nm"],
        p["gear_ratio"],
    )
    r, x0, thl0, gain, ws = m.r_m, m.x0_m, m.thL0, m.spring_gain, m.ws_radps
    i, w = 0.0, 0.0
    from egrctl._native import lib

    th = lib.egr_plant_theta_from_pct(m, position_pct)
    stuck, direction = True, 1.0
    out = np.empty(duty.size)

    def spring(theta: float) -> tuple[float, float]:
        phi = theta / n_g + thl0
        s = math.sin(phi)
        return gain * s * (r * (math.cos(thl0) - math.cos(phi)) + x0), s

    def level(speed: float) -> float:
        q = speed / ws
        return Tc + (Ts - Tc) * math.exp(-q * q)

    def lin(i: float, w: float, th: float, v: float, tn: float) -> list[float]:
        return [Ad[k][0] * i + Ad[k][1] * w + Ad[k][2] * th + Bd[k][0] * v + Bd[k][1] * tn for k in range(3)]

    for k, d in enumerate(duty):
        v = d * p["vbat_V"]
        for _ in range(m.substeps):
            el, s = spring(th)
            if stuck:
                ta = kt * i - el
                cap = Ts + tcol * s
                if abs(ta) <= cap or (th <= 0 and ta < 0) or (th >= m.theta_max and ta > 0):
                    i = m.ai * i + m.bi * v
                    continue
                stuck, direction = False, math.copysign(1.0, ta)
            sg = direction if w == 0 else math.copysign(1.0, w)
            x1 = lin(i, w, th, v, sg * (level(w) + tcol * s) + el)
            wm = max(0.0, 0.5 * (w + x1[1]) * sg) * sg
            el_m, s_m = spring(0.5 * (th + x1[2]))
            x1 = lin(i, w, th, v, sg * (level(wm) + tcol * s_m) + el_m)
            i = x1[0]
            if x1[1] * sg < 0:
                th += 0.5 * w * (w / (w - x1[1])) * m.h
                w = 0.0
                el, s = spring(th)
                ta = kt * i - el
                if abs(ta) <= Ts + tcol * s:
                    stuck = True
                else:
                    direction = math.copysign(1.0, ta)
            else:
                w, th = x1[1], x1[2]
            if th < 0 or th > m.theta_max:
                th, w, stuck = min(max(th, 0.0), m.theta_max), 0.0, True
        out[k] = th
    return out


def rate(fn: object, sim_s: float, repeat: int = 3) -> float:
    best = math.inf
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()  # type: ignore[operator]
        best = min(best, time.perf_counter() - t0)
    return sim_s / best


def main() -> None:
    valve = default_valve()
    c_seconds, py_seconds = 20.0, 0.5
    print(f"C plant, {1 / PERIOD_S / 1e3:.0f} kHz control period, 4 sub-steps, {c_seconds:g} simulated s per run")
    c_rates = {}
    for name, duty in scenarios(valve, c_seconds).items():
        c_rates[name] = rate(lambda d=duty: egrctl.simulate_open_loop(valve, d, position_pct=20.0), c_seconds)
        print(f"  {name:<18} {c_rates[name]:>10,.0f} x real time")
    duty = scenarios(valve, py_seconds)["stick-slip pulses"]
    c_th = egrctl.simulate_open_loop(valve, duty, position_pct=20.0)["theta_rad"]
    py_th = python_plant(valve, duty, 20.0)
    agree = float(np.max(np.abs(c_th - py_th)))
    py_rate = rate(lambda: python_plant(valve, duty, 20.0), py_seconds, repeat=1)
    print(
        f"pure-Python step, stick-slip pulses: {py_rate:,.2f} x real time (max |theta_C - theta_py| = {agree:.2e} rad)"
    )
    print(f"ratio C / Python (stick-slip pulses): {c_rates['stick-slip pulses'] / py_rate:,.0f}")
    target = 3000.0
    worst = min(c_rates.values())
    print(
        f"target >= {target:,.0f} x real time: stick-slip {'met' if c_rates['stick-slip pulses'] >= target else 'NOT met'}, "
        f"worst case ({min(c_rates, key=c_rates.get)}) {worst:,.0f} x"
    )


if __name__ == "__main__":
    main()
