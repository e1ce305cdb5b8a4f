"""Which tolerance drives the failures: pass rate per quarter of each swept parameter.

For every toleranced parameter the variants are ranked by its drawn value and split into
four quarters (equal values always share a quarter, so a parameter that does not vary
fills one quarter and is never ranked). Each quarter's pass rate is reported per
controller, with a chi-square test of the 2 x 4 table (pass/fail by quarter): its p-value
is the chance that pass rates this different arise with a parameter that does not matter.
A flat row means the controller does not care about that tolerance; a steep, significant
one names what to fix (or what to tighten in production). With a dozen parameters tested at
once, one of them would reach p < 0.05 by chance every other sweep, so a row is called
significant on its Holm-adjusted p-value (`p_adjusted`: the family-wise error over all the
parameters tested for that controller stays under 0.05).
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np

QUARTERS = 4
MIN_PER_QUARTER = 10  # below this the test is not trusted and nothing is ranked
SIGNIFICANT_P = 0.05


def quarters_of(x: np.ndarray) -> np.ndarray:
    """Quarter 0..3 of each value by its rank; ties take their average rank (one quarter)."""
    n = x.size
    values, inverse, counts = np.unique(x, return_inverse=True, return_counts=True)
    first = np.concatenate(([0], np.cumsum(counts)[:-1]))
    avg_rank = first + 0.5 * (counts - 1)  # 0-based
    return np.minimum((QUARTERS * (avg_rank[inverse] + 0.5) / n).astype(int), QUARTERS - 1)


def chi2_p_value(passed: np.ndarray, group: np.ndarray) -> float | None:
    """p-value of the chi-square test of homogeneity of pass rates across the quarters
    (df = quarters - 1 = 3: P(X > x) = erfc(sqrt(x/2)) + sqrt(2x/pi) exp(-x/2))."""
    sizes = np.bincount(group, minlength=QUARTERS)
    if np.any(sizes < MIN_PER_QUARTER):
        return None
    rate = passed.mean()
    if rate in (0.0, 1.0):
        return 1.0  # all pass or all fail: no difference to test
    ok = np.bincount(group, weights=passed.astype(float), minlength=QUARTERS)
    exp_ok, exp_bad = sizes * rate, sizes * (1.0 - rate)
    x = float(np.sum((ok - exp_ok) ** 2 / exp_ok + ((sizes - ok) - exp_bad) ** 2 / exp_bad))
    return math.erfc(math.sqrt(x / 2.0)) + math.sqrt(2.0 * x / math.pi) * math.exp(-x / 2.0)


def holm_adjusted(p: dict[str, float | None]) -> dict[str, float | None]:
    """Holm-Bonferroni adjusted p-values of the tested (not None) entries: the i-th smallest of m
    times (m - i + 1), made non-decreasing, at most 1."""
    tested = sorted((v, k) for k, v in p.items() if v is not None)
    out: dict[str, float | None] = dict.fromkeys(p)
    running = 0.0
    for i, (v, k) in enumerate(tested):
        running = max(running, min(1.0, (len(tested) - i) * v))
        out[k] = running
    return out


def pass_rate_by_quarter(results: list[dict[str, Any]], controllers: tuple[str, ...]) -> dict[str, Any]:
    """{param: {"range": [[lo, hi] or None per quarter], "n": [count per quarter],
    controller: [pass rate or None per quarter], "p_value": {controller: p or None},
    "p_adjusted": {controller: Holm-adjusted p over the parameters, or None}}}."""
    params = sorted(results[0]["params"]) if results else []
    out: dict[str, Any] = {}
    for k in params:
        x = np.array([r["params"][k] for r in results], dtype=float)
        group = quarters_of(x)
        masks = [group == q for q in range(QUARTERS)]
        row: dict[str, Any] = {
            "range": [[float(x[m].min()), float(x[m].max())] if m.any() else None for m in masks],
            "n": [int(m.sum()) for m in masks],
            "p_value": {},
        }
        for c in controllers:
            ok = np.array([r["controllers"][c]["pass"] for r in results], dtype=bool)
            row[c] = [float(ok[m].mean()) if m.any() else None for m in masks]
            row["p_value"][c] = chi2_p_value(ok, group)
        out[k] = row
    for c in controllers:
        adj = holm_adjusted({k: row["p_value"][c] for k, row in out.items()})
        for k, row in out.items():
            row.setdefault("p_adjusted", {})[c] = adj[k]
    return out


def strongest(by_quarter: dict[str, Any], controller: str, n: int = 3) -> list[str]:
    """Up to n parameters whose quarters differ significantly in pass rate (smallest adjusted
    p-value first), one line each: the four pass rates, the outer quarters' ranges, adjusted p."""
    sig = [(row["p_adjusted"][controller], k) for k, row in by_quarter.items()]
    sig = sorted((p, k) for p, k in sig if p is not None and p < SIGNIFICANT_P)[:n]
    out = []
    for p, k in sig:
        row = by_quarter[k]
        lo, hi = row["range"][0], row["range"][-1]
        rates = "/".join(f"{100 * r:.0f}" for r in row[controller])
        out.append(
            f"{k}: {rates} % from {lo[0]:.3g}..{lo[1]:.3g} to {hi[0]:.3g}..{hi[1]:.3g} (p = {p:.1g}, Holm-adjusted)"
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
            p = row["p_adjusted"][c]
            ax.plot(range(QUARTERS), y, marker="o", label=c if p is None else f"{c} (p {p:.1g})")
        ax.set_title(k, fontsize=9)
        ax.set_xticks(range(QUARTERS), ticks, fontsize=6)
        ax.set_ylim(-5, 105)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=6)
    for ax in axes.flat[len(keys) :]:
        ax.axis("off")
    for ax in axes[:, 0]:
        ax.set_ylabel("pass %")
    fig.suptitle(
        f"pass rate per quarter of each tolerance: {res['n']} variants ({res['distribution']}), seed {res['seed']}, "
        f"calibration mode {res['calibration_mode']}; p: chi-square test across the quarters, Holm-adjusted over the parameters"
    )
    fig.tight_layout()
    return save_figure(fig, path)
