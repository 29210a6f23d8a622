"""Sweeps: the same rows whatever runs them, dispersions that reach the model, resumption."""

from __future__ import annotations

import concurrent.futures
import json
import math
import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import numpy as np
import pytest

pd = pytest.importorskip("pandas")
pytest.importorskip("pyarrow")

import hubbeam  # noqa: E402
from hubbeam import cli  # noqa: E402
from hubbeam.beam import lab_arm  # noqa: E402
from hubbeam.io import OutputExistsError  # noqa: E402
from hubbeam.model import HubBeam  # noqa: E402
from hubbeam.sensitivity import sensitivity  # noqa: E402
from hubbeam.simulate import simulate  # noqa: E402
from hubbeam.spillover import spillover  # noqa: E402
from hubbeam.steer import rest_to_rest  # noqa: E402
from hubbeam.study import load_study  # noqa: E402

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"

STUDY = """
seed = 5
samples = {samples}
truth_modes = 6
peak_samples = 41
[plan]
n_modes = 2
angle_deg = 60
duration = 1.5
[plans.paper]
family = "paper"
[plans.zvd]
family = "zvd"
[dispersions]
EI = {{ distribution = "uniform", percent = 10 }}
rho = {{ distribution = "normal", std_percent = 3, truncate = 3 }}
hub_inertia = {{ distribution = "uniform", percent = 20 }}
frequency_scale = {{ distribution = "normal", std = 0.01, truncate = 3 }}
"""


def _study(tmp_path: Path, samples: int = 6, text: str | None = None, name="study.toml"):
    path = tmp_path / name
    path.write_text(textwrap.dedent(text or STUDY.format(samples=samples)), encoding="utf-8")
    return path


def _frame(directory) -> pd.DataFrame:
    return hubbeam.sweep.read(directory)


# -- the name is a function and a module -------------------------------------------------------


def test_sweep_is_a_function_that_carries_read():
    import hubbeam.sweep  # (does not replace the function)

    assert callable(hubbeam.sweep) and not isinstance(hubbeam.sweep, type(sys))
    assert hubbeam.sweep.read is hubbeam.sweep_module.read
    from hubbeam.sweep import read, sweep

    assert sweep is hubbeam.sweep and read is hubbeam.sweep.read


def test_import_and_help_load_no_sweep_library():
    probe = (
        "import contextlib, io, sys\nimport hubbeam\nfrom hubbeam import cli\n"
        "with contextlib.suppress(SystemExit), contextlib.redirect_stdout(io.StringIO()):\n"
        "    cli.main(['sweep', '--help'])\n"
        "print(' '.join(m for m in ('dask', 'distributed', 'pandas', 'pyarrow', 'tqdm') "
        "if m in sys.modules))"
    )
    out = subprocess.run(
        [sys.executable, "-c", probe], capture_output=True, text=True, check=True, timeout=120
    )
    assert out.stdout.split() == []


def test_function_and_read_work_end_to_end(tmp_path):
    path = _study(tmp_path, samples=3)
    result = hubbeam.sweep(path, tmp_path / "o", workers=1)
    frame = hubbeam.sweep.read(tmp_path / "o")
    assert len(frame) == 6 and frame.attrs["complete"]
    assert list(frame["case"]) == [0, 0, 0, 1, 1, 1]
    assert list(frame["sample"]) == [0, 1, 2, 0, 1, 2]
    assert set(frame["plan"]) == {"paper", "zvd"}
    for name in ("samples.parquet", "summary.json", "cdf_residual_tip.png", "cdf_peak_torque.png"):
        assert (tmp_path / "o" / name).is_file(), name
    for p in ("EI", "rho", "hub_inertia", "frequency_scale"):
        assert (tmp_path / "o" / f"residual_tip_vs_{p}.png").is_file()
    worst = result.summary["cases"][0]["worst"]
    row = frame[(frame["case"] == 0) & (frame["sample"] == worst["sample"])].iloc[0]
    assert row["residual_tip"] == frame[frame["case"] == 0]["residual_tip"].max()
    assert worst["parameters"]["EI"] == row["EI"]
    tips = np.sort(frame[frame["case"] == 1]["residual_tip"].to_numpy())
    p50 = result.summary["cases"][1]["metrics"]["residual_tip"]["percentiles"]["50"]
    assert p50 == pytest.approx(0.5 * (tips[1] + tips[1]))  # 3 samples: the middle one


