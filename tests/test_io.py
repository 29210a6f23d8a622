"""File formats: atomic writes, output directories, trajectory.csv, maneuver.json, states.

The maneuver here is a stand-in built from hubbeam.simulate (a one-period sine acceleration),
so these tests do not depend on the planner; tests/test_cli.py checks the real thing.
"""

from __future__ import annotations

import dataclasses
import json
import math
import os
import re
import shutil
from dataclasses import dataclass
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

from hubbeam.beam import lab_arm
from hubbeam.io import (
    SCHEMA,
    SCHEMA_VERSION,
    InputFileError,
    OutputExistsError,
    atomic_path,
    atomic_write_text,
    check_output_directory,
    maneuver_document,
    output_directory,
    read_maneuver,
    read_state,
    read_trajectory,
    sample_count,
    sample_maneuver,
    write_json,
    write_trajectory,
)
from hubbeam.model import HubBeam
from hubbeam.simulate import simulate


@dataclass(frozen=True)
class FakeManeuver:
    """A one-period sine acceleration on [t0, t1]: rest to rest for the hub, not the beam."""

    model: HubBeam
    t0: float
    t1: float
    amplitude: float = 1.0
    trajectory: str = "free-motion-blend(minimal)"  # a known name: read_maneuver checks it
    plan_time: float = 0.0

    @property
    def x0(self) -> np.ndarray:
        return self.model.state()

    @property
    def x1(self) -> np.ndarray:
        return simulate(self.model, self.control, self.x0, (self.t0, self.t1)).x_final

    def control(self, t):
        t = np.asarray(t, dtype=float)
        return self.amplitude * np.sin(2 * math.pi * (t - self.t0) / (self.t1 - self.t0))

    def state(self, t):
        t = np.asarray(t, dtype=float)
        inner = t[(t > self.t0) & (t < self.t1)]
        times = np.concatenate(([self.t0], inner, [self.t1]))
        x = simulate(self.model, self.control, self.x0, (self.t0, self.t1), times).x
        return x[:, np.searchsorted(times, t)]

    def torque(self, t):
        return self.model.torque(self.control(t), self.state(t))

    def tip_deflection(self, t):
        return self.model.tip_deflection(self.state(t))

    def root_moment(self, t):
        return self.model.root_moment(self.state(t))

    @property
    def peak_control(self) -> float:
        return self.amplitude

    @property
    def control_energy(self) -> float:
        return self.amplitude**2 * (self.t1 - self.t0) / 2

    @property
    def verification(self):
        return SimpleNamespace(
            terminal_error=0.0, absolute_error=0.0, precision="float64", rtol=1e-9
        )


def fake_maneuver(n_modes: int = 2, t0: float = 0.5, t1: float = 1.5) -> FakeManeuver:
    return FakeManeuver(HubBeam(lab_arm(), n_modes), t0, t1)


# -- atomic writes ------------------------------------------------------------------------


def leftovers(d):
    return sorted(p.name for p in d.iterdir() if p.name.startswith("."))


def test_atomic_path_replaces_on_success(tmp_path):
    p = tmp_path / "a.txt"
    p.write_text("old")
    atomic_write_text(p, "new")
    assert p.read_text() == "new"
    assert leftovers(tmp_path) == []


def test_atomic_path_keeps_target_on_failure(tmp_path):
    p = tmp_path / "a.txt"
    p.write_text("old")
    with pytest.raises(RuntimeError), atomic_path(p) as tmp:
        tmp.write_text("half")
        raise RuntimeError("boom")
    assert p.read_text() == "old"
    assert leftovers(tmp_path) == []


def test_atomic_path_keeps_suffix(tmp_path):
    with atomic_path(tmp_path / "fig.png") as tmp:
        assert tmp.suffix == ".png"
        assert tmp.parent == tmp_path
        tmp.write_bytes(b"x")
    assert (tmp_path / "fig.png").read_bytes() == b"x"


def test_output_directory_new(tmp_path):
    out = tmp_path / "deep" / "out"
    with output_directory(out) as tmp:
        assert tmp.parent == out.parent and tmp != out
        assert not out.exists()  # built next to it, renamed at the end
        (tmp / "f").write_text("1")
    assert (out / "f").read_text() == "1"
    assert leftovers(out.parent) == []


def earlier_output(directory, files=None, **extra):
    """A directory laid out as an earlier hubbeam output: a valid record and its files."""
    files = {"trajectory": "trajectory.csv", "figures": {"hub": "hub.png"}, "animation": None}
    directory.mkdir()
    doc = {
        "schema": SCHEMA,
        "schema_version": SCHEMA_VERSION,
        "beam": {},
        "modal": {},
        "maneuver": {},
        "files": files,
        **extra,
    }
    (directory / "maneuver.json").write_text(json.dumps(doc))
    (directory / "trajectory.csv").write_text("t\n0\n")
    (directory / "hub.png").write_bytes(b"png")
    return directory


def test_output_directory_existing_needs_force(tmp_path):
    out = earlier_output(tmp_path / "out")
    with pytest.raises(OutputExistsError, match="--force"), output_directory(out):
        pytest.fail("must not be entered")  # pragma: no cover
    with pytest.raises(OutputExistsError):
        check_output_directory(out)
    assert (out / "trajectory.csv").exists()
    with output_directory(out, force=True) as tmp:
        (tmp / "new").write_text("2")
    assert sorted(p.name for p in out.iterdir()) == ["checksums.sha256", "new"]
    assert leftovers(tmp_path) == []


