"""Never silently wrong, never a traceback: the adversarial cases, each as the failing call.

Every bad input gets a ValueError (or an InputFileError, a ValueError) naming what is wrong;
the command line exits 2 with one line on stderr.
"""

from __future__ import annotations

import json
import string
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from hubbeam import Beam, HubBeam, lab_arm, rest_to_rest, steer
from hubbeam.beamfile import BeamFileError, load_beam
from hubbeam.errors import PrecisionError
from hubbeam.io import InputFileError, read_state

MODEL = HubBeam(lab_arm(), 3)


def run(*args: str, cwd: Path) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "hubbeam", *args],
        cwd=cwd,
        capture_output=True,
        text=True,
        timeout=120,
        env={"MPLBACKEND": "Agg", "PATH": "/usr/bin:/bin"},
    )


def test_subnormal_data_are_refused():
    with pytest.raises(ValueError, match=r"too small .* subnormal"):
        rest_to_rest(MODEL, 1e-315, 2.0)


def test_vanishing_duration_is_refused():
    with pytest.raises(ValueError, match=r"t1 - t0 = 1e-300 s is too short"):
        rest_to_rest(MODEL, 1.0, 1e-300)


def test_forced_bits_are_explained():
    with pytest.raises(PrecisionError, match=r"precision=64 forces .* needs about \d+ bits"):
        steer(MODEL, MODEL.state(), MODEL.state(1.0), 0.0, 2.0, precision=64)


def test_strings_are_not_numbers():
    m = rest_to_rest(HubBeam(lab_arm(), 1), 1.0, 2.0)
    with pytest.raises(ValueError, match="t must be real numbers, got a string"):
        m.control(t="1")
    with pytest.raises(ValueError, match="omega must be real numbers"):
        HubBeam.from_modal(["1", "2"], [-0.1, -0.2])


def test_material_overflow_names_the_parameters():
    with pytest.raises(ValueError, match=r"EI = .* out of range: give SI units"):
        Beam.from_material(length=1.0, E=1e300, density=2700.0, width=0.05, thickness=1e200)
    with pytest.raises(ValueError, match="length is beyond float64's range"):
        Beam(length=10**400, EI=1.0, rho=1.0)


@pytest.mark.parametrize(
    "content, message",
    [
        ('{"angle": ' + "9" * 400 + "}", "400 digits"),
        ('{"angle": 0, "q": [' + "9" * 400 + "]}", "400 digits"),
        ("[" * 100000 + "]" * 100000, "nested too deeply"),
    ],
    ids=["400-digit angle", "400-digit q", "nested 100000 deep"],
)
def test_hostile_state_files(tmp_path, content, message):
    p = tmp_path / "start.json"
    p.write_text(content)
    with pytest.raises(InputFileError, match=message):
        read_state(p, MODEL)


def test_cli_cases_exit_2_with_one_line(tmp_path):
    big = tmp_path / "big.toml"
    big.write_text(
        "length = 1.0\nE = 1e300\ndensity = 2700\nwidth = 0.05\nthickness = 1e200\n"
        "hub_inertia = 0.1\n"
    )
    deep = tmp_path / "deep.json"
    deep.write_text("[" * 100000 + "]" * 100000)
    out = ("--out", str(tmp_path / "o"))
    cases = [
        ("slew", "--time", "1e-300", *out),
        ("modes", "--beam", str(big)),
        ("slew", "--beam", str(big), *out),
        ("slew", "--modes", "1000", *out),
        ("steer", "--from", str(deep), "--to", str(deep), *out),
    ]
    for args in cases:
        proc = run(*args, cwd=tmp_path)
        assert proc.returncode == 2, (args, proc.stderr)
        assert "Traceback" not in proc.stderr, args
        assert proc.stderr.count("\n") == 1 and proc.stderr.startswith("hubbeam"), args
    assert not (tmp_path / "o").exists()


_TEXT = st.text(alphabet=string.printable, max_size=200)


