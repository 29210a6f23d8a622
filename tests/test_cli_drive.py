"""The drive commands of the CLI (export, track), the free-hub frequencies in ``modes`` and
the slew summary, --time-step, and the mistakes of issue 13 each ending with a clear message
(the checks run before any heavy work)."""

from __future__ import annotations

import csv
import json
import math
import os
import subprocess
import sys

import numpy as np
import pytest

from hubbeam import cli
from hubbeam.beam import lab_arm
from hubbeam.model import HubBeam

LAB = """name = "{name}"
length = {length}
E = {E}
density = {density}
width = {width}
thickness = {thickness}
offset = 0.04
hub_inertia = 0.1
"""


def call(*args: str) -> int:
    try:
        return cli.main(list(args))
    except SystemExit as exc:
        return int(exc.code)


def beam_file(tmp_path, **changes):
    values = {
        "name": "arm",
        "length": 1.0,
        "E": 69e9,
        "density": 2700.0,
        "width": 0.05,
        "thickness": 0.004,
    }
    values.update(changes)
    path = tmp_path / f"{values['name']}.toml"
    path.write_text(LAB.format(**values))
    return path


@pytest.fixture(scope="module")
def slew_dir(tmp_path_factory):
    out = tmp_path_factory.mktemp("slew") / "out"
    # the paper's polynomial: its 60-mode residual (7.7e-17 m at the tip) leaves the export's
    # own error visible (the optimal default trades 1e-10 J of spillover for less torque)
    assert call("slew", "--modes", "4", "--trajectory", "paper", "--out", str(out)) == 0
    return out


def test_modes_prints_both_sets_named(capsys):
    assert call("modes", "-n", "3") == 0
    out = capsys.readouterr().out
    assert "hub locked" in out and "free hub" in out
    rows = [line.split() for line in out.splitlines() if line[:4].strip().isdigit()]
    free = HubBeam(lab_arm(), 60).free_hub_frequencies(3) / (2 * math.pi)
    np.testing.assert_allclose([float(r[5]) for r in rows], free, rtol=1e-6)
    assert float(rows[0][3]) == pytest.approx(3.2665, abs=1e-4)
    assert float(rows[0][5]) == pytest.approx(5.4592, abs=1e-4)


def test_slew_summary_names_both_sets(slew_dir, capsys, tmp_path):
    assert call("slew", "--modes", "2", "--out", str(tmp_path / "s")) == 0
    out = capsys.readouterr().out
    assert "(hub locked)" in out and "free-hub frequencies  5.459" in out


@pytest.mark.parametrize("fmt", ["csv", "json", "mat", "ros2"])
def test_export_writes_each_format(slew_dir, fmt, capsys):
    assert call("export", str(slew_dir / "maneuver.json"), "--rate", "500", "--format", fmt) == 0
    out = capsys.readouterr().out
    suffix = cli.EXPORT_SUFFIX[fmt]
    path = slew_dir / f"drive-500hz.{suffix}"
    assert path.exists() and str(path) in out
    assert "J left" in out
    if fmt == "csv":
        with open(path, newline="") as fh:
            rows = list(csv.reader(fh))
        assert rows[0][:5] == ["t", "theta", "theta_dot", "v", "torque"]
        assert "root_strain" in rows[0]  # the lab arm's section is known
        assert len(rows) == 1 + 1001
    # never overwritten without --force
    assert call("export", str(slew_dir / "maneuver.json"), "--rate", "500", "--format", fmt) == 2
    assert "--force" in capsys.readouterr().err


def test_export_replay_figure_matches_the_documented_bound(slew_dir, capsys):
    assert call("export", str(slew_dir), "--rate", "1000", "--out", str(slew_dir / "x.csv")) == 0
    out = capsys.readouterr().out
    energy = float(out.split("replayed (zoh)")[1].split("J left")[0])
    assert energy <= 3e-22  # docs/drive.md, 1 kHz


def test_export_skips_a_replay_too_large_to_keep(slew_dir, capsys, monkeypatch):
    """The replay was gated on steps alone: with 80 modes (a 100-mode replay) and 1e6 steps
    ``simulate_torque`` refused it after the file had been written, and export failed."""
    import hubbeam.torquesim as torquesim

    monkeypatch.setattr(torquesim, "MAX_VALUES", 1000)
    out = slew_dir / "big.csv"
    assert call("export", str(slew_dir), "--rate", "1000", "--out", str(out)) == 0
    printed = capsys.readouterr().out
    assert "replay check skipped: 2001 steps of the 60-mode model" in printed
    assert out.exists()


