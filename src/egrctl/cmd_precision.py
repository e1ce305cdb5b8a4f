"""`egrctl bound` (time-optimal lower bound), `egrctl staircase` and `egrctl sweep` (issue 5)."""

from __future__ import annotations

import argparse
import os
import re
from pathlib import Path
from typing import Any

from .errors import EgrctlError

BOUND_HELP = """Lower bound on the time to move from --from to --to and stop there, under
|i| <= i_max and |v| <= Vbat. Method: bang-bang on the true plant model with an
ideal, dead-beat current-limited drive and perfect state knowledge (no sensor
lag, no quantisation): full current towards the target, then full reverse
current until the speed reaches zero. The switching instant is found by
bisection so that the valve stops at the target; the bound is the smaller stop
time of the two bracketing 50 us switch periods, minus one period."""


def cmd_bound(args: argparse.Namespace) -> int:
    from .bound import move_bound
    from .valve import load_valve

    valve = load_valve(args.valve)
    r = move_bound(valve, args.from_pct, args.to_pct)
    if args.json:
        from .cli import write_json

        write_json(args.json, r)
    print(
        f"bound {args.from_pct:g} -> {args.to_pct:g} %: {1e3 * r['bound_s']:.2f} ms (switch at {1e3 * r['switch_s']:.2f} ms)"
    )
    return 0


def _controllers(text: str) -> tuple[str, ...]:
    from .sweep import POSITION_CONTROLLERS

    names = tuple(x.strip() for x in text.split(",") if x.strip())
    if not names:
        raise argparse.ArgumentTypeError("needs at least one controller name")
    bad = [x for x in names if x not in POSITION_CONTROLLERS]
    if bad:
        raise argparse.ArgumentTypeError(f"unknown controller {bad[0]!r} (valid: {', '.join(POSITION_CONTROLLERS)})")
    if len(set(names)) != len(names):
        raise argparse.ArgumentTypeError("a controller is listed twice")
    return names


def _positive_int(text: str) -> int:
    try:
        v = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a whole number: {text!r}") from None
    if v < 1:
        raise argparse.ArgumentTypeError(f"must be at least 1, got {v}")
    return v


def cmd_staircase(args: argparse.Namespace) -> int:
    from .scenario import format_table, run_staircase
    from .valve import load_valve

    valve = load_valve(args.valve)
    out: dict[str, Any] = {}
    for c in args.controllers:
        r = run_staircase(valve, c)
        out[c] = r
        print(f"== {c}: {'PASS' if r['pass'] else 'FAIL'}")
        print(format_table(r))
    if args.json:
        from .cli import write_json

        write_json(args.json, out)
    return 0 if all(r["pass"] for r in out.values()) else 1


def staircase_help() -> str:
    """The `egrctl staircase` description, from the targets in metrics.py."""
    from . import metrics as mt

    return f"""The staircase 0-10-30-80-50-51-49-5-95-60-59.5 % (1 s holds) with the
precision targets, per hold: |steady error| <= {mt.TARGET_ERROR_PCT:g} %, pp <= {mt.TARGET_PP_PCT:g} % over
the last {mt.TARGET_PP_WINDOW_S:g} s, settling into +-{mt.TARGET_BAND_PCT:g} % within {1e3 * mt.TARGET_SMALL_SETTLE_S:g} ms (steps up to
{mt.TARGET_SMALL_STEP_PCT:g} %) or {mt.TARGET_BOUND_FACTOR:g}x the time-optimal bound, overshoot <= {mt.TARGET_OVERSHOOT_PCT:g} %.
Each row gives the commanded step and the true position at its start
(start %), from which direction and overshoot are judged.

Exit status: 0 if every hold of every controller passes (PASS), 1 if any hold
fails (FAIL), 2 for bad input."""


SWEEP_FILES = ("summary.json", "variants.json", "distributions.png", "sensitivity.png")
SCHEDULER_RE = re.compile(r"^(tcp|tls|inproc|ucx)://[^\s:/]+(:\d+)?$|^[^\s:/]+:\d+$")


