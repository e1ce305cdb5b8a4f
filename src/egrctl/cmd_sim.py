"""`egrctl simulate` and `egrctl paper`: closed-loop SIL runs, the paper's experiments."""

from __future__ import annotations

import argparse
import math
from pathlib import Path
from typing import Any

import numpy as np

from .cli import finite_float, seed_int, write_json
from .errors import EgrctlError
from .plant import breakaway, current_ramp, derived, warn_breakaway
from .sil import NON_POSITION_MODES
from .valve import Valve, load_valve

# Experiments of the paper (DESIGN section 3)
FIG9_DURATION_S = 10.0
FIG10_DURATION_S = 5.0
PAPER = {
    "static_friction_A": 10.4,
    "coulomb_friction_A": 0.8,
    "stribeck_velocity_rpm": 20.0,
    "fig10_proposed_final_pct": 83.4,
    "fig10_proposed_error_pct": 3.4,
}


def parse_options(pairs: list[str] | None) -> dict[str, float]:
    out: dict[str, float] = {}
    for item in pairs or []:
        key, sep, val = item.partition("=")
        if not sep or not key:
            raise EgrctlError(f"--set expects NAME=VALUE, got {item!r}")
        try:
            out[key.strip()] = float(val)
        except ValueError:
            raise EgrctlError(f"--set {key}: not a number: {val!r}") from None
    return out


def parse_steps(text: str) -> list[tuple[float, float]]:
    """'0:10,1:30,2:80' -> [(0, 10), (1, 30), (2, 80)] (time s : setpoint %)."""
    steps = []
    for part in text.split(","):
        t, sep, v = part.partition(":")
        try:
            if not sep:
                raise ValueError
            steps.append((float(t), float(v)))
        except ValueError:
            raise EgrctlError(f"--steps expects TIME:PCT[,TIME:PCT...], got {part!r}") from None
    return steps


# SIL arrays under the documented log channel names (egrctl.logs): measured
# signals under the names identification reads, true values beside them.
LOG_CHANNELS = {
    "time_s": "t",
    "setpoint_pct": "setpoint_pct",
    "position_pct": "position_meas_pct",
    "position_true_pct": "position_pct",
    "current_A": "current_meas_A",
    "current_true_A": "current_A",
    "current_ref_A": "current_ref_A",
    "duty": "duty",
    "speed_rpm": "speed_meas_rpm",
    "speed_true_rpm": "speed_rpm",
    "stuck": "stuck",
    "flags": "flags",
}


BIG_LOG_VALUES = 5_000_000  # a log of more values than this shows its progress (~50 MB of CSV)


def write_sil_log(
    path: Path, arrays: dict[str, np.ndarray], vbat_V: float, every: int = 1, name: Path | None = None
) -> Path:
    """The SIL arrays as a log; a big one shows its progress on stderr, naming `name` (the final path)."""
    from .cli import Progress
    from .logs import write_log

    log = {name: np.asarray(arrays[key])[::every] for name, key in LOG_CHANNELS.items()}
    log["vbat_V"] = np.full(log["time_s"].size, vbat_V)
    rows = log["time_s"].size
    if rows * len(log) < BIG_LOG_VALUES:
        return write_log(path, log)
    with Progress(f"writing {name or path} ({rows:,} samples x {len(log)} channels)") as progress:
        return write_log(path, log, progress)


def _load_cal(path: str | None) -> Any:
    if path is None:
        return None
    from .calibration import load_calibration

    return load_calibration(path)


def _summary(controller: str, m: dict[str, Any], start_pct: float) -> str:
    st = "never" if m["settling_time_s"] is None else f"{m['settling_time_s']:.3f} s"
    return (
        f"{controller} {start_pct:.4g} -> {m['setpoint_pct']:g} %: final {m['final_pct']:.2f} % "
        f"(error {m['steady_error_pct']:+.2f} %), pp {m['pp_last_1s_pct']:.2f} % over the last "
        f"{m['pp_window_s']:.2g} s, hunting {'yes' if m['hunting'] else 'no'}, "
        f"settling {st} (band {m['settling_band_pct']:g} %)"
    )


