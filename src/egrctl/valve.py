"""Valve files: the TOML schema, validation and loading.

The schema below is the one list of valve parameters. Every key is also the
name of the field of the C struct `egr_plant_params_t` (plant parameters) or
is used by the controllers (`i_max_A`).
"""

from __future__ import annotations

import json
import math
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from . import checks as ck
from .checks import api
from .environment import SECTIONS as ENVIRONMENT_SECTIONS
from .environment import environment_toml, parse_environment
from .errors import EgrctlError
from .tomlfile import read_toml

FRICTION_MODELS = {"karnopp": 0, "lugre": 1}


@dataclass(frozen=True)
class Field:
    section: str
    key: str
    lo: float
    hi: float
    lo_open: bool = False  # lo excluded
    integer: bool = False
    help: str = ""
    default: float | None = None  # optional key when set

    def range_text(self) -> str:
        left = "(" if self.lo_open else "["
        return f"{left}{self.lo:g}, {self.hi:g}]"


# The bounds keep every derived quantity finite and the physics that of a small DC-motor valve
# actuator (with a wide margin); the cross-constraints below bound what the fields imply together.
SCHEMA: tuple[Field, ...] = (
    Field("supply", "vbat_V", 1.0, 60.0, help="battery voltage"),
    Field("motor", "kt_Nm_per_A", 1e-3, 10.0, help="torque constant (= ke)"),
    Field("motor", "R_ohm", 1e-3, 100.0, help="armature resistance"),
    Field("motor", "L_H", 1e-6, 1.0, help="armature inductance"),
    Field("motor", "i_max_A", 0.1, 500.0, help="motor maximum current"),
    Field("mechanics", "J_kgm2", 1e-8, 1.0, help="motor-side inertia"),
    Field("mechanics", "gear_ratio", 1.0, 1000.0, help="motor/crank gear ratio n"),
    Field("mechanics", "crank_radius_mm", 0.1, 1000.0, help="crank radius r"),
    Field("mechanics", "crank_angle0_deg", 0.0, 90.0, help="initial crank angle thL0"),
    Field("mechanics", "travel_deg", 1.0, 180.0, help="crank travel, closed to open"),
    Field("friction", "Ts_Nm", 0.0, 100.0, help="static friction"),
    Field("friction", "Tc_Nm", 0.0, 100.0, help="Coulomb friction"),
    Field("friction", "ws_rpm", 0.1, 1e4, help="Stribeck speed scale in (11)"),
    Field("friction", "B_Nm_s_per_rad", 0.0, 10.0, help="viscous friction"),
    Field("friction", "lugre_sigma0_Nm_per_rad", 1e2, 1e7, help="LuGre bristle stiffness", default=1e5),
    Field("friction", "lugre_sigma1_Nm_s_per_rad", 0.0, 1e4, help="LuGre bristle damping", default=3.0),
    Field("spring", "spring_stiffness_N_per_mm", 0.0, 1e4, help="return spring rate"),
    Field("spring", "spring_preload_mm", 0.0, 1e3, help="spring preload x0"),
    Field("spring", "spring_coulomb_Nm", 0.0, 100.0, help="spring Coulomb part (9)"),
    Field("sensors", "pos_lag_s", 0.0, 1.0, help="position sensor lag"),
    Field("sensors", "pos_adc_bits", 8, 16, integer=True, help="position ADC resolution"),
    Field("sensors", "pos_adc_at_0pct", 0, 65535, integer=True, help="ADC counts at 0 %"),
    Field("sensors", "pos_adc_at_100pct", 0, 65535, integer=True, help="ADC counts at 100 %"),
    Field("sensors", "current_noise_A", 0.0, 10.0, help="current sensor noise (rms)"),
    Field("sensors", "current_offset_A", -10.0, 10.0, help="current sensor offset"),
    Field("sensors", "speed_lag_s", 0.0, 1.0, help="bench speed sensor lag"),
)
FIELDS = {f.key: f for f in SCHEMA}
MIN_ADC_SPAN = 100  # position ADC counts over the stroke
SECTIONS = sorted({f.section for f in SCHEMA})
CONTROL_PERIOD_S = 50e-6  # plant.PERIOD_S (a test keeps the two equal): the PWM and current-loop period


@dataclass(frozen=True)
class Cross:
    """A constraint on several fields together: `value(p)` within [lo, hi].

    Each is monotone in every one of its keys over the valid ranges (the lift: concave in the crank
    angle, so its minimum is at an end), so a box of ranges meets it everywhere when it meets it at
    every corner of its keys: what a tolerance file is checked on (sweep.load_tolerance_spec)."""

    keys: tuple[str, ...]
    text: str  # the quantity, e.g. "L_H / R_ohm (tau_e)"
    value: Callable[[dict[str, float]], float]
    lo: float
    hi: float
    unit: str
    why: str

    def holds(self, p: dict[str, float]) -> bool:
        v = self.value(p)
        return math.isfinite(v) and self.lo <= v <= self.hi

    def message(self, p: dict[str, float]) -> str:
        sec = FIELDS[self.keys[0]].section
        vals = ", ".join(f"{k} = {p[k]:g}" for k in self.keys)
        bound = f">= {self.lo:g}" if self.hi == math.inf else f"<= {self.hi:g}" if self.lo == -math.inf else (
            f"in [{self.lo:g}, {self.hi:g}]"
        )
        return f"[{sec}] {self.text} = {self.value(p):.4g}{self.unit} must be {bound}{self.unit} ({self.why}; {vals})"


