"""Uncertainty and design studies: a nominal plan against thousands of perturbed arms.

:func:`sweep` runs a study file (:mod:`hubbeam.study`): every case (each plan at each
point of the design grid) is planned once on the nominal arm, then its hub motion
``v(t)`` is applied to ``samples`` perturbed arms, each simulated on a truth model of ``M``
modes by the independent simulator (:func:`hubbeam.simulate.simulate`, as in
:func:`hubbeam.spillover.spillover`). ``hubbeam.sweep(...)`` is this function and
``hubbeam.sweep.read(DIR)`` loads its results.

Per sample (one row of ``samples.parquet``)
-------------------------------------------
``case``, ``plan``, ``family``, ``grid_<key>``, ``sample``
    Which case and sample (``sample`` numbers the perturbed arm: the same index is the
    same arm in every case).
one column per dispersed parameter
    Its sampled value, in absolute units.
``frequency_1``
    The perturbed truth model's first frequency [rad/s].
``residual_energy``
    Elastic energy left at ``t1`` in the ``M`` truth modes [J].
``residual_tip``, ``residual_root_moment``
    ``sup_{t > t1}`` of the free vibration's tip deflection [m] and root moment [N m]:
    ``sum_j |u_j(l)| a_j`` and ``EI sum_j |u_j''(0)| a_j`` with ``a_j`` the modal amplitudes
    (the definitions of :class:`hubbeam.spillover.Spillover`).
``peak_torque``, ``peak_root_moment``
    ``max |tau|`` and ``max |EI w_xx(0, t)|`` [N m] over ``peak_samples`` uniform times of
    the maneuver on the perturbed truth model (NaN without a hub inertia).
``simulator_error``
    The simulation's own error estimate (absolute, normalized state).
``nonlinear_terminal_error``, ``nonlinear_angle_error``, ``nonlinear_residual_energy``
    With ``nonlinear = true``: :func:`hubbeam.nonlinear.nonlinear_miss` of the nominal plan's
    hub torque applied open loop to the perturbed arm's nonlinear model (``N`` modes; the
    frequency scale does not enter it). NaN for plans without a torque history (ZV/ZVD,
    Gramian).

The hub motion is what the plan prescribes (the hub servo tracks the planned angle), so
the hub inertia and the friction enter the torque, not the vibration.

Files in the output directory
-----------------------------
``study.toml`` (the study as given), ``sweep.json`` (what identifies the run: the study's
fingerprint, batch size, cases), ``plans/case-NNNN.pickle`` and ``plans.json`` (each case's
plan and its verification: the planner's own, and the nominal arm's residuals on the truth
model), ``batches/case-NNNN-batch-NNNNNN.parquet`` (written atomically as each batch
finishes), and at the end ``samples.parquet``, ``summary.json`` and the figures
(``cdf_residual_tip.png``, ``cdf_peak_torque.png``, ``residual_tip_vs_<parameter>.png``).
A rerun of the same study into the same directory skips every batch already written.

Execution
---------
Samples go to any :class:`concurrent.futures.Executor` or Dask ``distributed.Client`` in
batches; by default a ``distributed.LocalCluster`` with one single-threaded worker process
per core, ``scheduler="tcp://host:8786"`` for an existing cluster, ``workers=1`` serially
in this process. Each row is a function of the study and its sample index alone, so the
rows are the same, bit for bit, whatever the workers and the batching.
"""

from __future__ import annotations

import concurrent.futures
import dataclasses
import json
import math
import os
import re
import shutil
import sys
import time
from collections.abc import Callable, Iterable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from .io import jsonable
from .study import (
    FLAT_FAMILIES,
    PARAMETERS,
    Study,
    StudyError,
    load_study,
    perturbed_beam,
    plan_family,
    sample_parameters,
)

__all__ = [
    "METRICS",
    "SCHEMA",
    "CasePlan",
    "Study",
    "StudyError",
    "SweepResult",
    "evaluate_sample",
    "load_study",
    "plan_case",
    "read",
    "sweep",
]

SCHEMA = "hubbeam-sweep/1"
#: Metrics of every row, in column order.
METRICS = (
    "frequency_1",
    "residual_energy",
    "residual_tip",
    "residual_root_moment",
    "peak_torque",
    "peak_root_moment",
    "simulator_error",
)
NONLINEAR_METRICS = (
    "nonlinear_terminal_error",
    "nonlinear_angle_error",
    "nonlinear_residual_energy",
)
#: Percentiles of the summary.
PERCENTILES = (50.0, 90.0, 95.0, 99.0, 99.9)
#: A plan's own break points are used as panel edges up to this many (as in compare).
MAX_BREAKPOINTS = 2048
_NAN = float("nan")


# -- planning -----------------------------------------------------------------------------------


