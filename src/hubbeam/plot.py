"""Figures of a maneuver, drawn from plain arrays with matplotlib's Agg canvas.

Figures are built with the object-oriented API (``Figure`` with a ``FigureCanvasAgg``),
never through pyplot: importing this module leaves matplotlib's global backend and
pyplot's figure registry as the caller had them.

Every ``*_figure`` function is pure: arrays in, a :class:`matplotlib.figure.Figure` out, of
the fixed size :data:`FIGSIZE` at :data:`DPI` (so a PNG is exactly :data:`PIXELS`).
:func:`save_figure` writes a figure atomically and closes it; :func:`save_animation` writes
the animated GIF of the beam.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from pathlib import Path

import matplotlib
import matplotlib.patches
import numpy as np
from matplotlib.animation import FuncAnimation, PillowWriter
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from .io import atomic_path

__all__ = [
    "ANIMATION_PIXELS",
    "DPI",
    "FIGSIZE",
    "PIXELS",
    "control_figure",
    "hub_figure",
    "nice_scale",
    "save_animation",
    "save_figure",
    "shapes_figure",
    "tip_figure",
]

#: Size of every static figure [inches] and its resolution [dots per inch].
FIGSIZE = (8.0, 5.0)
DPI = 100
#: Pixel size ``(width, height)`` of every PNG written by :func:`save_figure`.
PIXELS = (int(FIGSIZE[0] * DPI), int(FIGSIZE[1] * DPI))
_ANIM_SIZE = (9.0, 4.0)
_ANIM_DPI = 80
#: Pixel size of the animated GIF.
ANIMATION_PIXELS = (int(_ANIM_SIZE[0] * _ANIM_DPI), int(_ANIM_SIZE[1] * _ANIM_DPI))


def _figure(rows: int, title: str, size: tuple[float, float] = FIGSIZE) -> tuple[Figure, list]:
    fig = Figure(figsize=size, dpi=DPI, layout="constrained")
    FigureCanvasAgg(fig)
    axes = fig.subplots(rows, 1, sharex=True, squeeze=False)[:, 0]
    fig.suptitle(title)
    for ax in axes:
        ax.grid(True, alpha=0.3)
    return fig, list(axes)


def hub_figure(
    t: np.ndarray, theta: np.ndarray, rate: np.ndarray, *, title: str = "Hub motion"
) -> Figure:
    """Hub angle [deg] (top) and rate [deg/s] (bottom) against time [s]."""
    fig, (a1, a2) = _figure(2, title)
    a1.plot(t, np.degrees(theta), color="C0")
    a1.axhline(math.degrees(theta[0]), color="0.5", ls=":", lw=1, label="start")
    a1.axhline(math.degrees(theta[-1]), color="0.5", ls="--", lw=1, label="end")
    a1.set_ylabel("hub angle θ [deg]")
    a1.legend(loc="best", fontsize="small")
    a2.plot(t, np.degrees(rate), color="C1")
    a2.set_ylabel("hub rate θ' [deg/s]")
    a2.set_xlabel("time t [s]")
    return fig


def control_figure(
    t: np.ndarray, v: np.ndarray, torque: np.ndarray, *, title: str = "Control"
) -> Figure:
    """The control ``v = theta''`` [rad/s^2] (top) and the motor torque [N m] (bottom)."""
    fig, (a1, a2) = _figure(2, title)
    a1.plot(t, v, color="C2")
    a1.set_ylabel("v = θ'' [rad/s²]")
    a2.plot(t, torque, color="C3")
    a2.set_ylabel("hub torque τ [N m]")
    a2.set_xlabel("time t [s]")
    for ax in (a1, a2):
        ax.axhline(0.0, color="0.5", lw=0.8)
    return fig


def tip_figure(
    t: np.ndarray, tip: np.ndarray, root_moment: np.ndarray, *, title: str = "Beam response"
) -> Figure:
    """Tip deflection [mm] in the rotating frame (top) and root bending moment [N m]."""
    fig, (a1, a2) = _figure(2, title)
    a1.plot(t, 1e3 * tip, color="C4")
    a1.set_ylabel("tip deflection w(l) [mm]")
    a2.plot(t, root_moment, color="C5")
    a2.set_ylabel("root moment EI w''(0) [N m]")
    a2.set_xlabel("time t [s]")
    for ax in (a1, a2):
        ax.axhline(0.0, color="0.5", lw=0.8)
    return fig


def shapes_figure(
    positions: np.ndarray,
    times: np.ndarray,
    deflections: np.ndarray,
    *,
    title: str = "Beam shape in the rotating hub frame",
) -> Figure:
    """Snapshots of the deflection ``w(x, t)`` [mm] along the beam, one curve per time.

    Parameters
    ----------
    positions : ndarray, shape (P,)
        Distance from the clamped end [m].
    times : ndarray, shape (K,)
        Snapshot times [s].
    deflections : ndarray, shape (K, P)
        ``w(positions)`` at each time [m].
    """
    fig = Figure(figsize=FIGSIZE, dpi=DPI, layout="constrained")
    FigureCanvasAgg(fig)
    ax = fig.subplots()
    cmap = matplotlib.colormaps["viridis"]
    span = float(times[-1] - times[0]) or 1.0
    for tk, wk in zip(times, deflections, strict=True):
        color = cmap(0.9 * (tk - times[0]) / span)
        ax.plot(positions, 1e3 * wk, color=color, lw=1.6, label=f"t = {tk:.3g} s")
    ax.legend(loc="best", fontsize="small", ncols=3 if len(times) > 6 else 1)
    ax.axhline(0.0, color="0.3", lw=0.8)
    ax.set_xlabel("distance from the clamped end x [m]")
    ax.set_ylabel("deflection w(x, t) [mm]")
    ax.set_title(title)
    ax.grid(True, alpha=0.3)
    return fig


def save_figure(fig: Figure, path: str | Path) -> Path:
    """Write ``fig`` as PNG to ``path`` atomically (exactly :data:`PIXELS` for our figures)."""
    p = Path(path)
    with atomic_path(p) as tmp:
        fig.savefig(tmp, format="png", dpi=fig.dpi)
    return p


def nice_scale(peak: float, length: float, fraction: float = 0.1) -> float:
    """A round magnification (1, 2 or 5 times a power of ten) showing ``peak`` as about
    ``fraction * length``; 1 if ``peak`` is zero or already large."""
    if not peak > 0 or peak >= fraction * length:
        return 1.0
    raw = fraction * length / peak
    e = math.floor(math.log10(raw))
    m = raw / 10**e
    step = 1 if m < 2 else 2 if m < 5 else 5
    return float(step * 10**e)


def save_animation(
    path: str | Path,
    times: np.ndarray,
    theta: np.ndarray,
    positions: np.ndarray,
    deflections: np.ndarray,
    *,
    offset: float,
    title: str = "",
    fps: int = 20,
    progress: Callable[[int, int], None] | None = None,
) -> Path:
    """Write an animated GIF of the beam (PillowWriter): inertial top view and hub frame.

    Left, the hub and the beam seen from above in the inertial frame, rotated by
    ``theta(t)`` with the deflection magnified; right, the deflection ``w(x, t)`` [mm] in the
    rotating hub frame, with the envelope of the whole maneuver in grey.

    Parameters
    ----------
    path : str or Path
        The ``.gif`` to write (atomically).
    times : ndarray, shape (K,)
        Frame times [s].
    theta : ndarray, shape (K,)
        Hub angle at each frame [rad].
    positions : ndarray, shape (P,)
        Distance from the clamped end [m].
    deflections : ndarray, shape (K, P)
        Deflection at each frame [m].
    offset : float
        Distance from the axis to the clamped end [m].
    progress : callable, optional
        ``progress(frame, total)`` after each frame.
    """
    length = float(positions[-1])
    w_mm = 1e3 * deflections
    peak = float(np.max(np.abs(deflections)))
    scale = nice_scale(peak, length)
    fig = Figure(figsize=_ANIM_SIZE, dpi=_ANIM_DPI, layout="constrained")
    FigureCanvasAgg(fig)
    left, right = fig.subplots(1, 2, width_ratios=(1, 1.4))
    reach = offset + length
    hub_r = max(offset, 0.08 * reach)
    r = reach * 1.1
    left.set(xlim=(-r, r), ylim=(-r, r), aspect="equal", xlabel="x [m]", ylabel="y [m]")
    left.set_title(f"inertial frame (deflection x{scale:g})", fontsize="medium")
    left.grid(True, alpha=0.3)
    hub = matplotlib.patches.Circle((0, 0), hub_r, fc="0.75", ec="0.3")
    left.add_patch(hub)
    (spoke,) = left.plot([], [], color="0.3", lw=1)
    (arm,) = left.plot([], [], color="C0", lw=2.5)
    (target,) = left.plot(
        [0, reach * math.cos(theta[-1])], [0, reach * math.sin(theta[-1])], "k--", lw=0.8
    )
    lim = 1.15 * max(float(np.max(np.abs(w_mm))), 1e-9)
    right.set(xlim=(0, length), ylim=(-lim, lim), xlabel="distance from the clamp x [m]")
    right.set_ylabel("deflection w [mm]")
    right.set_title("rotating hub frame", fontsize="medium")
    right.grid(True, alpha=0.3)
    right.fill_between(
        positions,
        w_mm.min(axis=0),
        w_mm.max(axis=0),
        color="0.85",
        label="range over the maneuver",
    )
    right.legend(loc="lower left", fontsize="small")
    right.axhline(0.0, color="0.3", lw=0.8)
    (shape,) = right.plot([], [], color="C0", lw=2)
    label = right.text(0.02, 0.95, "", transform=right.transAxes, va="top")
    if title:
        fig.suptitle(title)
    s = offset + positions
    u = np.linspace(0.0, 1.0, 2)

    def draw(k: int):
        c, sn = math.cos(theta[k]), math.sin(theta[k])
        wk = scale * deflections[k]
        arm.set_data(c * s - sn * wk, sn * s + c * wk)
        spoke.set_data(u * offset * c, u * offset * sn)
        shape.set_data(positions, w_mm[k])
        label.set_text(f"t = {times[k]:.2f} s   θ = {math.degrees(theta[k]):.1f}°")
        return arm, spoke, shape, label, target

    draw(0)
    fig.canvas.draw()  # lay out once, then freeze the layout: the frames only move lines
    fig.set_layout_engine("none")
    anim = FuncAnimation(fig, draw, frames=len(times), blit=False)
    p = Path(path)
    with atomic_path(p) as tmp:
        anim.save(
            str(tmp),
            writer=PillowWriter(fps=fps),
            dpi=_ANIM_DPI,
            progress_callback=progress,
        )
    return p


def tracking_figure(
    t: np.ndarray,
    closed: np.ndarray,
    opened: np.ndarray,
    *,
    t1: float,
    band: float,
    ylabel: str,
    title: str = "Tracking",
) -> Figure:
    """A tracked quantity [mm] with feedback (top) and without it (bottom): the settling band
    ``+-band`` after ``t1`` and the end of the plan marked."""
    fig, (a1, a2) = _figure(2, title)
    for ax, y, label, color in (
        (a1, closed, "with feedback", "C0"),
        (a2, opened, "feedforward only", "C3"),
    ):
        ax.plot(t, 1e3 * y, color=color, label=label)
        ax.axvline(t1, color="0.5", ls=":", lw=1)
        ax.axhspan(-1e3 * band, 1e3 * band, color="C2", alpha=0.15, lw=0)
        ax.set_ylabel(ylabel)
        ax.legend(loc="best", fontsize="small")
    a2.set_xlabel("time t [s]")
    return fig
