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
from .plant import PERIOD_S, _check_position, c_model, c_state, new_record
from .tuning import firmware_config, new_controller
from .valve import Valve

FW_FLOAT = ("setpoint_fw_pct", "pos_fw_pct", "current_ref_A", "duty", "ki_eff")
FW_C_NAME = {"setpoint_fw_pct": "setpoint_pct", "current_ref_A": "i_ref_A"}

SetpointSpec = float | Sequence[tuple[float, float]] | np.ndarray


def setpoint_array(setpoint: Any, n: int) -> np.ndarray:
    """A constant, a list of (time s, %) steps, or an array with one value per period."""
    if isinstance(setpoint, (int, float)) and not isinstance(setpoint, bool):
        arr = np.full(n, float(setpoint))
    elif isinstance(setpoint, np.ndarray) and setpoint.ndim == 1 and setpoint.size == n:
        arr = np.ascontiguousarray(setpoint, dtype=float)
    elif isinstance(setpoint, (list, tuple)) or (isinstance(setpoint, np.ndarray) and setpoint.ndim == 2):
        steps = [tuple(s) for s in setpoint]
        if not steps or any(len(s) != 2 for s in steps):
            raise EgrctlError("setpoint steps must be a list of (time_s, pct) pairs")
        times = [float(s[0]) for s in steps]
        if any(not math.isfinite(x) or x < 0 for x in times) or times != sorted(times):
            raise EgrctlError("setpoint step times must be finite, >= 0 and increasing")
        t = np.arange(n) * PERIOD_S
        late = [x for x in times if x > t[-1]]
        if late:
            raise EgrctlError(f"setpoint step at {late[0]:g} s is after the end of the run ({n * PERIOD_S:g} s)")
        arr = np.full(n, float(steps[0][1]))
        for t_s, pct in steps:
            arr[t >= t_s - 1e-12] = float(pct)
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


def _duration(duration_s: float) -> int:
    if not isinstance(duration_s, (int, float)) or not math.isfinite(duration_s) or duration_s <= 0:
        raise EgrctlError(f"duration must be a positive number of seconds, got {duration_s!r}")
    if duration_s > 3600:
        raise EgrctlError(f"duration {duration_s:g} s is longer than the 3600 s limit of one run")
    return max(2, int(round(duration_s / PERIOD_S)))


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
    record_every > 1 keeps every N-th sample only (long runs, sweeps); metrics use what is kept.
    """
    n = _duration(duration)
    sp = setpoint_array(setpoint, n)
    start = _check_position(from_pct)
    cfg = firmware_config(valve, controller, calibration, options)
    ctrl = new_controller(cfg, options)
    model = c_model(valve, substeps)
    state = c_state(model, start, seed)
    if not isinstance(record_every, (int, np.integer)) or record_every < 1:
        raise EgrctlError(f"record_every must be a whole number >= 1, got {record_every!r}")
    n_rec = -(-n // record_every)
    rec = new_record(n_rec)
    arrays = rec.arrays
    arrays["setpoint_pct"] = sp[::record_every]
    fw: dict[str, np.ndarray] = {k: np.zeros(n_rec) for k in FW_FLOAT}
    fw["flags"] = np.zeros(n_rec, dtype=np.uint32)
    fw["mode"] = np.zeros(n_rec, dtype=np.uint8)
    fw["in_band"] = np.zeros(n_rec, dtype=np.uint8)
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
    load = None
    if load_Nm is not None:
        load = np.ascontiguousarray(np.broadcast_to(np.asarray(load_Nm, dtype=float), (n,)))
        if not np.all(np.isfinite(load)):
            raise EgrctlError("load torque contains NaN or infinite values")
    inp = ffi.new("egr_sil_input_t *")
    inp.n = n
    inp.setpoint_pct = ptr(sp)
    inp.current_ref_A = ptr(cur)
    inp.load_Nm = ptr(load)
    inp.speed_valid = 1
    inp.adc_fault_from = n if adc_fault_at_s is None else int(round(adc_fault_at_s / PERIOD_S))
    inp.adc_fault_value = int(adc_fault_value)
    inp.record_every = int(record_every)
    wall0 = time.perf_counter()
    lib.egr_sil_run(model, state, ctrl, inp, rec.c, frec)
    wall = time.perf_counter() - wall0
    arrays.update(fw)
    t = arrays["t"]
    segs = segments_from_setpoint(t, arrays["setpoint_pct"], start)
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
    metrics = dict(seg_metrics[-1])
    metrics.update(
        controller=controller,
        setpoint_pct=float(sp[-1]),
        from_pct=start,
        sim_seconds=n * PERIOD_S,
        wall_seconds=wall,
        flags=int(fw["flags"][-1]),
    )
    return {
        "arrays": arrays,
        "metrics": metrics,
        "segments": [dict(m, t0=s.t0, setpoint_pct=s.setpoint_pct) for s, m in zip(segs, seg_metrics, strict=True)],
    }


def segment(t0: float, t1: float, setpoint_pct: float, start_pct: float) -> Segment:
    return Segment(t0, t1, setpoint_pct, start_pct)