@settings(max_examples=150, deadline=None)
@given(_TEXT)
def test_state_file_parser_fuzz(tmp_path_factory, text):
    p = tmp_path_factory.mktemp("s") / "s.json"
    p.write_text(text)
    try:
        read_state(p, MODEL)
    except InputFileError:
        pass  # refused with a message naming the file: the only acceptable failure


_JSONISH = st.recursive(
    st.none() | st.booleans() | st.floats(allow_nan=True) | st.integers() | _TEXT,
    lambda inner: st.lists(inner, max_size=4) | st.dictionaries(_TEXT, inner, max_size=4),
    max_leaves=12,
)


@settings(max_examples=150, deadline=None)
@given(
    st.dictionaries(
        st.sampled_from(["angle", "angle_deg", "rate", "rate_deg", "q", "qdot", "profile"]),
        _JSONISH,
        max_size=4,
    )
)
def test_state_document_fuzz(tmp_path_factory, doc):
    p = tmp_path_factory.mktemp("s") / "s.json"
    p.write_text(json.dumps(doc))
    try:
        x = read_state(p, MODEL)
    except InputFileError:
        return
    assert x.shape == (MODEL.n_states,) and np.all(np.isfinite(x))


@settings(max_examples=150, deadline=None)
@given(
    st.dictionaries(
        st.sampled_from(
            [
                "name",
                "length",
                "EI",
                "rho",
                "E",
                "density",
                "width",
                "thickness",
                "offset",
                "hub_inertia",
                "other",
            ]
        ),
        st.floats(allow_nan=True, allow_infinity=True) | st.integers() | _TEXT | st.booleans(),
        max_size=7,
    )
)
def test_beam_file_fuzz(tmp_path_factory, doc):
    lines = []
    for k, v in doc.items():
        if isinstance(v, bool):
            lines.append(f"{k} = {'true' if v else 'false'}")
        elif isinstance(v, str):
            lines.append(f"{k} = {json.dumps(v)}")
        elif isinstance(v, float) and not np.isfinite(v):
            lines.append(f"{k} = {'nan' if np.isnan(v) else ('inf' if v > 0 else '-inf')}")
        else:
            lines.append(f"{k} = {v!r}")
    p = tmp_path_factory.mktemp("b") / "b.toml"
    p.write_text("\n".join(lines) + "\n")
    try:
        beam = load_beam(p)
    except BeamFileError:
        return
    assert beam.EI > 0 and beam.rho > 0 and beam.length > 0


@st.composite
def fuzz_problems(draw):
    """The adversarial pass's distribution: 1-12 modes, omega in [0.01, 30], T in [0.1, 3]."""
    n = draw(st.integers(1, 12))
    w = np.sort(np.array(draw(st.lists(st.floats(0.01, 30.0), min_size=n, max_size=n))))
    b = np.array(draw(st.lists(st.floats(0.01, 1.0), min_size=n, max_size=n)))
    b *= np.array(draw(st.lists(st.sampled_from([-1.0, 1.0]), min_size=n, max_size=n)))
    T = draw(st.floats(0.1, 3.0))
    family = draw(st.sampled_from(["blend-smooth", "blend-minimal", "paper"]))
    rtol = draw(st.sampled_from([1e-9, 1e-10]))
    seed = draw(st.integers(0, 2**31 - 1))
    return w, b, T, family, rtol, seed


