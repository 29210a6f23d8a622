"""Study files: every mistake named with its key and file, before any work; the sampling."""

from __future__ import annotations

import math
import textwrap

import numpy as np
import pytest

from hubbeam.beam import Beam, lab_arm
from hubbeam.study import PARAMETERS, StudyError, load_study, perturbed_beam, sample_parameters

BASE = """
seed = 11
samples = 8
truth_modes = 6
[plan]
family = "paper"
n_modes = 2
angle_deg = 45
duration = 2.0
"""


def _write(tmp_path, text: str, name: str = "study.toml"):
    path = tmp_path / name
    path.write_text(textwrap.dedent(text), encoding="utf-8")
    return path


def _error(tmp_path, text: str) -> str:
    path = _write(tmp_path, text)
    with pytest.raises(StudyError) as info:
        load_study(path)
    message = str(info.value)
    assert str(path) in message
    return message


def test_a_good_study_loads(tmp_path):
    s = load_study(
        _write(tmp_path, BASE + '[dispersions]\nEI = {distribution="uniform", percent=10}\n')
    )
    assert s.samples == 8 and s.seed == 11 and s.parameters == ("EI",)
    assert s.plans[0].family == "paper" and s.plans[0].angle == pytest.approx(math.pi / 4)
    d = s.dispersions[0]
    assert (d.a, d.b) == pytest.approx((0.9 * lab_arm().EI, 1.1 * lab_arm().EI), rel=1e-15)


@pytest.mark.parametrize(
    ("extra", "key", "words"),
    [
        ('youngs = {distribution="uniform", percent=1}', "dispersions.youngs", "unknown key"),
        ('EI = {distribution="normal", std=-1.0, truncate=2}', "dispersions.EI.std", ">= 0"),
        ('EI = {distribution="normal", std_percent=5}', "dispersions.EI", "without truncation"),
        ('EI = {distribution="normal", std_percent=40, truncate=3}', "dispersions.EI", "not > 0"),
        ('rho = {distribution="uniform", percent=120}', "dispersions.rho", "not > 0"),
        ('EI = {distribution="gaussian", std=1}', "dispersions.EI.distribution", "one of"),
        ('EI = {distribution="uniform", percent=10, std=1}', "dispersions.EI.std", "unknown"),
        ('offset = {distribution="fixed", value=-0.1}', "dispersions.offset", ">= 0"),
        # accepted, then each draw (kept by rejection) waited practically forever
        (
            'EI = {distribution="normal", std_percent=10, truncate=1e-9}',
            "dispersions.EI.truncate",
            "must be at least 0.1 standard deviations",
        ),
    ],
)
def test_bad_dispersions_are_named(tmp_path, extra, key, words):
    message = _error(tmp_path, BASE + "[dispersions]\n" + extra + "\n")
    assert f"{key}:" in message and words in message


def test_truth_with_fewer_modes_than_a_plan_is_refused(tmp_path):
    """A 2-mode truth for a 4-mode plan was accepted, and its residuals measured on a model
    without two of the plan's own modes (4.75e-17 m)."""
    text = BASE.replace("truth_modes = 6", "truth_modes = 2").replace("n_modes = 2", "n_modes = 4")
    message = _error(tmp_path, text + '[dispersions]\nEI = {distribution="uniform", percent=1}\n')
    assert "truth_modes: 2 is fewer than the 4 modes of plan" in message


def test_missing_seed_is_named(tmp_path):
    message = _error(tmp_path, BASE.replace("seed = 11\n", ""))
    assert "seed: missing" in message


@pytest.mark.parametrize(
    ("old", "new", "key"),
    [
        ("samples = 8", "samples = 0", "samples"),
        ("samples = 8", "sample = 8", "sample"),
        ('family = "paper"', 'family = "bang"', "plan.family"),
        ("duration = 2.0", "duration = -2.0", "plan.duration"),
        ("duration = 2.0", "", "plan.duration"),
        ("n_modes = 2", "n_modes = 2\nspread = 3", "plan.spread"),
    ],
)
def test_bad_plans_are_named(tmp_path, old, new, key):
    message = _error(tmp_path, BASE.replace(old, new))
    assert f"{key}:" in message


def test_optimal_options_are_checked_at_load(tmp_path):
    text = BASE.replace('family = "paper"', 'family = "optimal"\nobjective = "fastest"')
    assert "objective" in _error(tmp_path, text)


def test_not_toml_and_missing_file(tmp_path):
    assert "not a valid TOML" in _error(tmp_path, "seed = = 3")
    with pytest.raises(StudyError, match="cannot read"):
        load_study(tmp_path / "absent.toml")


