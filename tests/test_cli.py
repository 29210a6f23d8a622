"""The command line, run as ``python -m hubbeam`` in a subprocess, against the library."""

from __future__ import annotations

import csv
import importlib
import io
import json
import math
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from hubbeam import cli
from hubbeam.beam import lab_arm
from hubbeam.beamfile import example_path, load_beam
from hubbeam.errors import PrecisionError
from hubbeam.io import check_output_directory, read_maneuver, read_trajectory
from hubbeam.model import HubBeam
from hubbeam.optimal import Optimal
from hubbeam.simulate import simulate
from hubbeam.steer import rest_to_rest

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"
PNGS = ("hub.png", "control.png", "tip.png", "shapes.png")


def run(*args: str, cwd: Path) -> subprocess.CompletedProcess:
    env = {**os.environ, "MPLBACKEND": "Agg"}
    return subprocess.run(
        [sys.executable, "-m", "hubbeam", *args],
        cwd=cwd,
        capture_output=True,
        text=True,
        env=env,
        timeout=300,
    )


def call(*args: str) -> int:
    """Run ``hubbeam`` in this process (fast); argparse's exit becomes the return code."""
    try:
        return cli.main(list(args))
    except SystemExit as exc:
        return int(exc.code)


def png_size(path: Path) -> tuple[int, int]:
    data = path.read_bytes()
    assert data[:8] == b"\x89PNG\r\n\x1a\n"
    return int.from_bytes(data[16:20], "big"), int.from_bytes(data[20:24], "big")


def relative_error(model, maneuver) -> float:
    """A fresh, independent verification of a maneuver (as steer defines it)."""
    sim = simulate(model, maneuver.control, maneuver.x0, (maneuver.t0, maneuver.t1))
    scale = max(np.linalg.norm(maneuver.x0), np.linalg.norm(maneuver.x1))
    return float(np.linalg.norm(sim.x_final - maneuver.x1) / scale)


def same_order(a: float, b: float, floor: float = 1e-13) -> bool:
    """Two error measurements agree within a factor 10 (both at round-off counts as equal)."""
    return max(a, floor) <= 10 * max(b, floor) and max(b, floor) <= 10 * max(a, floor)


# -- slew ---------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def slew(tmp_path_factory):
    cwd = tmp_path_factory.mktemp("slew")
    proc = run("slew", "--modes", "2", "--angle", "60", "--time", "1.5", cwd=cwd)
    return proc, cwd / "hubbeam-out" / "lab-arm"


@pytest.fixture(scope="module")
def library():
    """The default slew's plan through the library: the CLI's default family (optimal,
    least peak torque, the band of --robust only reported)."""
    family = Optimal(objective=cli.DEFAULT_OBJECTIVE, robust=cli.DEFAULT_ROBUST / 100)
    return rest_to_rest(HubBeam(lab_arm(), 2), math.radians(60), 1.5, trajectory=family)


def test_slew_succeeds_quietly(slew):
    proc, out = slew
    assert proc.returncode == 0, proc.stderr
    assert proc.stderr == ""  # no progress bar in a pipe, no warnings
    text = proc.stdout
    for words in (
        "modal frequencies",
        "Hz",
        "peak hub torque",
        "N m",
        "peak root moment",
        "peak tip deflection",
        "control energy",
        "terminal error",
        "precision",
        "worst over +-10%",
    ):
        assert words in text
    assert len(text.splitlines()) <= 13
    assert sorted(p.name for p in out.iterdir()) == sorted(
        ["maneuver.json", "trajectory.csv", "beam.toml", "checksums.sha256", *PNGS]
    )
    assert not [p for p in out.parent.iterdir() if p.name.startswith(".")]  # no temp dirs


def test_slew_json_agrees_with_a_fresh_verification(slew, library):
    _, out = slew
    doc = json.loads((out / "maneuver.json").read_text())
    assert doc["schema"] == "hubbeam.maneuver" and doc["schema_version"] == 1
    assert doc["command"] == "slew"
    assert doc["inputs"]["angle_deg"] == 60.0 and doc["inputs"]["time"] == 1.5
    assert doc["beam"]["name"] == "lab-arm" and doc["beam"]["EI"] == lab_arm().EI
    model = HubBeam(lab_arm(), 2)
    np.testing.assert_array_equal(doc["modal"]["omega"], model.omega)
    np.testing.assert_array_equal(doc["modal"]["coupling"], model.b)
    assert doc["maneuver"]["end"]["theta"] == pytest.approx(math.radians(60), abs=0)
    ver = doc["verification"]
    assert ver["terminal_error"] <= ver["rtol"] == 1e-9
    m = library
    assert doc["maneuver"]["trajectory"] == m.trajectory.name
    fresh = relative_error(model, m)
    assert same_order(ver["terminal_error"], fresh), (ver["terminal_error"], fresh)
    assert doc["results"]["control_energy"] == pytest.approx(m.control_energy, rel=1e-12)
    assert doc["results"]["peak_control"] == pytest.approx(m.peak_control, rel=1e-12)
    # the summary printed what the file holds
    stdout = slew[0].stdout
    assert f"{ver['terminal_error']:.2e}" in stdout
    assert f"{doc['results']['peak_torque']:.4g} N m" in stdout