# -- bit for bit, whatever runs the samples -----------------------------------------------------


@pytest.fixture(scope="module")
def serial(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("serial")
    path = _study(tmp, samples=8)
    hubbeam.sweep(path, tmp / "o", workers=1, plot=False, batch_size=8)
    return path, tmp / "o"


def test_local_cluster_and_shuffled_batches_give_identical_rows(serial, tmp_path):
    path, reference = serial
    out = tmp_path / "cluster"
    result = hubbeam.sweep(path, out, workers=2, plot=False, batch_size=3, shuffle=1)
    assert result.batches_run == 2 * 3
    pd.testing.assert_frame_equal(_frame(out), _frame(reference), check_exact=True)
    assert (out / "samples.parquet").read_bytes() == (reference / "samples.parquet").read_bytes()


def test_identical_rows_where_blas_would_use_threads(tmp_path):
    """A truth model large enough for a multi-threaded BLAS to split its products: every
    batch runs BLAS on one thread (threadpoolctl), in this process as in Dask's workers."""
    pytest.importorskip("threadpoolctl", reason="the sweep extra's threadpoolctl pins BLAS")
    text = STUDY.format(samples=4).replace("truth_modes = 6", "truth_modes = 30")
    text = text.replace("n_modes = 2", "n_modes = 10").replace('[plans.zvd]\nfamily = "zvd"\n', "")
    path = _study(tmp_path, text=text)
    hubbeam.sweep(path, tmp_path / "serial", workers=1, plot=False)
    hubbeam.sweep(path, tmp_path / "cluster", workers=2, plot=False, batch_size=1)
    serial = (tmp_path / "serial" / "samples.parquet").read_bytes()
    assert serial == (tmp_path / "cluster" / "samples.parquet").read_bytes()


def test_optimal_plans_are_identical_in_this_process_and_in_a_worker(tmp_path):
    """The plans (an Optimal one's convex program among them) ran with this process's
    multi-threaded BLAS when serial, with one thread in a worker: the optimal rows of the
    worked study differed by up to 2e-9 m of residual tip. Plans now run on one BLAS
    thread wherever they run."""
    pytest.importorskip("threadpoolctl", reason="the sweep extra's threadpoolctl pins BLAS")
    text = (EXAMPLES / "study_ei.toml").read_text(encoding="utf-8")
    path = _study(tmp_path, text=text.replace("samples = 2000", "samples = 2"))
    hubbeam.sweep(path, tmp_path / "serial", workers=1, plot=False)
    hubbeam.sweep(path, tmp_path / "cluster", workers=2, plot=False, batch_size=1)
    serial = (tmp_path / "serial" / "samples.parquet").read_bytes()
    assert serial == (tmp_path / "cluster" / "samples.parquet").read_bytes()

    a = json.loads((tmp_path / "serial" / "plans.json").read_text(encoding="utf-8"))
    b = json.loads((tmp_path / "cluster" / "plans.json").read_text(encoding="utf-8"))
    assert _without_plan_time(a) == _without_plan_time(b)


def _without_plan_time(obj):
    if isinstance(obj, dict):
        return {k: _without_plan_time(v) for k, v in obj.items() if k != "plan_time"}
    if isinstance(obj, list):
        return [_without_plan_time(v) for v in obj]
    return obj


def test_thread_pool_and_odd_batches_give_identical_rows(serial, tmp_path):
    path, reference = serial
    out = tmp_path / "threads"
    with concurrent.futures.ThreadPoolExecutor(2) as pool:
        hubbeam.sweep(path, out, executor=pool, plot=False, batch_size=5, shuffle=7)
    pd.testing.assert_frame_equal(_frame(out), _frame(reference), check_exact=True)


def test_a_batch_is_the_same_rows_in_any_order(serial):
    path, reference = serial
    study = load_study(path)
    blob = (reference / "plans" / "case-0000.pickle").read_bytes()
    rows = hubbeam.sweep.run_batch(study, blob, 0, [7, 2, 5])
    frame = _frame(reference)
    expect = frame[frame["case"] == 0].set_index("sample").loc[[7, 2, 5]]
    for col in ("EI", "residual_tip", "peak_torque", "residual_energy"):
        assert rows[col] == list(expect[col]), col


# -- the dispersions reach the model ------------------------------------------------------------


def test_ei_alone_scales_the_first_frequency_as_its_square_root(tmp_path):
    text = STUDY.format(samples=12).split("[dispersions]")[0]
    text += '[dispersions]\nEI = { distribution = "normal", std_percent = 8, truncate = 3 }\n'
    path = _study(tmp_path, text=text)
    hubbeam.sweep(path, tmp_path / "o", workers=1, plot=False)
    frame = _frame(tmp_path / "o")
    arm = lab_arm()
    # omega_1 = sqrt(EI / rho) (B_1 / l)^2 with B_1 = 1.8751040687119611 (cos B cosh B = -1)
    omega_nominal = math.sqrt(arm.EI / arm.rho) * (1.8751040687119611 / arm.length) ** 2
    for _, row in frame.iterrows():
        expected = omega_nominal * math.sqrt(row["EI"] / arm.EI)
        assert row["frequency_1"] == pytest.approx(expected, rel=1e-13)
    assert frame["EI"].std() > 0.03 * arm.EI  # the samples really differ
    assert frame.groupby("sample")["EI"].nunique().max() == 1  # same arm in every case


def test_nominal_record_matches_spillover(tmp_path):
    text = STUDY.format(samples=1).split("[dispersions]")[0]
    path = _study(tmp_path, text=text)
    hubbeam.sweep(path, tmp_path / "o", workers=1, plot=False)
    record = json.loads((tmp_path / "o" / "plans.json").read_text())["cases"][0]
    m = rest_to_rest(HubBeam(lab_arm(), 2), math.radians(60), 1.5)
    spill = spillover(m, truth_modes=6)
    nominal = record["nominal"]
    assert nominal["residual_energy"] == pytest.approx(spill.energy, rel=1e-9)
    assert nominal["residual_tip"] == pytest.approx(spill.tip_amplitude, rel=1e-9)
    assert nominal["residual_root_moment"] == pytest.approx(spill.root_moment_amplitude, rel=1e-9)
    row = _frame(tmp_path / "o").iloc[0]  # no dispersion: every sample is the nominal arm
    assert row["residual_tip"] == pytest.approx(spill.tip_amplitude, rel=1e-9)
    # the peaks: max over the study's 41 uniform times of the truth model's own torque and
    # root moment along a separately simulated trajectory
    truth = HubBeam(lab_arm(), 6)
    times = np.linspace(m.t0, m.t1, 41)
    sim = simulate(truth, m.control, np.zeros(truth.n_states), (m.t0, m.t1), times=times)
    tau = truth.torque(m.control(times), sim.x)
    assert row["peak_torque"] == pytest.approx(np.max(np.abs(tau)), rel=1e-12)
    moment = truth.root_moment(sim.x)
    assert row["peak_root_moment"] == pytest.approx(np.max(np.abs(moment)), rel=1e-12)
    assert row["peak_torque"] == pytest.approx(m.peak_torque, rel=0.05)  # N = 2 vs M = 6 modes


def test_frequency_scale_matches_sensitivity(tmp_path):
    text = STUDY.format(samples=1).split("[dispersions]")[0]
    text += '[dispersions]\nfrequency_scale = { distribution = "fixed", value = 1.04 }\n'
    path = _study(tmp_path, text=text)
    hubbeam.sweep(path, tmp_path / "o", workers=1, plot=False)
    row = _frame(tmp_path / "o").iloc[0]
    m = rest_to_rest(HubBeam(lab_arm(), 2), math.radians(60), 1.5)
    sens = sensitivity(m, band=0.04, points=3, truth_modes=6)
    assert row["residual_energy"] == pytest.approx(sens.residual_energy[2], rel=1e-8)
    assert row["residual_tip"] == pytest.approx(sens.tip_amplitude[2], rel=1e-8)
    assert row["residual_root_moment"] == pytest.approx(sens.root_moment_amplitude[2], rel=1e-8)


def test_hub_inertia_enters_the_torque_only(tmp_path):
    text = STUDY.format(samples=4).split("[dispersions]")[0]
    text += '[dispersions]\nhub_inertia = { distribution = "uniform", low = 0.05, high = 0.3 }\n'
    path = _study(tmp_path, text=text)
    hubbeam.sweep(path, tmp_path / "o", workers=1, plot=False)
    frame = _frame(tmp_path / "o")
    paper = frame[frame["case"] == 0]
    assert paper["residual_tip"].nunique() == 1  # the hub motion is prescribed
    assert paper["peak_torque"].nunique() == 4
    order = np.argsort(paper["hub_inertia"].to_numpy())
    assert np.all(np.diff(paper["peak_torque"].to_numpy()[order]) > 0)


# -- output directories, resumption, interruption -----------------------------------------------


def test_rerun_resumes_and_other_outputs_are_refused(tmp_path):
    path = _study(tmp_path, samples=2)
    out = tmp_path / "o"
    first = hubbeam.sweep(path, out, workers=1, plot=False)
    again = hubbeam.sweep(path, out, workers=1, plot=False)
    assert again.batches_run == 0 and again.batches_resumed == first.batches_run
    other = _study(tmp_path, samples=3, name="other.toml")
    with pytest.raises(OutputExistsError, match="another study"):
        hubbeam.sweep(other, out, workers=1, plot=False)
    assert len(hubbeam.sweep(other, out, workers=1, plot=False, force=True).frame()) == 6
    foreign = tmp_path / "mine"
    foreign.mkdir()
    (foreign / "notes.txt").write_text("keep")
    for force in (False, True):
        with pytest.raises(OutputExistsError):
            hubbeam.sweep(path, foreign, workers=1, plot=False, force=force)
    assert (foreign / "notes.txt").read_text() == "keep"


def test_out_below_a_file_is_refused_naming_the_file(tmp_path):
    """It was refused by mkdir, as "f1/x: Not a directory"."""
    path = _study(tmp_path, samples=2)
    (tmp_path / "f1").write_text("mine")
    with pytest.raises(OutputExistsError, match=r"f1 is not a directory: .*f1/x cannot be"):
        hubbeam.sweep(path, tmp_path / "f1" / "x", workers=1, plot=False)
    assert (tmp_path / "f1").read_text() == "mine"


def test_force_from_the_sweeps_own_study_file_keeps_it(tmp_path):
    """Rerunning with --force from the study.toml inside the sweep directory: the study is
    read before anything is replaced, so the copy still holds it (it used to be emptied)."""
    path = _study(tmp_path, samples=2)
    out = tmp_path / "o"
    hubbeam.sweep(path, out, workers=1, plot=False)
    text = (out / "study.toml").read_text()
    assert text == path.read_text()
    again = hubbeam.sweep(out / "study.toml", out, workers=1, plot=False, force=True)
    assert (out / "study.toml").read_text() == text
    assert len(again.frame()) == 4


@pytest.mark.parametrize(
    "where",
    ["batches/my_analysis.ipynb", "residual_my_figure.png", "plans/mine/keep.txt", "notes.txt"],
)
def test_force_refuses_a_sweep_directory_holding_user_files(tmp_path, where):
    """--force replaces only files a sweep writes, by exact name, inside plans/ and
    batches/ too: a user's file anywhere in the directory is refused and kept."""
    path = _study(tmp_path, samples=2)
    out = tmp_path / "o"
    hubbeam.sweep(path, out, workers=1, plot=False)
    mine = out / where
    mine.parent.mkdir(parents=True, exist_ok=True)
    mine.write_text("keep")
    with pytest.raises(OutputExistsError, match=where.split("/")[0]):
        hubbeam.sweep(path, out, workers=1, plot=False, force=True)
    assert mine.read_text() == "keep"
    assert (out / "samples.parquet").exists()  # nothing of the sweep was removed either


def test_force_replaces_a_sweep_with_the_temporaries_of_a_killed_run(tmp_path):
    path = _study(tmp_path, samples=2)
    out = tmp_path / "o"
    hubbeam.sweep(path, out, workers=1, plot=False)
    (out / "batches" / ".case-0000-batch-000001.tmp-0123abcd.parquet").write_text("x")
    (out / ".summary.tmp-89abcdef.json").write_text("x")
    again = hubbeam.sweep(path, out, workers=1, plot=False, force=True)
    assert len(again.frame()) == 4
    assert not list(out.glob(".*tmp*")) and not list((out / "batches").glob(".*"))


def test_own_names_of_large_sweeps():
    """Case and batch numbers grow past 4 and 6 digits: still the sweep's own names."""
    from hubbeam.sweep import _OWN_ENTRIES, _batch_path

    assert _OWN_ENTRIES["plans"].fullmatch("case-10000.pickle")
    assert _OWN_ENTRIES["batches"].fullmatch(_batch_path(Path("o"), 10000, 1000000).name)
    assert not _OWN_ENTRIES["batches"].fullmatch("case-1-batch-000001.parquet")


def test_read_of_an_unfinished_sweep(tmp_path):
    path = _study(tmp_path, samples=4)
    out = tmp_path / "o"
    hubbeam.sweep(path, out, workers=1, plot=False, batch_size=2)
    for name in ("samples.parquet", "batches/case-0001-batch-000001.parquet"):
        (out / name).unlink()
    frame = hubbeam.sweep.read(out)
    assert len(frame) == 6 and not frame.attrs["complete"]
    with pytest.raises(FileNotFoundError):
        hubbeam.sweep.read(tmp_path)


def test_sigint_keeps_finished_batches_and_rerun_gives_the_same_file(tmp_path):
    path = _study(tmp_path, samples=40)
    text = path.read_text().replace("truth_modes = 6", "truth_modes = 14\nbatch_size = 2")
    path.write_text(text)
    env = {**os.environ, "MPLBACKEND": "Agg"}
    command = [sys.executable, "-m", "hubbeam", "sweep", str(path), "--workers", "1"]
    proc = subprocess.Popen(
        [*command, "--out", "o", "--no-plot"],
        cwd=tmp_path,
        env=env,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    batches = tmp_path / "o" / "batches"
    deadline = time.monotonic() + 240
    while time.monotonic() < deadline and proc.poll() is None:
        if batches.is_dir() and len(list(batches.glob("*.parquet"))) >= 3:
            break
        time.sleep(0.05)
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=240)
    if proc.returncode == 0:  # pragma: no cover - a very fast machine finished first
        pytest.skip("the sweep finished before the signal")
    assert proc.returncode == 130, err
    assert "interrupted" in err and "Traceback" not in err
    kept = {p.name: p.read_bytes() for p in batches.glob("*.parquet")}
    assert 3 <= len(kept) < 40
    assert not list(batches.glob(".*"))  # no temporary file left behind
    rerun = subprocess.run(
        [*command, "--out", "o", "--no-plot"],
        cwd=tmp_path,
        env=env,
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert rerun.returncode == 0, rerun.stderr
    assert f"{len(kept)} resumed" in rerun.stdout
    for name, data in kept.items():
        assert (batches / name).read_bytes() == data  # finished batches kept, not redone
    whole = subprocess.run(
        [*command, "--out", "whole", "--no-plot"],
        cwd=tmp_path,
        env=env,
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert whole.returncode == 0, whole.stderr
    assert (tmp_path / "o" / "samples.parquet").read_bytes() == (
        tmp_path / "whole" / "samples.parquet"
    ).read_bytes()


def test_cli_refuses_a_bad_study_before_any_work(tmp_path, capsys):
    text = STUDY.format(samples=2).replace("seed = 5\n", "")
    path = _study(tmp_path, text=text)
    assert cli.main(["sweep", str(path), "--out", str(tmp_path / "o"), "--workers", "1"]) == 2
    err = capsys.readouterr().err
    assert str(path) in err and "seed" in err
    assert not (tmp_path / "o").exists()


def test_cli_runs_a_study(tmp_path, capsys):
    path = _study(tmp_path, samples=2)
    out = tmp_path / "o"
    assert cli.main(["sweep", str(path), "--out", str(out), "--workers", "1", "--no-plot"]) == 0
    printed = capsys.readouterr().out
    assert "residual_tip per case" in printed and "paper" in printed and "zvd" in printed
    assert len(hubbeam.sweep.read(out)) == 4


def test_sigint_stops_a_cluster_run_at_once(tmp_path):
    path = _study(tmp_path, samples=40)
    text = path.read_text().replace("truth_modes = 6", "truth_modes = 14\nbatch_size = 2")
    path.write_text(text)
    proc = subprocess.Popen(
        [sys.executable, "-m", "hubbeam", "sweep", str(path), "--workers", "2", "--out", "o"],
        cwd=tmp_path,
        env={**os.environ, "MPLBACKEND": "Agg"},
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    batches = tmp_path / "o" / "batches"
    deadline = time.monotonic() + 240
    while time.monotonic() < deadline and proc.poll() is None:
        if batches.is_dir() and len(list(batches.glob("*.parquet"))) >= 2:
            break
        time.sleep(0.05)
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=120)  # the wait polls: no hang in the scheduler call
    if proc.returncode == 0:  # pragma: no cover - a very fast machine finished first
        pytest.skip("the sweep finished before the signal")
    assert proc.returncode == 130, err
    assert "interrupted" in err
    kept = len(list(batches.glob("*.parquet")))
    assert kept >= 2 and not list(batches.glob(".*"))
