"""Software-in-the-loop runs: firmware (float32, as on the target) against the plant, in C."""

from __future__ import annotations

import math
import time
from collections.abc import Sequence
from typing import Any

import numpy as np

from ._native import ffi, lib
from .calibration import Calibration
from .errors import EgrctlError
from .metrics import Segment, paper_band_pct, segments_from_setpoint, step_metrics
from .plant import PERIOD_S, _check_position, c_model, c_state, channel_arrays, new_record
from .tuning import firmware_config, new_controller
from .valve import Valve

FW_FLOAT = ("setpoint_fw_pct", "pos_fw_pct", "current_ref_A", "duty", "ki_eff")
FW_C_NAME = {"setpoint_fw_pct": "setpoint_pct", "current_ref_A": "i_ref_A"}

# controller modes without a position setpoint, and the step metrics they do not report
NON_POSITION_MODES = ("off", "current")
POSITION_STEP_KEYS = ("steady_error_pct", "hunting", "settling_time_s", "settling_band_pct", "overshoot_pct")

SetpointSpec = float | Sequence[tuple[float, float]] | np.ndarray


def _min_hold_text(min_samples: int) -> str:
    return f"{min_samples * PERIOD_S:g} s ({min_samples} control periods of {PERIOD_S * 1e6:g} us)"


def _steps_array(steps: list[tuple[float, float]], n: int, start_pct: float, min_samples: int) -> np.ndarray:
    """The setpoint of (time s, %) steps: start_pct until the first step, each step until the next."""
    t = np.arange(n) * PERIOD_S
    end_s = n * PERIOD_S
    arr = np.full(n, float(start_pct))
    prev_i, prev_t, before = 0, -math.inf, "the start position"
    for k, (t_s, pct) in enumerate(steps, 1):
        name = f"setpoint step {k} ({t_s:g}:{pct:g})"
        if not math.isfinite(t_s) or t_s < 0:
            raise EgrctlError(f"{name}: the time must be finite and >= 0 s")
        if t_s <= prev_t:
            raise EgrctlError(f"{name}: step times must be strictly increasing, step {k - 1} is at {prev_t:g} s")
        if t_s >= end_s:
            raise EgrctlError(f"{name} is at or after the end of the run ({end_s:g} s)")
        i = int(np.searchsorted(t, t_s - 1e-12))
        if (k > 1 or i > 0) and i - prev_i < min_samples:
            raise EgrctlError(
                f"{name} leaves {before} only {(i - prev_i) * PERIOD_S:g} s; "
                f"each setpoint must hold at least {_min_hold_text(min_samples)}"
            )
        arr[i:] = pct
        prev_i, prev_t, before = i, t_s, f"step {k}"
    if n - prev_i < min_samples:
        raise EgrctlError(
            f"setpoint step {len(steps)} ({prev_t:g}:{steps[-1][1]:g}) is only {(n - prev_i) * PERIOD_S:g} s "
            f"before the end of the run ({end_s:g} s); each setpoint must hold at least {_min_hold_text(min_samples)}"
        )
    return arr


def _check_holds(arr: np.ndarray, min_samples: int) -> None:
    """Every constant stretch of a setpoint array must be long enough to be judged."""
    bounds = np.concatenate(([0], np.flatnonzero(np.diff(arr) != 0) + 1, [arr.size]))
    short = np.flatnonzero(np.diff(bounds) < min_samples)
    if short.size:
        a, b = bounds[short[0]], bounds[short[0] + 1]
        raise EgrctlError(
            f"setpoint array holds {arr[a]:g} % for only {(b - a) * PERIOD_S:g} s at t = {a * PERIOD_S:g} s; "
            f"each setpoint must hold at least {_min_hold_text(min_samples)}"
        )