def test_slew_time_step_rounds_up(tmp_path, capsys):
    out = tmp_path / "ts"
    assert (
        call("slew", "--modes", "2", "--time", "1.2345", "--time-step", "0.01", "--out", str(out))
        == 0
    )
    doc = json.loads((out / "maneuver.json").read_text())
    assert doc["maneuver"]["t1"] - doc["maneuver"]["t0"] == pytest.approx(1.24, abs=1e-12)


def test_track_writes_report_and_figures(tmp_path, capsys):
    out = tmp_path / "tr"
    args = ("track", "--truth-modes", "12", "--stiffness", "1.1", "--out", str(out))
    assert call(*args) == 0
    text = capsys.readouterr().out
    assert "tip settles" in text and "without" in text and "loop margins" in text
    doc = json.loads((out / "track.json").read_text())
    assert doc["results"]["settled"] is True
    for name in ("tip_error.png", "tip_deflection.png"):
        assert (out / name).stat().st_size > 1000
    assert call(*args) == 2  # the directory exists
    assert call(*args, "--force") == 0  # its own earlier output is replaced (it was refused)
    (out / "tip_error.png").write_bytes(b"my annotated figure")
    assert call(*args, "--force") == 2  # not once the user changed a file in it
    assert (out / "tip_error.png").read_bytes() == b"my annotated figure"


def test_track_on_the_nonlinear_truth(tmp_path, capsys):
    out = tmp_path / "nl"
    args = ("track", "--nonlinear", "--truth-modes", "6", "--out", str(out))
    assert call(*args) == 0
    text = capsys.readouterr().out
    assert "6-mode nonlinear truth" in text
    doc = json.loads((out / "track.json").read_text())
    assert doc["truth"]["nonlinear"] is True and doc["truth"]["modes"] == 6
    assert doc["results"]["settled"] is True
    # the feedforward alone on the nonlinear truth: the hub misses (4e-5 rad, 4e-5 m at the
    # tip), where on the linear truth it leaves less than 1e-9 m
    assert 1e-5 <= doc["results"]["open_loop_peak_tip_error_after"] <= 1e-4
    assert call("track", "--nonlinear", "--linear-truth", "--out", str(tmp_path / "x")) == 2


def _run(*args, cwd):
    env = {**os.environ, "MPLBACKEND": "Agg"}
    return subprocess.run(
        [sys.executable, "-m", "hubbeam", *args],
        cwd=cwd,
        capture_output=True,
        text=True,
        env=env,
        timeout=120,
    )


@pytest.mark.parametrize(
    ("changes", "words"),
    [
        ({"width": 50, "thickness": 4}, "millimetres"),
        ({"E": 69}, "GPa"),
        ({"E": 69000}, "MPa"),
        ({"density": 2.7}, "g/cm^3"),
        ({"length": 1000, "width": 50, "thickness": 4}, "millimetres"),
        ({"thickness": 0.4}, "slender"),
    ],
)
def test_unit_mistakes_are_named_at_once(tmp_path, changes, words):
    path = beam_file(tmp_path, **changes)
    proc = _run("slew", "--beam", str(path), "--out", "o", cwd=tmp_path)
    assert proc.returncode == 2
    assert words in proc.stderr and "Traceback" not in proc.stderr
    assert not (tmp_path / "o").exists()


def test_direct_form_off_by_orders_of_magnitude(tmp_path):
    path = tmp_path / "d.toml"
    path.write_text("length = 1.0\nEI = 1.84e7\nrho = 0.54\nhub_inertia = 0.1\n")  # N mm^2
    proc = _run("modes", "--beam", str(path), cwd=tmp_path)
    assert proc.returncode == 2 and "orders of magnitude" in proc.stderr


def test_tiny_torque_limit_is_refused_at_once(tmp_path):
    proc = _run("slew", "--max-torque", "1e-6", "--out", "o", cwd=tmp_path)
    assert proc.returncode == 2 and "max" in proc.stderr
    assert not (tmp_path / "o").exists()


def test_too_fast_slew_warns_beyond_small_deflections(tmp_path):
    proc = _run("slew", "--modes", "1", "--time", "0.25", "--out", "o", cwd=tmp_path)
    assert "warning" in proc.stderr and "small-deflection" in proc.stderr


def test_long_slew_finishes(tmp_path):
    """The 300 s slew of issue 13 (its 60-mode spillover check is closed form now)."""
    proc = _run("slew", "--time", "300", "--out", "o", cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    assert "left in modes 5-60" in proc.stdout