@settings(max_examples=12, deadline=None)
@given(fuzz_problems())
def test_reported_error_bounds_another_simulation(problem):
    from hubbeam import FreeMotionBlend, MinimalPolynomial, MinimalTransition, SmoothTransition
    from hubbeam.errors import UncontrollableError
    from hubbeam.simulate import simulate

    w, b, T, family, rtol, seed = problem
    try:
        model = HubBeam.from_modal(w, b)
    except UncontrollableError:
        return  # repeated frequencies: refused, rightly
    fam = {
        "blend-smooth": FreeMotionBlend(SmoothTransition(2.0)),
        "blend-minimal": FreeMotionBlend(MinimalTransition()),
        "paper": MinimalPolynomial(),
    }[family]
    rng = np.random.default_rng(seed)
    x0, x1 = rng.normal(size=model.n_states), rng.normal(size=model.n_states)
    try:
        m = steer(model, x0, x1, 0.0, T, rtol=rtol, trajectory=fam)
    except PrecisionError:
        return  # an honest refusal
    shift = np.r_[m.x0[0], np.zeros(model.n_states - 1)]
    panels = max(20000, int(8 * w.max() * T))
    other = simulate(model, m.control, m.x0 - shift, (0.0, T), panels=panels, nodes_per_panel=24)
    measured = np.linalg.norm(other.x_final - (m.x1 - shift)) / m.verification.scale
    assert measured <= m.verification.terminal_error <= rtol


def test_baselines_refuse_what_they_cannot_do():
    from hubbeam import MinimalPolynomial, minimum_energy, shaped_rest_to_rest, spillover

    x0, x1 = MODEL.state(), MODEL.state(theta=1.0)
    # a 10 ms minimum-energy slew of the lab arm cannot be represented: refused, not a
    # terminal error of 35 with a negative "energy"
    with pytest.raises(PrecisionError, match="minimum-energy control reaches only"):
        minimum_energy(MODEL, x0, x1, 0.0, 0.01)
    for T in (1e-12, 1e-300):
        with pytest.raises(ValueError, match="too short"):
            minimum_energy(MODEL, x0, x1, 0.0, T)
    with pytest.raises(ValueError, match="subnormal"):
        minimum_energy(MODEL, x0, 1e-315 * x1, 0.0, 2.0)
    with pytest.raises(ValueError, match="too short"):
        shaped_rest_to_rest(MODEL, 1.0, 1e-300)
    with pytest.raises(ValueError, match="angle must be at most"):
        shaped_rest_to_rest(MODEL, 1e300, 2.0)
    for bad in ("mv", None):
        with pytest.raises(TypeError, match="not a hubbeam plan"):
            spillover(bad)
    with pytest.raises(TypeError, match=r"pass MinimalPolynomial\(\)"):
        steer(MODEL, x0, x1, 0.0, 2.0, trajectory=MinimalPolynomial)
    with pytest.raises(ValueError, match="booleans"):
        HubBeam.from_modal([True, 2.0], [0.5, 0.5])


def test_unreachable_limits_and_endless_slews_are_refused_at_once(tmp_path):
    from hubbeam import fastest_slew
    from hubbeam.limits import rigid_lower_bound

    # the rigid body's bang-bang time is a true lower bound: J phi'' = tau for the mean angle
    J = MODEL.rigid_inertia + MODEL.rho * float((MODEL.b**2).sum())
    assert J == pytest.approx(lab_arm().total_inertia, rel=1e-12)
    assert rigid_lower_bound(MODEL, 1.0, {"torque": 1.0}) == pytest.approx(2 * np.sqrt(J))
    with pytest.raises(ValueError, match=r"no slew .* can meet max_torque=1e-300: even the rigid"):
        fastest_slew(MODEL, 1.0, max_torque=1e-300)
    with pytest.raises(ValueError, match="predicted to take"):
        fastest_slew(MODEL, 1.0, max_torque=1e-6, budget=0.01)
    with pytest.raises(ValueError, match=r"over 1e\+07 s is predicted"):
        steer(MODEL, MODEL.state(), MODEL.state(1.0), 0.0, 1e7)
    for args in (("--max-torque", "1e-6"), ("--time", "1e6")):
        proc = run("slew", *args, "--out", str(tmp_path / "o"), cwd=tmp_path)
        assert proc.returncode == 2 and "--max-seconds" in proc.stderr, proc.stderr
        assert "Traceback" not in proc.stderr