def test_force_refuses_an_output_the_user_edited(tmp_path):
    """An output lists its files with their SHA-256 (checksums.sha256): --force replaces it
    while they are as written (a listed file removed is no loss), never once the user
    edited one, added one or changed the list itself."""
    out = tmp_path / "out"
    files = {"trajectory": "trajectory.csv", "checksums": "checksums.sha256"}
    doc = {k: {} for k in ("beam", "modal", "maneuver")}
    doc.update(schema=SCHEMA, schema_version=SCHEMA_VERSION, files=files)

    def write():
        with output_directory(out, force=True) as tmp:
            (tmp / "trajectory.csv").write_text("t\n0\n")
            (tmp / "maneuver.json").write_text(json.dumps(doc))

    write()
    lines = (out / "checksums.sha256").read_text().splitlines()
    assert [ln.split("  ")[1] for ln in lines] == ["maneuver.json", "trajectory.csv"]
    write()  # unmodified: replaced
    (out / "trajectory.csv").unlink()
    write()  # a listed file removed: replaced
    edits = {
        "trajectory.csv": lambda: (out / "trajectory.csv").write_text("t\n0\nmy edits\n"),
        "notes.txt": lambda: (out / "notes.txt").write_text("mine"),
        "checksums.sha256": lambda: (out / "checksums.sha256").write_text("not a list\n"),
        "no checksums": lambda: (out / "checksums.sha256").unlink(),
    }
    for name, edit in edits.items():
        write()
        edit()
        before = _snapshot(out)
        with pytest.raises(OutputExistsError, match="unmodified"):
            check_output_directory(out, force=True)
        with pytest.raises(OutputExistsError), output_directory(out, force=True):
            pytest.fail(f"{name}: entered")  # pragma: no cover
        assert _snapshot(out) == before, name
        shutil.rmtree(out)
    assert leftovers(tmp_path) == []


def test_force_never_takes_a_users_checksummed_directory_for_an_output(tmp_path):
    """A directory of the user's with its own checksums.sha256 (a release folder, a backup)
    is no hubbeam output: without a hubbeam record --force refuses it, checksums or not
    (found by a review session: it was replaced)."""
    import hashlib

    mine = tmp_path / "mydata"
    mine.mkdir()
    lines = []
    for name, text in (("results.txt", "precious results"), ("thesis.tex", "draft")):
        (mine / name).write_text(text)
        lines.append(f"{hashlib.sha256(text.encode()).hexdigest()}  {name}\n")
    (mine / "checksums.sha256").write_text("".join(lines))
    before = _snapshot(mine)
    with pytest.raises(OutputExistsError, match="not a hubbeam output"):
        check_output_directory(mine, force=True)
    with pytest.raises(OutputExistsError), output_directory(mine, force=True):
        pytest.fail("entered")  # pragma: no cover
    assert _snapshot(mine) == before


def test_force_data_loss_reproduction(tmp_path, monkeypatch):
    # the reported case: a '{}' maneuver.json beside the user's notes
    project = tmp_path / "project"
    project.mkdir()
    (project / "maneuver.json").write_text("{}")
    (project / "notes.txt").write_text("notes")
    with pytest.raises(OutputExistsError, match="not a hubbeam output"):
        check_output_directory(project, force=True)
    with pytest.raises(OutputExistsError), output_directory(project, force=True):
        pytest.fail("must not be entered")  # pragma: no cover
    assert (project / "notes.txt").read_text() == "notes"


def _foreign_directories(root):
    """Ten kinds of directory that --force must never replace (name -> path)."""
    kinds = {}
    d = earlier_output(root / "user-file-beside-record")
    (d / "notes.txt").write_text("mine")
    kinds["user file beside a valid record"] = d
    d = root / "empty-json-record"
    d.mkdir()
    (d / "maneuver.json").write_text("{}")
    (d / "notes.txt").write_text("mine")
    kinds["'{}' record beside user files"] = d
    d = root / "not-json"
    d.mkdir()
    (d / "maneuver.json").write_text("this is not JSON")
    kinds["maneuver.json that is not JSON"] = d
    d = root / "other-program"
    d.mkdir()
    (d / "maneuver.json").write_text(json.dumps({"schema": "flight.plan", "files": {}}))
    kinds["another program's maneuver.json"] = d
    d = earlier_output(root / "subdir")
    (d / "raw").mkdir()
    (d / "raw" / "data.bin").write_bytes(b"\0")
    kinds["subdirectory beside a valid record"] = d
    real = root / "real-data"
    real.mkdir()
    (real / "thesis.tex").write_text("years of work")
    link = root / "link-to-data"
    link.symlink_to(real, target_is_directory=True)
    kinds["symbolic link to a directory"] = link
    d = earlier_output(root / "linked-file")
    (d / "hub.png").unlink()
    (d / "hub.png").symlink_to(real / "thesis.tex")
    kinds["listed name that is a link"] = d
    d = earlier_output(root / "future-version", schema_version=SCHEMA_VERSION + 1)
    doc = json.loads((d / "maneuver.json").read_text())
    doc["schema_version"] = SCHEMA_VERSION + 1
    (d / "maneuver.json").write_text(json.dumps(doc))
    kinds["record of another schema version"] = d
    d = root / "escaping-names"
    d.mkdir()
    doc = {k: {} for k in ("beam", "modal", "maneuver")}
    doc.update(schema=SCHEMA, schema_version=SCHEMA_VERSION, files={"x": "../thesis.tex"})
    (d / "maneuver.json").write_text(json.dumps(doc))
    (d / "thesis.tex").write_text("mine")
    kinds["record listing a path outside it"] = d
    d = root / "record-is-directory"
    d.mkdir()
    (d / "maneuver.json").mkdir()
    (d / "maneuver.json" / "keep").write_text("mine")
    kinds["maneuver.json that is a directory"] = d
    return kinds