def test_slew_csv_equals_the_library(slew, library):
    _, out = slew
    with (out / "trajectory.csv").open() as fh:
        rows = list(csv.reader(fh))
    header = rows[0]
    assert header == [
        "t",
        "v",
        "torque",
        "theta",
        "theta_dot",
        "tip_deflection",
        "root_moment",
        "q_1",
        "q_2",
        "qdot_1",
        "qdot_2",
    ]
    data = np.array(rows[1:], dtype=float)
    t = data[:, 0]
    assert t[0] == 0.0 and t[-1] == 1.5 and np.all(np.diff(t) > 0)
    model = HubBeam(lab_arm(), 2)
    m = library
    x = m.state(t)
    theta, rate, q, qdot = model.physical(x)
    expected = np.column_stack(
        [
            t,
            m.control(t),
            m.torque(t),
            theta,
            rate,
            m.tip_deflection(t),
            m.root_moment(t),
            q.T,
            qdot.T,
        ]
    )
    np.testing.assert_allclose(data, expected, rtol=1e-12, atol=1e-15)
    # the planned states in the file obey (2.1): simulate the control to the same times
    sim = simulate(model, m.control, m.x0, (m.t0, m.t1), times=t[::50])
    np.testing.assert_allclose(x[:, ::50], sim.x, rtol=0, atol=1e-9 * np.abs(x).max())
    # peaks in the JSON are those of the file
    doc = json.loads((out / "maneuver.json").read_text())
    assert doc["results"]["peak_torque"] == np.abs(data[:, 2]).max()
    assert doc["results"]["peak_tip_deflection"] == np.abs(data[:, 5]).max()
    assert doc["results"]["peak_root_moment"] == np.abs(data[:, 6]).max()
    assert doc["results"]["samples"] == len(t)
    back = read_trajectory(out / "trajectory.csv")
    np.testing.assert_array_equal(back.table(), data)


def test_slew_figures_are_pngs_of_the_promised_size(slew):
    _, out = slew
    for name in PNGS:
        p = out / name
        assert p.stat().st_size > 10_000, name
        assert png_size(p) == (800, 500), name


def test_slew_reads_back(slew, library):
    _, out = slew
    rec = read_maneuver(out / "maneuver.json")
    assert rec.beam == lab_arm() and rec.model.n_modes == 2
    assert (rec.t0, rec.t1) == (0.0, 1.5)
    m = rec.replan()
    assert m.trajectory.name == rec.trajectory
    t = np.linspace(0, 1.5, 7)
    np.testing.assert_array_equal(m.control(t), library.control(t))
    assert load_beam(out / "beam.toml") == lab_arm()


def test_existing_output_needs_force(tmp_path):
    out = tmp_path / "o"
    out.mkdir()
    (out / "mine.txt").write_text("keep")
    proc = run("slew", "--modes", "1", "--out", str(out), cwd=tmp_path)
    assert proc.returncode == 2
    assert "exists" in proc.stderr and "--force" in proc.stderr
    assert "Traceback" not in proc.stderr and proc.stdout == ""
    assert [p.name for p in out.iterdir()] == ["mine.txt"]
    # --force replaces previous outputs only, never a directory of something else
    assert call("slew", "--modes", "1", "--out", str(out), "--force") == 2
    assert [p.name for p in out.iterdir()] == ["mine.txt"]
    (out / "mine.txt").unlink()
    assert call("slew", "--modes", "1", "--out", str(out)) == 2  # empty, but exists
    assert call("slew", "--modes", "1", "--out", str(out), "--force") == 0
    first = (out / "maneuver.json").read_text()
    assert call("slew", "--modes", "2", "--out", str(out), "--force") == 0
    assert (out / "maneuver.json").read_text() != first
    assert sorted(p.name for p in tmp_path.iterdir()) == ["o"]


def test_slew_with_beam_file_and_animation(tmp_path, monkeypatch, capsys):
    monkeypatch.setattr(cli, "ANIMATION_FRAMES", 6)  # the real 60 frames take ~15 s here
    monkeypatch.chdir(tmp_path)
    beam = tmp_path / "short.toml"
    beam.write_text(
        'name = "short"\nlength = 0.5\nEI = 10.0\nrho = 0.4\noffset = 0.1\nhub_inertia = 0.05\n'
    )
    assert call("slew", "--beam", str(beam), "--modes", "1", "--animate") == 0
    assert "beam.gif" in capsys.readouterr().out
    out = tmp_path / "hubbeam-out" / "short"
    gif = (out / "beam.gif").read_bytes()
    assert gif[:6] == b"GIF89a" and len(gif) > 10_000
    size = int.from_bytes(gif[6:8], "little"), int.from_bytes(gif[8:10], "little")
    assert size == (720, 320)
    doc = json.loads((out / "maneuver.json").read_text())
    assert doc["beam"]["length"] == 0.5 and doc["files"]["animation"] == "beam.gif"
    assert doc["inputs"]["beam_file"] == str(beam)
    for name in PNGS:
        assert png_size(out / name) == (800, 500)