@dataclass(frozen=True, eq=False)
class CasePlan:
    """One case of a study, planned on the nominal arm.

    Attributes
    ----------
    index : int
        Position in ``study.plans``.
    name, family : str
        The plan's name in the study and its family.
    grid : dict
        The case's design-grid point.
    n_modes : int
        ``N``.
    control : callable
        ``v(t)``, vectorized, zero outside ``[t0, t1]``.
    t0, t1 : float
        The maneuver [s].
    breakpoints : ndarray or None
        Interior times where ``v`` has a kink or jump.
    plan : object
        The planner's own result (a :class:`hubbeam.Maneuver`, a shaped or Gramian plan).
    record : dict
        The planner's verification and the nominal arm's measurements (``plans.json``).
    """

    index: int
    name: str
    family: str
    grid: dict
    n_modes: int
    control: Callable[[np.ndarray], np.ndarray]
    t0: float
    t1: float
    breakpoints: np.ndarray | None
    plan: Any
    record: dict


def plan_case(study: Study, index: int) -> CasePlan:
    """Plan case ``index`` of ``study`` on the nominal arm and measure it there."""
    from .model import HubBeam

    spec = study.plans[index]
    model = HubBeam(study.beam, spec.n_modes)
    start = time.perf_counter()
    breakpoints = None
    if spec.family in FLAT_FAMILIES:
        from .limits import fastest_slew
        from .steer import rest_to_rest

        family = plan_family(spec)
        if spec.limits:
            plan = fastest_slew(model, spec.angle, trajectory=family, **dict(spec.limits))
        else:
            plan = rest_to_rest(model, spec.angle, spec.duration, trajectory=family)
        control, t0, t1 = plan.control, plan.t0, plan.t1
        ver = plan.verification
        own = {
            "precision": str(ver.precision),
            "terminal_error": float(ver.terminal_error),
            "rtol": float(ver.rtol),
            "passed": bool(ver.passed),
            "trajectory": getattr(plan.trajectory, "name", type(plan.trajectory).__name__),
        }
    elif spec.family in ("zv", "zvd"):
        from .compare import _plan_shaped

        opts = dict(spec.options)
        method = spec.family + ("-fit" if opts.get("fit", False) else "")
        plan = _plan_shaped(
            model, spec.angle, spec.duration, 0.0, method, opts.get("profile", "smooth")
        )
        control, t0, t1, breakpoints = plan.control, plan.t0, plan.t1, plan.breakpoints
        own = {"precision": plan.precision, "message": plan.message}
    else:  # gramian
        from .compare import _plan_gramian

        x0 = np.zeros(model.n_states)
        x1 = np.zeros(model.n_states)
        x1[0] = spec.angle
        plan = _plan_gramian(model, x0, x1, 0.0, spec.duration)
        control, t0, t1 = plan.control, plan.t0, plan.t1
        own = {"precision": plan.precision, "message": plan.message}
    plan_time = time.perf_counter() - start
    if breakpoints is not None:
        b = np.asarray(breakpoints, dtype=float)
        b = np.unique(b[(b > t0) & (b < t1)])
        breakpoints = b if 0 < b.size <= MAX_BREAKPOINTS else None
    case = CasePlan(
        index=index,
        name=spec.name,
        family=spec.family,
        grid=dict(study.grid[index]),
        n_modes=spec.n_modes,
        control=control,
        t0=float(t0),
        t1=float(t1),
        breakpoints=breakpoints,
        plan=plan,
        record={},
    )
    with blas_single_thread():
        nominal = evaluate_sample(study, case, None)
    record = {
        "case": index,
        "plan": spec.name,
        "family": spec.family,
        "grid": dict(study.grid[index]),
        "n_modes": spec.n_modes,
        "truth_modes": study.truth_modes_for(spec.n_modes),
        "angle": spec.angle,
        "t0": float(t0),
        "t1": float(t1),
        "duration": float(t1 - t0),
        "plan_time": plan_time,
        "planner": own,
        "nominal": {k: v for k, v in nominal.items() if k in METRICS + NONLINEAR_METRICS},
    }
    return dataclasses.replace(case, record=jsonable(record))


# -- one sample ---------------------------------------------------------------------------------


@dataclass(frozen=True)
class _PerturbedManeuver:
    """The nominal plan's torque and targets on a perturbed arm (for ``nonlinear_miss``)."""

    model: Any
    torque: Callable
    x0: np.ndarray
    x1: np.ndarray
    t0: float
    t1: float
    verification: Any