PLOT_SUFFIXES = (".png", ".pdf", ".svg")


def _check_outputs(args: argparse.Namespace) -> None:
    """Suffixes and distinct paths of the output files, before anything runs."""
    from .logs import LOG_SUFFIXES

    if args.log and Path(args.log).suffix.lower() not in LOG_SUFFIXES:
        raise EgrctlError(f"log file must end in .csv or .mf4, got {Path(args.log).name}")
    if args.plot and Path(args.plot).suffix.lower() not in PLOT_SUFFIXES:
        raise EgrctlError(f"plot file must end in .png, .pdf or .svg, got {Path(args.plot).name}")
    seen: dict[Path, str] = {}
    for opt in ("json", "plot", "log"):
        path = getattr(args, opt)
        if path:
            key = Path(path).resolve()
            if key in seen:
                raise EgrctlError(f"--{seen[key]} and --{opt} name the same file {path}; give each its own")
            seen[key] = opt


def _valve_file(valve: Valve) -> str | None:
    """The absolute path of the file a valve was read from (None for one built in memory)."""
    path = Path(valve.source)
    return str(path.resolve()) if path.is_file() else None


def _run_info(args: argparse.Namespace, valve: Valve, setpoint: Any, current: float | None) -> dict[str, Any]:
    """Everything needed to repeat the run, for the JSON output."""
    steps = isinstance(setpoint, list)
    return {
        "valve": valve.name,
        "valve_file": _valve_file(valve),
        "calibration_file": None if args.calibration is None else str(Path(args.calibration).resolve()),
        "controller": args.controller,
        "setpoint_pct": None if steps or args.controller in NON_POSITION_MODES else setpoint,
        "steps": [list(s) for s in setpoint] if steps else None,
        "steps_spec": args.steps,
        "current_A": current,
        "from_pct": args.from_pct,
        "duration_s": args.duration,
        "seed": args.seed,
        "substeps": args.substeps,
        "set": parse_options(args.set),
    }


def _setpoint_and_current(args: argparse.Namespace, valve: Valve) -> tuple[Any, float | None]:
    """The setpoint spec (the start position for current/off: they hold no setpoint) and the current reference."""
    if args.steps and args.setpoint is not None:
        raise EgrctlError("give either --setpoint or --steps, not both")
    if args.controller in NON_POSITION_MODES:
        if args.calibration is not None:
            raise EgrctlError(f"--calibration has no use with --controller {args.controller} (no position control)")
        if args.steps or args.setpoint is not None:
            what = "takes --current, not" if args.controller == "current" else "has no position control: no"
            raise EgrctlError(f"--controller {args.controller} {what} --setpoint/--steps")
    if args.controller == "current":
        if args.current is None:
            raise EgrctlError("--controller current needs --current AMPS (the current reference)")
        i_max = valve.params["i_max_A"]
        if abs(args.current) > i_max:
            raise EgrctlError(
                f"--current {args.current:g} A is outside the valid range -{i_max:g}..{i_max:g} A "
                f"(i_max_A of valve {valve.name})"
            )
        return args.from_pct, args.current
    if args.current is not None:
        raise EgrctlError("--current is only for --controller current")
    if args.controller in NON_POSITION_MODES:
        return args.from_pct, None
    if args.steps:
        return parse_steps(args.steps), None
    if args.setpoint is None:
        raise EgrctlError("--setpoint PCT (or --steps) is required")
    return args.setpoint, None


# Runs longer than this record (and log) every 10th period by default: 2 kHz, the rate of
# the firmware's position loop. Their metrics are on that record (times to 0.5 ms).
LONG_RUN_S = 60.0
LONG_RUN_RECORD_EVERY = 10


def record_and_log_every(duration_s: float, log_every: int | None) -> tuple[int, int]:
    """(record every N-th period in the C loop, log every M-th recorded sample).

    Short runs record every period (the metrics at full rate); long ones record at most
    every 10th (2 kHz: --log-every is a multiple of it, or shares a divisor with it)."""
    if duration_s <= LONG_RUN_S:
        every = log_every or 1
        return 1, every
    every = log_every or LONG_RUN_RECORD_EVERY
    rec = math.gcd(every, LONG_RUN_RECORD_EVERY)
    return rec, every // rec


