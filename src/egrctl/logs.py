"""Bench logs: CSV and ASAM MDF4 (asammdf), channel mapping and validation.

Channels (names as written by egrctl; map other names with a channel map):

| channel        | unit | required | meaning                                             |
|----------------|------|----------|-----------------------------------------------------|
| `time_s`       | s    | yes      | sample time, strictly increasing                    |
| `current_A`    | A    | yes      | measured armature current (signed, + = opening)     |
| `position_pct` | %    | yes      | measured valve position, 0 closed .. 100 open       |
| `duty`         | 1    | yes      | H-bridge duty, -1..1                                |
| `vbat_V`       | V    | yes      | battery voltage                                     |
| `speed_rpm`    | rpm  | no       | motor speed from the bench sensor                   |
| `phase`        | -    | no       | procedure step id of the firmware (egrfw_ident_t.code: phase*10000 + step*10 + sub) |

In MDF4 files `time_s` may also be the master channel (the timestamps).
A channel map (TOML file with `name = "log name"` lines, optionally under a
`[channels]` table, or `name=log_name` pairs) renames channels of CANape/INCA
logs onto these names.
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from pathlib import Path

import numpy as np
import tomllib

from .errors import EgrctlError

REQUIRED = ("time_s", "current_A", "position_pct", "duty", "vbat_V")
LOG_SUFFIXES = (".csv", ".mf4", ".mdf")
# units of the documented channels and of the extra channels a SIL run logs
UNITS = {
    "time_s": "s",
    "current_A": "A",
    "position_pct": "%",
    "duty": "",
    "vbat_V": "V",
    "speed_rpm": "rpm",
    "phase": "",
    "setpoint_pct": "%",
    "position_true_pct": "%",
    "current_true_A": "A",
    "current_ref_A": "A",
    "speed_true_rpm": "rpm",
    "stuck": "",
    "flags": "",
}
OPTIONAL = ("speed_rpm", "phase")
CHANNELS = REQUIRED + OPTIONAL
MIN_SAMPLES = 100
MIN_DURATION_S = 0.5


def parse_channel_map(specs: Iterable[str] | None) -> dict[str, str]:
    """`--channel-map` values: TOML files or `ours=theirs` pairs (comma separated allowed)."""
    out: dict[str, str] = {}
    for spec in specs or []:
        if "=" not in spec and (spec.endswith(".toml") or Path(spec).is_file()):
            path = Path(spec)
            try:
                doc = tomllib.loads(path.read_text())
            except FileNotFoundError:
                raise EgrctlError(f"channel map file not found: {path}") from None
            except tomllib.TOMLDecodeError as e:
                raise EgrctlError(f"{path}: not valid TOML: {e}") from None
            table = doc.get("channels", doc)
            pairs = [(k, v) for k, v in table.items()]
            if any(not isinstance(v, str) for _, v in pairs):
                raise EgrctlError(f"{path}: channel map values must be strings (log channel names)")
        else:
            pairs = []
            for item in spec.split(","):
                if not item.strip():
                    continue
                if "=" not in item:
                    raise EgrctlError(f"channel map entry {item!r} is not NAME=LOG_NAME")
                k, v = item.split("=", 1)
                pairs.append((k.strip(), v.strip()))
        for k, v in pairs:
            if k not in CHANNELS:
                raise EgrctlError(f"channel map: unknown channel {k!r} (valid: {', '.join(CHANNELS)})")
            if not v:
                raise EgrctlError(f"channel map: empty log name for {k!r}")
            out[k] = v
    return out


def _read_csv(path: Path) -> dict[str, np.ndarray]:
    try:
        with path.open() as f:
            header = f.readline()
            if not header.strip():
                raise EgrctlError(f"{path}: empty CSV file")
            names = [h.strip().strip('"') for h in header.strip().split(",")]
            try:
                data = np.loadtxt(f, delimiter=",", ndmin=2)
            except ValueError as e:
                raise EgrctlError(f"{path}: not a numeric CSV log: {str(e).splitlines()[0]}") from None
    except FileNotFoundError:
        raise EgrctlError(f"log file not found: {path}") from None
    except UnicodeDecodeError:
        raise EgrctlError(f"{path}: not a text CSV file") from None
    if data.size == 0:
        return {n: np.zeros(0) for n in names}
    if data.shape[1] != len(names):
        raise EgrctlError(f"{path}: {data.shape[1]} columns but {len(names)} header names")
    return {n: data[:, i] for i, n in enumerate(names)}


def _read_mdf(path: Path, wanted: Iterable[str]) -> dict[str, np.ndarray]:
    from asammdf import MDF

    if not path.is_file():
        raise EgrctlError(f"log file not found: {path}")
    try:
        mdf = MDF(str(path))
    except Exception as e:  # noqa: BLE001 - asammdf raises many types
        raise EgrctlError(f"{path}: not a readable MDF file: {type(e).__name__}") from None
    sigs: dict[str, tuple[np.ndarray, np.ndarray]] = {}
    try:
        names = set(mdf.channels_db)
        for name in wanted:
            if name in names:
                sig = mdf.get(name)
                sigs[name] = (np.asarray(sig.samples, dtype=float), np.asarray(sig.timestamps, dtype=float))
    finally:
        mdf.close()
    return _common_time_base(sigs, list(wanted))


def _common_time_base(sigs: dict[str, tuple[np.ndarray, np.ndarray]], order: list[str]) -> dict[str, np.ndarray]:
    """Channels of different MDF groups (rates) onto the time base of the first one found
    (in CHANNELS order: the time channel, else the current): linear interpolation, and a
    sample-and-hold for the integer step id."""
    out: dict[str, np.ndarray] = {}
    if not sigs:
        return out
    base_name = next(n for n in order if n in sigs)
    base_t = sigs[base_name][1]
    for name, (y, t) in sigs.items():
        if t.size == base_t.size and np.array_equal(t, base_t):
            out[name] = y
        elif t.size < 2 or np.any(np.diff(t) <= 0):
            out[name] = y  # left to the validation (sizes, monotonic time)
        elif name == order[-1]:  # phase: hold the last value
            k = np.clip(np.searchsorted(t, base_t, side="right") - 1, 0, t.size - 1)
            out[name] = y[k]
        else:
            out[name] = np.interp(base_t, t, y)
    out["__master__"] = base_t
    return out


def read_log(
    path: str | Path, channel_map: dict[str, str] | None = None, i_max_A: float | None = None
) -> dict[str, np.ndarray]:
    """Read and validate a log; returns our channel names -> float arrays."""
    path = Path(path)
    cmap = dict(channel_map or {})
    src = {c: cmap.get(c, c) for c in CHANNELS}
    suffix = path.suffix.lower()
    if suffix in (".mf4", ".mdf", ".dat"):
        raw = _read_mdf(path, [src[c] for c in CHANNELS])
        if src["time_s"] not in raw and "__master__" in raw:
            raw[src["time_s"]] = raw["__master__"]
    elif suffix == ".csv":
        raw = _read_csv(path)
    else:
        raise EgrctlError(f"{path}: unknown log format {path.suffix!r} (use .csv or .mf4)")
    log: dict[str, np.ndarray] = {}
    for c in CHANNELS:
        name = src[c]
        if name not in raw:
            if c in REQUIRED:
                have = ", ".join(sorted(k for k in raw if not k.startswith("__"))) or "none"
                hint = f" (mapped from {name!r})" if name != c else ""
                raise EgrctlError(f"{path}: missing channel {c!r}{hint}; channels in the log: {have}")
            continue
        log[c] = np.asarray(raw[name], dtype=float).ravel()
    validate_log(log, str(path), i_max_A)
    return log


def validate_log(log: dict[str, np.ndarray], where: str, i_max_A: float | None = None) -> None:
    n = log["time_s"].size
    for c, a in log.items():
        if a.size != n:
            raise EgrctlError(f"{where}: channel {c!r} has {a.size} samples, time_s has {n}")
    for c, a in log.items():
        bad = np.flatnonzero(~np.isfinite(a))
        if bad.size:
            raise EgrctlError(
                f"{where}: channel {c!r} has NaN or infinite values ({bad.size} samples, first at sample {bad[0]})"
            )
    t = log["time_s"]
    if n < MIN_SAMPLES or (t[-1] - t[0]) < MIN_DURATION_S:
        dur = float(t[-1] - t[0]) if n else 0.0
        raise EgrctlError(
            f"{where}: log too short ({n} samples, {dur:.3g} s); an identification needs at least "
            f"{MIN_SAMPLES} samples and {MIN_DURATION_S:g} s"
        )
    dt = np.diff(t)
    bad = np.flatnonzero(dt <= 0)
    if bad.size:
        k = int(bad[0]) + 1
        raise EgrctlError(
            f"{where}: time_s is not strictly increasing at sample {k} ({t[k - 1]:.6g} s -> {t[k]:.6g} s)"
        )
    if i_max_A is not None and math.isfinite(i_max_A):
        peak = float(np.max(np.abs(log["current_A"])))
        if peak > 5.0 * i_max_A:
            raise EgrctlError(
                f"{where}: current_A peaks at {peak:.4g}, more than 5x the valve's {i_max_A:g} A limit: "
                "wrong unit (mA?); the channel must be in A"
            )
    pos = log["position_pct"]
    if np.max(pos) > 150.0 or np.min(pos) < -50.0 or (np.max(np.abs(pos)) <= 1.5 and np.ptp(pos) > 0.05):
        # raw ADC counts or 0..1 fractions instead of %
        raise EgrctlError(
            f"{where}: position_pct spans {np.min(pos):.4g}..{np.max(pos):.4g}: wrong unit; "
            "the channel must be in % of stroke (0..100)"
        )
    duty = log["duty"]
    if np.max(np.abs(duty)) > 1.0 + 1e-6:
        raise EgrctlError(f"{where}: duty reaches {np.max(np.abs(duty)):.4g}; it must be within -1..1 (not %)")
    vb = log["vbat_V"]
    if np.min(vb) <= 0 or np.max(vb) > 100:
        raise EgrctlError(f"{where}: vbat_V spans {np.min(vb):.4g}..{np.max(vb):.4g}: must be in V (0..100)")


def write_log(path: str | Path, log: dict[str, np.ndarray]) -> Path:
    """Write CSV or MDF4 (by suffix), atomically."""
    path = Path(path)
    suffix = path.suffix.lower()
    names = [c for c in CHANNELS if c in log] + [c for c in log if c not in CHANNELS]
    tmp = path.with_name(path.name + ".tmp" + path.suffix)
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        if suffix == ".csv":
            data = np.column_stack([np.asarray(log[c], dtype=float) for c in names])
            fmt = ["%.9g" if c == "time_s" else "%.7g" for c in names]
            np.savetxt(tmp, data, delimiter=",", header=",".join(names), comments="", fmt=fmt)
        elif suffix in LOG_SUFFIXES:
            from asammdf import MDF, Signal

            t = np.asarray(log["time_s"], dtype=float)
            mdf = MDF(version="4.10")
            sigs = [Signal(np.asarray(log[c]), t, name=c, unit=UNITS.get(c, "")) for c in names]
            mdf.append(sigs, comment="egrctl bench log")
            mdf.save(str(tmp), overwrite=True)
            mdf.close()
        else:
            raise EgrctlError(f"{path}: unknown log format {path.suffix!r} (use .csv or .mf4)")
        tmp.replace(path)
    except OSError as e:
        tmp.unlink(missing_ok=True)
        raise EgrctlError(f"cannot write log {path}: {e.strerror}") from None
    return path