def cmd_sweep(args: argparse.Namespace) -> int:
    from .cli import write_json
    from .outputs import OutputFiles
    from .sensitivity import plot_sensitivity, strongest
    from .sweep import DISTRIBUTIONS, load_tolerance_spec, pass_rate_text, plot_sweep, run_sweep
    from .valve import load_valve

    valve = load_valve(args.valve)
    if args.distribution is not None and args.distribution not in DISTRIBUTIONS:
        raise EgrctlError(f"--distribution must be one of {', '.join(DISTRIBUTIONS)}, got {args.distribution!r}")
    tol, file_distribution = load_tolerance_spec(args.tolerances, valve)
    distribution = args.distribution or file_distribution
    if args.scheduler is not None and not SCHEDULER_RE.match(args.scheduler):
        raise EgrctlError(f"--scheduler must look like tcp://host:8786, got {args.scheduler!r}")
    out = Path(args.out)
    if out.exists() and not out.is_dir():
        raise EgrctlError(f"--out {out} exists and is not a folder")
    jobs = args.jobs if args.jobs is not None else max(1, min(os.cpu_count() or 1, args.n))
    with OutputFiles() as files:
        files.folder(out)  # fail before the run, not after it
        paths = {name: files.path(out / name) for name in SWEEP_FILES}
        res = run_sweep(
            valve,
            tol,
            args.controllers,
            args.n,
            args.seed,
            mode=args.calibration_mode,
            jobs=jobs,
            scheduler=args.scheduler,
            progress=not args.quiet,
            distribution=distribution,
        )
        write_json(paths["summary.json"], {k: v for k, v in res.items() if k != "variants"})
        write_json(paths["variants.json"], res["variants"])
        plot_sweep(res, paths["distributions.png"])
        plot_sensitivity(res, paths["sensitivity.png"])
    for c, s in res["summary"].items():
        e = s["worst_abs_error_pct"]
        print(f"{c:>13}: {pass_rate_text(s)}")
        print(
            f"{'':>13}  hunting {100 * s['hunting_rate']:.1f} %, worst |error| p50 {e['p50']:.3f} p99 {e['p99']:.3f} %"
        )
        lines = strongest(res["summary_by_quarter"], c)
        if lines:
            print(
                f"{'':>13}  pass rate by quarter of the drawn value, where it differs (chi-square, Holm-adjusted p < 0.05):"
            )
            for line in lines:
                print(f"{'':>13}    {line}")
    if args.calibration_mode == "b":
        failed = res["identification_failed"]
        print(
            f"identification failed on {failed} of {args.n} variants (nominal calibration used there)"
            if failed
            else f"identified all {args.n} variants"
        )
    print(f"-> {out / SWEEP_FILES[0]}, {', '.join(SWEEP_FILES[1:])}")
    return 0


def register(sub: Any) -> None:
    from .cli import _valve_arg, finite_float, seed_int

    b = sub.add_parser("bound", help="time-optimal lower bound on a move-and-stop", description=BOUND_HELP)
    _valve_arg(b)
    b.add_argument("--from", dest="from_pct", type=finite_float, required=True, help="start position %%")
    b.add_argument("--to", dest="to_pct", type=finite_float, required=True, help="target position %%")
    b.add_argument("--json", default=None, help="write the result as JSON")
    b.set_defaults(func=cmd_bound)

    s = sub.add_parser(
        "staircase",
        help="staircase 0-10-30-80-50-51-49-5-95-60-59.5 %% (1 s holds) with the precision targets",
        description=staircase_help(),
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    _valve_arg(s)
    s.add_argument("--controllers", type=_controllers, default=("precision",), help="comma-separated (precision)")
    s.add_argument("--json", default=None, help="write the per-hold table as JSON")
    s.set_defaults(func=cmd_staircase)

    w = sub.add_parser("sweep", help="the staircase on N valve variants drawn from a tolerance spec")
    _valve_arg(w)
    w.add_argument("--tolerances", required=True, help="tolerance TOML (e.g. valves/tolerances.toml)")
    w.add_argument(
        "--controllers",
        type=_controllers,
        default=("conventional", "proposed", "precision"),
        help="comma-separated (conventional,proposed,precision)",
    )
    w.add_argument("--n", type=_positive_int, required=True, help="number of variants")
    w.add_argument("--seed", type=seed_int, default=0, help="seed of the variant draw and the sensor noise (0)")
    w.add_argument("--out", required=True, help=f"output folder ({', '.join(SWEEP_FILES)})")
    w.add_argument("--jobs", type=_positive_int, default=None, help="worker processes (default: CPU count)")
    w.add_argument(
        "--scheduler", default=None, help="Dask scheduler address (tcp://host:8786) instead of the local pool"
    )
    w.add_argument(
        "--calibration-mode",
        choices=("a", "b"),
        default="a",
        help="a: nominal calibration for every variant; b: identify each variant first",
    )
    w.add_argument(
        "--distribution",
        default=None,
        help="how each parameter is drawn over its range, instead of the tolerance file's `distribution`: "
        "uniform (every value equally likely; the default of a file that does not say) or normal "
        "(the range is +-3 sigma about its middle, draws beyond it are redrawn)",
    )
    w.add_argument("--quiet", action="store_true", help="no progress bar")
    w.set_defaults(func=cmd_sweep)