def setpoint_array(setpoint: Any, n: int, start_pct: float = 0.0, min_samples: int = 2) -> np.ndarray:
    """A constant, a list of (time s, %) steps, or an array with one value per period.

    Before the first step the setpoint is start_pct (the valve holds where it starts).
    Every setpoint must hold for at least min_samples periods, so that it can be judged.
    """
    if isinstance(setpoint, (int, float)) and not isinstance(setpoint, bool):
        arr = np.full(n, float(setpoint))
    elif isinstance(setpoint, np.ndarray) and setpoint.ndim == 1 and setpoint.size == n:
        arr = np.ascontiguousarray(setpoint, dtype=float)
        if np.all(np.isfinite(arr)):
            _check_holds(arr, min_samples)
    elif isinstance(setpoint, (list, tuple)) or (isinstance(setpoint, np.ndarray) and setpoint.ndim == 2):
        steps = [tuple(s) for s in setpoint]
        if not steps or any(len(s) != 2 for s in steps):
            raise EgrctlError("setpoint steps must be a list of (time_s, pct) pairs")
        arr = _steps_array([(float(a), float(b)) for a, b in steps], n, start_pct, min_samples)
    elif isinstance(setpoint, np.ndarray):
        raise EgrctlError(f"setpoint array has {setpoint.size} samples, expected {n} (one per 50 us period)")
    else:
        raise EgrctlError(
            f"setpoint must be a number, a list of (time, %) steps or an array, got {type(setpoint).__name__}"
        )
    if not np.all(np.isfinite(arr)):
        raise EgrctlError("setpoint contains NaN or infinite values")
    bad = arr[(arr < 0) | (arr > 100)]
    if bad.size:
        raise EgrctlError(f"setpoint must be within 0..100 %, got {bad[0]:g} %")
    return arr


MIN_DURATION_S = 2 * PERIOD_S  # a run must have two samples to be judged


def _duration(duration_s: float) -> int:
    if not isinstance(duration_s, (int, float)) or not math.isfinite(duration_s) or duration_s <= 0:
        raise EgrctlError(f"duration must be a positive number of seconds, got {duration_s!r}")
    if duration_s > 3600:
        raise EgrctlError(f"duration {duration_s:g} s is longer than the 3600 s limit of one run")
    if duration_s < MIN_DURATION_S * (1 - 1e-9):
        raise EgrctlError(f"duration {duration_s:g} s is shorter than the minimum {_min_hold_text(2)}")
    return int(round(duration_s / PERIOD_S))