# -- steer --------------------------------------------------------------------------------


def test_steer_vibrating_start_to_rest(tmp_path):
    start, end = EXAMPLES / "vibrating_start.json", EXAMPLES / "rest_at_45deg.json"
    proc = run(
        "steer", "--from", str(start), "--to", str(end), "--t0", "0.5", "--time", "1.5",
        "--modes", "2", "--out", "o", cwd=tmp_path,
    )  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    assert proc.stderr == ""
    doc = json.loads((tmp_path / "o" / "maneuver.json").read_text())
    assert doc["command"] == "steer"
    assert (doc["maneuver"]["t0"], doc["maneuver"]["t1"]) == (0.5, 2.0)
    given = json.loads(start.read_text())
    np.testing.assert_array_equal(doc["maneuver"]["start"]["q"], given["q"])
    np.testing.assert_array_equal(doc["maneuver"]["start"]["qdot"], given["qdot"])
    assert doc["maneuver"]["end"]["theta_deg"] == pytest.approx(45.0, rel=1e-15)
    rec = read_maneuver(tmp_path / "o")
    fresh = relative_error(rec.model, rec.replan())
    assert same_order(doc["verification"]["terminal_error"], fresh)
    for name in PNGS:
        assert png_size(tmp_path / "o" / name) == (800, 500)


def test_steer_profile_to_moving_end(tmp_path):
    start, end = EXAMPLES / "bent_start.json", EXAMPLES / "moving_end.json"
    proc = run(
        "steer", "--from", str(start), "--to", str(end), "--t1", "2", "--modes", "3",
        "--out", "o", cwd=tmp_path,
    )  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    doc = json.loads((tmp_path / "o" / "maneuver.json").read_text())
    model = HubBeam(lab_arm(), 3)
    prof = json.loads(start.read_text())["profile"]
    q, _ = model.project(prof["positions"], prof["deflection"], prof["rate"])
    np.testing.assert_allclose(doc["maneuver"]["start"]["q"], q, rtol=1e-15)
    assert doc["maneuver"]["end"]["rate"] == pytest.approx(math.radians(30), rel=1e-15)
    data = read_trajectory(tmp_path / "o" / "trajectory.csv")
    assert data.theta_dot[-1] == pytest.approx(math.radians(30), rel=1e-8)
    assert doc["verification"]["terminal_error"] <= 1e-9


@pytest.mark.parametrize(
    ("extra", "words"),
    [
        (["--t0", "1", "--t1", "1"], "--t1"),
        (["--modes", "1"], "'q' has 2 modal values but the model has 1 modes"),
    ],
)
def test_steer_bad_input(tmp_path, monkeypatch, capsys, extra, words):
    monkeypatch.chdir(tmp_path)
    start, end = EXAMPLES / "vibrating_start.json", EXAMPLES / "rest_at_45deg.json"
    assert call("steer", "--from", str(start), "--to", str(end), *extra) == 2
    err = capsys.readouterr().err
    assert words in err and "Traceback" not in err
    assert not (tmp_path / "hubbeam-out").exists()