def test_payload_needs_the_field(tmp_path):
    text = BASE + '[dispersions]\ntip_mass = {distribution="uniform", low=0.1, high=0.2}\n'
    if hasattr(lab_arm(), "tip_mass"):
        assert load_study(_write(tmp_path, text)).parameters == ("tip_mass",)
    else:
        message = _error(tmp_path, text)
        assert "dispersions.tip_mass" in message and "no field 'tip_mass'" in message


@pytest.mark.skipif(
    not hasattr(Beam(length=1.0, EI=1.0, rho=1.0), "tip_mass"),
    reason="this Beam has no tip_mass field yet (added on another branch)",
)
def test_payload_reaches_the_beam(tmp_path):
    text = BASE.replace("[plan]", "[beam]\ntip_mass = 0.2\n[plan]")
    text += '[dispersions]\ntip_mass = {distribution="uniform", percent=40}\n'
    s = load_study(_write(tmp_path, text))
    for i in range(5):
        params = sample_parameters(s, i)
        beam, _ = perturbed_beam(s, params)
        assert beam.tip_mass == params["tip_mass"]
        assert 0.12 <= beam.tip_mass <= 0.28


@pytest.mark.skipif(
    not hasattr(Beam(length=1.0, EI=1.0, rho=1.0), "damping"),
    reason="this Beam has no damping field yet (added on another branch)",
)
def test_damping_reaches_the_beam(tmp_path):
    text = BASE + '[dispersions]\ndamping = {distribution="uniform", low=0.0, high=0.02}\n'
    s = load_study(_write(tmp_path, text))
    beam, _ = perturbed_beam(s, sample_parameters(s, 3))
    assert beam.damping == sample_parameters(s, 3)["damping"]


def test_samples_come_from_numpys_spawned_children(tmp_path):
    text = BASE + textwrap.dedent(
        """
        [dispersions]
        EI = {distribution="uniform", percent=10}
        frequency_scale = {distribution="normal", std=0.01, truncate=4}
        """
    )
    s = load_study(_write(tmp_path, text))
    children = np.random.SeedSequence(11).spawn(8)
    for i in range(8):
        params = sample_parameters(s, i)
        streams = children[i].spawn(len(PARAMETERS))
        u = np.random.default_rng(streams[PARAMETERS.index("EI")]).random()
        assert params["EI"] == 0.9 * lab_arm().EI + (0.2 * lab_arm().EI) * u
        z = np.random.default_rng(streams[PARAMETERS.index("frequency_scale")]).standard_normal()
        assert params["frequency_scale"] == 1.0 + 0.01 * z  # |z| < 4 on these seeds


def test_samples_do_not_depend_on_order_or_other_dispersions(tmp_path):
    one = load_study(
        _write(tmp_path, BASE + '[dispersions]\nEI = {distribution="uniform", percent=10}\n', "a")
    )
    two = load_study(
        _write(
            tmp_path,
            BASE
            + '[dispersions]\nrho = {distribution="uniform", percent=5}\n'
            + 'EI = {distribution="uniform", percent=10}\n',
            "b",
        )
    )
    forward = [sample_parameters(one, i)["EI"] for i in range(8)]
    backward = [sample_parameters(two, i)["EI"] for i in reversed(range(8))][::-1]
    assert forward == backward


def test_truncated_normal_stays_within_bounds(tmp_path):
    text = BASE + '[dispersions]\nrho = {distribution="normal", std_percent=10, truncate=1}\n'
    s = load_study(_write(tmp_path, text))
    rho0 = lab_arm().rho
    values = np.array([sample_parameters(s, i)["rho"] for i in range(400)])
    assert np.all(np.abs(values - rho0) <= 0.1 * rho0 * (1 + 1e-12))
    assert values.std() < 0.1 * rho0  # truncation narrows it (untruncated: 0.1 rho0)


def test_grid_crosses_plans(tmp_path):
    text = BASE.replace('[plan]\nfamily = "paper"', "[plan]")
    text += '[plans.a]\nfamily = "paper"\n[plans.b]\nfamily = "zvd"\n'
    text += "[grid]\nduration = [1.5, 2.5]\n"
    s = load_study(_write(tmp_path, text))
    assert [(p.name, p.duration) for p in s.plans] == [
        ("a", 1.5),
        ("b", 1.5),
        ("a", 2.5),
        ("b", 2.5),
    ]
    assert s.grid == ({"duration": 1.5},) * 2 + ({"duration": 2.5},) * 2