def evaluate_sample(study: Study, case: CasePlan, index: int | None) -> dict[str, Any]:
    """The row of sample ``index`` of ``case`` (``None``: the nominal arm).

    The perturbed arm's truth model (``M`` modes, every frequency times the sampled
    ``frequency_scale``) is simulated from rest under the case's ``v(t)``.
    """
    from .model import HubBeam
    from .simulate import simulate

    params = {} if index is None else sample_parameters(study, index)
    beam, scale = perturbed_beam(study, params)
    truth = HubBeam(beam, study.truth_modes_for(case.n_modes))
    jr = truth.rigid_inertia
    if scale != 1.0:
        extra = {}  # a damped model keeps its damping ratios and hub friction
        if getattr(truth, "zeta", None) is not None:
            extra["damping"] = truth.zeta
        if getattr(truth, "hub_friction", None) is not None:
            extra["hub_friction"] = truth.hub_friction
        dyn = HubBeam.from_modal(
            truth.omega * scale, truth.b, hub_inertia=jr, rho=truth.rho, **extra
        )
    else:
        dyn = truth
    times = np.linspace(case.t0, case.t1, study.peak_samples)
    bp = case.breakpoints
    if bp is not None:
        bp = bp[~np.isin(bp, times)]
        bp = bp if bp.size else None
    sim = simulate(
        dyn, case.control, np.zeros(dyn.n_states), (case.t0, case.t1), times=times, breakpoints=bp
    )
    xf = np.asarray(sim.x_final)
    amp = np.hypot(xf[2::2], xf[3::2]) / dyn.omega
    modes = truth.modes
    x = np.array(sim.x)
    v = case.control(times)
    peak_torque = _NAN if jr is None else float(np.max(np.abs(dyn.torque(v, x))))
    x[2::2] /= scale  # the same q = xi / omega on the unscaled model's shapes
    row: dict[str, Any] = {
        "case": case.index,
        "plan": case.name,
        "family": case.family,
        **{f"grid_{k}": float(val) for k, val in case.grid.items()},
        "sample": -1 if index is None else int(index),
        **{p: float(params[p]) for p in study.parameters if p in params},
        "frequency_1": float(dyn.omega[0]),
        "residual_energy": float(dyn.elastic_energy(xf)),
        "residual_tip": float(np.abs(modes.tip) @ amp),
        "residual_root_moment": float(beam.EI * (np.abs(modes.root_curvature) @ amp)),
        "peak_torque": peak_torque,
        "peak_root_moment": float(np.max(np.abs(truth.root_moment(x)))),
        "simulator_error": float(sim.error_estimate),
    }
    if study.nonlinear:
        row.update(_nonlinear(case, beam))
    return row


def _nonlinear(case: CasePlan, beam) -> dict[str, float]:
    plan = case.plan
    if not (callable(getattr(plan, "torque", None)) and hasattr(plan, "verification")):
        return dict.fromkeys(NONLINEAR_METRICS, _NAN)
    from .model import HubBeam
    from .nonlinear import nonlinear_miss

    model = HubBeam(beam, case.n_modes)
    view = _PerturbedManeuver(
        model=model,
        torque=plan.torque,
        x0=np.zeros(model.n_states),
        x1=np.asarray(plan.x1, dtype=float),
        t0=case.t0,
        t1=case.t1,
        verification=plan.verification,
    )
    miss = nonlinear_miss(view)
    return {
        "nonlinear_terminal_error": float(miss.terminal_error),
        "nonlinear_angle_error": float(miss.angle_error),
        "nonlinear_residual_energy": float(miss.residual_energy),
    }


def columns(study: Study) -> list[str]:
    """The columns of ``samples.parquet``, in order."""
    cols = ["case", "plan", "family", *(f"grid_{k}" for k in study.grid_keys), "sample"]
    cols += list(study.parameters) + list(METRICS)
    if study.nonlinear:
        cols += list(NONLINEAR_METRICS)
    return cols


# -- worker side --------------------------------------------------------------------------------

#: Cases unpickled in this process, by (fingerprint, case).
_CASES: dict[tuple[str, int], CasePlan] = {}


def _case_from(blob: bytes, key: tuple[str, int]) -> CasePlan:
    case = _CASES.get(key)
    if case is None:
        import pickle

        case = pickle.loads(blob)
        if len(_CASES) > 64:
            _CASES.clear()
        _CASES[key] = case
    return case


def blas_single_thread():
    """A context in which BLAS runs on one thread (threadpoolctl), if threadpoolctl is there.

    A multi-threaded BLAS may split a matrix product's sums differently from a
    single-threaded one, which changes the last bits. Dask's workers run BLAS on one thread
    (``OPENBLAS_NUM_THREADS=1``); every batch runs so too, wherever it runs, so that the
    rows do not depend on it. Without threadpoolctl (the ``sweep`` extra installs it) a
    serial run in a process whose BLAS is multi-threaded may differ from a worker's in the
    last bits for truth models large enough for BLAS to use threads.
    """
    import contextlib

    try:
        from threadpoolctl import threadpool_limits
    except ImportError:
        return contextlib.nullcontext()
    return threadpool_limits(limits=1, user_api="blas")


