"""File formats: atomic writes, output directories, trajectory.csv, maneuver.json, states.

The maneuver here is a stand-in built from hubbeam.simulate (a one-period sine acceleration),
so these tests do not depend on the planner; tests/test_cli.py checks the real thing.
"""

from __future__ import annotations

import json
import math
import os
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
    trajectory: str = "fake-sine"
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
    assert sorted(p.name for p in out.iterdir()) == ["new"]
    assert leftovers(tmp_path) == []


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
    np.testing.assert_array_equal(s.tip_deflection, m.model.tip_deflection(x))
    np.testing.assert_array_equal(s.root_moment, m.model.root_moment(x))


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
        m, s, command="slew", inputs={"angle_deg": 9.0}, files={"trajectory": "t.csv"}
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
    assert rec.trajectory == "fake-sine"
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