def _snapshot(path):
    """Every entry under ``path`` (links not followed) with its content."""
    out = {}
    for p in sorted(Path(path).rglob("*")):
        out[str(p)] = p.readlink() if p.is_symlink() else (p.read_bytes() if p.is_file() else None)
    return out


def test_force_never_deletes_foreign_directories_of_ten_kinds(tmp_path):
    kinds = _foreign_directories(tmp_path)
    assert len(kinds) == 10
    before = _snapshot(tmp_path)
    for kind, d in kinds.items():
        with pytest.raises(OutputExistsError) as info, output_directory(d, force=True) as tmp:
            (tmp / "maneuver.json").write_text("{}")  # pragma: no cover
            pytest.fail(f"{kind}: replaced")  # pragma: no cover
        assert str(d) in str(info.value), kind
    assert _snapshot(tmp_path) == before
    assert leftovers(tmp_path) == []


def test_force_names_the_foreign_files(tmp_path):
    d = earlier_output(tmp_path / "out")
    (d / "notes.txt").write_text("mine")
    (d / "raw").mkdir()
    with pytest.raises(OutputExistsError, match=r"notes\.txt, raw"):
        check_output_directory(d, force=True)


def test_stale_temporaries_of_dead_processes_are_removed(tmp_path):
    import subprocess
    import sys

    proc = subprocess.run(
        [sys.executable, "-c", "import os; print(os.getpid())"],
        capture_output=True,
        text=True,
        check=True,
    )
    dead = int(proc.stdout)  # that process has exited
    stale = tmp_path / f".out.tmp-{dead}-0123abcd"
    stale.mkdir()
    (stale / "trajectory.csv").write_text("big")
    old = tmp_path / f".out.old-{dead}-0123abcd"
    old.mkdir()
    live = tmp_path / f".out.tmp-{os.getpid()}-89abcdef"
    live.mkdir()
    unrelated = tmp_path / f".other.tmp-{dead}-0123abcd"
    unrelated.mkdir()
    mine = tmp_path / f".out.tmp-{dead}-notmine"
    mine.mkdir()
    with output_directory(tmp_path / "out") as tmp:
        (tmp / "f").write_text("1")
    assert not stale.exists() and not old.exists()
    assert live.exists() and unrelated.exists() and mine.exists()


def test_force_never_replaces_foreign_directories(tmp_path, monkeypatch):
    other = tmp_path / "other"
    other.mkdir()
    (other / "thesis.tex").write_text("years of work")
    with pytest.raises(OutputExistsError, match="not a hubbeam output directory"):
        check_output_directory(other, force=True)
    monkeypatch.chdir(other)
    (other / "maneuver.json").write_text("{}")
    for p in (Path("."), tmp_path):
        with pytest.raises(OutputExistsError, match="current directory"):
            check_output_directory(p, force=True)
    assert (other / "thesis.tex").read_text() == "years of work"
    empty = tmp_path / "empty"
    empty.mkdir()
    check_output_directory(empty, force=True)  # an empty directory may be replaced


def test_output_directory_not_a_directory(tmp_path):
    f = tmp_path / "file"
    f.write_text("x")
    with pytest.raises(OutputExistsError, match="not a directory"):
        check_output_directory(f, force=True)


def test_output_directory_failure_leaves_nothing(tmp_path):
    out = tmp_path / "out"
    with pytest.raises(RuntimeError), output_directory(out) as tmp:
        (tmp / "f").write_text("1")
        raise RuntimeError("boom")
    assert not out.exists()
    assert leftovers(tmp_path) == []


# -- trajectory.csv -----------------------------------------------------------------------


def test_sample_count():
    assert sample_count(2.0, 1.0) == 1001
    assert sample_count(2.0, 100.0) == 32 * 200 + 1
    assert sample_count(1e6, 1e6, n_modes=4) == 1_000_000 // 15
    assert sample_count(1e6, 1e6, n_modes=1000) == 2001


def test_samples_agree_with_the_maneuver():
    m = fake_maneuver()
    s = sample_maneuver(m, n=51)
    assert s.t[0] == m.t0 and s.t[-1] == m.t1 and s.t.shape == (51,)
    x = m.state(s.t)
    theta, rate, q, qdot = m.model.physical(x)
    np.testing.assert_array_equal(s.theta, theta)
    np.testing.assert_array_equal(s.theta_dot, rate)
    np.testing.assert_array_equal(s.q, q)
    np.testing.assert_array_equal(s.qdot, qdot)
    np.testing.assert_array_equal(s.v, m.control(s.t))
    np.testing.assert_array_equal(s.torque, m.model.torque(m.control(s.t), x))
    v = m.control(s.t)  # the mode-acceleration corrected outputs
    np.testing.assert_array_equal(s.tip_deflection, m.model.tip_deflection(x, v))
    np.testing.assert_array_equal(s.root_moment, m.model.root_moment(x, v))


