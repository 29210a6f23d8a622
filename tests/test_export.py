"""Fixed-rate export: each format read back with its standard reader and replayed on the
60-mode torque-driven model (hubbeam.torquesim, no flat-output code) meets the bound that
docs/drive.md documents against the rate."""

from __future__ import annotations

import csv
import json
import math

import numpy as np
import pytest

import hubbeam as hb
from hubbeam.export import COLUMNS, export, sample_times
from hubbeam.io import OutputExistsError
from hubbeam.torquesim import simulate_torque

#: docs/drive.md: residual elastic energy [J] on the 60-mode torque-driven lab arm after a
#: replay of the 90 deg / 2 s / 4-mode plan, by rate [Hz] and hold (10x the measured value).
ENERGY_BOUND = {
    ("zoh", 100): 1.2e-13,
    ("zoh", 1000): 3e-22,
    ("zoh", 10000): 1.3e-22,
    ("linear", 100): 7e-21,
    ("linear", 1000): 1.4e-22,
    ("linear", 10000): 1.3e-22,
}
#: docs/drive.md: |theta - target| [rad] and |theta'| [rad/s] after the replay, any rate.
ANGLE_BOUND, RATE_BOUND = 1e-10, 1e-8


@pytest.fixture(scope="module")
def plan():
    return hb.rest_to_rest(hb.HubBeam(hb.lab_arm(), 4), math.pi / 2, 2.0)


@pytest.fixture(scope="module")
def truth():
    return hb.HubBeam(hb.lab_arm(), 60)


def _read(fmt: str, path):
    """(t, torque) read back with the format's standard reader."""
    if fmt == "csv":
        with open(path, newline="") as fh:
            rows = list(csv.reader(fh))
        head = rows[0]
        data = np.array(rows[1:], dtype=float)
        return data[:, head.index("t")], data[:, head.index("torque")]
    if fmt == "json":
        doc = json.loads(path.read_text())
        return np.array(doc["columns"]["t"]), np.array(doc["columns"]["torque"])
    if fmt == "mat":
        from scipy.io import loadmat

        doc = loadmat(path, squeeze_me=False)
        tq = doc["torque"][0, 0]
        values = tq["signals"][0, 0]["values"]
        assert values.shape[1] == 1 and tq["time"].shape == values.shape
        return tq["time"][:, 0], values[:, 0]
    import yaml

    loader = getattr(yaml, "CSafeLoader", yaml.SafeLoader)
    doc = yaml.load(path.read_text(), Loader=loader)
    pts = doc["points"]
    t = np.array(
        [p["time_from_start"]["sec"] + 1e-9 * p["time_from_start"]["nanosec"] for p in pts]
    )
    return t, np.array([p["effort"][0] for p in pts])


def _replay(truth, t, torque, rate, hold):
    sim = simulate_torque(truth, torque, rate, t0=t[0], hold=hold, extra_steps=1)
    x = sim.x_final
    return truth.elastic_energy(x), abs(x[0] - math.pi / 2), abs(x[1])


CASES = [
    (f, h, r) for f in ("csv", "json", "mat", "ros2") for h, r in [("zoh", 100), ("zoh", 1000)]
]
CASES += [("csv", "linear", 100), ("mat", "zoh", 10000), ("json", "linear", 1000)]


@pytest.mark.parametrize(("fmt", "hold", "rate"), CASES)
def test_replayed_export_meets_documented_bound(plan, truth, tmp_path, fmt, hold, rate):
    path = tmp_path / f"plan.{fmt}"
    export(plan, path, rate, fmt, hold)
    t, torque = _read(fmt, path)
    np.testing.assert_allclose(t, np.arange(t.size) / rate, rtol=0, atol=1e-9)
    assert t[-1] >= plan.t1 - 1e-12 and t[-2] < plan.t1
    energy, angle, rate_err = _replay(truth, t, torque, rate, hold)
    assert energy <= ENERGY_BOUND[hold, rate]
    assert angle <= ANGLE_BOUND and rate_err <= RATE_BOUND


def test_zoh_values_are_step_means(plan):
    s = plan.sample(50, "zoh")
    k = 37
    a, b = s.t[k], s.t[k] + 1 / 50
    from scipy.integrate import quad

    mean = quad(lambda t: float(plan.torque(t)), a, b, epsabs=1e-14, limit=200)[0] * 50
    assert s.torque[k] == pytest.approx(mean, rel=1e-10, abs=1e-12)
    assert s.theta[k] == pytest.approx(float(plan.state(a)[0]), rel=1e-14)


def test_linear_values_are_point_samples(plan):
    s = plan.sample(250, "linear")
    np.testing.assert_allclose(s.torque, plan.torque(s.t), rtol=1e-13, atol=1e-13)
    np.testing.assert_allclose(s.tip_deflection, plan.tip_deflection(s.t), rtol=1e-13, atol=0)


def test_root_strain_is_surface_strain_at_the_gauge(plan):
    thickness = 0.004
    s = plan.sample(100, thickness=thickness)
    # at the root: strain = c M / EI with c = thickness / 2
    np.testing.assert_allclose(
        s.root_strain, 0.5 * thickness * s.root_moment / plan.model.beam.EI, rtol=1e-12, atol=1e-18
    )
    s2 = plan.sample(100, thickness=thickness, gauge=0.5)
    assert not np.allclose(s2.root_strain, s.root_strain)
    with pytest.raises(ValueError, match="gauge"):
        plan.sample(100, thickness=thickness, gauge=2.0)


