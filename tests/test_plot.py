"""Figures: non-empty PNGs of the promised pixel size, the GIF, the magnification rule."""

from __future__ import annotations

import struct

import numpy as np
import pytest
from PIL import Image

from hubbeam import plot


def png_size(path) -> tuple[int, int]:
    """Width and height from the IHDR chunk of a PNG file."""
    data = path.read_bytes()
    assert data[:8] == b"\x89PNG\r\n\x1a\n", "not a PNG"
    assert data[12:16] == b"IHDR"
    return struct.unpack(">II", data[16:24])


@pytest.fixture
def series():
    t = np.linspace(0.0, 2.0, 201)
    s = t / 2
    theta = np.pi / 2 * s**3 * (10 - 15 * s + 6 * s**2)
    return t, theta, np.gradient(theta, t)


def figures(series):
    t, theta, rate = series
    pos = np.linspace(0.0, 1.0, 31)
    times = np.linspace(0.0, 2.0, 9)
    shapes = np.array([1e-2 * np.sin(3 * tk) * pos**2 for tk in times])
    return {
        "hub": plot.hub_figure(t, theta, rate),
        "control": plot.control_figure(t, np.sin(t), np.cos(t)),
        "tip": plot.tip_figure(t, 1e-3 * np.sin(5 * t), np.cos(5 * t)),
        "shapes": plot.shapes_figure(pos, times, shapes),
    }


def test_figures_are_pngs_of_the_promised_size(tmp_path, series):
    for name, fig in figures(series).items():
        p = plot.save_figure(fig, tmp_path / f"{name}.png")
        assert p.stat().st_size > 10_000, name  # axes, labels and curves, not a blank page
        assert png_size(p) == plot.PIXELS == (800, 500), name
        with Image.open(p) as im:  # really decodable, and not one flat colour
            assert len(im.convert("L").getcolors(maxcolors=1 << 16) or range(300)) > 20
    assert sorted(q.name for q in tmp_path.iterdir()) == [
        "control.png",
        "hub.png",
        "shapes.png",
        "tip.png",
    ]


def test_figures_have_labelled_axes(series):
    for name, fig in figures(series).items():
        for ax in fig.axes:
            assert ax.get_ylabel(), name
            assert "[" in ax.get_ylabel(), f"{name}: no unit in {ax.get_ylabel()!r}"
        assert "[s]" in fig.axes[-1].get_xlabel() or "[m]" in fig.axes[-1].get_xlabel()


def test_animation_gif(tmp_path):
    times = np.linspace(0.0, 1.0, 5)
    pos = np.linspace(0.0, 1.0, 21)
    defl = np.array([1e-3 * np.sin(tk) * pos**2 for tk in times])
    calls = []
    p = plot.save_animation(
        tmp_path / "beam.gif",
        times,
        times * 0.5,
        pos,
        defl,
        offset=0.04,
        progress=lambda i, n: calls.append((i, n)),
    )
    assert p.read_bytes()[:6] == b"GIF89a"
    with Image.open(p) as im:
        assert im.size == plot.ANIMATION_PIXELS
        assert im.n_frames == 5
    assert calls[-1] == (4, 5)
    assert [q.name for q in tmp_path.iterdir()] == ["beam.gif"]


@pytest.mark.parametrize(
    ("peak", "expected"),
    [(0.0, 1.0), (0.5, 1.0), (0.01, 10.0), (0.02, 5.0), (0.03, 2.0), (1e-4, 1000.0)],
)
def test_nice_scale(peak, expected):
    assert plot.nice_scale(peak, 1.0) == expected
