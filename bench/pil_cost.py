"""What the firmware costs on its target, measured on the product image in QEMU's MPS2
AN386 (Cortex-M4F, egrctl.pil) against the plant.

Method:
- Instructions: a TCG plugin (bench/pil_icount.c) counts every instruction the CPU
  executes between the markers around egrfw_ctrl_step (egrfw_ident_step for the
  identification), tick by tick. Each instruction is attributed to a task through the
  image's DWARF inline chains (addr2line -i): supervisor, position task (cascade /
  proposed / precision step), current loop (current loop, back-EMF observer, pulse
  sequencer), top level (egrfw_ctrl_step's own code), identification; an out-of-line
  helper (PI step, table, sqrt) counts for the task that called it. The few marker
  instructions are board glue and are left out of the tick.
  Cross-check: with -icount shift=0 the image's SysTick (25 MHz) counts one per 40
  instructions, so its mean over a run must match the plugin's mean (+ the glue).
- Cycles: each instruction costs its Cortex-M4 TRM timing (ALU 1, LDR/STR 2, LDRD/STRD 3,
  LDM/STM/PUSH/POP 1+N, MLA 2, SDIV/UDIV 12, VLDR/VSTR 2, VPUSH/VPOP 1+N, VMLA/VFMA 3,
  VDIV.F32/VSQRT.F32 14, others 1), plus 3 for every instruction after which the CPU did
  not go on to the next one (a taken branch, call or return: the worst pipeline refill),
  zero-wait-state fetch (an 80 MHz part with a flash accelerator). CPU load = mean cycles
  per tick x 20 kHz / 80 MHz; the worst tick's time is its cycles / 80 MHz.
- Stack: the image paints its free stack; the high-water mark after boot and init, and
  again over the ticks, against the -fstack-usage frames of the link-time build along
  the deepest call path of the image's call graph (objdump).

    .venv/bin/python bench/pil_cost.py [--valve valves/default.toml] [--duration 10]
"""

from __future__ import annotations

import argparse
import re
import subprocess
import sys
import tempfile
import time
from collections import defaultdict
from pathlib import Path

import numpy as np

from egrctl import pil, plant, tuning
from egrctl.identify.bench import LOG_DECIM, bench_config
from egrctl.scenario import HOLD_S, STAIRCASE
from egrctl.sil import _Inputs, setpoint_changes
from egrctl.valve import load_valve

HERE = Path(__file__).resolve().parent
CATEGORIES = ("glue", "top level", "supervisor", "position task", "current loop", "identification")
GLUE, TOP, SUP, POS, CL, IDENT = range(6)
INHERIT = 255
NCAT = 8  # record slots of the plugin (PIL_NCAT)
SLOT_DIV = 7  # instruction slot 7: the VDIV/VSQRT of the tick (PIL_SLOT_DIV)
SLOT_LAT = 6  # slot 6: the tick up to its last current-loop instruction (PIL_SLOT_LAT)
ROOTS = {
    "egrfw_ctrl_step": TOP,
    "egrfw_diag_step": SUP,
    "egrfw_cascade_step": POS,
    "egrfw_proposed_step": POS,
    "egrfw_precision_step": POS,
    "egrfw_current_loop_step": CL,
    "egrfw_current_loop_feed": CL,
    "egrfw_precision_emf": CL,
    "egrfw_precision_fast": CL,
    "egrfw_ident_step": IDENT,
}
CPU_HZ = 80e6
TICK_HZ = 20e3
BUDGET_INSTR = 600
BUDGET_LOAD = 0.20
BUDGET_STACK_B = 1024
BUDGET_FLASH_B = 16 * 1024
BUDGET_RAM_B = 4 * 1024
# the init's functions (main_target.c's controller_setup is inlined into main): left out of
# the call graph for the stack of the tick loop alone
INIT = (r"controller_setup", r"egrfw_\w*_init(_\w+)?", r"egrfw_check_\w+", r"egrfw_table_check")
SYSTICK_INSTR = 40  # -icount shift=0: 1 ns per instruction; SysTick on the 25 MHz processor clock


# --- the image: instructions, their cost and their task ----------------------------------


