"""The egrctl command line as the tests run it: a fresh Python process, output captured."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def egrctl(*args: str, cwd: str | Path = ROOT) -> subprocess.CompletedProcess:
    """`egrctl ARGS...` from `cwd` (the repo by default, so relative valve paths work)."""
    return subprocess.run([sys.executable, "-m", "egrctl.cli", *args], capture_output=True, text=True, cwd=cwd)
