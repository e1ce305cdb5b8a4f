"""Emit the cffi API-mode C source of egrctl._native from the C headers.

The headers are the one declaration of the C API. Quoted #includes are followed
(dependencies first); every other preprocessor line is dropped except integer
"#define NAME 123", which cffi understands.

usage: cffi_gen.py OUT.c -I DIR [-I DIR ...] HEADER [HEADER ...]
"""

import re
import sys
from pathlib import Path

import cffi

KEEP = re.compile(r"^\s*#\s*define\s+\w+\s+-?\d+\s*$")
INCLUDE = re.compile(r'^\s*#\s*include\s+"([^"]+)"')


def resolve(name: str, dirs: list[Path]) -> Path:
    for d in dirs:
        if (d / name).is_file():
            return d / name
    raise SystemExit(f"cffi_gen: cannot find header {name}")


def collect(header: Path, dirs: list[Path], seen: set[Path], out: list[str]) -> None:
    header = header.resolve()
    if header in seen:
        return
    seen.add(header)
    lines = header.read_text().splitlines()
    for ln in lines:
        m = INCLUDE.match(ln)
        if m:
            collect(resolve(m.group(1), [header.parent, *dirs]), dirs, seen, out)
    out.append("\n".join(ln for ln in lines if not ln.lstrip().startswith("#") or KEEP.match(ln)))


def main() -> None:
    args = sys.argv[1:]
    out = Path(args.pop(0))
    dirs: list[Path] = []
    headers: list[Path] = []
    while args:
        a = args.pop(0)
        if a == "-I":
            dirs.append(Path(args.pop(0)))
        else:
            headers.append(Path(a))
    parts: list[str] = []
    seen: set[Path] = set()
    for h in headers:
        collect(h, dirs, seen, parts)
    ffi = cffi.FFI()
    ffi.cdef("\n".join(parts))
    ffi.set_source("egrctl._native", "\n".join(f'#include "{h.name}"' for h in headers))
    ffi.emit_c_code(str(out))


if __name__ == "__main__":
    main()
