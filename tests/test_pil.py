"""Processor in the loop: the product firmware image boots in QEMU's MPS2 AN386
(Cortex-M4F), runs closed loop against the plant and gives the SIL's results bit for
bit; a missing QEMU, an image that does not boot and a HardFault each end in one line.

Without qemu-system-arm these tests skip, unless EGRCTL_REQUIRE_PIL is set (scripts/test.sh
sets it: its setup installs QEMU, so there the PIL must run).
"""

import json
import os
import shutil
import struct
import subprocess
import time

import numpy as np
import pytest

from egrctl import pil
from egrctl.errors import EgrctlError
from egrctl.sil import simulate
from egrctl.valve import default_valve

if shutil.which(os.environ.get(pil.QEMU_ENV, pil.QEMU_PACKAGE)) is None and not os.environ.get("EGRCTL_REQUIRE_PIL"):
    pytest.skip("qemu-system-arm is not installed (bash scripts/setup.sh installs it)", allow_module_level=True)

DURATION_S = 0.3
RUNS = {
    "conventional": dict(setpoint=[(0.0, 30.0), (0.15, 60.0)]),
    "proposed": dict(setpoint=[(0.0, 30.0), (0.15, 60.0)]),
    "precision": dict(setpoint=[(0.0, 30.0), (0.15, 60.0)]),
    "current": dict(setpoint=50.0, current_ref_A=np.where(np.arange(6000) < 3000, 4.0, -2.5)),
    "off": dict(setpoint=50.0),
}


def _differences(a: dict, b: dict) -> list[str]:
    """Channels whose bytes differ (NaN-safe: the bits are compared, not the values)."""
    out = []
    for k in sorted(set(a) | set(b)):
        x, y = a.get(k), b.get(k)
        if x is None or y is None or x.dtype != y.dtype or x.shape != y.shape or x.tobytes() != y.tobytes():
            first = "" if x is None or y is None or x.shape != y.shape else f" from sample {np.flatnonzero(x != y)[:1]}"
            out.append(f"{k}{first}")
    return out


@pytest.mark.parametrize("controller", list(RUNS))
def test_the_image_runs_closed_loop_and_equals_the_sil_bit_for_bit(controller):
    valve = default_valve()
    kw = RUNS[controller]
    sil = simulate(valve, controller, duration=DURATION_S, from_pct=5.0, **kw)
    qemu = simulate(valve, controller, duration=DURATION_S, from_pct=5.0, target="qemu", **kw)
    assert _differences(sil["arrays"], qemu["arrays"]) == []
    m_sil, m_qemu = (dict(r["metrics"], wall_seconds=None) for r in (sil, qemu))
    assert m_sil == m_qemu
    assert sil["segments"] == qemu["segments"]
    if controller != "off":  # the loop really ran on the target: the bridge was driven
        assert np.count_nonzero(qemu["arrays"]["duty"]) > 0.9 * qemu["arrays"]["duty"].size


def test_a_hardfault_names_the_faulting_function_in_one_line():
    t0 = time.monotonic()
    with pytest.raises(pil.PilError) as e, pil.target() as link:
        link.command("PIL_CMD_CRASH")
    msg = str(e.value)
    assert "\n" not in msg
    assert "HardFault" in msg and "in pil_crash+0x0 " in msg and "undefined instruction" in msg
    assert time.monotonic() - t0 < 10


def _with_reset_vector_at(elf: bytes, symbol_addr: int) -> bytes:
    """The ELF with its reset vector (word 1 of .isr_vector) pointing at symbol_addr."""
    shoff, shentsize, shnum, shstrndx = (
        struct.unpack_from("<I", elf, 0x20)[0],
        *struct.unpack_from("<HHH", elf, 0x2E),
    )
    sections = [struct.unpack_from("<10I", elf, shoff + i * shentsize) for i in range(shnum)]
    names_at = sections[shstrndx][4]
    for sh in sections:
        name = elf[names_at + sh[0] :].split(b"\0", 1)[0]
        if name == b".isr_vector":
            out = bytearray(elf)
            struct.pack_into("<I", out, sh[4] + 4, symbol_addr | 1)
            return bytes(out)
    raise AssertionError("no .isr_vector")


def test_an_image_that_does_not_boot_times_out_in_one_line_and_qemu_is_killed(tmp_path):
    elf = pil.build_image()
    # reset straight into the start-up file's Default_Handler, an endless loop: no hello ever
    addr = _symbol_address(elf, "Default_Handler")
    bad = tmp_path / "no_boot.elf"
    bad.write_bytes(_with_reset_vector_at(elf.read_bytes(), addr))
    link = pil.Link(bad, boot_timeout_s=1.0)
    t0 = time.monotonic()
    with pytest.raises(pil.PilError) as e, link:
        pass
    assert time.monotonic() - t0 < 8
    assert str(e.value).startswith("PIL target: the image did not boot: no hello on the link within 1 s")
    assert link.proc is None and link.tmp is None  # QEMU killed, FIFOs removed


def _symbol_address(elf, name: str) -> int:
    out = subprocess.run(["arm-none-eabi-nm", str(elf)], capture_output=True, text=True, check=True).stdout
    for ln in out.splitlines():
        parts = ln.split()
        if len(parts) == 3 and parts[2] == name:
            return int(parts[0], 16) & ~1
    raise AssertionError(f"{name} not in {elf}")


