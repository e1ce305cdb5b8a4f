"""Plant speed: simulated seconds per wall second of the C plant (20 kHz, 4 sub-steps),
and of a straightforward pure-Python step of the same model, measured in one run.

    .venv/bin/python bench/bench_plant.py

Timing is noisy on a shared machine: the ratio measured in the same run is the figure,
and each figure is the best of 5 rounds in which all runs take turns.
The C figure times the C loop alone (one call, no recording); the scenarios span
holding still (the common case for a valve) to never stopping (the worst case).
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable

import numpy as np

import egrctl
from egrctl._native import ffi, lib
from egrctl.plant import PERIOD_S, c_model, c_state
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
    return {"holding": holding, "stick-slip pulses": stick_slip, "always moving": moving}


class PyPlant:
    """The same Karnopp plant, one sub-step at a time in plain Python (its constants from the C model)."""

    def __init__(self, valve: egrctl.Valve, position_pct: float) -> None:
        self.m = m = c_model(valve)
        p = valve.params
        self.Ad = [[m.Ad[r][k] for k in range(3)] for r in range(3)]
        self.Bd = [[m.Bd[r][k] for k in range(2)] for r in range(3)]
        self.kt, self.Ts, self.Tc = p["kt_Nm_per_A"], p["Ts_Nm"], p["Tc_Nm"]
        self.tcol, self.n_g, self.vbat = p["spring_coulomb_Nm"], p["gear_ratio"], p["vbat_V"]
        self.i = self.w = 0.0
        self.th = lib.egr_plant_theta_from_pct(m, position_pct)
        self.stuck, self.direction = True, 1.0
        self.mid_tn: float | None = None  # the last slip sub-step's midpoint torque: the next predictor's

    def spring(self, theta: float) -> tuple[float, float]:
        m = self.m
        phi = theta / self.n_g + m.thL0
        s = math.sin(phi)
        return m.spring_gain * s * (m.r_m * (m.cos_thL0 - math.cos(phi)) + m.x0_m), s

    def level(self, speed: float) -> float:
        q = speed / self.m.ws_radps
        return self.Tc + (self.Ts - self.Tc) * math.exp(-q * q)

    def lin(self, v: float, tn: float) -> list[float]:
        A, B = self.Ad, self.Bd
        return [A[k][0] * self.i + A[k][1] * self.w + A[k][2] * self.th + B[k][0] * v + B[k][1] * tn for k in range(3)]

    def step(self, duty: float) -> None:
        m, v = self.m, duty * self.vbat
        for _ in range(m.substeps):
            el, s = self.spring(self.th)
            if self.stuck:
                ta = self.kt * self.i - el
                cap = self.Ts + self.tcol * s
                if abs(ta) <= cap or (self.th <= 0 and ta < 0) or (self.th >= m.theta_max and ta > 0):
                    self.i = m.ai * self.i + m.bi * v
                    continue
                self.stuck, self.direction = False, math.copysign(1.0, ta)
            sg = self.direction if self.w == 0 else math.copysign(1.0, self.w)
            tn0 = sg * (self.level(self.w) + self.tcol * s) + el if self.mid_tn is None else self.mid_tn
            x1 = self.lin(v, tn0)
            wm = max(0.0, 0.5 * (self.w + x1[1]) * sg) * sg
            el_m, s_m = self.spring(0.5 * (self.th + x1[2]))
            self.mid_tn = sg * (self.level(wm) + self.tcol * s_m) + el_m
            x1 = self.lin(v, self.mid_tn)
            self.i = x1[0]
            if x1[1] * sg < 0:
                self.mid_tn = None
                self.th += 0.5 * self.w * (self.w / (self.w - x1[1])) * m.h
                self.w = 0.0
                el, s = self.spring(self.th)
                ta = self.kt * self.i - el
                if abs(ta) <= self.Ts + self.tcol * s:
                    self.stuck = True
                else:
                    self.direction = math.copysign(1.0, ta)
            else:
                self.w, self.th = x1[1], x1[2]
            if self.th < 0 or self.th > m.theta_max:
                self.th, self.w, self.stuck = min(max(self.th, 0.0), m.theta_max), 0.0, True
                self.mid_tn = None

    def position_pct(self) -> float:
        return lib.egr_plant_position_pct(self.m, self.th)


def python_run(valve: egrctl.Valve, duty: np.ndarray, position_pct: float) -> np.ndarray:
    plant = PyPlant(valve, position_pct)
    out = np.empty(duty.size)
    for k, d in enumerate(duty):
        out[k] = plant.th
        plant.step(float(d))
    return out


def c_run(valve: egrctl.Valve, duty: np.ndarray, position_pct: float) -> Callable[[], None]:
    model = c_model(valve)
    d = ffi.cast("double *", ffi.from_buffer(duty))

    def run() -> None:
        state = c_state(model, position_pct, 0)
        lib.egr_plant_run_open_loop(model, state, duty.size, d, ffi.NULL, ffi.NULL)  # nothing recorded

    return run


def best_rates(runs: dict[str, tuple[Callable[[], object], float]], rounds: int) -> dict[str, float]:
    """Simulated s per wall s of each run, the best of `rounds`. The runs take turns
    round by round, so on a shared machine every figure sees the same slow and fast spells."""
    best = dict.fromkeys(runs, math.inf)
    for _ in range(rounds):
        for name, (fn, _) in runs.items():
            t0 = time.perf_counter()
            fn()
            best[name] = min(best[name], time.perf_counter() - t0)
    return {name: sim_s / best[name] for name, (_, sim_s) in runs.items()}


def print_targets(rates: dict[str, float], target: float) -> None:
    for name, r in rates.items():
        print(f"target >= {target:,.0f} x real time, {name}: {'met' if r >= target else 'NOT met'} ({r:,.0f} x)")


def main() -> None:
    valve = default_valve()
    c_seconds, py_seconds = 20.0, 0.5
    py_duty = scenarios(valve, py_seconds)["stick-slip pulses"]
    runs: dict[str, tuple[Callable[[], object], float]] = {
        name: (c_run(valve, duty, 20.0), c_seconds) for name, duty in scenarios(valve, c_seconds).items()
    }
    runs["python"] = (lambda: python_run(valve, py_duty, 20.0), py_seconds)
    rates = best_rates(runs, rounds=5)
    py_rate = rates.pop("python")
    print(f"C plant alone, {1 / PERIOD_S / 1e3:.0f} kHz control period, 4 sub-steps, {c_seconds:g} simulated s per run")
    for name, r in rates.items():
        print(f"  {name:<18} {r:>10,.0f} x real time")
    c_th = egrctl.simulate_open_loop(valve, py_duty, position_pct=20.0)["theta_rad"]
    agree = float(np.max(np.abs(c_th - python_run(valve, py_duty, 20.0))))
    print(
        f"pure-Python step, stick-slip pulses: {py_rate:,.2f} x real time (max |theta_C - theta_py| = {agree:.1e} rad)"
    )
    print(f"ratio C / Python (stick-slip pulses): {rates['stick-slip pulses'] / py_rate:,.0f}")
    print_targets(rates, 3000)


if __name__ == "__main__":
    main()
