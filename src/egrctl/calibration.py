"""Calibration: the feed-forward tables and friction values a controller is given.

Either computed from a valve model (`from_valve`, the "true" calibration) or
identified from bench logs and stored as TOML (`load_calibration`).
"""

from __future__ import annotations

import difflib
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from .errors import EgrctlError
from .tomlfile import read_toml
from .valve import Valve

TABLE_POINTS = np.linspace(0.0, 100.0, 11)


@dataclass
class Calibration:
    """Spring map per direction (A-eq vs position %) and friction values in A-eq."""

    position_pct: np.ndarray
    spring_opening_A: np.ndarray
    spring_closing_A: np.ndarray
    static_friction_opening_A: float
    static_friction_closing_A: float
    coulomb_friction_A: float
    viscous_gain_A_per_rpm: float
    stribeck_velocity_rpm: float
    source: str = "<model>"
    extra: dict[str, Any] = field(default_factory=dict)

    @property
    def spring_elastic_A(self) -> np.ndarray:
        return 0.5 * (self.spring_opening_A + self.spring_closing_A)

    def to_toml(self) -> str:
        def arr(a: np.ndarray) -> str:
            return "[" + ", ".join(f"{float(x):.6g}" for x in a) + "]"

        return "\n".join(
            [
                "# egrctl calibration: feed-forward tables and friction, in A-eq (torque / kt)",
                f'source = "{self.source}"',
                "",
                "[spring_map]",
                f"position_pct = {arr(self.position_pct)}",
                f"opening_A = {arr(self.spring_opening_A)}",
                f"closing_A = {arr(self.spring_closing_A)}",
                "",
                "[friction]",
                f"static_opening_A = {self.static_friction_opening_A:.6g}",
                f"static_closing_A = {self.static_friction_closing_A:.6g}",
                f"coulomb_A = {self.coulomb_friction_A:.6g}",
                f"viscous_A_per_rpm = {self.viscous_gain_A_per_rpm:.6g}",
                f"stribeck_velocity_rpm = {self.stribeck_velocity_rpm:.6g}",
                "",
            ]
        )

    def save(self, path: str | Path) -> Path:
        """Write atomically: a failed write leaves no partial file behind."""
        path = Path(path)
        tmp = path.with_name(path.name + ".tmp")
        try:
            path.parent.mkdir(parents=True, exist_ok=True)
            tmp.write_text(self.to_toml())
            tmp.replace(path)
        except OSError as e:
            tmp.unlink(missing_ok=True)
            raise EgrctlError(f"cannot write calibration {path}: {e.strerror}") from None
        return path


def stribeck_minimum_rpm(valve: Valve) -> tuple[float, float]:
    """The paper's Stribeck velocity: the speed of lowest steady friction, and that friction (A-eq)."""
    p = valve.params
    ws = p["ws_rpm"] * math.pi / 30

    def friction(w: np.ndarray) -> np.ndarray:
        return p["Tc_Nm"] + (p["Ts_Nm"] - p["Tc_Nm"]) * np.exp(-((w / ws) ** 2)) + p["B_Nm_s_per_rad"] * w

    lo, hi = 0.05 * math.pi / 30, 300.0 * math.pi / 30
    for _ in range(4):  # grid, then zoom on the minimum: ~1e-5 rpm resolution
        w = np.linspace(lo, hi, 400)
        k = int(np.argmin(friction(w)))
        lo, hi = w[max(k - 1, 0)], w[min(k + 1, w.size - 1)]
    w_min = 0.5 * (lo + hi)
    return float(w_min * 30 / math.pi), float(friction(np.array([w_min]))[0] / p["kt_Nm_per_A"])


