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
    for sub in (cfg.current_loop, cfg.cascade, cfg.proposed):
        sub.i_max_A = p["i_max_A"]
    cal = calibration if calibration is not None else from_valve(valve)
    _set_table(cfg.proposed.ff_open, cal.position_pct, cal.spring_opening_A)
    _set_table(cfg.proposed.ff_close, cal.position_pct, cal.spring_closing_A)
    if cfg.proposed.ff_mode == lib.EGRFW_FF_OFF:
        cfg.proposed.ff_mode = lib.EGRFW_FF_SINGLE  # the paper: one spring curve, measured opening
    for k, v in (overrides or {}).items():
        set_override(cfg, k, v)
    return cfg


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
        }
        raise EgrctlError(f"firmware rejected the configuration: {reasons.get(rc, f'error {rc}')}")
    return c