def test_steer_missing_state_file(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    assert call("steer", "--from", "nope.json", "--to", "nope.json") == 2
    assert "nope.json: file not found" in capsys.readouterr().err


# -- modes --------------------------------------------------------------------------------


def test_modes_table(tmp_path):
    proc = run("modes", "-n", "3", "--beam", str(example_path()), cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    rows = [line.split() for line in proc.stdout.splitlines() if line[:4].strip().isdigit()]
    m = lab_arm().modes(3)
    assert [int(r[0]) for r in rows] == [1, 2, 3]
    np.testing.assert_allclose([float(r[1]) for r in rows], m.roots, rtol=1e-14)
    np.testing.assert_allclose([float(r[2]) for r in rows], m.frequencies, rtol=1e-7)
    np.testing.assert_allclose([float(r[3]) for r in rows], m.frequencies_hz, rtol=1e-6)
    np.testing.assert_allclose([float(r[4]) for r in rows], m.coupling, rtol=1e-6)
    assert "rad/s" in proc.stdout and "Hz" in proc.stdout


def test_closed_pipe_ends_quietly(tmp_path):
    """``hubbeam modes | head -1`` printed "hubbeam: error: : Broken pipe" and exited 2."""
    proc = subprocess.Popen(
        [sys.executable, "-m", "hubbeam", "modes", "-n", "3000"],
        cwd=tmp_path,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
    )
    proc.stdout.readline()
    proc.stdout.close()  # the reader goes away, as head does
    err = proc.stderr.read().decode()
    assert proc.wait(timeout=120) == 141
    assert err == ""


def test_modes_default_is_six_modes_of_the_lab_arm(capsys):
    assert call("modes") == 0
    out = capsys.readouterr().out
    assert "lab-arm" in out
    assert sum(line[:4].strip().isdigit() for line in out.splitlines()) == 6


# -- bad input: exit code 2, a message naming the problem, no traceback --------------------

GOOD = 'name = "b"\nlength = 1.0\nEI = 10.0\nrho = 0.5\nhub_inertia = 0.1\n'


@pytest.mark.parametrize(
    ("text", "words"),
    [
        (GOOD.replace("EI = 10.0\n", ""), "missing key 'EI'"),
        (GOOD.replace("rho = 0.5", "rho = -0.5"), "'rho' must be positive"),
        (GOOD + "colour = 3\n", "unknown key 'colour'"),
        (GOOD.replace("= 1.0", "= one"), "invalid TOML"),
    ],
)
@pytest.mark.parametrize("command", ["slew", "modes"])
def test_bad_beam_file(tmp_path, monkeypatch, capsys, text, words, command):
    monkeypatch.chdir(tmp_path)
    p = tmp_path / "bad.toml"
    p.write_text(text)
    assert call(command, "--beam", str(p)) == 2
    err = capsys.readouterr().err
    assert str(p) in err and words in err
    assert err.startswith("hubbeam: error:") and "Traceback" not in err
    assert not (tmp_path / "hubbeam-out").exists()


def test_bad_beam_file_in_a_subprocess(tmp_path):
    p = tmp_path / "bad.toml"
    p.write_text(GOOD.replace("rho = 0.5", "rho = -0.5"))
    proc = run("slew", "--beam", str(p), cwd=tmp_path)
    assert proc.returncode == 2 and proc.stdout == ""
    assert proc.stderr == f"hubbeam: error: {p}: 'rho' must be positive [kg/m], got -0.5\n"


@pytest.mark.parametrize(
    "args",
    [
        ["slew", "--time", "-1"],
        ["slew", "--time", "0"],
        ["slew", "--angle", "abc"],
        ["slew", "--angle", "nan"],
        ["slew", "--modes", "0"],
        ["slew", "--beam", "missing.toml"],
        ["modes", "-n", "0"],
        ["steer", "--from", "a.json"],
        ["steer", "--from", "a.json", "--to", "b.json", "--time", "1", "--t1", "2"],
        ["slew", "--rtol", "0"],
        ["slew", "--rtol", "1.5"],
        ["slew", "--trajectory", "gevrey"],
        ["slew", "--max-torque", "1", "--time", "2"],
        ["slew", "--max-torque", "-1"],
        ["nonsense"],
        [],
    ],
)
def test_bad_usage_exits_2(tmp_path, monkeypatch, capsys, args):
    monkeypatch.chdir(tmp_path)
    assert call(*args) == 2
    err = capsys.readouterr().err
    assert err and "Traceback" not in err
    assert list(tmp_path.iterdir()) == []


def test_too_many_modes_names_the_option(tmp_path, monkeypatch, capsys):
    """--modes 100000 named the spillover check's truth modes (100020), not --modes."""
    monkeypatch.chdir(tmp_path)
    assert call("slew", "--modes", "100000") == 2
    assert "argument --modes: must be at most 99980" in capsys.readouterr().err


@pytest.mark.parametrize(
    ("args", "words"),
    [
        (["--angle", "1e-300"], "--angle 1e-300 deg is beyond what float64 can steer"),
        (["--angle", "1e300"], "--angle 1e+300 deg is beyond what float64 can steer"),
        (["--time", "1e-9"], "--time = 1e-09 s is too short"),
    ],
)
def test_slew_numbers_no_plan_takes_name_the_option(tmp_path, monkeypatch, capsys, args, words):
    """They named the library's x0 and x1 or t1 - t0; --angle 1e300 failed inside the
    convex program ("Problem data contains NaN or Inf")."""
    monkeypatch.chdir(tmp_path)
    assert call("slew", "--modes", "2", *args) == 2
    err = capsys.readouterr().err
    assert words in err and "Traceback" not in err
    assert list(tmp_path.iterdir()) == []


def test_unreachable_limit_is_refused_with_the_bound_that_shows_it(tmp_path, monkeypatch, capsys):
    """The budget check came first and named no bound (only raising --max-seconds showed
    "even the rigid body needs ...")."""
    monkeypatch.chdir(tmp_path)
    assert call("slew", "--max-torque", "1e-8") == 2
    err = capsys.readouterr().err
    arm = lab_arm()  # bang-bang time of the whole arm as a rigid body: 2 sqrt(J angle / tau)
    J = arm.hub_inertia + arm.rho * ((arm.offset + arm.length) ** 3 - arm.offset**3) / 3
    least = 2.0 * math.sqrt(J * (math.pi / 2) / 1e-8)
    assert f"a {least:.4g} s maneuver (a lower bound of any slew within --max-torque 1e-08)" in err
    assert "relax the limits, or raise --max-seconds" in err
    assert list(tmp_path.iterdir()) == []


def test_out_below_a_file_names_the_file(tmp_path, monkeypatch, capsys):
    """--out f1/sub with f1 a file said only "f1: File exists"."""
    monkeypatch.chdir(tmp_path)
    (tmp_path / "f1").write_text("mine")
    assert call("slew", "--modes", "1", "--out", "f1/sub/x") == 2
    assert "f1 is not a directory: f1/sub/x cannot be created in it" in capsys.readouterr().err
    assert (tmp_path / "f1").read_text() == "mine"


def test_beam_file_with_the_wrong_damping_count_names_the_file(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    p = tmp_path / "damped.toml"
    p.write_text(GOOD + "damping = [0.01, 0.02]\n")
    assert call("slew", "--beam", str(p), "--modes", "3") == 2
    err = capsys.readouterr().err
    assert err.startswith(f"hubbeam: error: {p}: damping gives 2 ratios")
    assert "(--modes 3)" in err
    assert not (tmp_path / "hubbeam-out").exists()


def test_slew_smooth_trajectory(tmp_path, monkeypatch, capsys):
    """--trajectory smooth plans with the free-motion blend and is recorded in the JSON."""
    monkeypatch.chdir(tmp_path)
    assert call("slew", "--modes", "6", "--trajectory", "smooth", "--rtol", "1e-8") == 0
    doc = json.loads((tmp_path / "hubbeam-out/lab-arm/maneuver.json").read_text())
    text = json.dumps(doc)
    assert "free-motion-blend(smooth" in text
    record = read_maneuver(tmp_path / "hubbeam-out/lab-arm")
    again = record.replan()
    assert again.trajectory.name.startswith("free-motion-blend(smooth")
    model = HubBeam(lab_arm(), 6)
    paper = rest_to_rest(model, math.pi / 2, 2.0)
    assert again.peak_control < paper.peak_control  # the point of the option
    assert relative_error(model, again) <= 1e-8


def test_slew_within_a_torque_limit(tmp_path, monkeypatch, capsys):
    """--max-torque finds the duration; the written plan respects the limit (dense check)."""
    monkeypatch.chdir(tmp_path)
    assert call("slew", "--modes", "3", "--max-torque", "1.5") == 0
    record = read_maneuver(tmp_path / "hubbeam-out/lab-arm")
    m = record.replan()
    t = np.linspace(m.t0, m.t1, 20001)
    assert np.max(np.abs(m.torque(t))) <= 1.5 * (1 + 1e-9)
    faster = rest_to_rest(HubBeam(lab_arm(), 3), math.pi / 2, 0.99 * (m.t1 - m.t0))
    assert np.max(np.abs(faster.torque(t * 0.99))) > 1.5
    assert "limits" in record.document["inputs"]


def test_bad_usage_in_a_subprocess(tmp_path):
    proc = run("slew", "--time", "-1", cwd=tmp_path)
    assert proc.returncode == 2
    assert "--time: must be positive" in proc.stderr and "usage:" in proc.stderr


def test_help(tmp_path):
    proc = run("--help", cwd=tmp_path)
    assert proc.returncode == 0
    for command in ("slew", "steer", "modes", "compare"):
        assert command in proc.stdout


def test_compare_is_wired(tmp_path, monkeypatch, capsys):
    assert call("compare", "--help") == 0
    assert "usage: hubbeam compare" in capsys.readouterr().out
    monkeypatch.chdir(tmp_path)
    assert call("compare", "--beam", "nope.toml") == 2
    assert "nope.toml: beam file not found" in capsys.readouterr().err


# -- in process: exit code 1 and the progress bar -----------------------------------------


def test_precision_failure_exits_1(tmp_path, monkeypatch, capsys):
    def fail(*args, **kw):
        raise PrecisionError("the verified terminal error 1e-3 does not meet rtol=1e-9")

    monkeypatch.setattr(importlib.import_module("hubbeam.steer"), "rest_to_rest", fail)
    out = tmp_path / "o"
    assert cli.main(["slew", "--modes", "1", "--out", str(out)]) == 1
    err = capsys.readouterr().err
    assert "does not meet rtol" in err and err.startswith("hubbeam: error:")
    assert not out.exists() and list(tmp_path.iterdir()) == []


class FakeTTY(io.StringIO):
    def isatty(self) -> bool:
        return True


def test_progress_bar_only_on_a_terminal():
    tty = FakeTTY()
    bar = cli.Progress(tty)
    bar(0.5, "planning")
    assert "50%" in tty.getvalue() and "planning" in tty.getvalue()
    assert tty.getvalue().startswith("\r[") and "\n" not in tty.getvalue()
    bar.clear()
    assert tty.getvalue().endswith("\r")
    bar(0.2, "again")
    bar(1.0, "done")  # done: erased, not drawn
    assert "done" not in tty.getvalue() and tty.getvalue().endswith("\r")
    pipe = io.StringIO()
    quiet = cli.Progress(pipe)
    quiet(0.5, "planning")
    quiet.clear()
    assert pipe.getvalue() == ""


def test_progress_bar_drawn_during_slew(tmp_path, monkeypatch, capsys):
    monkeypatch.setattr(sys, "stderr", FakeTTY())
    assert cli.main(["slew", "--modes", "1", "--out", str(tmp_path / "o")]) == 0
    drawn = sys.stderr.getvalue()
    assert "planning" in drawn and "figures" in drawn and drawn.endswith("\r")
    assert "terminal error" in capsys.readouterr().out


def test_force_refuses_the_reported_data_loss(tmp_path):
    # mkdir project; echo '{}' > project/maneuver.json; echo notes > project/notes.txt
    # hubbeam slew --modes 1 --out project --force
    project = tmp_path / "project"
    project.mkdir()
    (project / "maneuver.json").write_text("{}\n")
    (project / "notes.txt").write_text("notes\n")
    proc = run("slew", "--modes", "1", "--out", str(project), "--force", cwd=tmp_path)
    assert proc.returncode == 2, proc.stderr
    assert "not a hubbeam output" in proc.stderr and "Traceback" not in proc.stderr
    assert (project / "notes.txt").read_text() == "notes\n"
    assert (project / "maneuver.json").read_text() == "{}\n"
    # a user's file added to a real earlier output is not deleted either
    out = tmp_path / "out"
    assert call("slew", "--modes", "1", "--out", str(out)) == 0
    (out / "notes.txt").write_text("mine")
    before = sorted(p.name for p in out.iterdir())
    assert call("slew", "--modes", "1", "--out", str(out), "--force") == 2
    assert sorted(p.name for p in out.iterdir()) == before
    (out / "notes.txt").unlink()
    assert call("slew", "--modes", "1", "--out", str(out), "--force") == 0


def _tree(path: Path) -> dict[str, bytes]:
    return {str(p.relative_to(path)): p.read_bytes() for p in sorted(path.rglob("*"))}


@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGINT], ids=["SIGTERM", "SIGINT"])
def test_signal_at_ten_points_leaves_no_partial_output(tmp_path, monkeypatch, sig):
    monkeypatch.setattr(cli, "ANIMATION_FRAMES", 8)
    monkeypatch.chdir(tmp_path)
    out = tmp_path / "o"
    assert call("slew", "--modes", "1", "--out", str(out), "--animate") == 0
    earlier = _tree(out)
    calls = {"n": 0, "at": 0}
    original = cli.Progress.__call__

    def progress(self, fraction, label):
        calls["n"] += 1
        if calls["n"] == calls["at"]:
            os.kill(os.getpid(), sig)
        return original(self, fraction, label)

    monkeypatch.setattr(cli.Progress, "__call__", progress)
    # the stages of one run (planning, sampling, each file and frame) numbered 1..n
    calls.update(n=0, at=-1)
    assert call("slew", "--modes", "2", "--out", str(out), "--animate", "--force") == 0
    stages = calls["n"]
    assert stages >= 10
    new = _tree(out)
    points = np.unique(np.linspace(1, stages, 10).round().astype(int))
    assert points.size == 10
    for at in points:
        calls.update(n=0, at=int(at))
        code = call("slew", "--modes", "1", "--out", str(out), "--animate", "--force")
        assert code == (143 if sig == signal.SIGTERM else 130), at
        assert _tree(out) == new, at  # the earlier output intact
        assert sorted(p.name for p in tmp_path.iterdir()) == ["o"], at  # no leftovers
    assert earlier != new


def test_sigterm_exit_code_of_a_real_process(tmp_path):
    env = {**os.environ, "MPLBACKEND": "Agg"}
    proc = subprocess.Popen(
        [sys.executable, "-m", "hubbeam", "slew", "--modes", "8", "--animate", "--out", "o"],
        cwd=tmp_path,
        env=env,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    time.sleep(3.0)
    proc.send_signal(signal.SIGTERM)
    _, err = proc.communicate(timeout=120)
    if proc.returncode == 0:  # pragma: no cover - a very fast machine finished first
        return
    assert proc.returncode == 143, err
    assert "terminated" in err and "Traceback" not in err
    assert list(tmp_path.iterdir()) == []


# -- maneuver.json read back: the record obeys the command line's own limits -------------


@pytest.mark.parametrize("trajectory", ["paper", "smooth", "robust"])
def test_records_of_every_trajectory_read_back(tmp_path, trajectory):
    out = tmp_path / "o"
    assert call("slew", "--modes", "1", "--trajectory", trajectory, "--out", str(out)) == 0
    rec = read_maneuver(out)
    assert (
        rec.trajectory == json.loads((out / "maneuver.json").read_text())["maneuver"]["trajectory"]
    )
    assert rec.replan().trajectory.name == rec.trajectory


def test_record_beyond_the_modes_the_cli_accepts_is_refused(tmp_path, monkeypatch):
    """read_maneuver asks the parser of ``hubbeam slew`` what ``--modes`` accepts, so a
    bound set there (issue 16, item 5) holds for records too, whatever its value."""
    import argparse

    from hubbeam.io import InputFileError

    out = tmp_path / "o"
    assert call("slew", "--modes", "2", "--out", str(out)) == 0
    read_maneuver(out)
    real = cli.build_parser

    def at_most_one(text):
        if int(text) > 1:
            raise argparse.ArgumentTypeError(f"at most 1, got {text!r}")
        return int(text)

    def bounded_parser(argv=None):
        parser = real(argv)
        for action in parser._actions:
            if isinstance(action, argparse._SubParsersAction):
                action.choices["slew"]._option_string_actions["--modes"].type = at_most_one
        return parser

    monkeypatch.setattr(cli, "build_parser", bounded_parser)
    with pytest.raises(InputFileError, match=r"modal\.n_modes = 2 is beyond what 'hubbeam slew"):
        read_maneuver(out)


def test_robust_band_is_reported_and_recorded(tmp_path, capsys):
    out = tmp_path / "o"
    args = ["--modes", "1", "--robust", "5", "--trajectory", "paper"]
    assert call("slew", *args, "--out", str(out)) == 0
    text = capsys.readouterr().out
    assert "worst over +-5%" in text and "simulated" in text
    res = json.loads((out / "maneuver.json").read_text())["results"]
    sens = res["sensitivity"]
    assert sens["band"] == 0.05 and sens["points"] == cli.SENSITIVITY_POINTS
    assert abs(sens["worst_error"]) <= 0.05
    # the band contains e = 0, where the residual is the spillover check's (another code path)
    assert sens["worst_residual_energy"] >= 0.999 * res["spillover"]["energy"]
    assert read_maneuver(out).trajectory == "minimal-polynomial"


def test_optimal_family_from_the_command_line(tmp_path, capsys):
    paper, best = tmp_path / "paper", tmp_path / "best"
    assert call("slew", "--modes", "1", "--trajectory", "paper", "--out", str(paper)) == 0
    args = ["--trajectory", "optimal", "--objective", "energy", "--smooth", "0"]
    assert call("slew", "--modes", "1", *args, "--out", str(best)) == 0
    rec = read_maneuver(best)
    assert rec.trajectory.startswith("optimal(objective=energy")
    # the paper's polynomial is a member of the smooth=0 family: the optimum is not worse
    e_paper = json.loads((paper / "maneuver.json").read_text())["results"]["control_energy"]
    e_best = rec.results["control_energy"]
    assert e_best <= e_paper * (1 + 1e-9)
    assert rec.replan().trajectory.name == rec.trajectory
    assert (
        call("slew", "--trajectory", "optimal", "--smooth", "99", "--out", str(tmp_path / "x"))
        == 2
    )


def test_two_concurrent_runs_into_one_out(tmp_path):
    # both plan at once into the same new directory: one wins, the other is refused (exit 2)
    # or, with --force, replaces it whole; never a mixed or partial directory
    env = {**os.environ, "MPLBACKEND": "Agg"}
    for force in ([], ["--force"]):
        procs = [
            subprocess.Popen(
                [sys.executable, "-m", "hubbeam", "slew", "--modes", str(n), "--out", "o", *force],
                cwd=tmp_path,
                env=env,
                stdout=subprocess.DEVNULL,
                stderr=subprocess.PIPE,
                text=True,
            )
            for n in (1, 2)
        ]
        codes = sorted(p.wait(timeout=300) for p in procs)
        assert codes in ([0, 0], [0, 2]), codes
        assert sorted(p.name for p in tmp_path.iterdir()) == ["o"]  # no temporaries left
        doc = json.loads((tmp_path / "o" / "maneuver.json").read_text())
        listed = {
            "maneuver.json",
            "trajectory.csv",
            "beam.toml",
            "checksums.sha256",
            *doc["files"]["figures"].values(),
        }
        assert {p.name for p in (tmp_path / "o").iterdir()} == listed
        check_output_directory(tmp_path / "o", force=True)  # every file as its run wrote it
        n = doc["modal"]["n_modes"]
        assert len(read_trajectory(tmp_path / "o" / "trajectory.csv").q) == n  # one run's files


def test_force_ignores_a_record_that_lists_a_users_file(tmp_path):
    # a tampered record listing the user's notes as its animation must not get them deleted
    out = tmp_path / "o"
    assert call("slew", "--modes", "1", "--out", str(out)) == 0
    p = out / "maneuver.json"
    doc = json.loads(p.read_text())
    doc["files"]["animation"] = "notes.txt"
    p.write_text(json.dumps(doc))
    (out / "notes.txt").write_text("notes")
    assert call("slew", "--modes", "1", "--out", str(out), "--force") == 2
    assert (out / "notes.txt").read_text() == "notes"
    # every name the command writes is one the check knows
    from hubbeam.io import OUTPUT_NAMES

    assert {*cli.FIGURES.values(), cli.ANIMATION} <= OUTPUT_NAMES


@pytest.mark.parametrize("delay", [0.15, 0.3, 0.5])
def test_early_ctrl_c_is_quiet(tmp_path, delay):
    # a signal while numpy and the CLI are still being imported: one line, exit 130, no
    # traceback (the entry point installs its handlers before any heavy import)
    env = {**os.environ, "MPLBACKEND": "Agg"}
    proc = subprocess.Popen(
        [sys.executable, "-m", "hubbeam", "slew", "--modes", "2", "--out", "o"],
        cwd=tmp_path,
        env=env,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    time.sleep(delay)
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=120)
    if proc.returncode == 0:  # pragma: no cover - a fast machine had finished
        return
    # 130, or death by the signal itself (-2): a shell reports both as 130; the point is
    # one line and no traceback (CPython re-raises SIGINT at exit in some interleavings)
    assert proc.returncode in (130, -signal.SIGINT), err
    assert "Traceback" not in err and err.count("\n") == 1
    assert sorted(p.name for p in tmp_path.iterdir()) == []


def test_empty_out_is_refused(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    assert call("slew", "--modes", "1", "--out", "") == 2
    assert "--out must name a directory" in capsys.readouterr().err
    assert list(tmp_path.iterdir()) == []


# -- the consistent nonlinear check (docs/theory.md 10.7) ---------------------------------


def test_slew_reports_the_nonlinear_arm(tmp_path, monkeypatch, capsys):
    """The paper's default slew stays inside the thresholds; its record carries the figures
    (the issue's 2.4e-5 m; the optimal default leaves about 10x less)."""
    monkeypatch.chdir(tmp_path)
    assert call("slew", "--trajectory", "paper") == 0
    out = capsys.readouterr().out
    assert "nonlinear arm" in out and "NOT CLAIMED" not in out
    doc = json.loads((tmp_path / "hubbeam-out/lab-arm/maneuver.json").read_text())
    nl = doc["results"]["nonlinear"]
    assert nl["within"] and nl["reasons"] == []
    assert nl["tip_vibration"] == pytest.approx(2.43e-5, rel=0.02)
    assert nl["deflection_ratio"] == pytest.approx(0.0211, rel=0.01)
    read_maneuver(tmp_path / "hubbeam-out/lab-arm")  # still a valid record


def test_record_without_the_nonlinear_block_still_reads(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    assert call("slew", "--modes", "2") == 0
    path = tmp_path / "hubbeam-out/lab-arm/maneuver.json"
    doc = json.loads(path.read_text())
    del doc["results"]["nonlinear"]
    path.write_text(json.dumps(doc))
    assert read_maneuver(path).model.n_modes == 2


def test_fast_slew_is_flagged_and_exits_1(tmp_path, monkeypatch, capsys):
    """The lab arm in 0.05 s: its tip moves by metres; exit 1 unless --accept-nonlinear."""
    monkeypatch.chdir(tmp_path)
    assert call("slew", "--time", "0.05", "--out", "a") == 1
    out = capsys.readouterr().out
    assert "NOT CLAIMED BY THE LINEAR PLAN" in out and "small-deflection" in out
    doc = json.loads((tmp_path / "a/maneuver.json").read_text())
    assert not doc["results"]["nonlinear"]["within"]
    assert doc["results"]["nonlinear"]["deflection_ratio"] > 10
    assert call("slew", "--time", "0.05", "--out", "b", "--accept-nonlinear") == 0


def test_slew_nonlinear_corrects_the_plan(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    assert call("slew", "--nonlinear") == 0
    doc = json.loads((tmp_path / "hubbeam-out/lab-arm/maneuver.json").read_text())
    assert doc["maneuver"]["trajectory"].startswith("nonlinear-corrected(truth=servo")
    assert doc["results"]["nonlinear"]["tip_vibration"] <= 1e-9
    # the record keeps the corrected points: it reads back and replans to the same plan
    rec = read_maneuver(tmp_path / "hubbeam-out/lab-arm")
    points = doc["maneuver"]["trajectory_parameters"]["points"]
    np.testing.assert_array_equal(rec.replan().trajectory.points, points)
