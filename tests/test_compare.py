"""The comparison runs end to end on a small case and reports every method honestly."""

from __future__ import annotations

import csv
import json
import math

import numpy as np
import pytest

from hubbeam.beam import lab_arm
from hubbeam.compare import METHODS, Comparison, compare, compare_main
from hubbeam.model import HubBeam

ERRORS = [-0.1, 0.0, 0.1]


@pytest.fixture(scope="module")
def small() -> Comparison:
    return compare(
        lab_arm(), math.pi / 2, 2.0, 2, truth_modes=10, frequency_errors=ERRORS, samples=401
    )


def test_every_method_has_a_row(small):
    assert [r.method for r in small.rows] == list(METHODS)
    for r in small.rows:
        if r.method == "python-control":
            assert r.status in ("ok", "raised", "unavailable")
        else:
            assert r.ok, r.message


def test_each_method_reaches_its_claim(small):
    for name in ("hubbeam", "gramian", "zv", "zvd", "zv-fit", "zvd-fit"):
        r = small.row(name)
        assert r.terminal_error <= 1e-9, name
        assert len(r.sensitivity) == len(ERRORS)
        # e = 0 is the nominal truth: the same number from the combined simulation
        assert r.sensitivity[1] == pytest.approx(r.residual_energy, rel=1e-6, abs=1e-30)
        assert r.peak_control > 0 and r.control_energy > 0 and r.peak_torque > 0
    model = HubBeam(lab_arm(), 2)
    zv, zvd = small.row("zv"), small.row("zvd")
    assert zv.extension == pytest.approx(sum(math.pi / w for w in model.omega))
    assert zvd.extension == pytest.approx(2 * zv.extension)
    for name in ("hubbeam", "gramian", "zv-fit", "zvd-fit"):
        assert small.row(name).extension == pytest.approx(0.0, abs=1e-12)
    # fitting the shaped maneuver into the same duration costs peak acceleration
    assert small.row("zv-fit").peak_control > zv.peak_control
    assert small.row("zvd-fit").peak_control > zvd.peak_control


def test_python_control_is_verified_not_trusted(small):
    r = small.row("python-control")
    if r.status == "ok":
        assert "claims" in r.message
        assert math.isfinite(r.terminal_error)
    elif r.status == "raised":
        assert r.message


def test_python_control_failure_is_recorded():
    pytest.importorskip("control")
    calls = []
    c = compare(
        lab_arm(),
        1.0,
        2.0,
        4,
        truth_modes=4,
        frequency_errors=[0.0],
        methods=["python-control"],
        progress=lambda f, label: calls.append((f, label)),
    )
    assert calls == [(0.0, "python-control"), (1.0, "done")]
    r = c.row("python-control")
    assert r.status == "raised"
    assert "controllable" in r.message
    assert "raised" in c.to_table()


def test_fit_variant_that_does_not_fit_is_reported():
    c = compare(lab_arm(), 1.0, 0.1, 1, truth_modes=1, frequency_errors=[0.0], methods=["zvd-fit"])
    r = c.row("zvd-fit")
    assert r.status == "raised" and "longer than the duration" in r.message


def test_residual_definitions(small):
    """The tip amplitude is sum_j |u_j(l)| a_j: check it bounds a long free-motion window."""
    r = small.row("gramian")
    truth = HubBeam(lab_arm(), 10)
    from hubbeam.simulate import free_response, simulate

    x = simulate(truth, r.control, np.zeros(truth.n_states), (r.t0, r.t1)).x_final
    t = np.linspace(r.t1, r.t1 + 50.0, 200001)
    w_tip = truth.tip_deflection(free_response(truth, x, t, t0=r.t1))
    assert np.max(np.abs(w_tip)) <= r.residual_tip * (1 + 1e-9)
    assert np.max(np.abs(w_tip)) >= 0.5 * r.residual_tip
    rms = math.sqrt(np.mean(w_tip**2))
    assert rms == pytest.approx(r.residual_tip_rms, rel=0.05)
    assert r.residual_energy == pytest.approx(float(truth.elastic_energy(x)), rel=1e-12)


def test_table_json_csv_figures(small, tmp_path):
    table = small.to_table()
    for name in METHODS:
        assert name in table
    p = small.to_json(tmp_path / "c.json")
    doc = json.loads(p.read_text())
    assert doc["n_modes"] == 2 and len(doc["rows"]) == len(small.rows)
    assert doc["rows"][0]["method"] == "hubbeam"
    assert doc["rows"][0]["sensitivity"][1] == pytest.approx(small.rows[0].sensitivity[1])
    q = small.to_csv(tmp_path / "c.csv")
    rows = list(csv.DictReader(q.open()))
    assert [r["method"] for r in rows] == [r.method for r in small.rows]
    gram = [r["method"] for r in rows].index("gramian")
    assert float(rows[gram]["peak_control"]) == pytest.approx(small.row("gramian").peak_control)
    figs = small.plot(tmp_path / "figs")
    assert len(figs) == 2
    for f in figs:
        assert f.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert not [f for f in tmp_path.rglob(".*") if f.is_file()]  # no temporary files left
    ratios = small.ratios()
    assert ratios["hubbeam"]["peak_control"] == pytest.approx(1.0)


