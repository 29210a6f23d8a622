"""Figures of a sweep (:mod:`hubbeam.sweep`): distributions per case, residual per parameter."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np

__all__ = ["case_labels", "sweep_figures"]


def case_labels(frame) -> dict[int, str]:
    """``case -> label``: the plan's name, with its design-grid point when there is one."""
    grid = [c for c in frame.columns if c.startswith("grid_")]
    labels = {}
    for c, group in frame.groupby("case", sort=True):
        first = group.iloc[0]
        label = str(first["plan"])
        if grid:
            label += " (" + ", ".join(f"{g[5:]}={first[g]:g}" for g in grid) + ")"
        labels[int(c)] = label
    return labels


def _cdf(ax, frame, column: str, labels: dict[int, str]) -> None:
    for c, group in frame.groupby("case", sort=True):
        x = np.sort(group[column].to_numpy(dtype=float))
        x = x[np.isfinite(x)]
        if x.size == 0:
            continue
        p = np.arange(1, x.size + 1) / x.size
        ax.step(x, p, where="post", label=labels[int(c)])
    ax.set_ylabel("fraction of samples")
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize="small")


def sweep_figures(frame, parameters: Sequence[str], directory: str | Path) -> list[Path]:
    """Write the CDFs of residual tip amplitude and peak torque, and residual vs parameters.

    Returns
    -------
    list of Path
        ``cdf_residual_tip.png``, ``cdf_peak_torque.png`` and one
        ``residual_tip_vs_<parameter>.png`` per dispersed parameter.
    """
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    from .io import atomic_path

    def subplots():
        fig = Figure(figsize=(6.4, 4.2))
        FigureCanvasAgg(fig)  # its own Agg canvas: no pyplot, no global backend
        return fig, fig.subplots()

    out = Path(directory)
    labels = case_labels(frame)
    written = []

    def save(fig, name: str) -> None:
        path = out / name
        with atomic_path(path) as tmp:
            fig.savefig(tmp, dpi=110, bbox_inches="tight")
        written.append(path)

    positive = frame["residual_tip"].to_numpy(dtype=float)
    log = bool(np.all(positive[np.isfinite(positive)] > 0))
    fig, ax = subplots()
    _cdf(ax, frame, "residual_tip", labels)
    if log:
        ax.set_xscale("log")
    ax.set_xlabel("residual tip amplitude after the maneuver [m]")
    ax.set_title("Residual tip vibration over the perturbed arms")
    save(fig, "cdf_residual_tip.png")

    if np.any(np.isfinite(frame["peak_torque"].to_numpy(dtype=float))):
        fig, ax = subplots()
        _cdf(ax, frame, "peak_torque", labels)
        ax.set_xlabel("peak hub torque [N m]")
        ax.set_title("Peak torque over the perturbed arms")
        save(fig, "cdf_peak_torque.png")

    for param in parameters:
        fig, ax = subplots()
        for c, group in frame.groupby("case", sort=True):
            ax.scatter(group[param], group["residual_tip"], s=4, alpha=0.5, label=labels[int(c)])
        if log:
            ax.set_yscale("log")
        ax.set_xlabel(param)
        ax.set_ylabel("residual tip amplitude [m]")
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize="small", markerscale=3)
        save(fig, f"residual_tip_vs_{param}.png")
    return written


def summary_table(summary: dict, metric: str = "residual_tip") -> str:
    """A plain-text table of one metric's percentiles per case (from ``summary.json``)."""
    from .sweep import PERCENTILES

    head = ["case", "plan", *(f"p{q:g}" for q in PERCENTILES), "max"]
    rows = []
    for c in summary["cases"]:
        m = c["metrics"].get(metric)
        label = c["plan"] + (
            " (" + ", ".join(f"{k}={v:g}" for k, v in c["grid"].items()) + ")" if c["grid"] else ""
        )
        if m is None:
            rows.append([str(c["case"]), label, *(["-"] * (len(PERCENTILES) + 1))])
            continue
        vals = [m["percentiles"][f"{q:g}"] for q in PERCENTILES] + [m["max"]]
        rows.append([str(c["case"]), label, *(f"{v:.3e}" for v in vals)])
    widths = [max(len(r[i]) for r in [head, *rows]) for i in range(len(head))]
    lines = [f"{metric} per case"]
    lines.append("  ".join(h.ljust(w) for h, w in zip(head, widths, strict=True)))
    lines += ["  ".join(x.ljust(w) for x, w in zip(r, widths, strict=True)) for r in rows]
    return "\n".join(lines)
