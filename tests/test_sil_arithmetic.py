"""The SIL runs the firmware's float32 arithmetic exactly as a plain ISO C99 build does.

The extension is built with LTO, AVX2/FMA where available, and the firmware inlined
into the SIL loop; none of that may change a single rounding of the firmware (the
Cortex-M4F build fuses nothing either). The reference is bench/fw_cost.c built with
`cc -O2 -std=c99` and no other flags: the same 1 s, 0 -> 80 % run, bit for bit.
"""

import re
import subprocess
import sys
from pathlib import Path

import pytest

from egrctl._native import lib
from egrctl.plant import PERIOD_S, c_model
from egrctl.sil import simulate
from egrctl.valve import default_valve

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "bench"))
from fw_cost import build, struct_hex  # noqa: E402


@pytest.mark.parametrize("controller", ["proposed", "precision"])
def test_sil_matches_a_plain_c99_build_bit_for_bit(tmp_path, controller):
    exe = build(tmp_path)
    out = subprocess.run([str(exe), *struct_hex(controller), "1"], capture_output=True, text=True, check=True)
    ref = float(re.search(r"final position (\S+) %", out.stdout).group(1))
    # the harness: seed 1, from 0 %, 80 % from the start; one period more here, because
    # a record holds the state at the start of its period
    valve = default_valve()
    r = simulate(valve, controller, 80.0, 1.0 + PERIOD_S, seed=1)
    # the harness prints the position of its final angle, computed from the angle
    assert lib.egr_plant_position_pct(c_model(valve), r["arrays"]["theta_rad"][-1]) == ref
