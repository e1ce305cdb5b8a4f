"""Firmware configuration for a valve: start from the firmware's own defaults
(`egrfw_ctrl_cfg_default`), set what the valve file and calibration imply,
then apply user overrides such as ``proposed.kp_A_per_pct=4``.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from ._native import ffi, lib
from .calibration import Calibration, from_valve
from .errors import EgrctlError
from .plant import PERIOD_S
from .valve import Valve

CONTROLLERS = {
    "off": lib.EGRFW_MODE_OFF,
    "current": lib.EGRFW_MODE_CURRENT,
    "conventional": lib.EGRFW_MODE_CONVENTIONAL,
    "proposed": lib.EGRFW_MODE_PROPOSED,
    "precision": lib.EGRFW_MODE_PRECISION,
}
CURRENT_LOOP_BANDWIDTH_HZ = 500.0
ADC_MARGIN = 6  # counts beyond the 0/100 % readings before the sensor counts as failed


def _set_table(tab: Any, x: np.ndarray, y: np.ndarray) -> None:
    n = len(x)
    if n > lib.EGRFW_TABLE_MAX:
        raise EgrctlError(f"feed-forward table has {n} points, the firmware holds at most {lib.EGRFW_TABLE_MAX}")
    tab.n = n
    for k in range(n):
        tab.x[k] = float(x[k])
        tab.y[k] = float(y[k])


def _fields(ctype: Any, prefix: str = "") -> dict[str, Any]:
    """Dotted names of every scalar field of a firmware config struct."""
    out: dict[str, Any] = {}
    for name, f in ctype.fields:
        t = f.type
        if t.kind == "struct":
            out.update(_fields(t, f"{prefix}{name}."))
        elif t.kind == "primitive":
            out[prefix + name] = t
    return out


CONFIG_FIELDS = _fields(ffi.typeof("egrfw_ctrl_cfg_t"))


def set_override(cfg: Any, dotted: str, value: float) -> None:
    t = CONFIG_FIELDS.get(dotted)
    if t is None:
        close = [k for k in CONFIG_FIELDS if dotted.split(".")[-1] in k]
        hint = f"; did you mean {', '.join(close[:3])}" if close else ""
        raise EgrctlError(f"unknown controller option '{dotted}'{hint}")
    if not math.isfinite(value):
        raise EgrctlError(f"controller option {dotted} must be finite, got {value!r}")
    obj = cfg
    parts = dotted.split(".")
    for p in parts[:-1]:
        obj = getattr(obj, p)
    if t.cname in ("float", "double"):
        setattr(obj, parts[-1], float(value))
    else:
        if not float(value).is_integer() or value < 0:
            raise EgrctlError(f"controller option {dotted} must be a non-negative whole number, got {value!r}")
        setattr(obj, parts[-1], int(value))


def firmware_config(
    valve: Valve,
    controller: str,
    calibration: Calibration | None = None,
    overrides: dict[str, float] | None = None,
) -> Any:
    if controller not in CONTROLLERS:
        raise EgrctlError(f"unknown controller '{controller}' (valid: {', '.join(CONTROLLERS)})")
    p = valve.params
    cfg = ffi.new("egrfw_ctrl_cfg_t *")
    lib.egrfw_ctrl_cfg_default(cfg)
    cfg.mode = CONTROLLERS[controller]
    a0, a100 = int(p["pos_adc_at_0pct"]), int(p["pos_adc_at_100pct"])
    full = 2 ** int(p["pos_adc_bits"]) - 1
    cfg.adc_at_0pct, cfg.adc_at_100pct = a0, a100
    cfg.adc_valid_min, cfg.adc_valid_max = max(0, a0 - ADC_MARGIN), min(full, a100 + ADC_MARGIN)
    wc = 2 * math.pi * CURRENT_LOOP_BANDWIDTH_HZ
    cfg.current_loop.kp_V_per_A = p["L_H"] * wc
    cfg.current_loop.ki_V_per_As = p["R_ohm"] * wc
    cfg.current_loop.ts_s = PERIOD_S
    for sub in (cfg.current_loop, cfg.cascade, cfg.proposed, cfg.precision):
        sub.i_max_A = p["i_max_A"]
    cal = calibration if calibration is not None else from_valve(valve)
    _set_table(cfg.proposed.ff_open, cal.position_pct, cal.spring_opening_A)
    _set_table(cfg.proposed.ff_close, cal.position_pct, cal.spring_closing_A)
    _precision_config(cfg.precision, valve, cal)
    if cfg.proposed.ff_mode == lib.EGRFW_FF_OFF:
        cfg.proposed.ff_mode = lib.EGRFW_FF_SINGLE  # the paper: one spring curve, measured opening
    for k, v in (overrides or {}).items():
        set_override(cfg, k, v)
    return cfg


def kinematic_gain(valve: Valve, points: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
    """d(position %)/d(motor angle) vs position, relative to its maximum (crank geometry only)."""
    from .plant import c_model

    x = np.linspace(0.0, 100.0, 11) if points is None else np.asarray(points, dtype=float)
    m = c_model(valve)
    th = np.array([lib.egr_plant_theta_from_pct(m, float(v)) for v in x])
    g = np.gradient(x, th)
    return x, g / np.max(g)


def precision_lag_s(sensor_lag_s: float, ts_s: float) -> float:
    """Delay the precision block compensates: the sensor lag plus half a position-task period
    (the sample is on average that old when the current acts on it)."""
    return float(sensor_lag_s) + 0.5 * float(ts_s)


def _precision_config(pc: Any, valve: Valve, cal: Calibration) -> None:
    """The precision block's calibration: spring tables per direction (indexed by
    position), breakaway above the elastic spring, Coulomb friction. The valve file
    gives what the ECU knows of its own hardware: L (pulse scaling) and the
    position-sensor lag (plus half a sample, see precision_lag_s)."""
    p = valve.params
    _set_table(pc.ff_open, cal.position_pct, cal.spring_opening_A)
    _set_table(pc.ff_close, cal.position_pct, cal.spring_closing_A)
    _set_table(pc.kin, *kinematic_gain(valve))
    pc.brk_open_A = cal.static_friction_opening_A
    pc.brk_close_A = cal.static_friction_closing_A
    pc.coulomb_A = cal.coulomb_friction_A
    pc.L_H = p["L_H"]
    pc.lag_s = precision_lag_s(p["pos_lag_s"], pc.ts_s)
    pc.fast_ts_s = PERIOD_S


def new_controller(cfg: Any) -> Any:
    c = ffi.new("egrfw_ctrl_t *")
    rc = lib.egrfw_ctrl_init(c, cfg)
    if rc != lib.EGRFW_OK:
        reasons = {
            lib.EGRFW_ERR_PARAM: "a parameter is out of range",
            lib.EGRFW_ERR_CURRENT_LOOP: "current loop settings are invalid",
            lib.EGRFW_ERR_CASCADE: "cascade settings are invalid",
            lib.EGRFW_ERR_PROPOSED: "proposed-controller settings are invalid",
            lib.EGRFW_ERR_TIMING: "sample times do not match pos_divider",
            lib.EGRFW_ERR_MODE: "the controller mode is not available",
            lib.EGRFW_ERR_PRECISION: "precision-controller settings are invalid",
        }
        raise EgrctlError(f"firmware rejected the configuration: {reasons.get(rc, f'error {rc}')}")
    return c
