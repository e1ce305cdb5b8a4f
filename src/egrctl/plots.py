"""Figures. matplotlib with the Agg backend; every function writes one PNG."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from .errors import EgrctlError  # noqa: E402


def _save(fig: plt.Figure, path: Path) -> Path:
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        fig.savefig(path, dpi=110)
    except OSError as e:
        raise EgrctlError(f"cannot write {path}: {e.strerror}") from None
    finally:
        plt.close(fig)
    return path


def plot_ramp(ramp: dict[str, np.ndarray], res: dict[str, float], path: Path, title: str) -> Path:
    """Fig. 4 of the paper: current, speed and position during a standstill current ramp."""
    t = ramp["t"]
    fig, ax = plt.subplots(3, 1, figsize=(8, 7), sharex=True)
    ax[0].plot(t, ramp["current_meas_A"], color="tab:green", lw=0.5, alpha=0.6, label="measured")
    ax[0].plot(t, ramp["current_A"], color="darkgreen", lw=1.2, label="true")
    ax[0].axhline(res["breakaway_current_A"], color="k", ls=":", lw=0.8)
    ax[0].annotate(
        f"peak {res['breakaway_current_A']:.2f} A\nstatic friction {res['static_friction_A']:.2f} A-eq",
        (res["breakaway_time_s"], res["breakaway_current_A"]),
        xytext=(-150, -30),
        textcoords="offset points",
        arrowprops={"arrowstyle": "->"},
    )
    ax[0].set_ylabel("current [A]")
    ax[0].legend(loc="upper left")
    ax[1].plot(t, ramp["speed_rpm"], color="purple")
    ax[1].set_ylabel("motor speed [rpm]")
    ax[2].plot(t, ramp["position_pct"], color="tab:blue")
    ax[2].set_ylabel("position [%]")
    ax[2].set_xlabel("time [s]")
    for a in ax:
        a.grid(alpha=0.3)
    fig.suptitle(title)
    fig.tight_layout()
    return _save(fig, path)