def test_trajectory_csv_round_trip(tmp_path):
    s = sample_maneuver(fake_maneuver(n_modes=3), n=101)
    p = tmp_path / "trajectory.csv"
    write_trajectory(p, s)
    header = p.read_text().splitlines()[0]
    assert header == (
        "t,v,torque,theta,theta_dot,tip_deflection,root_moment,q_1,q_2,q_3,qdot_1,qdot_2,qdot_3"
    )
    back = read_trajectory(p)
    np.testing.assert_array_equal(back.table(), s.table())  # %.17g is exact


def test_read_trajectory_rejects_other_files(tmp_path):
    p = tmp_path / "x.csv"
    p.write_text("a,b\n1,2\n")
    with pytest.raises(InputFileError, match="not a hubbeam trajectory"):
        read_trajectory(p)


# -- maneuver.json ------------------------------------------------------------------------


def document(m):
    s = sample_maneuver(m, n=201)
    return maneuver_document(
        m,
        s,
        command="slew",
        inputs={"angle_deg": math.degrees(m.x1[0] - m.x0[0])},
        files={"trajectory": "t.csv"},
    ), s


def test_document_content():
    m = fake_maneuver(n_modes=3)
    doc, s = document(m)
    assert doc["schema"] == SCHEMA and doc["schema_version"] == SCHEMA_VERSION == 1
    assert doc["modal"]["n_modes"] == 3
    np.testing.assert_array_equal(doc["modal"]["omega"], m.model.omega)
    np.testing.assert_array_equal(doc["modal"]["coupling"], m.model.b)
    np.testing.assert_array_equal(doc["maneuver"]["x1"], m.x1)
    assert doc["maneuver"]["start"]["theta"] == 0.0
    end = doc["maneuver"]["end"]
    np.testing.assert_allclose(end["q"], m.model.physical(m.x1)[2], rtol=0, atol=0)
    assert doc["results"]["peak_torque"] == np.max(np.abs(s.torque))
    assert doc["results"]["peak_tip_deflection"] == np.max(np.abs(s.tip_deflection))
    assert doc["verification"]["precision"] == "float64"
    assert set(doc["units"]) >= {"t", "v", "torque", "q"}


def test_maneuver_json_round_trip(tmp_path):
    m = fake_maneuver(n_modes=2, t0=0.25, t1=1.75)
    doc, _ = document(m)
    p = tmp_path / "maneuver.json"
    write_json(p, doc)
    assert json.loads(p.read_text()) == json.loads(json.dumps(doc))
    rec = read_maneuver(tmp_path)  # a directory works too
    assert rec.beam == m.model.beam and rec.beam.name == m.model.beam.name
    assert rec.model.n_modes == 2
    np.testing.assert_array_equal(rec.model.omega, m.model.omega)
    np.testing.assert_array_equal(rec.x0, m.x0)
    np.testing.assert_array_equal(rec.x1, m.x1)
    assert (rec.t0, rec.t1) == (0.25, 1.75)
    assert rec.trajectory == "free-motion-blend(minimal)"
    assert rec.results == doc["results"]
    assert rec.verification["rtol"] == 1e-9


def test_write_json_is_strict(tmp_path):
    with pytest.raises(ValueError):
        write_json(tmp_path / "x.json", {"a": float("nan")})
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize(
    ("edit", "words"),
    [
        (lambda d: d.update(schema="other"), "not a hubbeam maneuver"),
        (lambda d: d.update(schema_version=2), "schema_version 2"),
        (lambda d: d["beam"].pop("EI"), "missing field 'EI'"),
        (lambda d: d["maneuver"].update(x0=[1.0]), "x0"),
    ],
)
def test_read_maneuver_errors(tmp_path, edit, words):
    doc, _ = document(fake_maneuver())
    edit(doc)
    p = tmp_path / "maneuver.json"
    write_json(p, doc)
    with pytest.raises(InputFileError, match=words):
        read_maneuver(p)


def test_read_maneuver_not_json(tmp_path):
    p = tmp_path / "maneuver.json"
    p.write_text("{")
    with pytest.raises(InputFileError, match="invalid JSON"):
        read_maneuver(p)
    with pytest.raises(InputFileError, match="not found"):
        read_maneuver(tmp_path / "nope.json")


# -- state files --------------------------------------------------------------------------


@pytest.fixture
def model():
    return HubBeam(lab_arm(), 3)


def state_file(tmp_path, obj):
    p = tmp_path / "state.json"
    p.write_text(json.dumps(obj))
    return p


def test_state_angles_and_modes(tmp_path, model):
    x = read_state(state_file(tmp_path, {"angle_deg": 90, "rate": 0.5, "q": [1e-3]}), model)
    np.testing.assert_array_equal(x, model.state(math.pi / 2, 0.5, [1e-3, 0, 0], [0, 0, 0]))
    x = read_state(state_file(tmp_path, {"angle": 1.0, "rate_deg": 180, "qdot": [1, 2, 3]}), model)
    np.testing.assert_array_equal(x, model.state(1.0, math.pi, None, [1, 2, 3]))
    assert not np.any(read_state(state_file(tmp_path, {"description": "rest"}), model))