def cmd_simulate(args: argparse.Namespace) -> int:
    from .cli import Progress
    from .outputs import OutputFiles
    from .plots import plot_response
    from .sil import simulate

    valve = load_valve(args.valve)
    if args.log_every is not None and args.log_every < 1:
        raise EgrctlError(f"--log-every must be >= 1, got {args.log_every}")
    _check_outputs(args)
    setpoint, current = _setpoint_and_current(args, valve)
    warn_breakaway(valve)
    record_every, log_stride = record_and_log_every(args.duration, args.log_every)
    with OutputFiles() as files:
        json_tmp = files.path(args.json) if args.json else None
        plot_tmp = files.path(args.plot) if args.plot else None
        log_tmp = files.path(args.log) if args.log else None
        rate = f"{20 / record_every:g} kHz record"
        with Progress(f"simulating {args.duration:g} s ({rate})") as progress:
            res = simulate(
                valve,
                args.controller,
                setpoint,
                args.duration,
                from_pct=args.from_pct,
                options=parse_options(args.set),
                calibration=_load_cal(args.calibration),
                current_ref_A=current,
                seed=args.seed,
                substeps=args.substeps,
                record_every=record_every,
                progress=progress if args.duration > LONG_RUN_S else None,
            )
        m = res["metrics"]
        if json_tmp:
            run = _run_info(args, valve, setpoint, current)
            write_json(json_tmp, dict(m, valve=valve.name, run=run, segments=res["segments"] or None))
        if plot_tmp:
            what = args.controller if current is None else f"current {current:g} A"
            last = res["segments"][-1] if res["segments"] else None  # the last step (none without a setpoint)
            plot_response(res["arrays"], plot_tmp, f"{valve.name}: {what}", last)
        if log_tmp:
            write_sil_log(log_tmp, res["arrays"], valve.params["vbat_V"], every=log_stride, name=Path(args.log))
    if m["mode"] != "position":
        a = res["arrays"]
        what = args.controller if current is None else f"current {current:g} A"
        print(
            f"{what} from {args.from_pct:g} %: final position {a['position_pct'][-1]:.2f} %, "
            f"measured current {a['current_meas_A'][-100:].mean():.2f} A"
        )
    else:
        for seg in res["segments"]:  # each from where the valve really was at its start
            print(f"t = {seg['t0']:g} s: " + _summary(args.controller, seg, seg["start_pct"]))
    print(f"{m['sim_seconds']:g} simulated s, {m['sim_seconds'] / max(m['wall_seconds'], 1e-9):,.0f}x real time")
    return 0


# ---------------------------------------------------------------- paper


def run_paper(valve: Valve, seed: int = 0) -> tuple[dict[str, Any], dict[str, Any]]:
    """All experiments of DESIGN section 3; returns (metrics, arrays per experiment).

    metrics also names the valve, its file and the seed, so that the run can be repeated.
    """
    from .sil import simulate

    d = derived(valve)
    metrics: dict[str, Any] = {"valve": valve.name, "valve_file": _valve_file(valve), "seed": seed}
    arrays: dict[str, Any] = {}
    for key, pos in (("fig4", 0.0), ("fig4_mid_stroke", 50.0)):
        ramp = current_ramp(valve, position_pct=pos, rate_A_per_s=10.0, seed=seed)
        res = breakaway(ramp, valve)
        res["position_pct"] = pos
        res["expected_static_friction_A"] = d["static_friction_with_spring_coulomb_A"][int(pos)]
        metrics[key], arrays[key] = res, ramp
    runs = {
        "fig9_10": ("proposed", 10.0, FIG9_DURATION_S),
        "fig9_100": ("proposed", 100.0, FIG9_DURATION_S),
        "fig10_conventional": ("conventional", 80.0, FIG10_DURATION_S),
        "fig10_proposed": ("proposed", 80.0, FIG10_DURATION_S),
    }
    for key, (ctl, sp, dur) in runs.items():
        r = simulate(valve, ctl, sp, dur, seed=seed)
        metrics[key] = r["metrics"]
        arrays[key] = r["arrays"]
    metrics["fig10_conventional"]["pp_first_half_pct"] = _pp_window(arrays["fig10_conventional"], 1.5, 2.5)
    # Section 2.2: the identification procedures on the simulated bench
    from .identify import analyse, run_bench

    ident = analyse(run_bench(valve, seed=seed), source="SIL bench")["result"]
    metrics["identification"] = ident
    return metrics, arrays