def disassemble(elf: Path) -> list[tuple[int, str, str]]:
    """(address, mnemonic, operands) of every instruction in the image's code."""
    out = subprocess.run(
        ["arm-none-eabi-objdump", "-d", "--no-show-raw-insn", str(elf)], capture_output=True, text=True, check=True
    ).stdout
    insns = []
    for ln in out.splitlines():
        m = re.match(r"^\s+([0-9a-f]+):\s+(\S+)\s*(.*)$", ln)
        if m and not m.group(2).startswith("."):
            insns.append((int(m.group(1), 16), m.group(2), m.group(3).split("@")[0].strip()))
    return insns


def _nregs(ops: str) -> int:
    m = re.search(r"\{([^}]*)\}", ops)
    if not m:
        return 1
    n = 0
    for part in m.group(1).split(","):
        r = re.match(r"\s*[a-z]*(\d+)\s*-\s*[a-z]*(\d+)", part)
        n += int(r.group(2)) - int(r.group(1)) + 1 if r else 1
    return n


def cycles(mn: str, ops: str) -> int:
    """Cortex-M4 (TRM r0p1, table 3-1 and the FPU's 7-1) cycles of one instruction, without
    the pipeline refill of a taken branch (the plugin adds it where the flow changes)."""
    m = mn.lower()
    base = re.sub(r"\.(w|n)$", "", m)
    if base.startswith(("vdiv", "vsqrt")):
        return 14
    if base.startswith(("vmla", "vmls", "vnmla", "vnmls", "vfma", "vfms", "vfnma", "vfnms")):
        return 3
    if base.startswith(("vldr", "vstr")):
        return 2
    if base.startswith(("vpush", "vpop", "vldm", "vstm")):
        return 1 + _nregs(ops)
    if base.startswith("vmov") and len(re.findall(r"\br\d+\b|\b(sl|fp|ip|lr)\b", ops)) >= 2:
        return 2
    if base.startswith("v"):
        return 1
    if base.startswith(("pop", "ldm", "push", "stm")):
        return 1 + _nregs(ops)
    if base.startswith(("ldrd", "strd")):
        return 3
    if base.startswith(("ldr", "str", "tbb", "tbh")):
        return 2
    if base.startswith(("sdiv", "udiv")):
        return 12
    if base.startswith(("mla", "mls")):
        return 2
    return 1


def is_divide(mn: str) -> bool:
    return mn.lower().startswith(("vdiv", "vsqrt"))


def inline_chains(elf: Path, addrs: list[int]) -> dict[int, list[str]]:
    """address -> its function and the functions it is inlined into, innermost first (DWARF)."""
    out = subprocess.run(
        ["arm-none-eabi-addr2line", "-e", str(elf), "-f", "-i", "-a", *(f"0x{a:x}" for a in addrs)],
        capture_output=True,
        text=True,
        check=True,
    ).stdout.splitlines()
    chains: dict[int, list[str]] = {}
    cur: list[str] | None = None
    i = 0
    while i < len(out):
        ln = out[i]
        if ln.startswith("0x"):
            cur = chains.setdefault(int(ln, 16), [])
            i += 1
            continue
        if cur is not None:
            cur.append(ln.strip())
        i += 2  # function name, then file:line
    return chains


def category(chain: list[str]) -> int:
    for fn in chain:
        if fn in ROOTS:
            return ROOTS[fn]
    if chain and chain[0].startswith("egrfw_"):
        return INHERIT  # an out-of-line helper: its caller's task
    return GLUE


def write_map(elf: Path, path: Path) -> dict[str, int]:
    insns = disassemble(elf)
    chains = inline_chains(elf, [a for a, _, _ in insns])
    lo, hi = min(a for a, _, _ in insns), max(a for a, _, _ in insns) + 4
    with open(path, "w") as f:
        f.write(f"{lo:x} {hi:x}\n")
        for a, mn, ops in insns:
            f.write(f"{a:x} {category(chains.get(a, []))} {cycles(mn, ops)} {int(is_divide(mn))}\n")
    return {"instructions": len(insns)}