def test_state_profile_is_projected(tmp_path, model):
    s = np.linspace(0, model.beam.length, 41)
    w = 1e-3 * (s / model.beam.length) ** 2
    obj = {"angle": 0.1, "profile": {"positions": s.tolist(), "deflection": w.tolist()}}
    x = read_state(state_file(tmp_path, obj), model)
    q, qd = model.project(s, w)
    np.testing.assert_array_equal(x, model.state(0.1, 0.0, q, qd))
    obj["profile"]["rate"] = (2 * w).tolist()
    x = read_state(state_file(tmp_path, obj), model)
    np.testing.assert_array_equal(x, model.state(0.1, 0.0, *model.project(s, w, 2 * w)))


@pytest.mark.parametrize(
    ("obj", "words"),
    [
        ({"angle": 1, "angle_deg": 2}, "not both"),
        ({"angel": 1}, "unknown key 'angel'"),
        ({"angle": "1"}, "'angle' must be a finite number"),
        ({"rate": True}, "'rate' must be a finite number"),
        ({"q": [1, 2, 3, 4]}, "4 modal values but the model has 3 modes"),
        ({"q": [1, "a"]}, "'q' must be a list"),
        ({"q": [1], "profile": {}}, "either 'profile' or 'q'"),
        ({"profile": {"positions": [0, 1]}}, "missing key 'profile.deflection'"),
        ({"profile": {"positions": [0, 1], "deflection": [0, 0], "x": 1}}, "profile.x"),
        ({"profile": {"positions": [0, 1], "deflection": [0, 0]}}, "at least 4"),
        ([1, 2], "JSON object"),
    ],
)
def test_state_errors_name_file_and_key(tmp_path, model, obj, words):
    p = state_file(tmp_path, obj)
    with pytest.raises(InputFileError) as info:
        read_state(p, model)
    assert str(info.value).startswith(str(p))
    assert words in str(info.value)


# -- maneuver.json that contradicts itself (issue 16, items 4 and 5) ----------------------

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"


@pytest.fixture(scope="module")
def real_records(tmp_path_factory):
    """Genuine records written by ``hubbeam slew`` and ``hubbeam steer`` (2 modes)."""
    from hubbeam import cli

    base = tmp_path_factory.mktemp("records")
    slew, steer = base / "slew", base / "steer"
    assert cli.main(["slew", "--modes", "2", "--out", str(slew)]) == 0
    start, end = EXAMPLES / "vibrating_start.json", EXAMPLES / "moving_end.json"
    args = ["steer", "--from", str(start), "--to", str(end), "--t0", "0.5", "--time", "1.5"]
    assert cli.main([*args, "--modes", "2", "--out", str(steer)]) == 0
    return {
        "slew": json.loads((slew / "maneuver.json").read_text()),
        "steer": json.loads((steer / "maneuver.json").read_text()),
    }


def tampered(tmp_path, doc, edit):
    doc = json.loads(json.dumps(doc))  # a deep copy
    edit(doc)
    p = tmp_path / "maneuver.json"
    p.write_text(json.dumps(doc, indent=2))  # NaN allowed: a hand edit may write it
    return p


def refused(p) -> str:
    with pytest.raises(InputFileError) as info:
        read_maneuver(p)
    message = str(info.value)
    assert message.startswith(f"{p}: "), message
    return message


def test_genuine_records_read_back_with_every_check(tmp_path, real_records):
    for command, doc in real_records.items():
        rec = read_maneuver(tampered(tmp_path, doc, lambda d: None))
        assert rec.model.n_modes == 2 and rec.document["command"] == command
        np.testing.assert_array_equal(rec.x1, doc["maneuver"]["x1"])


def _double_ei(d):
    d["beam"]["EI"] *= 2


def _double_ei_consistently(d):  # wave_speed updated too: only the modal block disagrees
    d["beam"]["EI"] *= 2
    d["beam"]["wave_speed"] = math.sqrt(d["beam"]["EI"] / d["beam"]["rho"])


def _move_x1(d):
    d["maneuver"]["x1"][0] += 0.5


def _stretch_duration(d):
    d["maneuver"]["duration"] *= 1.5


def _fail_verification(d):
    d["verification"]["terminal_error"] = 10 * d["verification"]["rtol"]


def _set(block, key, value):
    def edit(d):
        d[block][key] = value

    return edit