def _pp_window(a: dict[str, np.ndarray], t0: float, t1: float) -> float:
    sel = (a["t"] >= t0) & (a["t"] < t1)
    return float(np.ptp(a["position_pct"][sel]))


def _fmt(x: Any, unit: str = "", nd: int = 2, none: str = "never") -> str:
    if x is None:
        return none
    if isinstance(x, bool):
        return "yes" if x else "no"
    return f"{x:.{nd}f}{unit}"


def _rest(m: dict[str, Any], what: str = "") -> str:
    if m["rest_time_s"] is None:
        return (
            f"is still moving at the end of the run (pp {m['pp_last_1s_pct']:.3f} % over the last "
            f"{m['pp_window_s']:.2g} s, {m['slips_per_s']:.0f} slips/s)"
        )
    return f"comes to rest after {m['rest_time_s']:.3f} s{what}"


def _settles(m: dict[str, Any]) -> str:
    band = f"band {m['settling_band_pct']:g} %"
    if m["settling_time_s"] is None:
        return f"never settles ({band}{', hunting' if m['hunting'] else ''})"
    return f"settles in {m['settling_time_s']:.3f} s ({band})"


def _times_longer(m: dict[str, Any], ref: dict[str, Any]) -> str:
    if m["rest_time_s"] is None or not ref["rest_time_s"]:
        return ""
    return f" ({m['rest_time_s'] / ref['rest_time_s']:.0f}x the 100 % step)"


def _slips_note(p: dict[str, Any]) -> str:
    """What the slips in the last second of the Fig. 10 proposed run mean."""
    slips, pp = p["slips_per_s"], p["pp_last_1s_pct"]
    if p["hunting"]:
        return f"; it does not come to rest: {slips:.0f} slips/s keep it moving by {pp:.3f} % peak-to-peak"
    if slips <= 0:
        return ""
    by = "less than 0.001 %" if pp < 0.0005 else f"at most {pp:.3f} %"
    return f"; it rests right at breakaway, so current noise gives {slips:.0f} micro-slips/s that move it by {by}"


ABOUT = 1.1  # "about Ts/Kp": the estimate leaves out the spring's Coulomb friction


def _residual_note(valve: Valve, p: dict[str, Any]) -> str:
    """The paragraph on the Fig. 10 proposed residual error, following this run's numbers."""
    paper_final = PAPER["fig10_proposed_final_pct"]
    final, err = p["final_pct"], p["steady_error_pct"]
    if p["hunting"]:
        return (
            f"In this run the proposed controller does not come to rest at 80 %: it keeps hunting (pp "
            f"{p['pp_last_1s_pct']:.2f} % in the last 1 s, {p['slips_per_s']:.0f} slips/s, mean {final:.2f} %), "
            f"so there is no friction-limited rest position to compare with the paper's {paper_final} %."
        )
    from .tuning import firmware_config

    kp = firmware_config(valve, "proposed").proposed.kp_A_per_pct
    bound = valve.params["Ts_Nm"] / valve.params["kt_Nm_per_A"] / kp
    side = "above it too" if err >= 0.005 else "below it" if err <= -0.005 else "right on it"
    size = (
        f"both errors are within about Ts/Kp ({PAPER['fig10_proposed_error_pct']} % and {abs(err):.2f} %)."
        if abs(err) <= ABOUT * bound
        else f"its error is {abs(err) / bound:.1f}x Ts/Kp, more than the friction limit explains."
    )
    return (
        "The proposed controller's residual error is friction-limited: once the integrator is frozen inside the "
        f"band, the valve stays wherever its last stick-slip jump left it, up to about Ts/Kp = {bound:.1f} % from "
        "the target. Which side it lands on depends on the last jump: the paper's valve stopped above the "
        f"reference ({paper_final} %), this run stops {side} ({final:.2f} %, error {err:+.2f} %); {size}"
    )