def run_batch(study: Study, blob: bytes, case_index: int, indices: list[int]) -> dict[str, list]:
    """The rows of samples ``indices`` of one case, as columns (a task of :func:`sweep`)."""
    case = _case_from(blob, (study.fingerprint(), case_index))
    cols = columns(study)
    out: dict[str, list] = {c: [] for c in cols}
    with blas_single_thread():
        for i in indices:
            row = evaluate_sample(study, case, int(i))
            for c in cols:
                out[c].append(row[c])
    return out


def _plan_task(study: Study, index: int) -> tuple[bytes, dict]:
    import cloudpickle

    with blas_single_thread():  # as in every worker: the plan must not depend on where
        case = plan_case(study, index)
    return cloudpickle.dumps(case), case.record


# -- executors ----------------------------------------------------------------------------------


class _Serial:
    """Runs each task at once, in this process."""

    workers = 1

    def share(self, blob: bytes) -> bytes:
        return blob

    def submit(self, fn, *args):
        f: concurrent.futures.Future = concurrent.futures.Future()
        try:
            f.set_result(fn(*args))
        except BaseException as exc:  # re-raised by result()
            if isinstance(exc, KeyboardInterrupt | SystemExit):
                raise
            f.set_exception(exc)
        return f

    def wait(self, futures):
        return set(futures), set()

    def cancel(self, futures) -> None:
        pass


class _Pool:
    """A :class:`concurrent.futures.Executor`."""

    def __init__(self, executor: concurrent.futures.Executor) -> None:
        self.executor = executor
        self.workers = int(getattr(executor, "_max_workers", None) or os.cpu_count() or 1)

    def share(self, blob: bytes) -> bytes:
        return blob

    def submit(self, fn, *args):
        return self.executor.submit(fn, *args)

    def wait(self, futures):
        while True:  # short waits: a Ctrl-C reaches the main thread between them
            done, pending = concurrent.futures.wait(
                futures, timeout=0.25, return_when=concurrent.futures.FIRST_COMPLETED
            )
            if done:
                return set(done), set(pending)

    def cancel(self, futures) -> None:
        for f in futures:
            f.cancel()


class _Dask:
    """A Dask ``distributed.Client``."""

    def __init__(self, client) -> None:
        self.client = client
        info = client.scheduler_info()
        threads = sum(int(w.get("nthreads", 1)) for w in info.get("workers", {}).values())
        self.workers = max(1, threads)

    def share(self, blob: bytes):
        return self.client.scatter(blob, broadcast=True, hash=True)

    def submit(self, fn, *args):
        return self.client.submit(fn, *args, pure=False)

    def wait(self, futures):
        from distributed import wait

        futures = list(futures)
        while True:  # short waits: a Ctrl-C reaches the main thread between them
            try:
                done, pending = wait(futures, timeout=0.25, return_when="FIRST_COMPLETED")
            except TimeoutError:
                continue
            return set(done), set(pending)

    def cancel(self, futures) -> None:
        if futures:
            self.client.cancel(list(futures))


def _is_dask_client(obj: object) -> bool:
    return type(obj).__module__.split(".")[0] == "distributed" and hasattr(obj, "scatter")


class _Runner:
    """Context manager: the execution backend chosen from :func:`sweep`'s arguments."""

    def __init__(self, executor, scheduler, workers) -> None:
        self.executor, self.scheduler, self.workers = executor, scheduler, workers
        self._close: list = []

    def __enter__(self):
        if self.executor is not None:
            if _is_dask_client(self.executor):
                return _Dask(self.executor)
            if isinstance(self.executor, concurrent.futures.Executor):
                return _Pool(self.executor)
            raise TypeError(
                "executor must be a concurrent.futures.Executor or a distributed.Client, got "
                f"{type(self.executor).__name__}"
            )
        if self.scheduler is None and self.workers == 1:
            return _Serial()
        try:
            from distributed import Client
        except ImportError:
            raise ImportError(
                "running on a cluster needs dask's distributed: pip install 'hubbeam[sweep]' "
                "(or run serially with workers=1, --workers 1)"
            ) from None

        if self.scheduler is not None:
            client = Client(self.scheduler)
        else:
            cluster = _local_cluster(self.workers)
            self._close.append(cluster)
            client = Client(cluster)
        self._close.insert(0, client)
        return _Dask(client)

    def __exit__(self, *exc) -> None:
        import logging

        quiet = [logging.getLogger(n) for n in ("distributed", "tornado", "asyncio")]
        levels = [log.level for log in quiet]
        for log in quiet:  # a worker's last heartbeat may race the shutdown: not an error
            log.setLevel(logging.CRITICAL)
        try:
            for obj in self._close:
                try:
                    obj.close()
                except Exception:  # pragma: no cover - shutting down after an interruption
                    pass
        finally:
            for log, level in zip(quiet, levels, strict=True):
                log.setLevel(level)