def test_ros2_document_matches_the_message_layout(plan, tmp_path):
    import yaml

    # trajectory_msgs/msg/JointTrajectory and its parts, from the ROS 2 message definitions
    duration = {"sec": int, "nanosec": int}
    point = {
        "positions": [float],
        "velocities": [float],
        "accelerations": [float],
        "effort": [float],
        "time_from_start": duration,
    }
    layout = {
        "header": {"stamp": {"sec": int, "nanosec": int}, "frame_id": str},
        "joint_names": [str],
        "points": [point],
    }

    def check(doc, spec, where="msg"):
        if isinstance(spec, dict):
            assert isinstance(doc, dict) and set(doc) == set(spec), where
            for key, sub in spec.items():
                check(doc[key], sub, f"{where}.{key}")
        elif isinstance(spec, list):
            assert isinstance(doc, list), where
            for i, item in enumerate(doc):
                check(item, spec[0], f"{where}[{i}]")
        else:
            assert type(doc) is spec, f"{where}: {type(doc).__name__} is not {spec.__name__}"

    path = tmp_path / "plan.yaml"
    export(plan, path, 100, "ros2")
    doc = yaml.safe_load(path.read_text())
    check(doc, layout)
    n = len(doc["joint_names"])
    for p in doc["points"]:
        assert all(len(p[k]) == n for k in ("positions", "velocities", "accelerations", "effort"))
        assert 0 <= p["time_from_start"]["nanosec"] < 10**9  # uint32, normalized
        assert -(2**31) <= p["time_from_start"]["sec"] < 2**31  # int32
    stamps = [
        p["time_from_start"]["sec"] * 10**9 + p["time_from_start"]["nanosec"]
        for p in doc["points"]
    ]
    assert stamps == [10**7 * k for k in range(len(stamps))]


def test_mat_file_holds_simulink_structures(plan, tmp_path):
    from scipy.io import loadmat

    path = tmp_path / "plan.mat"
    s = export(plan, path, 200, "mat", thickness=0.004)
    doc = loadmat(path)
    for name in (*COLUMNS[1:], "root_strain"):
        st = doc[name][0, 0]
        assert set(st.dtype.names) == {"time", "signals"}
        sig = st["signals"][0, 0]
        assert set(sig.dtype.names) == {"values", "dimensions"}
        assert float(sig["dimensions"][0, 0]) == 1.0
        np.testing.assert_array_equal(sig["values"][:, 0], getattr(s, name))
    assert doc["trajectory"].shape == (s.t.size, len(s.names))
    np.testing.assert_array_equal(doc["trajectory"][:, 0], s.t)


def test_files_are_never_overwritten_without_force(plan, tmp_path):
    path = tmp_path / "plan.csv"
    path.write_text("mine")
    with pytest.raises(OutputExistsError, match="force"):
        export(plan, path, 100, "csv")
    assert path.read_text() == "mine"
    export(plan, path, 100, "csv", force=True)
    assert path.read_text().startswith("t,theta")
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".")]


def test_links_records_and_missing_parents(plan, tmp_path):
    """A broken link is replaced only with force; a maneuver.json (an export's own input)
    never; missing parent directories are made, a file in their place is named (found by a
    review session: the link was replaced silently, a record overwritten with CSV, and a
    missing parent gave an error naming a temporary file)."""
    link = tmp_path / "drive.csv"
    link.symlink_to(tmp_path / "nowhere.csv")
    with pytest.raises(OutputExistsError, match="force"):
        export(plan, link, 100, "csv")
    assert link.is_symlink() and not link.exists()
    record = tmp_path / "out" / "maneuver.json"
    record.parent.mkdir()
    record.write_text("{}")
    with pytest.raises(OutputExistsError, match="maneuver record"):
        export(plan, record, 100, "csv", force=True)
    assert record.read_text() == "{}"
    deep = tmp_path / "new" / "sub" / "drive.csv"
    export(plan, deep, 100, "csv")
    assert deep.read_text().startswith("t,theta")
    (tmp_path / "afile").write_text("mine")
    with pytest.raises(OutputExistsError, match="afile is a file"):
        export(plan, tmp_path / "afile" / "drive.csv", 100, "csv")
    assert (tmp_path / "afile").read_text() == "mine"


def test_bad_arguments_are_named(plan, tmp_path):
    with pytest.raises(ValueError, match="rate"):
        plan.sample(0)
    with pytest.raises(ValueError, match="hold"):
        plan.sample(100, "cubic")
    with pytest.raises(ValueError, match="format"):
        export(plan, tmp_path / "x", 100, "xls")
    with pytest.raises(ValueError, match="lower the rate"):
        sample_times(0.0, 1e4, 1e5)


def test_time_functions_accept_any_shape(plan):
    t = np.linspace(-0.5, 2.5, 24).reshape(2, 3, 4)
    flat = t.ravel()
    for f in (plan.control, plan.torque, plan.tip_deflection, plan.root_moment):
        out = f(t)
        assert out.shape == t.shape
        np.testing.assert_array_equal(out.ravel(), f(flat))
    assert plan.state(t).shape == (plan.model.n_states, 2, 3, 4)
    assert np.asarray(plan.torque(1.0)).shape == ()
