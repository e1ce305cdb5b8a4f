"""The product image and its layout image, with debug information, for the A2L (egrctl a2l).

Both from the sources, flags (firmware/target/flags.sh), start-up and linker script of the
product image of firmware/target/check_target.sh, plus -g (debug sections only: the code and the
addresses are the same):
- the product image (precision: TARGET_PRODUCT_DEFS; link-time optimisation, the calibration
  out of it, as check_target.sh builds it): its symbol table
  gives the addresses of `egrfw_calibration` and `ctrl`;
- the layout image (the same without -flto): its DWARF gives a2ltool every member's type, size
  and offset. GCC's link-time debug information refers a global's location to its compile-time
  entry (DW_AT_abstract_origin), which a2ltool 3.4 does not follow; the types are the target
  compiler's in both images.
"""

from __future__ import annotations

import os
import shutil
import subprocess
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

from .errors import EgrctlError

CC = "arm-none-eabi-gcc"


def firmware_dir() -> Path:
    """firmware/ of the source tree this egrctl runs from (an editable install or a checkout)."""
    fw = Path(__file__).resolve().parents[2] / "firmware"
    if not (fw / "target" / "main_target.c").is_file():
        raise EgrctlError("egrctl a2l: no firmware/ beside this egrctl (run from a checkout, or give --elf)")
    return fw


def _target_flags(fw: Path, name: str) -> list[str]:
    cmd = f'source "{fw / "target" / "flags.sh"}"; printf "%s\\n" "${{{name}[@]}}"'
    out = subprocess.run(["bash", "-c", cmd], check=True, capture_output=True, text=True).stdout
    return [f for f in out.splitlines() if f]


def _run(cmd: list[str]) -> None:
    r = subprocess.run(cmd, capture_output=True, text=True)
    if r.returncode != 0:
        raise EgrctlError(f"egrctl a2l: building the product image failed: {(r.stderr or r.stdout).strip()}")


def build_image(out_dir: Path, lto: bool = True, debug: bool = True) -> Path:
    """Builds the product image (lto) or the layout image into out_dir, with -g unless not
    debug (as check_target.sh builds it); returns the ELF."""
    if shutil.which(CC) is None:
        raise EgrctlError(
            f"egrctl a2l: {CC} not found (apt-get install gcc-arm-none-eabi libnewlib-arm-none-eabi), or give --elf"
        )
    fw = firmware_dir()
    tgt = fw / "target"
    g = ["-g"] if debug else []
    cflags = [
        *_target_flags(fw, "TARGET_CFLAGS"),
        *_target_flags(fw, "TARGET_PRODUCT_DEFS"),
        *g,
        f"-I{fw / 'include'}",
        f"-I{fw / 'src'}",
    ]
    ldflags = _target_flags(fw, "TARGET_LDFLAGS")
    obj = out_dir / (("a2l_obj_lto" if lto else "a2l_obj") + ("" if debug else "_nodebug"))
    flto = ["-flto"] if lto else []
    obj.mkdir(parents=True, exist_ok=True)
    jobs = [[CC, *cflags, "-c", str(tgt / "startup_cm4.c"), "-o", str(obj / "startup_cm4.o")]]
    objs = [str(obj / "startup_cm4.o")]
    for src in [*sorted((fw / "src").glob("*.c")), tgt / "main_target.c"]:
        o = obj / (src.stem + ".o")
        jobs.append([CC, *cflags, *flto, "-c", str(src), "-o", str(o)])  # the start-up stays out of LTO
        objs.append(str(o))
    # the calibration out of LTO, as check_target.sh builds it (the code must not know its values)
    jobs.append([CC, *cflags, "-c", str(tgt / "calibration.c"), "-o", str(obj / "calibration.o")])
    objs.append(str(obj / "calibration.o"))
    with ThreadPoolExecutor(max_workers=os.cpu_count() or 2) as pool:
        list(pool.map(_run, jobs))
    elf = out_dir / (("egrfw_target" if lto else "egrfw_target_layout") + ("" if debug else "_nodebug") + ".elf")
    _run([CC, *ldflags, *flto, *g, f"-Wl,-T,{tgt / 'cm4.ld'}", *objs, "-o", str(elf)])
    return elf