def from_valve(valve: Valve, points: np.ndarray = TABLE_POINTS) -> Calibration:
    """The calibration a perfect identification would give: the plant's own values."""
    from ._native import lib
    from .plant import geometry_model

    m = geometry_model(valve)
    kt = valve.params["kt_Nm_per_A"]
    th = [lib.egr_plant_theta_from_pct(m, float(x)) for x in points]
    el = np.array([lib.egr_plant_spring_elastic_Nm(m, t) for t in th]) / kt
    col = np.array([lib.egr_plant_spring_coulomb_Nm(m, t) for t in th]) / kt
    ts = valve.params["Ts_Nm"] / kt
    mean_col = float(np.mean(col))
    v_str, _ = stribeck_minimum_rpm(valve)
    return Calibration(
        position_pct=np.asarray(points, dtype=float),
        spring_opening_A=el + col,
        spring_closing_A=el - col,
        static_friction_opening_A=ts + mean_col,
        static_friction_closing_A=ts + mean_col,
        coulomb_friction_A=valve.params["Tc_Nm"] / kt,
        viscous_gain_A_per_rpm=valve.params["B_Nm_s_per_rad"] * math.pi / 30 / kt,
        stribeck_velocity_rpm=v_str,
        source=f"model of {valve.name}",
    )


def _num_list(doc: dict[str, Any], key: str, where: str) -> np.ndarray:
    v = doc.get(key)
    if not isinstance(v, list) or not v or not all(isinstance(x, (int, float)) and not isinstance(x, bool) for x in v):
        raise EgrctlError(f"{where}: [spring_map] {key} must be a non-empty list of numbers")
    a = np.asarray(v, dtype=float)
    if not np.all(np.isfinite(a)):
        raise EgrctlError(f"{where}: [spring_map] {key} contains NaN or infinite values")
    return a


# the keys of a calibration file, per table ("" is the top level): as written by Calibration.to_toml
KEYS = {
    "": ("source", "spring_map", "friction"),
    "spring_map": ("position_pct", "opening_A", "closing_A"),
    "friction": ("static_opening_A", "static_closing_A", "coulomb_A", "viscous_A_per_rpm", "stribeck_velocity_rpm"),
}


def _check_keys(table: dict[str, Any], name: str, where: str) -> None:
    """Missing and unknown keys of one table, in one line (a misspelt key is both)."""
    known = KEYS[name]
    missing = [k for k in known if k not in table and k != "source"]
    problems = [f"[{name}] {k} is missing" if name else f"the [{k}] table is missing" for k in missing]
    for k in table:
        if k not in known:
            close = difflib.get_close_matches(k, known, n=1, cutoff=0.6)
            hint = f"did you mean {close[0]!r}?" if close else f"valid: {', '.join(known)}"
            problems.append(f"unknown key {k!r} {f'in [{name}]' if name else 'at the top level'} ({hint})")
    if problems:
        raise EgrctlError(f"{where}: " + "; ".join(problems))


def load_calibration(path: str | Path) -> Calibration:
    where = str(path)
    doc = read_toml(path, "calibration file")
    _check_keys(doc, "", where)
    sm = doc.get("spring_map")
    fr = doc.get("friction")
    if not isinstance(sm, dict) or not isinstance(fr, dict):
        raise EgrctlError(f"{where}: needs [spring_map] and [friction] tables")
    _check_keys(sm, "spring_map", where)
    _check_keys(fr, "friction", where)
    pos = _num_list(sm, "position_pct", where)
    op = _num_list(sm, "opening_A", where)
    cl = _num_list(sm, "closing_A", where)
    if not (pos.size == op.size == cl.size):
        raise EgrctlError(f"{where}: [spring_map] position_pct, opening_A and closing_A must have the same length")
    if pos.size < 2 or pos.size > 32 or np.any(np.diff(pos) <= 0) or pos[0] < 0 or pos[-1] > 100:
        raise EgrctlError(f"{where}: [spring_map] position_pct must be 2..32 increasing values in [0, 100]")
    vals = {}
    for key, lo, hi in (
        ("static_opening_A", 0.0, 500.0),
        ("static_closing_A", 0.0, 500.0),
        ("coulomb_A", 0.0, 500.0),
        ("viscous_A_per_rpm", 0.0, 10.0),
        ("stribeck_velocity_rpm", 0.0, 1e4),
    ):
        v = fr.get(key)
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v) or not lo <= v <= hi:
            raise EgrctlError(f"{where}: [friction] {key} must be a number in [{lo:g}, {hi:g}], got {v!r}")
        vals[key] = float(v)
    return Calibration(
        pos,
        op,
        cl,
        vals["static_opening_A"],
        vals["static_closing_A"],
        vals["coulomb_A"],
        vals["viscous_A_per_rpm"],
        vals["stribeck_velocity_rpm"],
        source=str(doc.get("source", where)),
    )