def symbol_address(elf: Path, name: str) -> int:
    out = subprocess.run(["arm-none-eabi-nm", str(elf)], capture_output=True, text=True, check=True).stdout
    for ln in out.splitlines():
        parts = ln.split()
        if len(parts) == 3 and parts[2] == name:
            return int(parts[0], 16) & ~1
    raise SystemExit(f"pil_cost: {name} not in {elf}")


def build_plugin(d: Path) -> Path:
    so = d / "pil_icount.so"
    subprocess.run(
        ["cc", "-shared", "-fPIC", "-O2", "-Wall", "-Wextra", "-Werror", str(HERE / "pil_icount.c"), "-o", str(so)],
        check=True,
    )
    return so


# --- runs --------------------------------------------------------------------------------


def read_records(path: Path) -> np.ndarray:
    """Per tick: instructions per category (NCAT), then cycles per category (NCAT)."""
    return np.fromfile(path, dtype=np.uint32).reshape(-1, 2 * NCAT)


def scenario(controller: str, duration_s: float) -> dict:
    """The staircase (cut to duration_s) for the position controllers; a current of
    +-4 A at 2 Hz for 'current'; the valve at rest for 'off'."""
    n = int(round(duration_s / plant.PERIOD_S))
    if controller in ("off", "current"):
        cur = 4.0 * np.sin(np.arange(n) * 2 * np.pi * 2 * plant.PERIOD_S) if controller == "current" else None
        return dict(setpoint=50.0, current=cur, n=n, start=5.0)
    steps = [
        (i * HOLD_S, float(x))
        for i, x in enumerate(STAIRCASE[1:])
        if i == 0 or i * HOLD_S < duration_s - 4 * plant.PERIOD_S
    ]
    return dict(setpoint=steps, current=None, n=n, start=STAIRCASE[0])


def run_controller(
    valve,
    controller: str,
    duration_s: float,
    elf: Path,
    so: Path,
    tmp: Path,
    trace: int | None = None,
    n: int | None = None,
) -> dict:
    sc = scenario(controller, duration_s if n is None else n * plant.PERIOD_S)
    n = sc["n"]
    cfg = tuning.firmware_config(valve, controller)
    model = plant.c_model(valve)
    state = plant.c_state(model, sc["start"], 0)
    at, val = setpoint_changes(sc["setpoint"], n, sc["start"])
    inp = _Inputs(at, val, sc["current"], None, None)  # a clean bench: no faults
    rec = plant.new_record(n)
    out = tmp / f"{controller}.ticks"
    mp = tmp / "map.txt"
    args = {"map": str(mp), "out": str(out), "begin": hex(symbol_address(elf, "pil_tick_begin")),
            "end": hex(symbol_address(elf, "pil_tick_end")), "latency": str(CL)}  # fmt: skip
    if trace is not None:
        args["trace"] = str(trace)
    reads = np.zeros(n, dtype=bool)
    systick = np.zeros(n, dtype=np.uint32)
    prev = [0]

    def on_tick(k: int, r: pil.Reply) -> None:
        reads[k] = prev[0]
        prev[0] = r.reads_position
        systick[k] = r.systick

    t0 = time.perf_counter()
    with pil.Link(elf, icount=True, plugin=(so, args)) as link:
        r = link.configure(cfg)
        prev[0] = r.reads_position
        init = link.stats()
        link.stats(repaint=True)
        pil.run_closed_loop(model, state, None, inp, n, 1, rec.c, link=link, on_tick=on_tick)
        ticks = link.stats()
    wall = time.perf_counter() - t0
    recs = read_records(out)
    if recs.shape[0] != n:
        raise SystemExit(f"pil_cost: the plugin saw {recs.shape[0]} ticks of {n}")
    tr = Path(str(out) + ".trace")
    pcs = np.fromfile(tr, dtype=np.uint32) if tr.is_file() else None
    return dict(recs=recs, reads=reads, systick=systick, init=init, ticks=ticks, wall=wall, n=n, trace=pcs)