@pytest.mark.parametrize(
    ("edit", "words"),
    [
        # the six tamperings of issue 16, item 4
        (_double_ei, "beam.wave_speed = "),
        (_double_ei_consistently, "modal.omega[0] = "),
        (_move_x1, "maneuver.end.theta = 1.5707963267948966 contradicts maneuver.x1"),
        (_stretch_duration, "maneuver.duration = 3.0 contradicts maneuver.t1 - maneuver.t0"),
        (_fail_verification, "verification.terminal_error = 1e-08 exceeds verification.rtol"),
        (_set("maneuver", "trajectory", "bogus"), "maneuver.trajectory: unknown"),
        (_set("modal", "n_modes", 4.9), "modal.n_modes must be an integer, got 4.9"),
        # item 5: names and sizes that would exhaust memory or time
        (
            _set("maneuver", "trajectory", "free-motion-blend(smooth(spread=1e6))"),
            "maneuver.trajectory: spread must be at most 64",  # SmoothTransition's own bound
        ),
        (
            _set("maneuver", "trajectory", "free-motion-blend(smooth(spread=20))"),
            "'free-motion-blend(smooth(spread=20))': spread 20 exceeds 16",  # the record's
        ),
        (
            _set("maneuver", "trajectory", "robust-polynomial(order=9)"),
            "maneuver.trajectory: 'robust-polynomial(order=9)': order 9 exceeds 8",
        ),
        (_set("modal", "n_modes", 10**9), "modal.n_modes must be <= "),
        # more of the same kinds
        (_set("modal", "n_modes", True), "modal.n_modes must be an integer"),
        (_set("modal", "n_modes", "2"), "modal.n_modes must be an integer"),
        (_set("modal", "n_modes", 3), "maneuver.x0"),
        (_set("beam", "EI", float("nan")), "beam.EI must be finite"),
        (_set("beam", "EI", "18.4"), "beam.EI must be a real number"),
        (_set("beam", "rho", -1.0), "beam.rho must be positive"),
        (_set("beam", "hub_inertia", None), "beam.total_inertia = "),
        (_set("beam", "name", ""), "beam.name must be a non-empty string"),
        (_set("maneuver", "trajectory", None), "maneuver.trajectory"),
        (_set("maneuver", "trajectory", 7), "maneuver.trajectory: must be a family name"),
        (_set("maneuver", "trajectory", "optimal(no-such-thing)"), "maneuver.trajectory: "),
        (_set("maneuver", "t1", 0.0), "maneuver.t1 = 0.0 is not later than maneuver.t0"),
        (_set("maneuver", "x1", [1.0] * 5), "maneuver.x1: x1 must have length 6"),
        (_set("verification", "rtol", 1.5), "verification.rtol = 1.5 must lie in (0, 1)"),
        (_set("verification", "rtol", 0.0), "verification.rtol = 0.0 must lie in (0, 1)"),
        (_set("verification", "terminal_error", -1.0), "verification.terminal_error = -1.0"),
        (_set("verification", "terminal_error", None), "verification.terminal_error must be"),
        (lambda d: d["modal"]["coupling"].reverse(), "modal.coupling[0] = "),
        (lambda d: d["modal"].pop("omega"), "missing field 'omega' (modal.omega)"),
        (lambda d: d["modal"]["omega"].append(1.0), "modal.omega must have length 2"),
        (lambda d: d["maneuver"]["end"]["q"].append(0.0), "maneuver.end.q must have length 2"),
        (lambda d: d["maneuver"]["start"].update(theta_deg=1.0), "maneuver.start.theta_deg"),
        (lambda d: d.update(modal=[]), "modal must be a JSON object"),
        (lambda d: d["maneuver"]["x1"].__setitem__(5, False), "maneuver.x1[5] must be a number"),
        (lambda d: d["maneuver"]["end"]["q"].__setitem__(1, False), "maneuver.end.q[1] must be"),
        (lambda d: d["modal"]["tip"].__setitem__(0, True), "modal.tip[0] must be a number"),
        (lambda d: d["inputs"].update(modes=3), "inputs.modes = 3 contradicts modal.n_modes"),
        (lambda d: d["inputs"].update(rtol=1e-6), "inputs.rtol = 1e-06 contradicts"),
        (lambda d: d["inputs"].update(time=3.0), "inputs.time = 3.0 contradicts"),
        # were accepted: the slew's angle in both units, the command, the precision
        (lambda d: d["inputs"].update(angle_deg=45), "inputs.angle_deg = 45.0 contradicts"),
        (lambda d: d["inputs"].update(angle=0.7), "inputs.angle = 0.7 contradicts"),
        (lambda d: d.update(command=None), "command must be 'slew' or 'steer', got None"),
        (lambda d: d.update(command="track"), "command must be 'slew' or 'steer'"),
        (_set("verification", "precision", "fast"), "verification.precision must be"),
        (_set("verification", "precision", 53), "verification.precision must be"),
    ],
)
def test_read_maneuver_refuses_a_record_that_contradicts_itself(
    tmp_path, real_records, edit, words
):
    message = refused(tampered(tmp_path, real_records["slew"], edit))
    assert words in message, message


def _leaves(obj, path=()):
    """(path, value) of every number in a JSON tree."""
    if isinstance(obj, dict):
        for key, value in obj.items():
            yield from _leaves(value, (*path, key))
    elif isinstance(obj, list):
        for i, value in enumerate(obj):
            yield from _leaves(value, (*path, i))
    elif isinstance(obj, int | float) and not isinstance(obj, bool):
        yield path, obj


#: Numbers of a record that read_maneuver cannot check without replanning (the results, the
#: verification's diagnostics) or that are the user's own words (inputs other than those
#: that repeat a field of the record).
_UNCHECKED = {"results", "files", "units", "inputs"}
#: The hub friction enters the torque only (the results block), so no redundant field of
#: the record carries it; the payload and the damping are checked through the modal block.
_UNCHECKED_BEAM = {"hub_friction"}
_UNCHECKED_VERIFICATION = {"absolute_error", "scale", "simulator_error", "attempts"}


