"""Export a plan for a drive or a simulator: fixed-rate samples in CSV, JSON, MAT or ROS 2.

A plan is a signal on the whole time axis (:mod:`hubbeam.plan`); a drive needs it at a fixed
rate. :func:`sample` samples it at ``t_k = t0 + k / rate``, ``k = 0..K`` with
``t_K >= t1`` the first sample at or after the end:

- ``t`` [s], ``theta`` [rad], ``theta_dot`` [rad/s]: the planned hub motion at ``t_k``;
- ``v`` [rad/s^2] and ``torque`` [N m]: what the drive applies from ``t_k`` to
  ``t_{k+1}``. With ``hold="zoh"`` (zero-order hold) these are the **means** over that step
  (16-point Gauss-Legendre), so that the held torque has the planned impulse on every step
  and the hub ends at rest; with ``hold="linear"`` (first-order hold) the values at ``t_k``;
- ``tip_deflection`` [m] and ``root_moment`` [N m] at ``t_k``, as the plan reports them
  (with the quasi-static and, for a :class:`hubbeam.Maneuver`, the dynamic share of the
  unmodelled modes: docs/theory.md sections 12.6 and 12.8);
- ``root_strain`` [1] at ``t_k`` when the section is known (``thickness``): the bending
  strain ``(thickness / 2) w_xx(gauge)`` on the surface at the gauge position.

Writers: :func:`write_csv` (a header row, one row per sample), :func:`write_json`
(``{"schema": "hubbeam.samples", "rate", "hold", "units", "columns": {name: [...]}}``),
:func:`write_mat` (``scipy.io.savemat``: each column as a Simulink *From Workspace*
"structure with time", ``{time, signals: {values, dimensions}}``, plus the matrix
``trajectory = [t, columns...]``) and :func:`write_ros2` (a ``trajectory_msgs/JointTrajectory``
document in YAML: positions, velocities, accelerations and effort of the hub joint per
point). Every file is written atomically and an existing one is kept unless ``force``.
The accuracy of a replayed export against the rate is measured in ``docs/drive.md``.
"""

from __future__ import annotations

import csv
import json
import math
from collections.abc import Callable
from dataclasses import dataclass
from fractions import Fraction
from pathlib import Path
from typing import Any

import numpy as np

from . import _validate as val
from .io import OutputExistsError, atomic_path
from .torquesim import HOLDS

__all__ = [
    "COLUMNS",
    "FORMATS",
    "MAX_SAMPLES",
    "DriveSamples",
    "export",
    "sample",
    "write_csv",
    "write_json",
    "write_mat",
    "write_ros2",
]

#: Column names in file order (``root_strain`` only when the section is known).
COLUMNS = ("t", "theta", "theta_dot", "v", "torque", "tip_deflection", "root_moment")
UNITS = {
    "t": "s",
    "theta": "rad",
    "theta_dot": "rad/s",
    "v": "rad/s^2",
    "torque": "N m",
    "tip_deflection": "m",
    "root_moment": "N m",
    "root_strain": "1",
}
#: Export formats.
FORMATS = ("csv", "json", "mat", "ros2")
#: Most samples one export holds (a guard against absurd rates or spans).
MAX_SAMPLES = 20_000_000
_GAUSS = 16
_CHUNK = 50_000


@dataclass(frozen=True, eq=False)
class DriveSamples:
    """A plan sampled at a fixed rate (the module docstring says what each column means).

    Attributes
    ----------
    rate : float
        Samples per second [Hz].
    hold : str
        ``"zoh"`` or ``"linear"``.
    t, theta, theta_dot, v, torque, tip_deflection, root_moment : ndarray, shape (K+1,)
    root_strain : ndarray or None
    gauge, thickness : float or None
        Where the strain is taken [m] and the section thickness it assumes [m].
    """

    rate: float
    hold: str
    t: np.ndarray
    theta: np.ndarray
    theta_dot: np.ndarray
    v: np.ndarray
    torque: np.ndarray
    tip_deflection: np.ndarray
    root_moment: np.ndarray
    root_strain: np.ndarray | None = None
    gauge: float | None = None
    thickness: float | None = None

    @property
    def names(self) -> tuple[str, ...]:
        """The column names, in file order."""
        return COLUMNS + (("root_strain",) if self.root_strain is not None else ())

    def columns(self) -> dict[str, np.ndarray]:
        """Name -> column."""
        return {name: getattr(self, name) for name in self.names}

    def table(self) -> np.ndarray:
        """All columns, shape ``(K + 1, len(names))``."""
        return np.column_stack([getattr(self, n) for n in self.names])