def test_compare_main_writes_files(tmp_path, capsys):
    argv = [
        "-n",
        "1",
        "--truth-modes",
        "3",
        "--errors",
        "3",
        "--methods",
        "gramian,zv",
        "--no-plot",
        "-o",
        str(tmp_path),
    ]
    assert compare_main(argv) == 0
    out = capsys.readouterr().out
    assert "gramian" in out and "zv" in out
    assert (tmp_path / "compare_N1.json").exists() and (tmp_path / "compare_N1.csv").exists()
    assert compare_main(["-n", "0"]) == 2


@pytest.mark.parametrize(
    ("kwargs", "word"),
    [
        ({"n_modes": 0}, "n_modes"),
        ({"truth_modes": 1}, "truth_modes"),
        ({"duration": 0.0}, "duration"),
        ({"frequency_errors": [1.5]}, "frequency_errors"),
        ({"methods": ["lqr"]}, "methods"),
        ({"shaping_profile": "trapezoid"}, "shaping_profile"),
        ({"model_or_beam": "arm"}, "model_or_beam"),
    ],
)
def test_bad_input(kwargs, word):
    args = {"model_or_beam": lab_arm(), "angle": 1.0, "duration": 2.0, "n_modes": 2}
    args.update(kwargs)
    with pytest.raises(ValueError, match=word):
        compare(**args)


@pytest.mark.parametrize(
    ("kwargs", "word"), [({"methods": None}, "methods"), ({"progress": 3}, "progress")]
)
def test_wrong_types_are_named(kwargs, word):
    """methods=None and progress=3 failed inside the loop ("'NoneType' object is not
    iterable", "'int' object is not callable")."""
    with pytest.raises(TypeError, match=word):
        compare(lab_arm(), 1.0, 2.0, 2, **kwargs)


@pytest.mark.parametrize(
    ("argv", "words"),
    [
        # ran without limit: the Gramian alone takes 22 s at N = 100, 60 s at N = 200
        (
            ["--modes", "3000", "--truth-modes", "3000", "--methods", "gramian"],
            "predicted to take",
        ),
        (["--modes", "3", "--errors", "100000"], "raise --max-seconds"),
        (["--modes", "100"], "--truth-modes (60)"),
    ],
)
def test_cli_compare_refuses_at_once_what_it_cannot_finish(
    tmp_path, capsys, monkeypatch, argv, words
):
    import hubbeam.compare as module

    def never(*args, **kwargs):  # a refusal comes before any method runs
        raise AssertionError("compare ran")

    monkeypatch.setattr(module, "compare", never)
    assert compare_main([*argv, "--no-plot", "--out", str(tmp_path / "o")]) == 2
    assert words in capsys.readouterr().err
    assert not (tmp_path / "o").exists()


def test_cli_compare_checks_out_before_computing(tmp_path, capsys):
    """``-o`` naming a file failed only after the whole comparison, with "File exists"."""
    (tmp_path / "f1").write_text("mine")
    argv = ["--modes", "1", "--methods", "zv", "--no-plot"]
    assert compare_main([*argv, "--out", str(tmp_path / "f1")]) == 2
    assert "f1 exists and is not a directory" in capsys.readouterr().err
    assert compare_main([*argv, "--out", str(tmp_path / "f1" / "x")]) == 2
    assert "is not a directory" in capsys.readouterr().err
    assert (tmp_path / "f1").read_text() == "mine"


def test_cli_compare_never_overwrites_without_force(tmp_path, capsys):
    # the file handling is what is tested: two cheap methods suffice
    args = ["--modes", "1", "--truth-modes", "4", "--errors", "1", "--time", "2", "--no-plot"]
    args += ["--methods", "hubbeam,zv"]
    out = ["--out", str(tmp_path)]
    (tmp_path / "notes.txt").write_text("mine")
    assert compare_main([*args, *out]) == 0
    first = (tmp_path / "compare_N1.json").read_text()
    assert compare_main([*args, *out]) == 2
    assert "--force" in capsys.readouterr().err
    assert (tmp_path / "compare_N1.json").read_text() == first
    assert compare_main([*args, *out, "--force"]) == 0
    assert (tmp_path / "notes.txt").read_text() == "mine"


def test_optimal_row_is_robust_where_the_paper_is_not(small):
    opt, paper = small.row("hubbeam-optimal"), small.row("hubbeam")
    assert opt.ok and opt.terminal_error <= 1e-9
    # measured by compare's own simulation of the truth (not by the optimizer): within the
    # +-10% band the residual stays near the 1e-10 J it was planned for, far below the paper's
    assert max(opt.sensitivity) < 1e-3 * max(paper.sensitivity)
    assert max(opt.sensitivity) <= 2e-10