@pytest.mark.parametrize("command", ["slew", "steer"])
def test_every_checked_number_of_a_record_is_tamper_evident(tmp_path, real_records, command):
    """Changing any one number of beam, modal, maneuver or verification.rtol by one part
    in a million (or a zero to 1e-6) is refused; the message names a field."""
    doc = real_records[command]
    leaves = [
        (path, value)
        for path, value in _leaves(doc)
        if path[0] not in _UNCHECKED
        and not (path[0] == "verification" and path[1] in _UNCHECKED_VERIFICATION)
        and path != ("verification", "terminal_error")  # a smaller error is no contradiction
        and not (path[0] == "beam" and path[1] in _UNCHECKED_BEAM)
    ]
    assert len(leaves) > 40
    for path, value in leaves:

        def edit(d, path=path, value=value):
            obj = d
            for key in path[:-1]:
                obj = obj[key]
            obj[path[-1]] = value * (1 + 1e-6) if value else 1e-6

        message = refused(tampered(tmp_path, doc, edit))
        assert re.search(
            r": (schema_version |(maneuver|modal|beam|verification|inputs)\.)", message
        ), message


def test_a_record_keeps_payload_damping_and_friction(tmp_path):
    """The beam block carries tip_mass, tip_inertia, damping and hub_friction: reading the
    record gives the same beam and the same plan (they were dropped, so a damped arm was
    replanned and exported undamped, and a payload record was refused on reading)."""
    from hubbeam import cli
    from hubbeam.beam import Beam
    from hubbeam.model import HubBeam
    from hubbeam.steer import rest_to_rest

    spec = (
        "length = 1.0\nEI = 18.4\nrho = 0.54\noffset = 0.04\nhub_inertia = 0.1\n"
        "tip_mass = 0.1\ntip_inertia = 0.002\ndamping = 0.05\n"
        "hub_friction = [0.01, 0.0]\n"
    )
    (tmp_path / "arm.toml").write_text(spec)
    out = tmp_path / "o"
    args = ["slew", "--beam", str(tmp_path / "arm.toml"), "--modes", "2", "--robust", "0"]
    assert cli.main([*args, "--trajectory", "paper", "--out", str(out)]) == 0
    rec = read_maneuver(out)
    beam = Beam(
        length=1.0,
        EI=18.4,
        rho=0.54,
        offset=0.04,
        hub_inertia=0.1,
        tip_mass=0.1,
        tip_inertia=0.002,
        damping=0.05,
        hub_friction=(0.01, 0.0),
    )
    assert rec.beam == beam
    assert np.array_equal(rec.model.zeta, [0.05, 0.05])
    assert rec.document["modal"]["zeta"] == [0.05, 0.05]
    direct = rest_to_rest(HubBeam(beam, 2), rec.x1[0], rec.t1 - rec.t0, t0=rec.t0)
    again = rec.replan()
    t = np.linspace(rec.t0, rec.t1, 101)
    assert np.max(np.abs(again.control(t) - direct.control(t))) <= 1e-12 * direct.peak_control
    # a record whose damping was edited contradicts its modal block
    doc = json.loads((out / "maneuver.json").read_text())
    doc["beam"]["damping"] = 0.06
    (tmp_path / "edited.json").write_text(json.dumps(doc))
    with pytest.raises(InputFileError, match=r"modal\.zeta"):
        read_maneuver(tmp_path / "edited.json")


def test_replan_never_falls_back_to_the_default_family(tmp_path, real_records):
    rec = read_maneuver(tampered(tmp_path, real_records["slew"], lambda d: None))
    bogus = dataclasses.replace(rec, trajectory="bogus")
    with pytest.raises(ValueError, match="unknown trajectory family 'bogus'"):
        bogus.replan()
    huge = dataclasses.replace(rec, trajectory="free-motion-blend(smooth(spread=1e6))")
    with pytest.raises(ValueError, match="spread must be at most 64"):
        huge.replan()


@pytest.mark.parametrize(
    "name",
    [
        "minimal-polynomial",
        "free-motion-blend(minimal)",
        "free-motion-blend(smooth(spread=2))",
        "free-motion-blend(smooth(spread=16))",
        "robust-polynomial(order=8)",
    ],
)
def test_every_family_within_bounds_reads_back(tmp_path, real_records, name):
    p = tampered(tmp_path, real_records["slew"], _set("maneuver", "trajectory", name))
    assert read_maneuver(p).trajectory == name


def test_writing_a_record_neither_simulates_nor_plans(monkeypatch, tmp_path):
    import importlib

    sim_mod = importlib.import_module("hubbeam.simulate")
    spill_mod = importlib.import_module("hubbeam.spillover")
    steer_mod = importlib.import_module("hubbeam.steer")

    def forbidden(*a, **k):  # pragma: no cover - reached only if the writer computes
        raise AssertionError("a file writer must not simulate or plan")

    m = fake_maneuver(n_modes=2)
    s = sample_maneuver(m, n=101)
    for mod, name in ((sim_mod, "simulate"), (spill_mod, "spillover"), (steer_mod, "steer")):
        monkeypatch.setattr(mod, name, forbidden)
    doc = maneuver_document(m, s, command="slew", inputs={}, files={"trajectory": "t.csv"})
    assert doc["results"]["spillover"] is None  # not measured: the caller passes it
    write_json(tmp_path / "maneuver.json", doc)
    write_trajectory(tmp_path / "t.csv", s)
    assert json.loads((tmp_path / "maneuver.json").read_text())["schema"] == SCHEMA


# -- argument types, non-finite times and repeated JSON keys ------------------------------