def _local_cluster(workers: int):
    """A ``LocalCluster`` of single-threaded worker processes.

    Dask's nanny starts workers with ``MALLOC_TRIM_THRESHOLD_=65536``, which makes glibc
    return freed memory to the system at once; the simulator allocates and frees large
    temporary arrays for every sample, and with it a sample took 1.35x as long (measured:
    10 samples of the benchmark study, 1.01-1.04 s against 0.71-0.79 s). The sweep's own
    cluster starts its workers without it (dask's other settings, one BLAS thread, kept).
    """
    import logging

    import dask
    from distributed import LocalCluster

    environ = dict(dask.config.get("distributed.nanny.pre-spawn-environ", {}) or {})
    environ.pop("MALLOC_TRIM_THRESHOLD_", None)
    with dask.config.set({"distributed.nanny.pre-spawn-environ": environ}):
        return LocalCluster(
            n_workers=workers,
            threads_per_worker=1,
            processes=True,
            dashboard_address=":0",  # any free port: never a clash on a shared machine
            silence_logs=logging.ERROR,
        )


def default_workers() -> int:
    """One worker per core available to this process."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # pragma: no cover - not on Linux
        return max(1, os.cpu_count() or 1)


def default_batch_size(samples: int, workers: int) -> int:
    """About eight batches per worker and case, between 1 and 200 samples each."""
    return max(1, min(200, math.ceil(samples / (8 * max(1, workers)))))


# -- output directory ---------------------------------------------------------------------------

_OWN_FILES = ("study.toml", "sweep.json", "plans.json", "samples.parquet", "summary.json")
_OWN_FIGURES = (
    "cdf_residual_tip.png",
    "cdf_peak_torque.png",
    *(f"residual_tip_vs_{p}.png" for p in PARAMETERS),
)
#: What a sweep writes inside its two subdirectories (plans, and batches as they finish),
#: with the temporary names of :func:`hubbeam.io.atomic_path` that a killed run leaves.
_TEMP = r"\.tmp-[0-9a-f]{8}"
_OWN_ENTRIES = {
    "plans": re.compile(rf"case-\d{{4,}}\.pickle|\.case-\d{{4,}}{_TEMP}\.pickle"),
    "batches": re.compile(
        rf"case-\d{{4,}}-batch-\d{{6,}}\.parquet|\.case-\d{{4,}}-batch-\d{{6,}}{_TEMP}\.parquet"
    ),
}


def _own_name(name: str) -> bool:
    """One of the sweep's files at the top of its directory, or a temporary of one."""
    if name in _OWN_FILES or name in _OWN_FIGURES:
        return True
    match = re.fullmatch(rf"\.(.+){_TEMP}(\.[a-z]+)", name)
    return match is not None and match.group(1) + match.group(2) in _OWN_FILES + _OWN_FIGURES


def _foreign(out: Path, entries: list[str]) -> list[str]:
    """The entries of ``out`` a sweep does not write, by exact name (subdirectories
    included: ``plans/`` and ``batches/`` may hold only the sweep's own files). A symlink
    is never the sweep's."""
    foreign = []
    for name in entries:
        path = out / name
        if path.is_symlink():
            foreign.append(name)
        elif name in _OWN_ENTRIES:
            if not path.is_dir():
                foreign.append(name)
                continue
            pattern = _OWN_ENTRIES[name]
            for inner in sorted(path.iterdir()):
                if inner.is_symlink() or not inner.is_file() or not pattern.fullmatch(inner.name):
                    foreign.append(f"{name}/{inner.name}")
        elif not _own_name(name) or not path.is_file():
            foreign.append(name)
    return foreign