def paper_report(valve: Valve, m: dict[str, Any]) -> str:
    f4, f4m = m["fig4"], m["fig4_mid_stroke"]
    c, p = m["fig10_conventional"], m["fig10_proposed"]
    p10, p100 = m["fig9_10"], m["fig9_100"]
    idn = m["identification"]
    rows = [
        (
            "Fig. 4: static friction at 0 % (peak - spring)",
            f"{PAPER['static_friction_A']} A",
            f"{_fmt(f4['static_friction_A'], ' A')} (raw peak {_fmt(f4['breakaway_current_A'], ' A')}; "
            f"model Ts + spring Coulomb = {_fmt(f4['expected_static_friction_A'], ' A')})",
        ),
        (
            "Fig. 4: static friction at mid-stroke",
            "(not measured)",
            f"{_fmt(f4m['static_friction_A'], ' A')} (model {_fmt(f4m['expected_static_friction_A'], ' A')})",
        ),
        (
            "Sec. 2.2 / Fig. 4: Stribeck velocity and Coulomb friction (identified on the SIL bench)",
            "0.8 A at 20 rpm",
            f"{idn['coulomb_friction_A']:.2f} A (Coulomb level Tc; {idn['details']['gear_friction_at_spring_speed_A']:.2f} A "
            f"with the viscous part) at {idn['stribeck_velocity_rpm']:.1f} rpm; "
            f"valve file: Tc {valve.params['Tc_Nm'] / valve.params['kt_Nm_per_A']:.2f} A",
        ),
        (
            "Sec. 2.2: static friction, identified per direction",
            f"{PAPER['static_friction_A']} A",
            f"opening {idn['static_friction_A']['opening']:.2f} A, closing {idn['static_friction_A']['closing']:.2f} A "
            f"(average over positions), viscous gain {idn['viscous_gain_A_per_rpm']:.5f} A/rpm",
        ),
        ("Fig. 9: proposed 0 -> 100 %", "fast", f"{_settles(p100)}, {_rest(p100)}"),
        (
            "Fig. 9: proposed 0 -> 10 %",
            "much longer than 100 %",
            f"{_rest(p10, ' of stick-slip steps')}{_times_longer(p10, p100)}, final {_fmt(p10['final_pct'], ' %')}, "
            f"{_settles(p10)}",
        ),
        (
            "Fig. 10: conventional 0 -> 80 %",
            "vibrates, never settles",
            f"hunting {_fmt(c['hunting'])}: pp {_fmt(c['pp_last_1s_pct'], ' %')} in the last 1 s, "
            f"{_fmt(c['pp_first_half_pct'], ' %')} at 1.5-2.5 s, {c['slips_per_s']:.0f} slips/s",
        ),
        (
            "Fig. 10: proposed 0 -> 80 %",
            f"{PAPER['fig10_proposed_final_pct']} % (error {PAPER['fig10_proposed_error_pct']} %), no vibration",
            f"{_fmt(p['final_pct'], ' %')} (error {p['steady_error_pct']:+.2f} %), pp {_fmt(p['pp_last_1s_pct'], ' %', 3)} "
            f"in the last 1 s, hunting {_fmt(p['hunting'])}{_slips_note(p)}",
        ),
    ]
    lines = [
        f"# egrctl vs the paper, valve `{valve.name}`",
        "",
        "SIL: the float32 firmware against the C plant (20 kHz current loop, 2 kHz position loop, "
        "4 plant sub-steps per 50 us). Metrics on the true position (docs/DESIGN.md section 4); settling bands are "
        "the paper's allowable band, 5 % of the reference with a 0.5 % floor.",
        "",
        "| experiment | paper | egrctl |",
        "|---|---|---|",
        *[f"| {a} | {b} | {cc} |" for a, b, cc in rows],
        "",
        _residual_note(valve, p),
        "",
        "Figures: fig4.png, fig4_mid_stroke.png, fig9.png, fig10.png. All numbers: metrics.json.",
        "",
    ]
    return "\n".join(lines)


