"""egrctl: position control for high-friction DC-motor valves.

Firmware (C99) and plant (C) run together in software-in-the-loop; this
package drives them, reproduces the paper, identifies valves and sweeps
production tolerances.
"""

from .errors import EgrctlError
from .plant import breakaway, current_ramp, derived, simulate_open_loop
from .sil import simulate
from .valve import Valve, default_valve, load_valve

__version__ = "0.1.0"

__all__ = [
    "EgrctlError",
    "Valve",
    "breakaway",
    "current_ramp",
    "default_valve",
    "derived",
    "load_valve",
    "simulate",
    "simulate_open_loop",
]