def explain(elf: Path, insns: dict[int, tuple[str, str]], pcs: np.ndarray, top: int = 12) -> list[str]:
    """Where one tick's instructions went: source lines (innermost inline frame) by count,
    and every VDIV/VSQRT it ran."""
    addrs = sorted(set(int(a) for a in pcs))
    out = subprocess.run(
        ["arm-none-eabi-addr2line", "-e", str(elf), "-f", "-a", *(f"0x{a:x}" for a in addrs)],
        capture_output=True, text=True, check=True,
    ).stdout.splitlines()  # fmt: skip
    where = {}
    for i in range(0, len(out), 3):
        where[int(out[i], 16)] = f"{out[i + 1]} {Path(out[i + 2].split(' ')[0]).name}"
    count: dict[str, int] = defaultdict(int)
    divs: list[str] = []
    for a in pcs:
        a = int(a)
        count[where[a]] += 1
        mn, ops = insns.get(a, ("?", ""))
        if is_divide(mn):
            divs.append(f"{mn} {ops} at {where[a]}")
    lines = [f"    {n:4d}  {w}" for w, n in sorted(count.items(), key=lambda x: -x[1])[:top]]
    return lines + [f"    VDIV/VSQRT {len(divs)}:"] + [f"      {d}" for d in divs]


IDENT_PROCEDURES = {"stribeck": 1, "spring": 2, "viscous": 4, "static": 8}  # EGRFW_IDENT_DO_*