def cmd_paper(args: argparse.Namespace) -> int:
    from .outputs import OutputFiles
    from .plots import plot_fig9, plot_fig10, plot_ramp

    valve = load_valve(args.valve)
    out = Path(args.out)
    with OutputFiles() as files:
        files.folder(out)
        metrics, arrays = run_paper(valve, seed=args.seed)
        plot_ramp(
            arrays["fig4"], metrics["fig4"], files.path(out / "fig4.png"), f"Fig. 4: current ramp at 0 % ({valve.name})"
        )
        plot_ramp(
            arrays["fig4_mid_stroke"],
            metrics["fig4_mid_stroke"],
            files.path(out / "fig4_mid_stroke.png"),
            f"Fig. 4 at mid-stroke ({valve.name})",
        )
        plot_fig9(arrays["fig9_10"], arrays["fig9_100"], files.path(out / "fig9.png"))
        plot_fig10(arrays["fig10_conventional"], arrays["fig10_proposed"], files.path(out / "fig10.png"))
        write_json(files.path(out / "metrics.json"), metrics)
        report = paper_report(valve, metrics)
        try:
            files.path(out / "report.md").write_text(report)
        except OSError as e:
            raise EgrctlError(f"cannot write {out / 'report.md'}: {e.strerror}") from None
    print(report)
    print(f"wrote {out}/metrics.json, report.md and figures")
    return 0


# ---------------------------------------------------------------- parser


def _common(p: argparse.ArgumentParser) -> None:
    from .cli import _valve_arg

    _valve_arg(p)
    p.add_argument("--seed", type=seed_int, default=0, help="current-noise seed (0)")


def register(sub: Any) -> None:
    from .tuning import CONTROLLERS

    s = sub.add_parser("simulate", help="closed-loop SIL run of one controller")
    _common(s)
    s.add_argument("--controller", default="proposed", help=f"one of {', '.join(CONTROLLERS)} (proposed)")
    s.add_argument("--setpoint", type=finite_float, default=None, help="target position in %%")
    s.add_argument("--current", type=finite_float, default=None, help="current reference in A (--controller current)")
    s.add_argument("--steps", default=None, help="setpoint steps TIME:PCT[,TIME:PCT...] instead of --setpoint")
    s.add_argument("--from", dest="from_pct", type=finite_float, default=0.0, help="start position in %% (0)")
    s.add_argument("--duration", type=finite_float, default=2.0, help="simulated seconds (2)")
    s.add_argument(
        "--set",
        action="append",
        metavar="NAME=VALUE",
        help="firmware option, e.g. proposed.kp_A_per_pct=4 (repeatable)",
    )
    s.add_argument("--calibration", default=None, help="calibration TOML from `egrctl identify`")
    s.add_argument("--substeps", type=int, default=4, help="plant sub-steps per 50 us period (4)")
    s.add_argument("--json", default=None, help="write metrics JSON here")
    s.add_argument("--plot", default=None, help="write a plot here (.png, .pdf or .svg)")
    s.add_argument("--log", default=None, help="write a log here (.csv or .mf4)")
    s.add_argument(
        "--log-every",
        type=int,
        default=None,
        help=f"log every N-th 50 us sample (1; {LONG_RUN_RECORD_EVERY} for runs over {LONG_RUN_S:g} s, which "
        f"record at most every {LONG_RUN_RECORD_EVERY}th: a multiple of {LONG_RUN_RECORD_EVERY} records less)",
    )
    s.set_defaults(func=cmd_simulate)

    p = sub.add_parser("paper", help="reproduce the paper's Figs. 4, 9 and 10 with a report")
    _common(p)
    p.add_argument("--out", default="out/paper", help="output folder (out/paper)")
    p.set_defaults(func=cmd_paper)