def _lift_mm(p: dict[str, float]) -> float:
    a0, a1 = math.radians(p["crank_angle0_deg"]), math.radians(p["crank_angle0_deg"] + p["travel_deg"])
    return p["crank_radius_mm"] * (math.cos(a0) - math.cos(a1))


CROSS: tuple[Cross, ...] = (
    Cross(("Ts_Nm", "Tc_Nm"), "Ts_Nm - Tc_Nm", lambda p: p["Ts_Nm"] - p["Tc_Nm"], 0.0, math.inf, " N m",
          "static friction below Coulomb friction"),
    Cross(("crank_angle0_deg", "travel_deg"), "crank_angle0_deg + travel_deg",
          lambda p: p["crank_angle0_deg"] + p["travel_deg"], -math.inf, 180.0, " deg", "lift must grow with angle"),
    Cross(("crank_radius_mm", "crank_angle0_deg", "travel_deg"), "full lift", _lift_mm, 0.1, math.inf, " mm",
          "a valve needs a stroke"),
    Cross(("L_H", "R_ohm"), "L_H / R_ohm (tau_e)", lambda p: p["L_H"] / p["R_ohm"], CONTROL_PERIOD_S, 1.0, " s",
          "the electrical time constant, at least one 50 us tick (the supervisor's circuit model wants its tick within it)"),
    Cross(("J_kgm2", "R_ohm", "kt_Nm_per_A"), "J_kgm2 R_ohm / kt_Nm_per_A^2 (tau_m)",
          lambda p: p["J_kgm2"] * p["R_ohm"] / p["kt_Nm_per_A"] ** 2, 1e-5, 100.0, " s",
          "the mechanical time constant"),
    Cross(("kt_Nm_per_A", "J_kgm2", "L_H"), "kt_Nm_per_A / sqrt(J_kgm2 L_H)",
          lambda p: p["kt_Nm_per_A"] / math.sqrt(p["J_kgm2"] * p["L_H"]), 0.0, math.pi / CONTROL_PERIOD_S, " rad/s",
          "the motor's natural frequency must be below the 10 kHz Nyquist frequency of the 50 us period"),
    Cross(("vbat_V", "kt_Nm_per_A"), "vbat_V / kt_Nm_per_A (no-load speed)",
          lambda p: p["vbat_V"] / p["kt_Nm_per_A"], 0.0, 1e4, " rad/s", "about 95,000 rpm at most"),
)


@dataclass
class Valve:
    """A validated valve: `params` maps every schema key to its value."""

    name: str
    params: dict[str, float]
    friction_model: str = "karnopp"
    source: str = "<memory>"
    extra: dict[str, Any] = field(default_factory=dict)

    def with_params(self, **changes: float) -> Valve:
        """A copy with some parameters changed (numpy scalars accepted), validated."""
        p = dict(self.params)
        for k, v in changes.items():
            if k not in FIELDS:
                raise EgrctlError(f"unknown valve parameter '{k}'")
            p[k] = v
        valve = Valve(self.name, p, self.friction_model, self.source, dict(self.extra))
        validate(valve)
        valve.params = {k: float(v) for k, v in p.items()}
        return valve

    def to_toml(self) -> str:
        lines = [f"name = {json.dumps(self.name)}"]  # a JSON string is a valid TOML basic string
        for sec in SECTIONS:
            lines.append(f"\n[{sec}]")
            if sec == "friction":
                lines.append(f'model = "{self.friction_model}"')
            for f in SCHEMA:
                if f.section == sec:
                    v = self.params[f.key]
                    lines.append(f"{f.key} = {int(v) if f.integer else repr(float(v))}")
        env = self.extra.get("environment")
        return "\n".join(lines) + "\n" + (environment_toml(env) if env is not None else "")


def _where(f: Field) -> str:
    return f"[{f.section}] {f.key}"


def _number(v: Any) -> float | None:
    """A TOML or Python number as a float (None: not a number; an int beyond float is inf)."""
    if isinstance(v, bool) or not isinstance(v, (int, float, np.integer, np.floating)):
        return None
    try:
        return float(v)
    except OverflowError:
        return math.inf