def simulate(
    valve: Valve,
    controller: str = "proposed",
    setpoint: Any = 50.0,
    duration: float = 1.0,
    *,
    from_pct: float = 0.0,
    options: dict[str, float] | None = None,
    calibration: Calibration | None = None,
    current_ref_A: Any = None,
    load_Nm: Any = None,
    seed: int = 0,
    substeps: int = 4,
    adc_fault_at_s: float | None = None,
    adc_fault_value: int = 1023,
    band_pct: float | None = None,
    record_every: int = 1,
) -> dict[str, Any]:
    """Closed-loop run wholly in C. Returns {"arrays": {...}, "metrics": {...}, ...}.

    Arrays (one value per 50 us period): t, setpoint_pct, position_pct (true),
    position_meas_pct, pos_fw_pct, current_A, current_meas_A, current_ref_A,
    duty, speed_rpm, stuck, flags, mode, in_band, ki_eff, friction_Nm, spring_Nm.
    Metrics (DESIGN section 4) are for the last setpoint step; `segments` has them per step.
    Steps (time s, %) hold from_pct until the first one; each setpoint must hold two periods.
    Metrics say the `mode`: without a position setpoint ("current", "off") the step metrics
    (setpoint, error, hunting, settling, overshoot) are None and `segments` is empty.
    record_every > 1 keeps every N-th sample only (long runs, sweeps); metrics use what is kept.
    """
    n = _duration(duration)
    if not isinstance(record_every, (int, np.integer)) or record_every < 1:
        raise EgrctlError(f"record_every must be a whole number >= 1, got {record_every!r}")
    if n < 2 * record_every:
        raise EgrctlError(f"a {n * PERIOD_S:g} s run recorded every {record_every} periods keeps fewer than 2 samples")
    start = _check_position(from_pct)
    sp = setpoint_array(setpoint, n, start, 2 * int(record_every))
    cfg = firmware_config(valve, controller, calibration, options)
    ctrl = new_controller(cfg, options)
    model = c_model(valve, substeps)
    state = c_state(model, start, seed)
    n_rec = -(-n // record_every)
    rec = new_record(n_rec)
    arrays = rec.arrays
    arrays["setpoint_pct"] = sp[::record_every]
    fw = channel_arrays(
        n_rec, {**dict.fromkeys(FW_FLOAT, np.float64), "flags": np.uint32, "mode": np.uint8, "in_band": np.uint8}
    )
    frec = ffi.new("egr_sil_record_t *")
    ctypes = {np.dtype(np.uint32): "uint32_t *", np.dtype(np.uint8): "uint8_t *", np.dtype(float): "double *"}
    for k, a in fw.items():
        setattr(frec, FW_C_NAME.get(k, k), ffi.cast(ctypes[a.dtype], ffi.from_buffer(a)))
    keep: list[np.ndarray] = []

    def ptr(a: np.ndarray | None) -> Any:
        if a is None:
            return ffi.NULL
        keep.append(a)
        return ffi.cast("double *", ffi.from_buffer(a))

    cur = None
    if current_ref_A is not None:
        cur = np.ascontiguousarray(np.broadcast_to(np.asarray(current_ref_A, dtype=float), (n,)))
        if not np.all(np.isfinite(cur)):
            raise EgrctlError("current reference contains NaN or infinite values")
        i_max = float(cfg.current_loop.i_max_A)
        if np.any(np.abs(cur) > i_max * (1 + 1e-9)):
            worst = float(cur[np.argmax(np.abs(cur))])
            raise EgrctlError(
                f"current reference {worst:g} A is outside the valid range -{i_max:g}..{i_max:g} A (the limit i_max_A)"
            )
    load = None
    if load_Nm is not None:
        load = np.ascontiguousarray(np.broadcast_to(np.asarray(load_Nm, dtype=float), (n,)))
        if not np.all(np.isfinite(load)):
            raise EgrctlError("load torque contains NaN or infinite values")
    inp = ffi.new("egr_sil_input_t *")
    inp.n = n
    # the setpoint as its changes (period indices fit uint32: runs are at most 3600 s)
    at = np.concatenate(([0], np.flatnonzero(sp[1:] != sp[:-1]) + 1))
    assert n <= np.iinfo(np.uint32).max
    at = at.astype(np.uint32)
    sp_val = np.ascontiguousarray(sp[at])
    keep.append(at)
    inp.setpoint_n = at.size
    inp.setpoint_at = ffi.cast("uint32_t *", ffi.from_buffer(at))
    inp.setpoint_pct = ptr(sp_val)
    inp.current_ref_A = ptr(cur)
    inp.load_Nm = ptr(load)
    inp.speed_valid = 1
    inp.adc_fault_from = n if adc_fault_at_s is None else int(round(adc_fault_at_s / PERIOD_S))
    inp.adc_fault_value = int(adc_fault_value)
    inp.record_every = int(record_every)
    wall0 = time.perf_counter()
    if lib.egr_sil_run(model, state, ctrl, inp, rec.c, frec) != 0:
        raise EgrctlError("the SIL run rejected its inputs")  # a bug in egrctl, not in the user's input
    wall = time.perf_counter() - wall0
    arrays.update(fw)
    t = arrays["t"]
    segs = segments_from_setpoint(t, arrays["setpoint_pct"], start, arrays["position_pct"])
    seg_metrics = [
        step_metrics(
            t,
            arrays["position_pct"],
            arrays["stuck"],
            s,
            paper_band_pct(s.setpoint_pct) if band_pct is None else band_pct,
        )
        for s in segs
    ]
    mode = controller if controller in NON_POSITION_MODES else "position"
    segments = [dict(m, t0=s.t0, setpoint_pct=s.setpoint_pct) for s, m in zip(segs, seg_metrics, strict=True)]
    metrics = dict(seg_metrics[-1])
    if mode != "position":  # no position setpoint: step metrics would mean nothing
        metrics.update(dict.fromkeys(POSITION_STEP_KEYS))
        segments = []
    metrics.update(
        controller=controller,
        mode=mode,
        setpoint_pct=float(sp[-1]) if mode == "position" else None,
        current_ref_A=None if cur is None else float(cur[-1]),
        from_pct=start,
        sim_seconds=n * PERIOD_S,
        wall_seconds=wall,
        flags=int(fw["flags"][-1]),
    )
    return {
        "arrays": arrays,
        "metrics": metrics,
        "segments": segments,
    }


def segment(t0: float, t1: float, setpoint_pct: float, start_pct: float) -> Segment:
    return Segment(t0, t1, setpoint_pct, start_pct)