def sample_times(t0: float, t1: float, rate: float) -> np.ndarray:
    """``t0 + k / rate`` for ``k = 0..K``, ``t_K`` the first at or after ``t1``."""
    hz = val.positive_float("rate", rate)
    steps = (t1 - t0) * hz
    k = math.ceil(steps - 1e-9 * max(1.0, steps))
    if k + 1 > MAX_SAMPLES:
        raise ValueError(
            f"rate={hz:g} Hz over {t1 - t0:g} s gives {k + 1} samples, more than "
            f"{MAX_SAMPLES}: lower the rate"
        )
    return t0 + np.arange(k + 1) / hz


def sample(
    plan: Any,
    rate: float,
    hold: str = "zoh",
    *,
    thickness: float | None = None,
    gauge: float = 0.0,
    progress: Callable[[float, str], None] | None = None,
) -> DriveSamples:
    """Sample a plan at a fixed rate for a drive (the module docstring says how).

    Parameters
    ----------
    plan : hubbeam.plan.Plan
        A plan on a model built from a :class:`~hubbeam.Beam` with a hub inertia.
    rate : float
        Samples per second [Hz].
    hold : {"zoh", "linear"}
        How the drive holds the torque between samples.
    thickness : float, optional
        Section thickness [m] (bending direction): adds the ``root_strain`` column.
    gauge : float, optional
        Position of the strain gauge along the beam [m] (default 0, the root).
    progress : callable, optional
        ``progress(fraction, label)``, called between chunks.
    """
    from .plan import check_plan

    check_plan(plan)
    if hold not in HOLDS:
        raise ValueError(f"hold must be one of {', '.join(map(repr, HOLDS))}, got {hold!r}")
    model = plan.model
    t = sample_times(plan.t0, plan.t1, rate)
    dt = 1.0 / float(rate)
    if thickness is not None:
        thickness = val.positive_float("thickness", thickness)
        if model.beam is None:
            raise ValueError("root_strain needs mode shapes: a model built from a Beam")
        gauge = val.nonnegative_float("gauge", gauge)
        if gauge > model.beam.length:
            raise ValueError(
                f"gauge={gauge:g} m lies beyond the beam length {model.beam.length:g}"
            )
    g, w = np.polynomial.legendre.leggauss(_GAUSS)
    parts: dict[str, list] = {n: [] for n in (*COLUMNS[1:], "root_strain")}
    for a in range(0, t.size, _CHUNK):
        if progress is not None:
            progress(a / t.size, f"sampling {t.size} points at {float(rate):g} Hz")
        tt = t[a : a + _CHUNK]
        x = np.asarray(plan.state(tt))
        theta, rate_, _, _ = model.physical(x)
        parts["theta"].append(theta)
        parts["theta_dot"].append(rate_)
        vt = np.asarray(plan.control(tt), dtype=float)
        # with the quasi-static share of the unmodelled modes, as the plan reports them
        tip = np.asarray(model.tip_deflection(x, vt), dtype=float)
        moment = np.asarray(model.root_moment(x, vt), dtype=float)
        if callable(getattr(plan, "unmodelled_response", None)):  # and their dynamic share
            tip = tip + plan.unmodelled_response("tip_deflection", tt)
            moment = moment + plan.unmodelled_response("root_moment", tt)
        parts["tip_deflection"].append(tip)
        parts["root_moment"].append(moment)
        if thickness is not None and gauge == 0.0:
            parts["root_strain"].append(0.5 * thickness * moment / model.beam.EI)
        elif thickness is not None:  # the modal sum (no static share away from the root)
            _, _, q, _ = model.physical(x)
            curv = model.beam.shapes(model.n_modes, np.array([gauge]), 2)[:, 0]
            parts["root_strain"].append(0.5 * thickness * (curv @ q))
        if hold == "zoh":
            nodes = tt[:, None] + 0.5 * dt * (g + 1.0)
            parts["v"].append(np.asarray(plan.control(nodes)) @ w / 2.0)
            parts["torque"].append(np.asarray(plan.torque(nodes)) @ w / 2.0)
        else:
            torque = np.asarray(model.torque(vt, x), dtype=float)
            if callable(getattr(plan, "unmodelled_response", None)):
                torque = torque + plan.unmodelled_response("torque", tt)
            parts["v"].append(vt)
            parts["torque"].append(torque)
    cols = {k: np.concatenate(v) if v else None for k, v in parts.items()}
    if progress is not None:
        progress(1.0, "sampled")
    return DriveSamples(
        rate=float(rate),
        hold=hold,
        t=t,
        theta=cols["theta"],
        theta_dot=cols["theta_dot"],
        v=cols["v"],
        torque=cols["torque"],
        tip_deflection=cols["tip_deflection"],
        root_moment=cols["root_moment"],
        root_strain=cols["root_strain"] if thickness is not None else None,
        gauge=gauge if thickness is not None else None,
        thickness=thickness,
    )