def _check_field(f: Field, v: Any, source: str) -> None:
    if v is None:
        raise EgrctlError(f"{source}: missing field {_where(f)} ({f.help}, valid {f.range_text()})")
    x = _number(v)
    if x is None:
        what = f"{type(v).__name__} {v!r}" if not isinstance(v, (list, dict)) else type(v).__name__
        raise EgrctlError(f"{source}: {_where(f)} must be a number, got {what}")
    if math.isnan(x) or math.isinf(x):
        raise EgrctlError(f"{source}: {_where(f)} is {x}, valid {f.range_text()}")
    if f.integer and not x.is_integer():
        raise EgrctlError(f"{source}: {_where(f)} must be a whole number, got {v!r}")
    low_bad = x <= f.lo if f.lo_open else x < f.lo
    if low_bad or x > f.hi:
        raise EgrctlError(f"{source}: {_where(f)} = {x:g} is outside the valid range {f.range_text()}")


def check_cross(p: dict[str, float], source: str) -> None:
    """The cross-constraints of one set of values (all fields valid on their own)."""
    for c in CROSS:
        if not c.holds(p):
            raise EgrctlError(f"{source}: {c.message(p)}")
    full = 2 ** int(p["pos_adc_bits"]) - 1
    if not p["pos_adc_at_0pct"] + MIN_ADC_SPAN <= p["pos_adc_at_100pct"] <= full:
        raise EgrctlError(
            f"{source}: [sensors] pos_adc_at_100pct = {p['pos_adc_at_100pct']:g} must be at least "
            f"{MIN_ADC_SPAN} counts above pos_adc_at_0pct = {p['pos_adc_at_0pct']:g} (at most 1 % of stroke per "
            f"count) and at most {full} for {int(p['pos_adc_bits'])} bits"
        )


def validate(valve: Valve) -> None:
    """Raise EgrctlError naming the first bad field and its valid range."""
    p = valve.params
    for f in SCHEMA:
        _check_field(f, p.get(f.key, f.default), valve.source)
    check_cross({f.key: float(p.get(f.key, f.default)) for f in SCHEMA}, valve.source)  # type: ignore[arg-type]
    if valve.friction_model not in FRICTION_MODELS:
        raise EgrctlError(
            f"{valve.source}: [friction] model = {valve.friction_model!r}, valid: {', '.join(FRICTION_MODELS)}"
        )


def _section_params(doc: dict[str, Any], sec: str, source: str, params: dict[str, Any]) -> str | None:
    """The keys of one [section] into params; returns the friction model if the section names one."""
    table = doc.get(sec, {})
    if not isinstance(table, dict):
        raise EgrctlError(f"{source}: [{sec}] must be a table")
    model = None
    for key, val in table.items():
        if sec == "friction" and key == "model":
            if not isinstance(val, str):
                raise EgrctlError(f"{source}: [friction] model must be a string: {', '.join(FRICTION_MODELS)}")
            model = val
            continue
        f = FIELDS.get(key)
        if f is None or f.section != sec:
            hint = f" (it belongs in [{f.section}])" if f else ""
            raise EgrctlError(f"{source}: unknown key [{sec}] {key}{hint}")
        params[key] = val
    return model


def parse_valve(doc: dict[str, Any], source: str) -> Valve:
    known_top = {"name", *SECTIONS, *ENVIRONMENT_SECTIONS}
    for key in doc:
        if key not in known_top:
            raise EgrctlError(
                f"{source}: unknown section or key '{key}' (sections: {', '.join(SECTIONS)}; optional: "
                f"{', '.join(ENVIRONMENT_SECTIONS)})"
            )
    params: dict[str, Any] = {}
    model = "karnopp"
    for sec in SECTIONS:
        model = _section_params(doc, sec, source, params) or model
    name = doc.get("name", Path(source).stem)
    if not isinstance(name, str):
        raise EgrctlError(f"{source}: name must be a string, got {type(name).__name__}")
    for f in SCHEMA:
        if f.key not in params and f.default is not None:
            params[f.key] = f.default
    valve = Valve(name, params, model, source)
    validate(valve)
    valve.params = {k: float(v) for k, v in params.items()}
    if any(sec in doc for sec in ENVIRONMENT_SECTIONS):  # [load], [temperature], [ageing]
        valve.extra["environment"] = parse_environment(doc, source)
    return valve


@api(path=ck.path)
def load_valve(path: str | Path) -> Valve:
    """Read and validate a TOML valve file."""
    if Path(path).suffix.lower() != ".toml":
        raise EgrctlError(f"{path}: a valve file is TOML and ends in .toml")
    return parse_valve(read_toml(path, "valve file"), str(path))


def default_valve_path() -> Path:
    """valves/default.toml of the source tree, or the copy shipped in the package."""
    here = Path(__file__).resolve()
    for cand in (here.parents[2] / "valves" / "default.toml", here.parent / "data" / "default.toml"):
        if cand.is_file():
            return cand
    raise EgrctlError("cannot find valves/default.toml")


def default_valve() -> Valve:
    return load_valve(default_valve_path())
