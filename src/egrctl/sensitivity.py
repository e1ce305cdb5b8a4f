"""Which tolerance drives the failures: pass rate per quarter of each swept parameter.

For every toleranced parameter the variants are ranked by its drawn value and split into
four groups of (nearly) equal size; each group's pass rate is reported per controller.
Rank-based quarters work for any n (groups of an n < 4 sweep may be empty: None).
A flat row means the controller does not care about that tolerance; a steep one names
what to fix (or what to tighten in production).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

QUARTERS = 4


def pass_rate_by_quarter(results: list[dict[str, Any]], controllers: tuple[str, ...]) -> dict[str, Any]:
    """{param: {"range": [[lo, hi] per quarter], controller: [pass rate per quarter]}}."""
    params = sorted(results[0]["params"]) if results else []
    out: dict[str, Any] = {}
    for k in params:
        x = np.array([r["params"][k] for r in results], dtype=float)
        groups = np.array_split(np.argsort(x, kind="stable"), QUARTERS)
        row: dict[str, Any] = {"range": [[float(x[g].min()), float(x[g].max())] if g.size else None for g in groups]}
        for c in controllers:
            ok = np.array([r["controllers"][c]["pass"] for r in results], dtype=float)
            row[c] = [float(ok[g].mean()) if g.size else None for g in groups]
        out[k] = row
    return out


def spread(row: dict[str, Any], controller: str) -> float:
    """Highest minus lowest quarter pass rate (0 when a quarter is empty)."""
    rates = [r for r in row[controller] if r is not None]
    return max(rates) - min(rates) if len(rates) == QUARTERS else 0.0


def strongest(by_quarter: dict[str, Any], controller: str, n: int = 3) -> list[str]:
    """The n parameters whose quarters differ most in pass rate, as one-line texts."""
    ranked = sorted(by_quarter, key=lambda k: -spread(by_quarter[k], controller))[:n]
    out = []
    for k in ranked:
        row = by_quarter[k]
        lo, hi = row["range"][0], row["range"][-1]
        rates = row[controller]
        if lo is None or hi is None or spread(row, controller) == 0.0:
            continue
        out.append(
            f"{k} {100 * rates[0]:.0f} % ({lo[0]:.3g}..{lo[1]:.3g}) -> {100 * rates[-1]:.0f} % ({hi[0]:.3g}..{hi[1]:.3g})"
        )
    return out


def plot_sensitivity(res: dict[str, Any], path: Path) -> Path:
    """One panel per parameter: pass rate of each quarter, one line per controller."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from .plots import save_figure

    by_q = res["summary_by_quarter"]
    keys = list(by_q)
    cols = 4
    rows = max(1, -(-len(keys) // cols))
    fig, axes = plt.subplots(rows, cols, figsize=(14, 2.6 * rows), squeeze=False, sharey=True)
    for ax, k in zip(axes.flat, keys, strict=False):
        row = by_q[k]
        ticks = ["-" if r is None else f"{r[0]:.3g}\n..{r[1]:.3g}" for r in row["range"]]
        for c in res["controllers"]:
            y = [np.nan if v is None else 100 * v for v in row[c]]
            ax.plot(range(QUARTERS), y, marker="o", label=c)
        ax.set_title(k, fontsize=9)
        ax.set_xticks(range(QUARTERS), ticks, fontsize=6)
        ax.set_ylim(-5, 105)
        ax.grid(alpha=0.3)
    for ax in axes.flat[len(keys) :]:
        ax.axis("off")
    for ax in axes[:, 0]:
        ax.set_ylabel("pass %")
    axes.flat[0].legend(fontsize=7)
    fig.suptitle(
        f"pass rate per quarter of each tolerance: {res['n']} variants ({res['distribution']}), seed {res['seed']}, "
        f"calibration mode {res['calibration_mode']}"
    )
    fig.tight_layout()
    return save_figure(fig, path)