# -- writers --------------------------------------------------------------------------------


def _target(path: str | Path, force: bool, create: bool = True) -> Path:
    """The file to write: never a directory, an existing file (or any link, even a broken
    one) only with ``force``, and never a hubbeam record (``maneuver.json``, the input of an
    export); with ``create`` its missing parent directories are made."""
    p = Path(path)
    if p.is_dir():
        raise OutputExistsError(f"{p} is a directory: give a file name")
    if (p.exists() or p.is_symlink()) and not force:
        raise OutputExistsError(f"{p} exists: give --force (force=True) to replace it")
    if p.name == "maneuver.json":
        raise OutputExistsError(
            f"{p}: an export never replaces a maneuver record; give another file name"
        )
    if p.parent.exists() and not p.parent.is_dir():
        raise OutputExistsError(f"{p.parent} is a file, not a directory: cannot write {p.name}")
    if create:
        p.parent.mkdir(parents=True, exist_ok=True)
    return p


def _float(x: float) -> str:
    """A float that reads back exactly with Python, JSON and YAML 1.1 (dot and signed exponent)."""
    return f"{x:.16e}"


def write_csv(path: str | Path, samples: DriveSamples, *, force: bool = False) -> Path:
    """A header row of column names, then one row per sample (full precision)."""
    p = _target(path, force)
    table = samples.table()
    with atomic_path(p) as tmp, open(tmp, "w", encoding="utf-8", newline="") as fh:
        writer = csv.writer(fh, lineterminator="\n")
        writer.writerow(samples.names)
        for a in range(0, table.shape[0], _CHUNK):
            writer.writerows([repr(float(x)) for x in row] for row in table[a : a + _CHUNK])
    return p


def _metadata(samples: DriveSamples) -> dict[str, Any]:
    meta = {
        "rate": samples.rate,
        "hold": samples.hold,
        "units": {n: UNITS[n] for n in samples.names},
    }
    if samples.root_strain is not None:
        meta["gauge"] = samples.gauge
        meta["thickness"] = samples.thickness
    return meta


def write_json(path: str | Path, samples: DriveSamples, *, force: bool = False) -> Path:
    """``{"schema": "hubbeam.samples", "schema_version": 1, rate, hold, units, columns}``."""
    p = _target(path, force)
    doc = {"schema": "hubbeam.samples", "schema_version": 1, **_metadata(samples)}
    doc["columns"] = {n: [float(x) for x in c] for n, c in samples.columns().items()}
    with atomic_path(p) as tmp:
        tmp.write_text(json.dumps(doc, allow_nan=False) + "\n", encoding="utf-8")
    return p