def run_ident(valve, procedure: str, duration_s: float, elf: Path, so: Path, tmp: Path) -> dict:
    """One identification procedure on the end-of-line image, to its end or duration_s."""
    n = int(round(duration_s / plant.PERIOD_S))
    model = plant.c_model(valve)
    state = plant.c_state(model, 0.0, 0)
    out = tmp / f"ident_{procedure}.ticks"
    args = {"map": str(tmp / "map_ident.txt"), "out": str(out), "begin": hex(symbol_address(elf, "pil_tick_begin")),
            "end": hex(symbol_address(elf, "pil_tick_end"))}  # fmt: skip
    systick = np.zeros(n, dtype=np.uint32)

    def on_tick(k: int, r: pil.Reply) -> None:
        systick[k] = r.systick

    t0 = time.perf_counter()
    with pil.Link(elf, icount=True, plugin=(so, args)) as link:
        link.stats(repaint=True)
        cfg = bench_config(valve, procedures=IDENT_PROCEDURES[procedure])
        log = pil.run_ident(model, state, cfg, n, LOG_DECIM, 100, link, on_tick)
        st = link.stats()
    wall = time.perf_counter() - t0
    recs = read_records(out)
    k = recs.shape[0]
    phases = sorted({int(c) // 10000 for c in log["phase"]})
    return dict(recs=recs, reads=np.ones(k, bool), systick=systick[:k], init=st, ticks=st, wall=wall, n=k,
                phases=phases)  # fmt: skip


# --- static stack bound --------------------------------------------------------------------


def static_stack(elf: Path, su_dir: Path, exclude: tuple[str, ...] = ()) -> tuple[int, list[str]]:
    """The deepest path of the call graph from Reset_Handler (objdump calls and tail calls)
    in -fstack-usage frames of the link-time build (build_pil.sh and check_target.sh keep
    its .su files; the start-up file is compiled apart: its frame is read off its push).
    exclude: patterns of functions left out of the graph (the init, for the path of the tick alone)."""
    frames: dict[str, int] = {}
    for su in su_dir.glob("*.su"):
        for ln in su.read_text().splitlines():
            name, size, _kind = ln.rsplit("\t", 2)
            frames[name.rsplit(":", 1)[-1]] = max(frames.get(name.rsplit(":", 1)[-1], 0), int(size))
    dis = subprocess.run(["arm-none-eabi-objdump", "-d", str(elf)], capture_output=True, text=True, check=True).stdout
    calls: dict[str, set[str]] = defaultdict(set)
    fn = None
    for ln in dis.splitlines():
        m = re.match(r"^[0-9a-f]+ <([^>]+)>:", ln)
        if m:
            fn = m.group(1)
            continue
        push = re.search(r"\s(push|stmdb)(\.w)?\s+(sp!, )?(\{[^}]*\})", ln)
        if fn == "Reset_Handler" and push and fn not in frames:
            frames[fn] = 4 * _nregs(push.group(4))
        m = re.search(r"\s(bl|b\.w|b|blx)\s+[0-9a-f]+ <([^>+]+)>", ln)
        if fn and m and m.group(2) != fn:
            calls[fn].add(m.group(2))

    def frame(name: str) -> int:
        key = re.sub(r"\.\d+$", "", name)  # nm's clone suffix .N is not in the .su name
        return frames.get(key, frames.get(name, 0))

    def excluded(name: str) -> bool:
        return any(re.fullmatch(p, re.sub(r"\.(constprop|isra|part|lto_priv)\.\d+", "", name)) for p in exclude)

    def deepest(name: str, seen: tuple[str, ...]) -> tuple[int, list[str]]:
        best: tuple[int, list[str]] = (0, [])
        for c in calls.get(name, ()):
            if c not in seen and not excluded(c):
                d = deepest(c, (*seen, c))
                if d[0] > best[0]:
                    best = d
        return frame(name) + best[0], [name, *best[1]]

    return deepest("Reset_Handler", ("Reset_Handler",))


# --- report ----------------------------------------------------------------------------------


def summarise(r: dict) -> dict:
    recs = r["recs"].astype(np.int64)
    instr, cyc = recs[:, :NCAT], recs[:, NCAT:]
    tick = instr[:, 1:6].sum(axis=1)  # the step: every category but the glue
    tick_cyc = cyc[:, 1:6].sum(axis=1)
    reads = r["reads"][: len(tick)]
    out = dict(n=len(tick), tick=tick, cyc=tick_cyc, instr=instr)
    out["cl_only"] = tick[~reads]
    out["pos_ticks"] = tick[reads]
    out["per_cat"] = {c: instr[:, c] for c in (TOP, SUP, CL, IDENT)}
    out["per_cat"][POS] = instr[reads, POS]  # over the ticks that run the position task
    out["div"] = instr[:, SLOT_DIV]
    lat = cyc[:, SLOT_LAT] / CPU_HZ * 1e6  # us until the duty is ready
    out["lat_cl"], out["lat_pos"] = lat[~reads], lat[reads]
    out["cpi"] = tick_cyc.sum() / max(tick.sum(), 1)
    out["load"] = tick_cyc.mean() * TICK_HZ / CPU_HZ
    out["worst_us"] = tick_cyc.max() / CPU_HZ * 1e6
    out["worst_k"] = int(np.argmax(tick))
    glue = instr[:, GLUE]
    st = r["systick"][: len(tick)].astype(np.int64)
    out["systick_check"] = (st.mean() * SYSTICK_INSTR, (tick + glue).mean())
    return out


def mw(a: np.ndarray) -> str:
    return "-" if a.size == 0 or a.max() == 0 else f"{int(np.median(a))} / {int(a.max())}"


def image_sizes(tmp: Path) -> dict[str, tuple[int, int]]:
    env = dict(__import__("os").environ, EGRFW_TARGET_BUILD_DIR=str(tmp / "target"))
    out = subprocess.run(
        ["bash", str(pil.TARGET_DIR / "check_target.sh")], capture_output=True, text=True, env=env
    ).stdout
    sizes = {}
    for label, key in (("firmware flash", "product"), ("PIL image flash", "pil"), ("firmware+ident flash", "ident")):
        m = re.search(rf"^{re.escape(label)}=(\d+) B[^\n]*? ram=(\d+) B", out, re.M)
        if m:
            sizes[key] = (int(m.group(1)), int(m.group(2)))
    return sizes


def parse_args() -> argparse.Namespace:
    ap = argparse.ArgumentParser()
    ap.add_argument("--valve", default="valves/default.toml")
    ap.add_argument("--duration", type=float, default=10.0, help="simulated s per controller (the staircase is 10 s)")
    ap.add_argument(
        "--ident-duration", type=float, default=20.0, help="simulated s at most per identification procedure (20)"
    )
    ap.add_argument("--controllers", default=",".join(c for c in tuning.CONTROLLERS if c != "etb_pid"))  # the image has no etb_pid
    ap.add_argument("--explain", action="store_true", help="rerun each worst tick and say where its instructions went")
    return ap.parse_args()


def explain_worst(valve, results: dict, duration: float, elf: Path, so: Path, tmp: Path) -> dict:
    """Each controller's worst tick rerun with a trace: its instructions by source line."""
    insns = {a: (mn, ops) for a, mn, ops in disassemble(elf)}
    explained = {}
    for c, r in results.items():
        if c.startswith("ident") or c in ("off", "current"):  # no position task to explain
            continue
        k = int(summarise(r)["worst_k"])
        rr = run_controller(valve, c, duration, elf, so, tmp, trace=k, n=k + 10)  # the same steps up to k
        explained[c] = (k, explain(elf, insns, rr["trace"]))
    return explained


def measure(args: argparse.Namespace, valve) -> dict:
    """Every controller and identification procedure run on the PIL image; sizes and static stack bounds."""
    with tempfile.TemporaryDirectory(prefix="pil-cost-") as td:
        tmp = Path(td)
        so = build_plugin(tmp)
        elf = pil.build_image()
        elf_id = pil.build_image("ident")
        write_map(elf, tmp / "map.txt")
        write_map(elf_id, tmp / "map_ident.txt")
        sizes = image_sizes(tmp)
        results = {}
        for c in args.controllers.split(","):
            results[c] = run_controller(valve, c, args.duration, elf, so, tmp)
            print(f"  ran {c}: {results[c]['n']} ticks in {results[c]['wall']:.1f} s", file=sys.stderr, flush=True)
        for proc in IDENT_PROCEDURES if args.ident_duration > 0 else ():
            r = results[f"ident {proc}"] = run_ident(valve, proc, args.ident_duration, elf_id, so, tmp)
            print(f"  ran ident {proc}: {r['n']} ticks, phases {r['phases']}", file=sys.stderr, flush=True)
        explained = explain_worst(valve, results, args.duration, elf, so, tmp) if args.explain else {}
        stack = {"pil": static_stack(elf, elf.parent / f"{elf.stem}.obj")}
        prod_elf = tmp / "target" / "egrfw_target.elf"
        stack["product"] = static_stack(prod_elf, tmp / "target" / "lto") if prod_elf.is_file() else (0, [])
        stack["tick"] = static_stack(prod_elf, tmp / "target" / "lto", INIT) if prod_elf.is_file() else (0, [])
    return {"results": results, "explained": explained, "sizes": sizes, "stack": stack}


def print_table(results: dict) -> bool:
    """The cost table; True when every run's worst tick and load are within the targets."""
    print("instructions per 20 kHz tick, median / worst; the task columns: that task's part of a tick")
    print(
        f"{'controller':15s} {'ticks':>7s} {'tick':>11s} {'CL-only tick':>13s} {'pos-task tick':>13s} "
        f"{'supervisor':>11s} {'pos task':>11s} {'current loop':>12s} {'ident':>11s} {'vdiv+vsqrt':>10s} {'CPI':>5s} "
        f"{'worst us':>8s} {'load %':>6s}"
    )
    ok = True
    for c, r in results.items():
        s = summarise(r)
        pc = s["per_cat"]
        print(
            f"{c:15s} {s['n']:7d} {mw(s['tick']):>11s} {mw(s['cl_only']):>13s} {mw(s['pos_ticks']):>13s} "
            f"{mw(pc[SUP]):>11s} {mw(pc[POS]):>11s} {mw(pc[CL]):>12s} {mw(pc[IDENT]):>11s} {mw(s['div']):>10s} {s['cpi']:5.2f} "
            f"{s['worst_us']:8.2f} {100 * s['load']:6.2f}"
        )
        ok &= int(s["tick"].max()) <= BUDGET_INSTR and s["load"] <= BUDGET_LOAD
        results[c]["summary"] = s
    return ok


def print_worst(results: dict) -> None:
    print()
    print("the worst tick of each: instructions by task, VDIV/VSQRT, modelled cycles")
    for c, r in results.items():
        s = r["summary"]
        k = s["worst_k"]
        parts = ", ".join(
            f"{CATEGORIES[i]} {int(s['instr'][k, i])}" for i in (TOP, SUP, POS, CL, IDENT) if s["instr"][k, i]
        )
        print(
            f"  {c:15s} tick {k}: {int(s['tick'][k])} ({parts}), {int(s['div'][k])} VDIV/VSQRT, {int(s['cyc'][k])} cycles"
        )


def print_latency(results: dict, explained: dict) -> None:
    print()
    print("PWM duty ready after (modelled cycles at 80 MHz, from the tick's start), median / worst in us:")
    for c, r in results.items():
        s = r["summary"]
        if c.startswith("ident") or not (s["lat_cl"].size or s["lat_pos"].size) or s["lat_pos"].max(initial=0) == 0:
            continue
        a, b = s["lat_cl"], s["lat_pos"]
        both = np.concatenate([a, b])
        print(
            f"  {c:15s} current-loop-only ticks {np.median(a) if a.size else 0:5.2f} / {a.max(initial=0):5.2f}, "
            f"position-task ticks {np.median(b):5.2f} / {b.max():5.2f}; jitter {both.max() - both.min():5.2f} us"
        )
    for c, (k, lines) in explained.items():
        print(f"  {c} tick {k}, instructions by source line (innermost inlined function):")
        print("\n".join(lines))


def print_crosscheck(results: dict) -> None:
    print()
    print("cross-check, mean instructions per tick incl. the marker glue: SysTick x 40 (-icount) vs the plugin")
    for c, r in results.items():
        a, b = r["summary"]["systick_check"]
        print(f"  {c:15s} {a:8.1f} vs {b:8.1f}")
    for c, r in results.items():
        if c.startswith("ident"):
            print(f"{c}: {r['n'] * plant.PERIOD_S:g} s, phases {r['phases']} (5: done)")


def print_memory(results: dict, sizes: dict, stack: dict) -> bool:
    """Stack (painted and static) and image sizes; True when within the budgets."""
    ctl = [r for c, r in results.items() if not c.startswith("ident")]
    peak_init = max(r["init"]["stack_peak_B"] for r in ctl)
    peak_tick = max(r["ticks"]["stack_peak_B"] for r in ctl)
    base = max(r["ticks"]["stack_base_B"] for r in ctl)
    (sbound, spath), (pbound, ppath), (tbound, tpath) = stack["pil"], stack["product"], stack["tick"]
    print()
    print(
        f"stack of the PIL image (painted, from the top of RAM): boot + init {peak_init} B, ticks {peak_tick} B "
        f"(main's frame and the link glue: {base} B of it); -fstack-usage along its deepest call path "
        f"{sbound} B: {' > '.join(spath)}"
    )
    ident_peak = [r["ticks"]["stack_peak_B"] for c, r in results.items() if c.startswith("ident")]
    if ident_peak:
        print(f"  with the identification routines: {max(ident_peak)} B painted")
    print(f"  the product image (main_target.c) by -fstack-usage: {pbound} B: {' > '.join(ppath)}")
    print(f"  the product image without its init (the tick loop): {tbound} B: {' > '.join(tpath)}")
    print("  a tick run from the PWM interrupt would add its exception frame: 104 B with the FPU context")
    for k, (fl, ram) in sizes.items():
        print(f"image {k:8s} flash {fl:6d} B  ram (data+bss) {ram:5d} B")
    ok = peak_tick <= BUDGET_STACK_B
    if "product" in sizes:
        fl, ram = sizes["product"]
        worst = max(peak_tick, pbound)
        total = ram + worst
        print(f"product: flash {fl} B of {BUDGET_FLASH_B}, RAM {ram} B + stack {worst} B = {total} B of {BUDGET_RAM_B}")
        ok &= fl <= BUDGET_FLASH_B and total <= BUDGET_RAM_B and worst <= BUDGET_STACK_B
    return ok


def main() -> int:
    args = parse_args()
    valve = load_valve(args.valve)
    m = measure(args, valve)
    results = m["results"]
    print(f"Firmware cost on the Cortex-M4F (QEMU mps2-an386, product image, {valve.name} valve)")
    ok = print_table(results)
    print_worst(results)
    print_latency(results, m["explained"])
    print_crosscheck(results)
    ok &= print_memory(results, m["sizes"], m["stack"])
    print(
        f"targets (worst tick <= {BUDGET_INSTR} instructions, load <= {100 * BUDGET_LOAD:g} %, stack <= "
        f"{BUDGET_STACK_B} B, image within budget): {'met' if ok else 'NOT met'}"
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