def _read_manifest(directory: Path) -> dict | None:
    try:
        doc = json.loads((directory / "sweep.json").read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return None
    return doc if isinstance(doc, dict) and doc.get("schema") == SCHEMA else None


def _prepare(out: Path, study: Study, force: bool, batch_size: int, shuffle: int | None) -> dict:
    """The manifest to run under: a fresh one, or the one of the run being resumed."""
    from .io import OutputExistsError, atomic_write_text, check_parents

    fingerprint = study.fingerprint()
    try:  # before anything in out is replaced: the study may be read from there
        text = study.path.read_text(encoding="utf-8")
    except OSError:  # pragma: no cover - a Study built in memory
        text = ""
    if out.is_symlink() or (out.exists() and not out.is_dir()):
        raise OutputExistsError(f"{out} exists and is not a directory")
    if not out.exists():
        check_parents(out)
    if out.exists():
        entries = sorted(p.name for p in out.iterdir())
        manifest = _read_manifest(out)
        if manifest is not None and manifest.get("fingerprint") == fingerprint and not force:
            return manifest  # resume
        if entries and not force:
            what = "another study" if manifest is not None else "files that are not a sweep"
            raise OutputExistsError(
                f"output directory {out} holds {what}; use --force to start it over or "
                "--out DIR to write elsewhere"
            )
        if entries:
            foreign = _foreign(out, entries)
            if manifest is None or foreign:
                shown = ", ".join(foreign[:10]) or "no sweep.json"
                raise OutputExistsError(
                    f"{out} is not (only) a hubbeam sweep ({shown}); --force replaces only "
                    "what a sweep wrote: move those files away or choose another --out"
                )
            if Path.cwd().resolve().is_relative_to(out.resolve()):
                raise OutputExistsError(f"{out} is the current directory or contains it")
            for name in entries:
                target = out / name
                if target.is_dir() and not target.is_symlink():
                    shutil.rmtree(target)
                else:
                    target.unlink()
    out.mkdir(parents=True, exist_ok=True)
    (out / "plans").mkdir(exist_ok=True)
    (out / "batches").mkdir(exist_ok=True)
    manifest = {
        "schema": SCHEMA,
        "fingerprint": fingerprint,
        "study": study.name,
        "samples": study.samples,
        "seed": study.seed,
        "batch_size": batch_size,
        "shuffle": shuffle,
        "cases": [
            {"case": i, "plan": s.name, "family": s.family, "grid": study.grid[i]}
            for i, s in enumerate(study.plans)
        ],
    }
    atomic_write_text(out / "study.toml", text)
    atomic_write_text(out / "sweep.json", json.dumps(jsonable(manifest), indent=2) + "\n")
    return manifest


def _batches(study: Study, batch_size: int, shuffle: int | None) -> list[tuple[int, int, list]]:
    """``(case, batch, sample indices)`` of every batch."""
    order = np.arange(study.samples)
    if shuffle is not None:
        order = np.random.default_rng(shuffle).permutation(study.samples)
    out = []
    for c in range(len(study.plans)):
        for k, start in enumerate(range(0, study.samples, batch_size)):
            out.append((c, k, [int(i) for i in order[start : start + batch_size]]))
    return out


def _batch_path(out: Path, case: int, batch: int) -> Path:
    return out / "batches" / f"case-{case:04d}-batch-{batch:06d}.parquet"


def _schema(study: Study):
    import pyarrow as pa

    types = {"case": pa.int64(), "sample": pa.int64(), "plan": pa.string(), "family": pa.string()}
    return pa.schema([(c, types.get(c, pa.float64())) for c in columns(study)])


def _write_parquet(path: Path, table) -> None:
    import pyarrow.parquet as pq

    from .io import atomic_path

    with atomic_path(path) as tmp:
        pq.write_table(table, tmp)


# -- the sweep ----------------------------------------------------------------------------------


@dataclass(frozen=True)
class SweepResult:
    """What :func:`sweep` wrote.

    Attributes
    ----------
    directory : Path
        The output directory.
    summary : dict
        The contents of ``summary.json``.
    files : tuple of Path
        Every file written at the end (samples, summary, figures).
    batches_run, batches_resumed : int
        Batches computed by this call, and batches found already done.
    seconds : float
        Wall-clock time of this call.
    """

    directory: Path
    summary: dict
    files: tuple[Path, ...]
    batches_run: int
    batches_resumed: int
    seconds: float

    def frame(self):
        """``read(self.directory)``."""
        return read(self.directory)


def sweep(
    study: Study | str | os.PathLike,
    out: str | os.PathLike | None = None,
    *,
    executor: Any = None,
    scheduler: str | None = None,
    workers: int | None = None,
    force: bool = False,
    batch_size: int | None = None,
    shuffle: int | None = None,
    plot: bool = True,
    progress: bool | None = None,
) -> SweepResult:
    """Run a study: plan every case, apply each plan to every perturbed arm, write results.

    Parameters
    ----------
    study : Study or path
        A study (:func:`hubbeam.study.load_study`) or its TOML file.
    out : path, optional
        Output directory (module docstring); default ``<study stem>-sweep`` here. A
        directory holding an earlier run of the same study is resumed.
    executor : concurrent.futures.Executor or distributed.Client, optional
        Where the tasks run (then ``scheduler`` and ``workers`` are not used).
    scheduler : str, optional
        Address of a running Dask scheduler (``tcp://host:8786``).
    workers : int, optional
        Worker processes of the default ``LocalCluster`` (default: one per core); 1 runs
        serially in this process.
    force : bool
        Start over in ``out`` even if it holds an earlier sweep (another study's or this
        one's); only a sweep directory is ever replaced.
    batch_size : int, optional
        Samples per task (default: the study's ``batch_size``, else
        :func:`default_batch_size`). A resumed run keeps the batches it started with.
    shuffle : int, optional
        Put the samples into batches in the order of this seed's permutation (the rows do
        not change: a check of the independence from the batching).
    plot : bool
        Write the figures.
    progress : bool, optional
        Show a progress bar (default: when stderr is a terminal).

    Returns
    -------
    SweepResult

    Raises
    ------
    StudyError
        For a bad study file (before any work).
    OutputExistsError
        If ``out`` holds something else and ``force`` is not given.
    """
    start = time.perf_counter()
    if not isinstance(study, Study):
        study = load_study(study)
    if workers is not None:
        if isinstance(workers, bool) or not isinstance(workers, int) or workers < 1:
            raise ValueError(f"workers must be a positive integer, got {workers!r}")
    if batch_size is not None:
        if isinstance(batch_size, bool) or not isinstance(batch_size, int) or batch_size < 1:
            raise ValueError(f"batch_size must be a positive integer, got {batch_size!r}")
    if scheduler is not None and (not isinstance(scheduler, str) or not scheduler.strip()):
        raise ValueError(f"scheduler must be an address like tcp://host:8786, got {scheduler!r}")
    _check_libraries()
    out = Path(out) if out is not None else Path(f"{study.path.stem}-sweep")
    if str(out).strip() == "":
        raise ValueError("out must not be empty")
    n_workers = workers if workers is not None else default_workers()
    size = batch_size or study.batch_size or default_batch_size(study.samples, n_workers)
    manifest = _prepare(out, study, force, size, shuffle)
    size, shuffle = int(manifest["batch_size"]), manifest.get("shuffle")
    batches = _batches(study, size, shuffle)
    todo = [b for b in batches if not _batch_path(out, b[0], b[1]).exists()]
    resumed = len(batches) - len(todo)
    bar = _progress_bar(progress, sum(len(b[2]) for b in batches), sum(len(b[2]) for b in todo))
    try:
        with _Runner(executor, scheduler, n_workers) as runner:
            blobs = _plan_all(study, out, runner)
            _run_all(study, out, runner, blobs, todo, bar)
    finally:
        if bar is not None:
            bar.close()
    files = _finish(study, out, plot)
    summary = json.loads((out / "summary.json").read_text(encoding="utf-8"))
    return SweepResult(
        directory=out,
        summary=summary,
        files=tuple(files),
        batches_run=len(todo),
        batches_resumed=resumed,
        seconds=time.perf_counter() - start,
    )


def _check_libraries() -> None:
    missing = []
    for mod in ("pandas", "pyarrow", "cloudpickle"):
        try:
            __import__(mod)
        except ImportError:
            missing.append(mod)
    if missing:
        raise ImportError(
            f"hubbeam sweep needs {', '.join(missing)}: pip install 'hubbeam[sweep]'"
        )


def _progress_bar(enabled: bool | None, total: int, todo: int):
    if enabled is None:
        enabled = sys.stderr.isatty()
    if not enabled:
        return None
    try:
        from tqdm import tqdm
    except ImportError:  # pragma: no cover - tqdm is in the sweep extra
        return None
    return tqdm(total=total, initial=total - todo, unit="sample", desc="sweep", file=sys.stderr)


def _plan_all(study: Study, out: Path, runner) -> dict[int, Any]:
    """Each case's pickled plan, shared with the workers (planned where not yet on disk)."""
    from .io import atomic_path, atomic_write_text

    blobs: dict[int, bytes] = {}
    records: dict[int, dict] = {}
    try:
        old = json.loads((out / "plans.json").read_text(encoding="utf-8"))
        records = {int(r["case"]): r for r in old.get("cases", [])}
    except (OSError, ValueError, KeyError, TypeError):
        records = {}
    pending = {}
    for i in range(len(study.plans)):
        path = out / "plans" / f"case-{i:04d}.pickle"
        if path.exists() and i in records:
            blobs[i] = path.read_bytes()
        else:
            pending[runner.submit(_plan_task, study, i)] = i
    futures = set(pending)
    try:
        while futures:
            done, futures = runner.wait(futures)
            for f in done:
                i = pending[f]
                blob, record = f.result()
                with atomic_path(out / "plans" / f"case-{i:04d}.pickle") as tmp:
                    tmp.write_bytes(blob)
                blobs[i], records[i] = blob, record
                doc = {"cases": [records[k] for k in sorted(records)]}
                atomic_write_text(out / "plans.json", json.dumps(doc, indent=2) + "\n")
    except BaseException:
        runner.cancel(futures)
        raise
    return {i: runner.share(blobs[i]) for i in sorted(blobs)}


def _run_all(study, out, runner, blobs, todo, bar) -> None:
    import pyarrow as pa

    schema = _schema(study)
    # a serial runner computes at submission: one batch at a time, written at once
    window = 1 if isinstance(runner, _Serial) else 2 * runner.workers
    queue = list(todo)
    running: dict[Any, tuple[int, int, list]] = {}

    def write(f) -> None:
        c, k, idx = running.pop(f)
        table = pa.Table.from_pydict(f.result(), schema=schema)
        _write_parquet(_batch_path(out, c, k), table)
        if bar is not None:
            bar.update(len(idx))

    try:
        while queue or running:
            while queue and len(running) < window:
                c, k, idx = queue.pop(0)
                running[runner.submit(run_batch, study, blobs[c], c, idx)] = (c, k, idx)
            done, _ = runner.wait(set(running))
            for f in done:
                write(f)
    except BaseException:
        # keep what the workers finished before the interruption, then stop the rest
        for f in [f for f in running if _finished(f)]:
            try:
                write(f)
            except Exception:  # pragma: no cover - a failed batch is simply run again
                running.pop(f, None)
        runner.cancel(set(running))
        raise


def _finished(f) -> bool:
    try:
        return bool(f.done()) and not f.cancelled() and f.exception(timeout=0) is None
    except Exception:  # pragma: no cover - a future that cannot tell
        return False


# -- results ------------------------------------------------------------------------------------


def _collect(directory: Path):
    """All batch tables of a sweep directory, sorted by case and sample."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    files = sorted((directory / "batches").glob("case-*-batch-*.parquet"))
    if not files:
        return None
    table = pa.concat_tables([pq.read_table(f) for f in files])
    table = table.sort_by([("case", "ascending"), ("sample", "ascending")])
    return table.combine_chunks()


def _finish(study: Study, out: Path, plot: bool) -> list[Path]:
    from .io import atomic_write_text

    table = _collect(out)
    expected = study.samples * len(study.plans)
    if table is None or table.num_rows != expected:
        got = 0 if table is None else table.num_rows
        raise RuntimeError(f"{out}: {got} rows found, {expected} expected")
    _write_parquet(out / "samples.parquet", table)
    frame = table.to_pandas()
    plans = json.loads((out / "plans.json").read_text(encoding="utf-8"))
    summary = _summary(study, frame, plans)
    atomic_write_text(out / "summary.json", json.dumps(jsonable(summary), indent=2) + "\n")
    files = [out / "samples.parquet", out / "summary.json"]
    if plot:
        from .sweepplot import sweep_figures

        files += sweep_figures(frame, study.parameters, out)
    return files


def _summary(study: Study, frame, plans: dict) -> dict:
    metrics = [m for m in METRICS + NONLINEAR_METRICS if m in frame.columns]
    cases = []
    records = {int(r["case"]): r for r in plans.get("cases", [])}
    for c, group in frame.groupby("case", sort=True):
        entry = {
            "case": int(c),
            "plan": str(group["plan"].iloc[0]),
            "family": str(group["family"].iloc[0]),
            "grid": study.grid[int(c)],
            "samples": len(group),
            "verification": records.get(int(c)),
            "metrics": {},
        }
        for m in metrics:
            values = group[m].to_numpy(dtype=float)
            finite = values[np.isfinite(values)]
            if finite.size == 0:
                entry["metrics"][m] = None
                continue
            entry["metrics"][m] = {
                "mean": float(np.mean(finite)),
                "min": float(np.min(finite)),
                "max": float(np.max(finite)),
                "percentiles": {f"{q:g}": float(np.percentile(finite, q)) for q in PERCENTILES},
            }
        worst = group.loc[group["residual_tip"].idxmax()]
        entry["worst"] = {
            "by": "residual_tip",
            "sample": int(worst["sample"]),
            "parameters": {p: float(worst[p]) for p in study.parameters},
            "metrics": {m: float(worst[m]) for m in metrics},
        }
        cases.append(entry)
    nominal = {}
    for f in dataclasses.fields(study.beam):
        value = getattr(study.beam, f.name)
        nominal[f.name] = (
            value if isinstance(value, str | float | int) or value is None else str(value)
        )
    return {
        "schema": SCHEMA,
        "study": study.name,
        "samples": study.samples,
        "seed": study.seed,
        "nominal_beam": nominal,
        "dispersions": [dataclasses.asdict(d) for d in study.dispersions],
        "cases": cases,
    }


def read(directory: str | os.PathLike):
    """The rows of a sweep as a pandas DataFrame (one row per case and sample).

    A finished sweep is read from ``samples.parquet``; an unfinished one from the batches
    written so far, with ``frame.attrs["complete"] = False``.

    Raises
    ------
    FileNotFoundError
        If ``directory`` holds no sweep results.
    """
    import pyarrow.parquet as pq

    d = Path(directory)
    final = d / "samples.parquet"
    if final.exists():
        frame = pq.read_table(final).to_pandas()
        frame.attrs["complete"] = True
        return frame
    table = _collect(d) if (d / "batches").is_dir() else None
    if table is None:
        raise FileNotFoundError(f"{d}: no sweep results (samples.parquet or batches/) found")
    frame = table.to_pandas()
    frame.attrs["complete"] = False
    return frame


def _attach(fn: Callable, names: Iterable[str]) -> None:
    """``hubbeam.sweep`` is the function: it carries the module's API as attributes."""
    for name in names:
        setattr(fn, name, globals()[name])


_attach(
    sweep,
    (
        "read",
        "load_study",
        "Study",
        "StudyError",
        "SweepResult",
        "CasePlan",
        "plan_case",
        "evaluate_sample",
        "run_batch",
        "columns",
        "METRICS",
        "SCHEMA",
    ),
)