def write_mat(path: str | Path, samples: DriveSamples, *, force: bool = False) -> Path:
    """A MAT-file (version 5, ``scipy.io.savemat``) for MATLAB and Simulink.

    Each column but ``t`` is a "structure with time" that a Simulink *From Workspace* block
    reads by name (``time`` a column vector, ``signals.values`` a column,
    ``signals.dimensions = 1``); ``trajectory`` is the matrix ``[t, theta, ...]`` (its first
    column the time, the matrix form the block also reads), ``columns`` its column names.
    For a zero-order hold, clear the block's "Interpolate data" option.
    """
    from scipy.io import savemat

    p = _target(path, force)
    t = samples.t[:, None]
    doc: dict[str, Any] = {}
    for name, col in samples.columns().items():
        if name == "t":
            continue
        doc[name] = {"time": t, "signals": {"values": col[:, None], "dimensions": 1.0}}
    doc["t"] = t
    doc["trajectory"] = samples.table()
    doc["columns"] = np.array(samples.names, dtype=object)
    doc["rate"] = samples.rate
    doc["hold"] = samples.hold
    with atomic_path(p) as tmp:
        with open(tmp, "wb") as fh:
            savemat(fh, doc, do_compression=True, oned_as="column")
    return p


def _duration(k: int, rate: float) -> tuple[int, int]:
    """``(sec, nanosec)`` of ``k / rate`` rounded to the nanosecond (exact rational arithmetic)."""
    ns = round(Fraction(k) * 10**9 / Fraction(rate))
    return ns // 10**9, ns % 10**9


def write_ros2(
    path: str | Path,
    samples: DriveSamples,
    *,
    joint: str = "hub",
    frame_id: str = "",
    force: bool = False,
) -> Path:
    """A ``trajectory_msgs/msg/JointTrajectory`` in YAML (``ros2 topic pub`` reads it).

    One joint (``joint``); per point ``positions = [theta]``, ``velocities = [theta_dot]``,
    ``accelerations = [v]``, ``effort = [torque]`` and ``time_from_start`` (``sec``,
    ``nanosec``) from the first sample. The header stamp is zero (start on receipt).
    """
    p = _target(path, force)
    if not isinstance(joint, str) or not joint.strip():
        raise ValueError(f"joint must be a non-empty string, got {joint!r}")
    lines = [
        "header:",
        "  stamp:",
        "    sec: 0",
        "    nanosec: 0",
        f"  frame_id: {json.dumps(frame_id)}",
        f"joint_names: [{json.dumps(joint)}]",
        "points:",
    ]
    cols = (samples.theta, samples.theta_dot, samples.v, samples.torque)
    with atomic_path(p) as tmp, open(tmp, "w", encoding="utf-8") as fh:
        fh.write("\n".join(lines) + "\n")
        for k in range(samples.t.size):
            sec, ns = _duration(k, samples.rate)
            pos, vel, acc, eff = (_float(float(c[k])) for c in cols)
            fh.write(
                f"- positions: [{pos}]\n  velocities: [{vel}]\n  accelerations: [{acc}]\n"
                f"  effort: [{eff}]\n  time_from_start:\n    sec: {sec}\n    nanosec: {ns}\n"
            )
    return p


_WRITERS = {"csv": write_csv, "json": write_json, "mat": write_mat, "ros2": write_ros2}


def export(
    plan: Any,
    path: str | Path,
    rate: float,
    format: str = "csv",
    hold: str = "zoh",
    *,
    thickness: float | None = None,
    gauge: float = 0.0,
    force: bool = False,
    progress: Callable[[float, str], None] | None = None,
) -> DriveSamples:
    """Sample ``plan`` at ``rate`` (:func:`sample`) and write it to ``path`` in ``format``."""
    if format not in FORMATS:
        raise ValueError(f"format must be one of {', '.join(FORMATS)}, got {format!r}")
    _target(path, force, create=False)  # refuse before sampling
    samples = sample(plan, rate, hold, thickness=thickness, gauge=gauge, progress=progress)
    _WRITERS[format](path, samples, force=force)
    return samples
