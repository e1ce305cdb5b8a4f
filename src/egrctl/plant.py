"""The C valve plant from Python: model building, open-loop runs, derived quantities."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from ._native import ffi, lib
from .errors import EgrctlError
from .valve import FIELDS, FRICTION_MODELS, Valve

PERIOD_S = 50e-6  # 20 kHz PWM and current loop
RPM = math.pi / 30.0

_PARAM_FIELDS = [name for name, _ in ffi.typeof("egr_plant_params_t").fields]
_missing = [k for k in _PARAM_FIELDS if k not in FIELDS and k != "friction_model"]
if _missing:  # the schema and the C struct must name the same parameters
    raise ImportError(f"egr_plant_params_t fields missing from the valve schema: {_missing}")

RECORD_FLOAT = (
    "t",
    "current_A",
    "theta_rad",
    "speed_rpm",
    "position_pct",
    "position_meas_pct",
    "friction_Nm",
    "spring_Nm",
    "current_meas_A",
    "speed_meas_rpm",
)


def c_params(valve: Valve) -> Any:
    p = ffi.new("egr_plant_params_t *")
    for name in _PARAM_FIELDS:
        if name == "friction_model":
            p.friction_model = FRICTION_MODELS[valve.friction_model]
        elif FIELDS[name].integer:
            setattr(p, name, int(valve.params[name]))
        else:
            setattr(p, name, valve.params[name])
    return p


def c_model(valve: Valve, substeps: int = 4, period_s: float = PERIOD_S) -> Any:
    if not isinstance(substeps, (int, np.integer)) or not 1 <= substeps <= 256:
        raise EgrctlError(f"substeps must be a whole number in [1, 256], got {substeps!r}")
    m = ffi.new("egr_plant_model_t *")
    if lib.egr_plant_model_init(m, c_params(valve), period_s, int(substeps)) != lib.EGR_PLANT_OK:
        raise EgrctlError(f"{valve.source}: the plant rejected the valve parameters")
    return m


def c_state(model: Any, position_pct: float, seed: int) -> Any:
    s = ffi.new("egr_plant_state_t *")
    lib.egr_plant_state_init(model, s, float(position_pct), int(seed) & 0xFFFFFFFFFFFFFFFF)
    return s


@dataclass
class Record:
    """Numpy arrays, one element per 50 us control period, and the C struct pointing at them."""

    arrays: dict[str, np.ndarray]
    c: Any


def new_record(n: int) -> Record:
    arrays: dict[str, np.ndarray] = {k: np.zeros(n) for k in RECORD_FLOAT}
    arrays["stuck"] = np.zeros(n, dtype=np.uint8)
    rec = ffi.new("egr_plant_record_t *")
    for k, a in arrays.items():
        ctype = "uint8_t *" if a.dtype == np.uint8 else "double *"
        setattr(rec, k, ffi.cast(ctype, ffi.from_buffer(a)))
    return Record(arrays, rec)


def _check_position(position_pct: float) -> float:
    if not isinstance(position_pct, (int, float)) or not 0.0 <= position_pct <= 100.0:
        raise EgrctlError(f"initial position must be in [0, 100] %, got {position_pct!r}")
    return float(position_pct)


def _as_array(name: str, x: Any, n: int | None) -> np.ndarray:
    a = np.ascontiguousarray(np.asarray(x, dtype=float).ravel())
    if n is not None and a.size == 1:
        a = np.full(n, float(a[0]))
    if a.size == 0:
        raise EgrctlError(f"{name} is empty")
    if n is not None and a.size != n:
        raise EgrctlError(f"{name} has {a.size} samples, expected {n}")
    if not np.all(np.isfinite(a)):
        raise EgrctlError(f"{name} contains NaN or infinite values")
    return a


def simulate_open_loop(
    valve: Valve,
    duty: Any,
    vbat: float | None = None,
    load_Nm: Any = None,
    substeps: int = 4,
    seed: int = 0,
    position_pct: float = 0.0,
) -> dict[str, np.ndarray]:
    """Run the plant on a duty array (one value per 50 us period) wholly in C.

    Returns arrays t, current_A, theta_rad, speed_rpm, position_pct,
    position_meas_pct, stuck, friction_Nm, spring_Nm, current_meas_A,
    speed_meas_rpm; sample k is the state at the start of period k.
    """
    d = _as_array("duty", duty, None)
    if np.any(np.abs(d) > 1.0):
        raise EgrctlError("duty must be within [-1, 1]")
    n = d.size
    if vbat is not None:
        valve = valve.with_params(vbat_V=float(vbat))
    tl = None if load_Nm is None else _as_array("load_Nm", load_Nm, n)
    model = c_model(valve, substeps)
    state = c_state(model, _check_position(position_pct), seed)
    rec = new_record(n)
    tl_ptr = ffi.NULL if tl is None else ffi.cast("double *", ffi.from_buffer(tl))
    lib.egr_plant_run_open_loop(model, state, n, ffi.cast("double *", ffi.from_buffer(d)), tl_ptr, rec.c)
    return rec.arrays


def current_ramp(
    valve: Valve,
    position_pct: float = 50.0,
    rate_A_per_s: float = 10.0,
    i_start_A: float | None = None,
    i_stop_A: float | None = None,
    duration_s: float | None = None,
    compensate_spring: bool = True,
    substeps: int = 4,
    seed: int = 0,
) -> dict[str, np.ndarray]:
    """Open-loop current ramp at standstill (the breakaway test).

    At standstill there is no back-EMF, so a slow voltage ramp v = R*i_ref(t)
    is a current ramp; no controller is involved. With compensate_spring the
    ramp starts at the elastic spring torque of the start position (in A-eq).
    After breakaway the back-EMF pulls the current down: the paper's Fig. 4.
    """
    p = valve.params
    if not math.isfinite(rate_A_per_s) or rate_A_per_s == 0:
        raise EgrctlError(f"ramp rate must be finite and non-zero, got {rate_A_per_s!r}")
    pos = _check_position(position_pct)
    model = c_model(valve, substeps)
    theta = lib.egr_plant_theta_from_pct(model, pos)
    spring_A = lib.egr_plant_spring_elastic_Nm(model, theta) / p["kt_Nm_per_A"]
    i0 = (spring_A if compensate_spring else 0.0) if i_start_A is None else i_start_A
    i1 = math.copysign(p["i_max_A"], rate_A_per_s) if i_stop_A is None else i_stop_A
    if duration_s is None:
        duration_s = abs(i1 - i0) / abs(rate_A_per_s) + 0.2
    if not duration_s > 0:
        raise EgrctlError(f"ramp duration must be positive, got {duration_s!r}")
    n = int(round(duration_s / PERIOD_S))
    t = np.arange(n) * PERIOD_S
    i_ref = i0 + rate_A_per_s * t
    i_ref = np.minimum(i_ref, i1) if rate_A_per_s > 0 else np.maximum(i_ref, i1)
    duty = np.clip(i_ref * p["R_ohm"] / p["vbat_V"], -1.0, 1.0)
    out = simulate_open_loop(valve, duty, substeps=substeps, seed=seed, position_pct=pos)
    out["current_ref_A"] = i_ref
    return out


BREAKAWAY_SPEED_RPM = 5.0  # far above LuGre pre-sliding, far below the jump after breakaway


def breakaway(ramp: dict[str, np.ndarray], valve: Valve) -> dict[str, float]:
    """Breakaway from a standstill ramp: the raw peak current and the static friction.

    Breakaway is the first time the motor exceeds 5 rpm (Karnopp: the first
    slip; LuGre: past pre-sliding). The static friction is the peak current up
    to then minus the elastic spring torque at that position, in A-eq, as in
    the paper's procedure.
    """
    fast = np.flatnonzero(np.abs(ramp["speed_rpm"]) > BREAKAWAY_SPEED_RPM)
    if fast.size == 0:
        raise EgrctlError("the valve never broke away during the ramp")
    k0 = int(fast[0])
    sign = 1.0 if ramp["current_ref_A"][-1] >= ramp["current_ref_A"][0] else -1.0
    seg = ramp["current_A"][: k0 + 1] * sign
    kp = int(np.argmax(seg))
    kt = valve.params["kt_Nm_per_A"]
    model = c_model(valve)
    spring_A = lib.egr_plant_spring_elastic_Nm(model, ramp["theta_rad"][kp]) / kt
    peak = float(ramp["current_A"][kp])
    return {
        "breakaway_current_A": peak,
        "static_friction_A": sign * (peak - spring_A),
        "breakaway_time_s": float(ramp["t"][kp]),
        "breakaway_position_pct": float(ramp["position_pct"][kp]),
    }


def derived(valve: Valve) -> dict[str, Any]:
    """What a valve file implies: the figures `egrctl valve show` prints."""
    p = valve.params
    m = c_model(valve)
    kt = p["kt_Nm_per_A"]
    a_eq = 1.0 / kt

    def theta(pct: float) -> float:
        return lib.egr_plant_theta_from_pct(m, pct)

    spring = {pct: lib.egr_plant_spring_elastic_Nm(m, theta(pct)) * a_eq for pct in (0, 10, 50, 80, 100)}
    col = {pct: lib.egr_plant_spring_coulomb_Nm(m, theta(pct)) * a_eq for pct in (0, 50)}
    w_nl = p["vbat_V"] / kt
    return {
        "full_lift_mm": m.lift_m * 1e3,
        "stroke_motor_deg": math.degrees(m.theta_max),
        "no_load_speed_rpm": w_nl / RPM,
        "tau_e_ms": p["L_H"] / p["R_ohm"] * 1e3,
        "tau_m_ms": p["J_kgm2"] * p["R_ohm"] / (kt * kt) * 1e3,
        "spring_A": spring,
        "static_friction_A": p["Ts_Nm"] * a_eq,
        "coulomb_friction_A": p["Tc_Nm"] * a_eq,
        "spring_coulomb_A": p["spring_coulomb_Nm"] * a_eq,
        # at the closed stop the ramp must also lift the preload; at mid-stroke the spring is compensated
        "breakaway_A": {
            0: spring[0] + p["Ts_Nm"] * a_eq + col[0],
            50: spring[50] + p["Ts_Nm"] * a_eq + col[50],
        },
        "static_friction_with_spring_coulomb_A": {0: p["Ts_Nm"] * a_eq + col[0], 50: p["Ts_Nm"] * a_eq + col[50]},
    }