def test_readers_refuse_arguments_of_the_wrong_type_naming_them(tmp_path, model):
    p = state_file(tmp_path, {"angle": 1.0})
    with pytest.raises(TypeError, match=r"^model must be a hubbeam\.HubBeam, got NoneType"):
        read_state(p, None)
    for bad in (None, 5):
        with pytest.raises(TypeError, match=f"^path must be .*got {type(bad).__name__}"):
            read_state(bad, model)
        with pytest.raises(TypeError, match=f"^path must be .*got {type(bad).__name__}"):
            read_maneuver(bad)
        with pytest.raises(TypeError, match=f"^path must be .*got {type(bad).__name__}"):
            read_trajectory(bad)


@pytest.mark.parametrize("bad", ["nan", "inf", "-inf"])
def test_read_trajectory_refuses_non_finite_times(tmp_path, bad):
    s = sample_maneuver(fake_maneuver(n_modes=2), n=11)
    p = tmp_path / "trajectory.csv"
    write_trajectory(p, s)
    lines = p.read_text().splitlines()
    row = lines[4].split(",")
    lines[4] = ",".join([bad, *row[1:]])
    p.write_text("\n".join(lines) + "\n")
    with pytest.raises(InputFileError, match=rf"^{re.escape(str(p))}: column 't' .*finite"):
        read_trajectory(p)


def test_state_files_with_a_repeated_key_are_refused(tmp_path, model):
    p = tmp_path / "state.json"
    p.write_text('{"angle": 1, "angle": 2}')  # json.loads would keep the last silently
    with pytest.raises(InputFileError, match=rf"^{re.escape(str(p))}: duplicate key 'angle'"):
        read_state(p, model)
    p.write_text('{"profile": {"positions": [0, 1], "deflection": [0, 0], "positions": [0]}}')
    with pytest.raises(InputFileError, match="duplicate key 'positions'"):
        read_state(p, model)


def test_maneuver_files_with_a_repeated_key_are_refused(tmp_path):
    doc, _ = document(fake_maneuver())
    p = tmp_path / "maneuver.json"
    write_json(p, doc)
    text = p.read_text()
    p.write_text(text.replace("{", '{"schema": "other", ', 1))  # the genuine value comes last
    with pytest.raises(InputFileError, match=rf"^{re.escape(str(p))}: duplicate key 'schema'"):
        read_maneuver(p)


# -- a plan corrected for the nonlinear arm (hubbeam slew --nonlinear) ---------------------


@pytest.fixture(scope="module")
def nonlinear_record(tmp_path_factory):
    from hubbeam import cli

    out = tmp_path_factory.mktemp("nonlinear") / "slew"
    assert cli.main(["slew", "--nonlinear", "--modes", "2", "--out", str(out)]) == 0
    return out


def test_nonlinear_record_exports(tmp_path, nonlinear_record):
    from hubbeam import cli

    argv = ["export", str(nonlinear_record / "maneuver.json"), "--rate", "200"]
    assert cli.main([*argv, "--out", str(tmp_path / "drive.csv")]) == 0
    assert (tmp_path / "drive.csv").stat().st_size > 0


def test_nonlinear_record_reads_back_and_replans_to_its_own_plan(nonlinear_record):
    """Such a record was refused ("its points are not kept in the record"), so that
    ``hubbeam export`` could not take a file written by ``hubbeam slew``."""
    import csv

    doc = json.loads((nonlinear_record / "maneuver.json").read_text())
    params = doc["maneuver"]["trajectory_parameters"]
    assert doc["maneuver"]["trajectory"].startswith("nonlinear-corrected(truth=servo,")
    rec = read_maneuver(nonlinear_record)
    plan = rec.replan()
    assert plan.trajectory.name == doc["maneuver"]["trajectory"]
    np.testing.assert_array_equal(plan.trajectory.points, params["points"])
    with (nonlinear_record / "trajectory.csv").open() as f:
        rows = list(csv.DictReader(line for line in f if not line.startswith("#")))
    t = np.array([float(r["t"]) for r in rows])
    for column in ("v", "torque"):
        written = np.array([float(r[column]) for r in rows])
        got = plan.control(t) if column == "v" else plan.torque(t)
        np.testing.assert_allclose(got, written, rtol=0, atol=1e-12 * np.max(np.abs(written)))


@pytest.mark.parametrize(
    ("edit", "words"),
    [
        (lambda p: p.clear(), "trajectory_parameters.points must be a list of"),
        (lambda p: p["points"].__setitem__(0, 0.5), "first and last 6 exactly 0 and 1"),
        (lambda p: p["points"].pop(), "must be a list of 16 numbers"),
        (lambda p: p.update(order=0), "order must be an integer"),
        (lambda p: p.update(order=True), "order must be an integer"),
        (lambda p: p["points"].__setitem__(3, "x"), "points must be numbers"),
    ],
)
def test_nonlinear_record_with_bad_points_is_refused(tmp_path, nonlinear_record, edit, words):
    doc = json.loads((nonlinear_record / "maneuver.json").read_text())
    message = refused(
        tampered(tmp_path, doc, lambda d: edit(d["maneuver"]["trajectory_parameters"]))
    )
    assert words in message, message


def test_nonlinear_record_without_its_points_names_the_way_out(tmp_path, nonlinear_record):
    doc = json.loads((nonlinear_record / "maneuver.json").read_text())
    message = refused(
        tampered(tmp_path, doc, lambda d: d["maneuver"].pop("trajectory_parameters"))
    )
    assert "plan it again with hubbeam slew --nonlinear" in message
