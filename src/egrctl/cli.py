"""The `egrctl` command line. Each subcommand parses, calls the package, prints.

Every failure on bad input is one line on stderr and exit status 2.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sys
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any, NoReturn

from . import __version__
from .errors import EgrctlError

Handler = Callable[[argparse.Namespace], int]


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> NoReturn:
        sub = self.prog.removeprefix("egrctl").strip()
        where = f"{sub}: " if sub else ""
        sys.stderr.write(f"egrctl: error: {where}{message} (see egrctl {sub + ' ' if sub else ''}--help)\n")
        raise SystemExit(2)


def finite_float(text: str) -> float:
    try:
        v = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a number: {text!r}") from None
    if not math.isfinite(v):
        raise argparse.ArgumentTypeError(f"must be finite, got {text!r}")
    return v


SEED_MAX = 2**32 - 1


def seed_int(text: str) -> int:
    """A noise / draw seed: a whole number in [0, 2^32 - 1] (the C plant would wrap others)."""
    try:
        v = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a whole number: {text!r}") from None
    if not 0 <= v <= SEED_MAX:
        raise argparse.ArgumentTypeError(f"must be in [0, {SEED_MAX}], got {v}")
    return v


def write_json(path: str | Path, obj: Any) -> None:
    path = Path(path)
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        tmp = path.with_suffix(path.suffix + ".tmp")
        tmp.write_text(json.dumps(obj, indent=2, default=_json_default) + "\n")
        tmp.replace(path)
    except OSError as e:
        raise EgrctlError(f"cannot write {path}: {e.strerror}") from None


def _json_default(o: Any) -> Any:
    import numpy as np

    if isinstance(o, np.generic):
        return o.item()
    if isinstance(o, np.ndarray):
        return o.tolist()
    raise TypeError(f"not JSON serialisable: {type(o).__name__}")


class Progress:
    """Feedback for a long step, on stderr: a rich progress bar on a terminal, else one
    line `egrctl: LABEL...`. Nothing shows until the first call (a step that fails its
    checks first stays silent); the bar goes when the `with` block ends."""

    def __init__(self, label: str) -> None:
        self.label = label
        self._bar: Any = None
        self._task: Any = None
        self._started = False

    def __call__(self, done: int, total: int) -> None:
        if not self._started:
            self._started = True
            if sys.stderr.isatty():
                from rich.console import Console
                from rich.progress import BarColumn, Progress, TaskProgressColumn, TextColumn, TimeRemainingColumn

                cols = (TextColumn(self.label), BarColumn(), TaskProgressColumn(), TimeRemainingColumn())
                self._bar = Progress(*cols, console=Console(stderr=True), transient=True)
                self._bar.start()
                self._task = self._bar.add_task(self.label, total=total)
            else:
                sys.stderr.write(f"egrctl: {self.label}...\n")
                sys.stderr.flush()
        if self._bar is not None:
            self._bar.update(self._task, completed=done, total=total)

    def __enter__(self) -> Progress:
        return self

    def __exit__(self, *exc: object) -> None:
        if self._bar is not None:
            self._bar.stop()


# ---------------------------------------------------------------- valve show


def cmd_valve_show(args: argparse.Namespace) -> int:
    from .plant import derived, warn_breakaway
    from .valve import load_valve

    valve = load_valve(args.file)
    warn_breakaway(valve)
    d = derived(valve)
    if args.json:
        print(json.dumps({"name": valve.name, **d}, indent=2, default=str))
        return 0
    sp = d["spring_A"]
    ba = d["breakaway_A"]
    rows = [
        ("valve", f"{valve.name}  ({valve.source}, friction model {valve.friction_model})"),
        ("full lift", f"{d['full_lift_mm']:.3f} mm  (motor stroke {d['stroke_motor_deg']:.0f} deg)"),
        ("no-load speed", f"{d['no_load_speed_rpm']:.0f} rpm at {valve.params['vbat_V']:g} V"),
        ("tau_e / tau_m", f"{d['tau_e_ms']:.3f} ms / {d['tau_m_ms']:.3f} ms"),
        ("spring A-eq", "  ".join(f"{k}%: {v:.2f}" for k, v in sp.items())),
        (
            "static friction",
            f"{d['static_friction_A']:.2f} A-eq  (+ spring Coulomb {d['spring_coulomb_A']:.2f} A-eq x sin)",
        ),
        ("Coulomb friction", f"{d['coulomb_friction_A']:.2f} A-eq"),
        ("breakaway current", f"closed stop (0 %): {ba[0]:.2f} A   mid-stroke (50 %): {ba[50]:.2f} A"),
        ("", "(0 %: spring preload + Ts + spring Coulomb; 50 %: spring + Ts + spring Coulomb)"),
    ]
    for k, v in rows:
        print(f"{k:>18}  {v}")
    return 0


# ---------------------------------------------------------------- breakaway demo


def cmd_ramp(args: argparse.Namespace) -> int:
    from .plant import RAMP_RATE_MAX_A_PER_S, RAMP_RATE_MIN_A_PER_S, breakaway, current_ramp
    from .plots import plot_ramp
    from .valve import load_valve

    if not 0.0 <= args.position <= 100.0:
        raise EgrctlError(f"--position must be in [0, 100] %, got {args.position:g}")
    lo, hi = RAMP_RATE_MIN_A_PER_S, RAMP_RATE_MAX_A_PER_S
    if not lo <= abs(args.rate) <= hi:
        raise EgrctlError(
            f"--rate must be {lo:g}..{hi:g} A/s or -{hi:g}..-{lo:g} A/s (closing) for a quasi-static "
            f"breakaway test, got {args.rate:g}"
        )
    valve = load_valve(args.valve)
    ramp = current_ramp(valve, position_pct=args.position, rate_A_per_s=args.rate, seed=args.seed)
    res = breakaway(ramp, valve)
    out = Path(args.out)
    plot_ramp(ramp, res, out / "breakaway.png", f"{valve.name}: current ramp at {args.position:g} %")
    write_json(out / "breakaway.json", res)
    print(
        f"breakaway at {args.position:g} %: peak {res['breakaway_current_A']:.3f} A, "
        f"static friction {res['static_friction_A']:.3f} A-eq -> {out / 'breakaway.png'}"
    )
    return 0


# ---------------------------------------------------------------- parser


def _valve_arg(p: argparse.ArgumentParser) -> None:
    from .valve import default_valve_path

    p.add_argument("--valve", default=None, help="valve TOML file (default: valves/default.toml)")
    p.set_defaults(_default_valve=default_valve_path)


def build_parser() -> argparse.ArgumentParser:
    ap = _Parser(prog="egrctl", description=__doc__)
    ap.add_argument("--version", action="version", version=f"egrctl {__version__}")
    ap.add_argument("--debug", action="store_true", help="show tracebacks of internal errors")
    sub = ap.add_subparsers(dest="command", parser_class=_Parser)

    valve = sub.add_parser("valve", help="inspect valve files")
    vsub = valve.add_subparsers(dest="valve_command", parser_class=_Parser)
    show = vsub.add_parser("show", help="print the derived quantities of a valve file")
    show.add_argument("file")
    show.add_argument("--json", action="store_true", help="print JSON instead of a table")
    show.set_defaults(func=cmd_valve_show)

    ramp = sub.add_parser("ramp", help="open-loop current ramp at standstill: the breakaway test (Fig. 4)")
    _valve_arg(ramp)
    ramp.add_argument("--position", type=finite_float, default=50.0, help="start position in %% (50)")
    ramp.add_argument(
        "--rate",
        type=finite_float,
        default=10.0,
        help="ramp rate in A/s (10): 0.5..200 opens, -200..-0.5 closes; faster is no longer quasi-static "
        "(the breakaway reads > 1 %% high), slower only takes longer",
    )
    ramp.add_argument("--seed", type=seed_int, default=0, help="current-sensor noise seed (0)")
    ramp.add_argument("--out", default="out/ramp", help="output folder (out/ramp)")
    ramp.set_defaults(func=cmd_ramp)

    for register in _extra_commands():
        register(sub)
    return ap


# Modules that add subcommands: each has register(subparsers).
COMMAND_MODULES: list[str] = ["egrctl.cmd_precision", "egrctl.cmd_sim", "egrctl.cmd_identify"]


def _extra_commands() -> list[Callable[[Any], None]]:
    import importlib

    return [importlib.import_module(name).register for name in COMMAND_MODULES]


def _drop_stdout() -> None:
    """Point stdout at /dev/null, so that flushing it at exit cannot raise again."""
    devnull = os.open(os.devnull, os.O_WRONLY)
    os.dup2(devnull, sys.stdout.fileno())
    os.close(devnull)


def main(argv: Sequence[str] | None = None) -> int:
    ap = build_parser()
    args = ap.parse_args(argv)
    func: Handler | None = getattr(args, "func", None)
    if func is None:
        which = "valve show" if getattr(args, "command", None) == "valve" else "a command"
        sys.stderr.write(f"egrctl: error: choose {which} (see egrctl --help)\n")
        return 2
    try:
        if getattr(args, "valve", None) is None and hasattr(args, "_default_valve"):
            args.valve = str(args._default_valve())
        rc = func(args)
        sys.stdout.flush()  # a closed pipe shows here, not as noise at exit
        return rc
    except EgrctlError as e:
        sys.stderr.write(f"egrctl: error: {e}\n")
        return 2
    except KeyboardInterrupt:
        sys.stderr.write("egrctl: interrupted\n")
        return 130
    except BrokenPipeError:  # the reader of stdout went away (`| head`): stop quietly, as cat does
        _drop_stdout()
        return 141  # 128 + SIGPIPE
    except MemoryError:
        sys.stderr.write("egrctl: error: out of memory: record fewer samples (e.g. --log-every 10) or a shorter run\n")
        return 2
    except Exception as e:  # noqa: BLE001 - the CLI promises no traceback
        if args.debug:
            raise
        msg = str(e).splitlines()[0] if str(e) else ""
        sys.stderr.write(f"egrctl: internal error: {type(e).__name__}: {msg} (rerun with --debug)\n")
        return 3


if __name__ == "__main__":
    raise SystemExit(main())
