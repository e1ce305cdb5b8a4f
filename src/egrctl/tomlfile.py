"""Reading a TOML input file with one-line errors that name the file and what it is for."""

from __future__ import annotations

import tomllib
from pathlib import Path
from typing import Any

from .errors import EgrctlError


def read_toml(path: str | Path, kind: str) -> dict[str, Any]:
    """Parse `path`; `kind` ("valve file", "calibration file", ...) goes into the messages."""
    path = Path(path)
    try:
        text = path.read_text()
    except FileNotFoundError:
        raise EgrctlError(f"{kind} not found: {path}") from None
    except IsADirectoryError:
        raise EgrctlError(f"{kind} is a folder: {path}") from None
    except UnicodeDecodeError:
        raise EgrctlError(f"{path}: not a text file") from None
    except OSError as e:
        raise EgrctlError(f"cannot read {kind} {path}: {e.strerror}") from None
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as e:
        raise EgrctlError(f"{path}: not valid TOML: {e}") from None
