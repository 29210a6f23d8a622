"""Writers for results: tables, CSV, JSON and figures, apart from the computations.

The computations (:func:`hubbeam.compare.compare`, the planners, the analyses) return plain
results; this module turns them into what a person or another program reads. Nothing here
plans or simulates, and the figures are drawn on an Agg canvas of their own, never through
pyplot, so matplotlib's global state is left as it was.
"""

from __future__ import annotations

import csv
import io
import json
import math
import os
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from .io import atomic_path, atomic_write_text

if TYPE_CHECKING:  # pragma: no cover
    from .compare import Comparison

__all__ = [
    "comparison_figures",
    "comparison_table",
    "write_comparison_csv",
    "write_comparison_json",
]

_NAN = float("nan")


def _fmt(x: float, key: str) -> str:
    if not math.isfinite(x):
        return "-"
    if key in ("duration", "extension"):
        return f"{x:.3f}"
    if key == "plan_time":
        return f"{x:.2e}"
    return f"{x:.2e}" if (x != 0 and (abs(x) < 1e-2 or abs(x) >= 1e4)) or x == 0 else f"{x:.4g}"


def _atomic_write(path: str | os.PathLike, text: str) -> Path:
    """Write ``text`` atomically (creating the directory), via :mod:`hubbeam.io`."""
    p = Path(path)
    p.parent.mkdir(parents=True, exist_ok=True)
    atomic_write_text(p, text)
    return p


def _atomic_figure(fig, path: Path) -> Path:
    with atomic_path(path) as tmp:
        fig.savefig(tmp, format="png", dpi=120, bbox_inches="tight")
    return path


def comparison_table(comparison: Comparison) -> str:
    """A plain-text table for the terminal."""
    head = (
        f"{comparison.beam}: {math.degrees(comparison.angle):g} deg in {comparison.duration:g} s, "
        f"N = {comparison.n_modes} planned modes, truth M = {comparison.truth_modes} modes, "
        f"shaping profile {comparison.shaping_profile}"
    )
    cols = [
        ("method", 15, None),
        ("T [s]", 7, "duration"),
        ("term.err", 9, "terminal_error"),
        ("resid E [J]", 11, "residual_energy"),
        ("tip [m]", 9, "residual_tip"),
        ("peak|v|", 9, "peak_control"),
        ("int v^2", 9, "control_energy"),
        ("peak tau", 9, "peak_torque"),
        ("peak M", 9, "peak_root_moment"),
        ("plan [s]", 9, "plan_time"),
        ("precision", 10, None),
    ]
    lines = [head, " ".join(f"{c:>{w}}" if k else f"{c:<{w}}" for c, w, k in cols)]
    notes = []
    for r in comparison.rows:
        cells = [f"{r.method:<15}"]
        for _, w, key in cols[1:-1]:
            x = getattr(r, key)
            cells.append(f"{_fmt(x, key):>{w}}")
        cells.append(f"{r.precision or r.status:>10}")
        lines.append(" ".join(cells))
        if r.status != "ok" or r.message:
            notes.append(f"  {r.method}: [{r.status}] {r.message}")
    if notes:
        lines.append("notes:")
        lines.extend(notes)
    return "\n".join(lines)


def write_comparison_json(comparison: Comparison, path: str | os.PathLike) -> Path:
    """Write :meth:`to_dict` as JSON, atomically; return the path."""
    text = json.dumps(comparison.to_dict(), indent=2, allow_nan=False) + "\n"
    return _atomic_write(path, text)


def write_comparison_csv(comparison: Comparison, path: str | os.PathLike) -> Path:
    """Write one row per method (metrics, then the sensitivity curve), atomically."""
    from .compare import METRICS

    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    errs = [f"sensitivity_E[e={e:+.4f}]" for e in comparison.frequency_errors]
    w.writerow(["method", "status", "precision", *METRICS, *errs, "message"])
    for r in comparison.rows:
        sens = list(r.sensitivity) or [_NAN] * len(comparison.frequency_errors)
        w.writerow(
            [r.method, r.status, r.precision]
            + [repr(float(getattr(r, k))) for k in METRICS]
            + [repr(float(x)) for x in sens]
            + [r.message]
        )
    return _atomic_write(path, buf.getvalue())


def comparison_figures(comparison: Comparison, directory: str | os.PathLike) -> list[Path]:
    """Write the figures (PNG, Agg backend) into ``directory``; return their paths.

    ``compare_controls_N<N>.png``: the controls overlaid. ``compare_sensitivity_N<N>.png``:
    residual energy and tip amplitude against the frequency error (log scale).
    """
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    d = Path(directory)
    d.mkdir(parents=True, exist_ok=True)
    ok = [r for r in comparison.rows if r.ok and r.control is not None]
    paths = []

    fig = Figure(figsize=(8, 4.5))
    FigureCanvasAgg(fig)
    ax = fig.add_subplot(1, 1, 1)
    for r in ok:
        t = np.linspace(r.t0, r.t1, 2001)
        ax.plot(t, r.control(t), label=f"{r.method} (T = {r.duration:.3g} s)", lw=1.2)
    ax.set_xlabel("t [s]")
    ax.set_ylabel("v = theta'' [rad/s^2]")
    ax.set_title(
        f"{comparison.beam}: {math.degrees(comparison.angle):g} deg in {comparison.duration:g} s, "
        f"N = {comparison.n_modes}"
    )
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=8)
    paths.append(_atomic_figure(fig, d / f"compare_controls_N{comparison.n_modes}.png"))

    fig = Figure(figsize=(10, 4.5))
    FigureCanvasAgg(fig)
    e = 100.0 * np.asarray(comparison.frequency_errors)
    for k, (attr, label) in enumerate(
        (("sensitivity", "residual energy [J]"), ("sensitivity_tip", "tip amplitude [m]"))
    ):
        ax = fig.add_subplot(1, 2, k + 1)
        for r in ok:
            y = np.asarray(getattr(r, attr), dtype=float)
            if y.size == e.size:
                ax.semilogy(e, np.maximum(y, 1e-300), marker=".", label=r.method)
        ax.set_xlabel("frequency error [%]")
        ax.set_ylabel(label)
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=8)
    fig.suptitle(
        f"residual vibration on a {comparison.truth_modes}-mode truth, frequencies scaled by "
        f"1 + e (N = {comparison.n_modes})"
    )
    paths.append(_atomic_figure(fig, d / f"compare_sensitivity_N{comparison.n_modes}.png"))
    return paths