def test_a_missing_qemu_is_one_line_that_says_how_to_install_it(monkeypatch):
    monkeypatch.setenv(pil.QEMU_ENV, "qemu-system-arm-not-installed")
    with pytest.raises(EgrctlError) as e:
        simulate(default_valve(), "proposed", 50.0, 0.01, target="qemu")
    assert str(e.value) == (
        "PIL target: qemu-system-arm-not-installed not found: install it with `bash scripts/setup.sh` "
        "or `apt-get install qemu-system-arm`"
    )


def test_the_target_checks_the_struct_layouts_and_the_stack_is_painted():
    with pil.target() as link:
        assert link.hello["cfg_size"] > 0 and link.hello["tlm_size"] > 0
        base = link.stats()
        assert 0 < base["stack_base_B"] <= base["stack_peak_B"] < base["stack_size_B"]


def test_simulate_target_qemu_on_the_command_line_writes_the_sils_json_and_log(tmp_path):
    from cli_runner import egrctl

    base = ["simulate", "--controller", "proposed", "--steps", "0:20,0.05:40", "--duration", "0.1"]
    out = {}
    for target in ("sil", "qemu"):
        r = egrctl(
            *base,
            "--target",
            target,
            "--json",
            str(tmp_path / f"{target}.json"),
            "--log",
            str(tmp_path / f"{target}.csv"),
        )
        assert r.returncode == 0, r.stderr
        out[target] = json.loads((tmp_path / f"{target}.json").read_text())
        assert out[target].pop("wall_seconds") > 0
        assert out[target]["run"].pop("target") == target
        prov = out[target].pop("provenance")  # names the command line, which differs by --target and paths
        assert "--target" in prov["command"] and prov["controller"] == "proposed"
    assert out["sil"] == out["qemu"]
    assert (tmp_path / "sil.csv").read_bytes() == (tmp_path / "qemu.csv").read_bytes()


def test_an_unknown_target_is_one_line_exit_2():
    from cli_runner import egrctl

    r = egrctl("staircase", "--target", "fpga")
    assert r.returncode == 2 and r.stderr.count("\n") == 1 and "--target" in r.stderr


def test_a_fault_inside_the_closed_loop_names_the_period_and_the_function():
    from egrctl import plant, tuning
    from egrctl.sil import _Inputs, setpoint_changes

    valve = default_valve()
    model = plant.c_model(valve)
    state = plant.c_state(model, 0.0, 0)
    at, val = setpoint_changes(50.0, 100)
    with pil.target() as link:
        link.const = dict(link.const, PIL_CMD_TICK=link.const["PIL_CMD_CRASH"])  # every tick takes the fault path
        with pytest.raises(pil.PilError) as e:
            pil.run_closed_loop(
                model, state, tuning.firmware_config(valve, "proposed"), _Inputs(at, val, None, None, None), 100, 1,
                plant.new_record(100).c, link=link,
            )  # fmt: skip
    assert str(e.value).startswith("PIL target: HardFault at period 0 in pil_crash+0x0 (pc 0x")


def _pil_cost():
    import importlib.util
    from pathlib import Path

    path = Path(__file__).resolve().parent.parent / "bench" / "pil_cost.py"
    spec = importlib.util.spec_from_file_location("pil_cost", path)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


# The whole tick with the supervisor is measured at about 1,000 instructions worst and 27 %
# load (bench/pil_cost.py; 1,656 and 40 % before the supervisor's parts had ticks of their
# own): still over the 600 / 20 % budget, which the issue keeps open. These guard against
# growth; the controller's own share is held to the budget.
TICK_GUARD = 1100
LOAD_GUARD = 0.30


def test_the_worst_precision_tick_on_the_target(tmp_path):
    """Counted by the TCG plugin over the staircase's first 1.2 s: two set-point steps, each
    with its MOVE phase, the step that leaves it and the settling. precision's own work in a
    tick (its position task and the current loop with its pulses) stays within the 600
    instructions of the budget (588 for the whole tick before the supervisor); the whole tick,
    supervisor included, within the guard above."""
    if shutil.which("cc") is None:
        pytest.skip("no host C compiler for the instruction-count plugin")
    pc = _pil_cost()
    so = pc.build_plugin(tmp_path)
    elf = pil.build_image()
    pc.write_map(elf, tmp_path / "map.txt")
    s = pc.summarise(pc.run_controller(default_valve(), "precision", 1.2, elf, so, tmp_path))
    own = int(s["per_cat"][pc.POS].max()) + int(s["per_cat"][pc.CL].max())
    assert 250 < own <= pc.BUDGET_INSTR, own  # > 250: the position task's MOVE ticks were counted
    worst = int(s["tick"].max())
    assert own < worst <= TICK_GUARD, worst
    assert s["load"] <= LOAD_GUARD


def test_the_targets_dtc_memory_is_the_runs_dtc_list():
    """A DTC the firmware sets on the target (conventional's limit cycle trips P0404 after
    ~2.65 s) is in the PIL run's list as in the SIL's, status byte and freeze-frame time alike:
    the list is read from the target's DTC memory, not from the host's idle instance."""
    v = default_valve()
    sil = simulate(v, "conventional", 30.0, 3.0)["metrics"]["dtcs"]
    qemu = simulate(v, "conventional", 30.0, 3.0, target="qemu")["metrics"]["dtcs"]
    assert [d["code"] for d in sil] == ["P0404"]
    assert qemu == sil
