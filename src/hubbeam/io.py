"""Files written and read by the ``hubbeam`` command line.

- ``maneuver.json``: a planned maneuver, schema ``hubbeam.maneuver`` version 1
  (:func:`maneuver_document`, :func:`write_json`, :func:`read_maneuver`); the schema is
  documented in ``docs/cli.md``.
- ``trajectory.csv``: the maneuver sampled in time (:func:`sample_maneuver`,
  :func:`write_trajectory`, :func:`read_trajectory`).
- state files for ``hubbeam steer`` (:func:`read_state`).
- atomic writes: every file goes to a temporary file in the same directory and is then
  renamed over its target (:func:`atomic_path`); an output directory is built next to its
  final place and renamed into it (:func:`output_directory`).
"""

from __future__ import annotations

import json
import math
import os
import re
import secrets
import shutil
from collections.abc import Iterator, Mapping
from contextlib import contextmanager
from dataclasses import dataclass
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

import numpy as np

from . import _validate as val
from .beam import Beam
from .model import HubBeam

__all__ = [
    "CHECKSUMS",
    "SCHEMA",
    "SCHEMA_VERSION",
    "TRACK_NAMES",
    "TRACK_SCHEMA",
    "InputFileError",
    "ManeuverRecord",
    "OutputExistsError",
    "Samples",
    "atomic_path",
    "atomic_write_text",
    "check_output_directory",
    "listed_output_files",
    "maneuver_document",
    "output_directory",
    "read_maneuver",
    "read_state",
    "read_trajectory",
    "remove_stale_temporaries",
    "sample_count",
    "sample_maneuver",
    "trajectory_columns",
    "write_checksums",
    "write_json",
    "write_trajectory",
]

#: The ``schema`` field of ``maneuver.json``.
SCHEMA = "hubbeam.maneuver"
#: The ``schema_version`` this module writes and reads.
SCHEMA_VERSION = 1
#: Largest ``maneuver.json`` (bytes) read back; a record of 1000 modes is well under 1 MB.
MAX_JSON_BYTES = 64 * 2**20
#: Every file name a hubbeam output directory can hold (``slew``/``steer``): a record that
#: lists any other name is not one of ours, whatever it says.
OUTPUT_NAMES = frozenset(
    {
        "maneuver.json",
        "trajectory.csv",
        "beam.toml",
        "hub.png",
        "control.png",
        "tip.png",
        "shapes.png",
        "beam.gif",
        "checksums.sha256",
    }
)
#: Schema of the record ``hubbeam track`` writes (``track.json``), and the names such an
#: output directory may hold.
TRACK_SCHEMA = "hubbeam.track"
TRACK_NAMES = frozenset({"track.json", "tip_error.png", "tip_deflection.png", "checksums.sha256"})
#: Top-level fields every ``maneuver.json`` has.
RECORD_FIELDS = ("schema", "schema_version", "beam", "modal", "maneuver", "files")

#: Units of every quantity in ``maneuver.json`` and ``trajectory.csv``.
UNITS = {
    "t": "s",
    "v": "rad/s^2",
    "torque": "N m",
    "theta": "rad",
    "theta_dot": "rad/s",
    "tip_deflection": "m",
    "root_moment": "N m",
    "q": "m^(3/2)",
    "qdot": "m^(3/2)/s",
    "omega": "rad/s",
    "frequency_hz": "Hz",
    "coupling": "m^(3/2)",
    "control_energy": "rad^2/s^3",
    "plan_time": "s",
}


class OutputExistsError(FileExistsError):
    """The output directory exists and ``force`` was not given."""


class InputFileError(ValueError):
    """An input file (state or maneuver) that cannot be read; the message names the file."""


# -- atomic writes ------------------------------------------------------------------------


@contextmanager
def atomic_path(path: str | Path) -> Iterator[Path]:
    """A temporary path next to ``path``; renamed onto ``path`` if the block succeeds.

    The temporary name keeps the suffix of ``path`` (so that writers which infer the format
    from it, like matplotlib's ``savefig``, still work). On an exception the temporary file
    is removed and ``path`` is left untouched.
    """
    target = Path(path)
    tmp = target.with_name(f".{target.stem}.tmp-{secrets.token_hex(4)}{target.suffix}")
    try:
        yield tmp
        os.replace(tmp, target)
    finally:
        if tmp.exists():
            tmp.unlink()


def atomic_write_text(path: str | Path, text: str) -> None:
    """Write ``text`` (UTF-8) to ``path`` atomically."""
    with atomic_path(path) as tmp:
        tmp.write_text(text, encoding="utf-8")


@contextmanager
def output_directory(path: str | Path, *, force: bool = False) -> Iterator[Path]:
    """Build an output directory in a temporary directory next to it, then rename it.

    Parameters
    ----------
    path : str or Path
        The final directory. Its parent is created if needed.
    force : bool
        Replace ``path`` if it exists and is empty or a previous output (see
        :func:`check_output_directory`). Without it an existing ``path`` is an error and is
        never touched.

    Yields
    ------
    Path
        The temporary directory to write into (regular files only). When the block ends
        without an exception, :data:`CHECKSUMS` is written into it (:func:`write_checksums`)
        and it becomes ``path``; otherwise it is removed.

    Raises
    ------
    OutputExistsError
        If ``path`` may not be replaced (:func:`check_output_directory`).
    """
    target = Path(path)
    check_output_directory(target, force)
    target.parent.mkdir(parents=True, exist_ok=True)
    remove_stale_temporaries(target)
    tmp = target.with_name(f".{target.name}.tmp-{os.getpid()}-{secrets.token_hex(4)}")
    tmp.mkdir()
    try:
        yield tmp
        write_checksums(tmp)
        check_output_directory(target, force)
        with _signals_deferred():  # the swap and the removal of the old output, whole
            old = None
            if target.exists():
                old = target.with_name(f".{target.name}.old-{os.getpid()}-{secrets.token_hex(4)}")
                os.replace(target, old)
            os.replace(tmp, target)
            if old is not None:
                shutil.rmtree(old, ignore_errors=True)
    finally:
        if tmp.exists():
            shutil.rmtree(tmp, ignore_errors=True)


@contextmanager
def _signals_deferred() -> Iterator[None]:
    """Hold SIGINT and SIGTERM back while a block runs (the two renames of a replacement).

    A signal that arrives meanwhile is delivered when the block ends, so an interrupted
    run leaves either the earlier output or the new one in place, never neither.
    """
    import signal

    held = {signal.SIGINT, signal.SIGTERM}
    if not hasattr(signal, "pthread_sigmask"):  # pragma: no cover - not on POSIX
        yield
        return
    previous = signal.pthread_sigmask(signal.SIG_BLOCK, held)
    try:
        yield
    finally:
        signal.pthread_sigmask(signal.SIG_SETMASK, previous)


def remove_stale_temporaries(path: str | Path) -> list[Path]:
    """Remove the temporary directories that dead processes left next to ``path``.

    :func:`output_directory` builds ``path`` in ``.NAME.tmp-PID-XXXXXXXX`` (and moves an
    output it replaces to ``.NAME.old-PID-XXXXXXXX``). A process killed hard (SIGKILL, a
    power cut) cannot remove them; the next run into the same place does, for every PID
    that no longer runs. Entries of live processes and anything not matching these names
    exactly are left alone.

    Returns
    -------
    list of Path
        The directories removed.
    """
    target = Path(path)
    pattern = re.compile(rf"\.{re.escape(target.name)}\.(?:tmp|old)-(\d+)-[0-9a-f]{{8}}")
    removed: list[Path] = []
    try:
        siblings = list(target.parent.iterdir())
    except OSError:
        return removed
    for entry in siblings:
        match = pattern.fullmatch(entry.name)
        if match is None or entry.is_symlink() or not entry.is_dir():
            continue
        if _process_alive(int(match.group(1))):
            continue
        shutil.rmtree(entry, ignore_errors=True)
        removed.append(entry)
    return removed


def _process_alive(pid: int) -> bool:
    """Whether a process with this id runs (on this machine)."""
    if pid == os.getpid():
        return True
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except (PermissionError, OverflowError, OSError):
        return True  # it exists (or cannot be probed): leave its files alone
    return True


#: The file of every output directory that lists its other files with their SHA-256, in the
#: format of ``sha256sum`` (``sha256sum -c checksums.sha256`` checks it): ``--force``
#: replaces an earlier output only while it holds exactly those files, unmodified.
CHECKSUMS = "checksums.sha256"
_CHECKSUM_LINE = re.compile(r"([0-9a-f]{64})  (.+)")


def _sha256(path: Path) -> str:
    import hashlib

    digest = hashlib.sha256()
    with path.open("rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            digest.update(block)
    return digest.hexdigest()


def write_checksums(directory: str | Path) -> Path:
    """Write :data:`CHECKSUMS` into ``directory``: the SHA-256 of each of its files.

    Raises
    ------
    ValueError
        If the directory holds anything but regular files (an output never does).
    """
    d = Path(directory)
    lines = []
    for entry in sorted(d.iterdir()):
        if entry.name == CHECKSUMS:
            continue
        if entry.is_symlink() or not entry.is_file() or "\n" in entry.name:
            raise ValueError(f"{entry} is not a plain regular file: an output holds only those")
        lines.append(f"{_sha256(entry)}  {entry.name}\n")
    path = d / CHECKSUMS
    atomic_write_text(path, "".join(lines))
    return path


def _not_as_written(target: Path, entries: list[str]) -> list[str]:
    """The entries of ``target`` (regular files, checked by the caller) that are not as its
    :data:`CHECKSUMS` lists them: not in the list or modified (a malformed list makes every
    entry foreign). A listed file that is gone is no loss and not reported."""
    listed: dict[str, str] = {}
    path = target / CHECKSUMS
    try:
        if path.is_symlink() or not path.is_file() or path.stat().st_size > MAX_JSON_BYTES:
            return list(entries)
        for line in path.read_text(encoding="utf-8").splitlines():
            match = _CHECKSUM_LINE.fullmatch(line)
            if match is None or not _plain_name(match.group(2)):
                return list(entries)
            listed[match.group(2)] = match.group(1)
    except (OSError, UnicodeDecodeError):
        return list(entries)
    bad = []
    for name in entries:
        if name == CHECKSUMS:
            continue
        if name not in listed:
            bad.append(name)
        elif _sha256(target / name) != listed[name]:
            bad.append(f"{name} (modified)")
    return bad  # a listed file the user removed is no loss: it may be replaced


def check_parents(target: Path) -> None:
    """Raise :class:`OutputExistsError` if the nearest existing ancestor of ``target`` is
    not a directory (``--out notes.txt/plan``): the directory could not be created there."""
    for parent in target.parents:
        if parent.exists():
            if not parent.is_dir():
                raise OutputExistsError(
                    f"{parent} is not a directory: {target} cannot be created in it"
                )
            return


def check_output_directory(path: str | Path, force: bool = False) -> None:
    """Raise :class:`OutputExistsError` unless ``path`` may be written as an output directory.

    It may if it does not exist, or, with ``force``, if it is an empty directory or provably
    an earlier hubbeam output as hubbeam wrote it: a real directory (not a symbolic link)
    whose record (``maneuver.json`` or ``track.json``) is valid, holding nothing but that
    record and the regular files it lists (:func:`listed_output_files`), each with the
    SHA-256 its :data:`CHECKSUMS` lists (:func:`output_directory` writes it; a record that
    lists it needs it), so that a file the user edited or added makes it refuse. An output
    written before checksums were kept has its record alone (edits inside its files cannot
    be seen there). Anything else (a user's file beside a record, a record that is not JSON
    or belongs to another program, a directory with a ``checksums.sha256`` of its own but no
    record, a subdirectory, a link) is refused, naming the entries. Even with ``force``, a
    directory holding the current directory is never replaced: a mistyped ``--out .
    --force`` must not delete anything.
    """
    target = Path(path)
    if not target.exists() and not target.is_symlink():
        check_parents(target)
        return
    if target.is_symlink():
        raise OutputExistsError(
            f"{target} is a symbolic link; --force never replaces one: choose another --out"
        )
    if not target.is_dir():
        raise OutputExistsError(f"{target} exists and is not a directory")
    if not force:
        raise OutputExistsError(
            f"output directory {target} exists; use --force to replace it or --out DIR to "
            "write elsewhere"
        )
    if Path.cwd().resolve().is_relative_to(target.resolve()):
        raise OutputExistsError(
            f"{target} is the current directory or contains it; refusing to replace it"
        )
    entries = sorted(p.name for p in target.iterdir())
    if not entries:
        return
    allowed = listed_output_files(target)
    if allowed is None:
        raise OutputExistsError(
            f"{target} is not empty and is not a hubbeam output directory (no valid "
            f"maneuver.json of schema '{SCHEMA}' or track.json of schema '{TRACK_SCHEMA}'); "
            "--force replaces only those: choose another --out"
        )
    foreign = [
        name
        for name in entries
        if name not in allowed or (target / name).is_symlink() or not (target / name).is_file()
    ]
    if foreign:
        raise OutputExistsError(
            f"{target} holds files that are not part of its hubbeam output ({_listing(foreign)}); "
            "--force replaces only an unmodified earlier output: move them or choose "
            "another --out"
        )
    if CHECKSUMS in allowed and CHECKSUMS not in entries:
        raise OutputExistsError(
            f"{target}: its record lists {CHECKSUMS}, which is gone, so whether its files were "
            "modified cannot be told; --force replaces only an unmodified earlier output: "
            "choose another --out"
        )
    if CHECKSUMS in entries:
        changed = _not_as_written(target, entries)
        if changed:
            raise OutputExistsError(
                f"{target} is not the hubbeam output its {CHECKSUMS} lists ({_listing(changed)}); "
                "--force replaces only an unmodified earlier output: move your files or "
                "choose another --out"
            )


def _listing(names: list[str]) -> str:
    """The first ten of ``names``, comma-separated (``...`` for the rest)."""
    return ", ".join(names[:10]) + (", ..." if len(names) > 10 else "")


def listed_output_files(directory: str | Path) -> set[str] | None:
    """The names an earlier hubbeam output in ``directory`` may hold, or None if it is none.

    The directory is an earlier output if its ``maneuver.json`` is a regular file holding a
    JSON object of schema :data:`SCHEMA` and version :data:`SCHEMA_VERSION` with a ``files``
    block of plain file names, each one hubbeam writes (:data:`OUTPUT_NAMES`); or, for the
    output of ``hubbeam track``, if its ``track.json`` is such an object of schema
    :data:`TRACK_SCHEMA` listing names of :data:`TRACK_NAMES`. The names returned are the
    record's and every name its ``files`` block lists (nested mappings such as ``figures``
    included).
    """
    d = Path(directory)
    doc = _record_document(d / "maneuver.json")
    if doc is not None and doc.get("schema") == SCHEMA:
        if doc.get("schema_version") != SCHEMA_VERSION or any(k not in doc for k in RECORD_FIELDS):
            return None
        return _listed_names(doc, "maneuver.json", OUTPUT_NAMES)
    doc = _record_document(d / "track.json")
    if doc is not None and doc.get("schema") == TRACK_SCHEMA and doc.get("schema_version") == 1:
        return _listed_names(doc, "track.json", TRACK_NAMES)
    return None


def _record_document(record: Path) -> dict | None:
    """The JSON object in the regular file ``record`` (not a link, not too large, no
    repeated keys), or None."""
    if record.is_symlink() or not record.is_file():
        return None
    try:
        if record.stat().st_size > MAX_JSON_BYTES:
            return None
        doc = json.loads(record.read_text(encoding="utf-8"), object_pairs_hook=_unique_keys)
    except (OSError, UnicodeDecodeError, ValueError, RecursionError):
        return None
    return doc if isinstance(doc, dict) else None


def _listed_names(doc: dict, own: str, allowed: frozenset) -> set[str] | None:
    """``own`` and the names of ``doc["files"]`` (nested), or None if one is not a plain
    name of ``allowed`` (a tampered or foreign record)."""
    if not isinstance(doc.get("files"), dict):
        return None
    names = {own}
    pending: list[object] = list(doc["files"].values())
    while pending:
        item = pending.pop()
        if item is None:
            continue
        if isinstance(item, dict):
            pending.extend(item.values())
            continue
        if not isinstance(item, str) or not _plain_name(item) or item not in allowed:
            return None
        names.add(item)
    return names


def _plain_name(name: str) -> bool:
    """True for a file name with no directory part (``a.png``, not ``../a`` or ``d/a``)."""
    return bool(name) and name not in (".", "..") and "/" not in name and "\\" not in name


# -- sampling a maneuver ------------------------------------------------------------------


@dataclass(frozen=True)
class Samples:
    """A maneuver sampled at times ``t``: the columns of ``trajectory.csv``.

    Attributes
    ----------
    t : ndarray, shape (M,)
        Times [s].
    v, torque, theta, theta_dot, tip_deflection, root_moment : ndarray, shape (M,)
        Hub acceleration [rad/s^2], hub torque [N m], hub angle [rad] and rate [rad/s], tip
        deflection [m] and root bending moment [N m].
    q, qdot : ndarray, shape (N, M)
        Modal coordinates ``q_j`` and their rates.
    """

    t: np.ndarray
    v: np.ndarray
    torque: np.ndarray
    theta: np.ndarray
    theta_dot: np.ndarray
    tip_deflection: np.ndarray
    root_moment: np.ndarray
    q: np.ndarray
    qdot: np.ndarray

    @property
    def columns(self) -> list[str]:
        """CSV column names (:func:`trajectory_columns`)."""
        return trajectory_columns(self.q.shape[0])

    def table(self) -> np.ndarray:
        """All columns as an array of shape ``(M, 7 + 2N)``."""
        scalars = (self.t, self.v, self.torque, self.theta, self.theta_dot)
        rest = (self.tip_deflection, self.root_moment)
        return np.column_stack([*scalars, *rest, self.q.T, self.qdot.T])


def trajectory_columns(n_modes: int) -> list[str]:
    """Column names of ``trajectory.csv`` for a model with ``n_modes`` modes."""
    modal = [f"q_{j}" for j in range(1, n_modes + 1)]
    rates = [f"qdot_{j}" for j in range(1, n_modes + 1)]
    return [*_SCALAR_COLUMNS, *modal, *rates]


_SCALAR_COLUMNS = ("t", "v", "torque", "theta", "theta_dot", "tip_deflection", "root_moment")


def sample_count(
    duration: float, highest_frequency_hz: float, n_modes: int = 1, per_period: int = 32
) -> int:
    """Number of rows of ``trajectory.csv``: ``per_period`` samples per period of the
    highest mode, at least 1001, and at most what keeps the file near :data:`MAX_CELLS`
    numbers (then the highest modes are under-resolved in the file, never in the plan).
    """
    n = math.ceil(per_period * duration * highest_frequency_hz) + 1
    cap = max(2001, MAX_CELLS // (7 + 2 * n_modes))
    return int(min(max(n, 1001), cap))


#: Budget of numbers in ``trajectory.csv`` (about 25 bytes each).
MAX_CELLS = 1_000_000


def sample_maneuver(maneuver: Any, n: int | None = None) -> Samples:
    """Sample a maneuver uniformly on ``[t0, t1]``.

    Parameters
    ----------
    maneuver : hubbeam.steer.Maneuver
        A planned maneuver on a model built from a :class:`Beam` with a hub inertia.
    n : int, optional
        Number of samples; default :func:`sample_count` (32 per period of the highest mode,
        within a size budget).

    Returns
    -------
    Samples
        The planned trajectory: ``v`` from ``maneuver.control``, the state from
        ``maneuver.state``, torque, tip deflection and root moment from the maneuver.
    """
    model = maneuver.model
    if n is None:
        f_max = float(np.max(model.omega)) / (2 * math.pi)
        n = sample_count(maneuver.t1 - maneuver.t0, f_max, model.n_modes)
    t = np.linspace(maneuver.t0, maneuver.t1, n)
    x = np.asarray(maneuver.state(t))  # evaluated once; the outputs follow from it
    v = np.asarray(maneuver.control(t), dtype=float)
    theta, rate, q, qdot = model.physical(x)
    tip = np.asarray(model.tip_deflection(x, v), dtype=float)
    moment = np.asarray(model.root_moment(x, v), dtype=float)
    torque = np.asarray(model.torque(v, x), dtype=float)
    if callable(getattr(maneuver, "unmodelled_response", None)):  # docs/theory.md 12.8
        tip = tip + maneuver.unmodelled_response("tip_deflection", t)
        moment = moment + maneuver.unmodelled_response("root_moment", t)
        torque = torque + maneuver.unmodelled_response("torque", t)
    return Samples(
        t=t,
        v=v,
        torque=torque,
        theta=theta,
        theta_dot=rate,
        tip_deflection=tip,
        root_moment=moment,
        q=np.atleast_2d(q),
        qdot=np.atleast_2d(qdot),
    )


def write_trajectory(path: str | Path, samples: Samples) -> None:
    """Write ``trajectory.csv``: a header line, then one row per time, full float precision."""
    with atomic_path(path) as tmp:
        np.savetxt(
            tmp,
            samples.table(),
            delimiter=",",
            header=",".join(samples.columns),
            comments="",
            fmt="%.17g",
        )


def read_trajectory(path: str | Path) -> Samples:
    """Read a ``trajectory.csv`` written by :func:`write_trajectory`.

    Raises
    ------
    InputFileError
        If the file is missing, its columns are not those of a trajectory, or a time is
        not finite.
    TypeError
        If ``path`` is not a path.
    """
    p = val.path_argument("path", path)
    try:
        with p.open(encoding="utf-8") as fh:
            header = fh.readline().strip().split(",")
            data = np.loadtxt(fh, delimiter=",", ndmin=2)
    except (OSError, ValueError) as exc:
        raise InputFileError(f"{p}: cannot read trajectory: {exc}") from None
    n = max((len(header) - 7) // 2, 0)
    if header != trajectory_columns(n) or data.shape[1] != len(header):
        raise InputFileError(f"{p}: not a hubbeam trajectory (columns {header[:8]}...)")
    c = data.T
    bad = np.flatnonzero(~np.isfinite(c[0]))
    if bad.size:
        raise InputFileError(
            f"{p}: column 't' must hold finite times, got {float(c[0][bad[0]])!r} in data row "
            f"{int(bad[0]) + 1}"
        )
    return Samples(*c[:7], q=c[7 : 7 + n], qdot=c[7 + n :])


# -- maneuver.json ------------------------------------------------------------------------


def _floats(a: object) -> list[float]:
    return [float(x) for x in np.ravel(np.asarray(a, dtype=float))]


def _physical_state(model: HubBeam, x: np.ndarray) -> dict[str, Any]:
    theta, rate, q, qdot = model.physical(np.asarray(x, dtype=float))
    return {
        "theta": float(theta),
        "theta_deg": math.degrees(float(theta)),
        "rate": float(rate),
        "q": _floats(q),
        "qdot": _floats(qdot),
    }


def _beam_document(beam: Beam) -> dict[str, Any]:
    return {
        "name": beam.name,
        "length": beam.length,
        "EI": beam.EI,
        "rho": beam.rho,
        "offset": beam.offset,
        "hub_inertia": beam.hub_inertia,
        "tip_mass": beam.tip_mass,
        "tip_inertia": beam.tip_inertia,
        "damping": list(beam.damping) if isinstance(beam.damping, tuple) else beam.damping,
        "hub_friction": list(beam.hub_friction),
        "mass": beam.mass,
        "total_inertia": beam.total_inertia,
        "wave_speed": beam.wave_speed,
    }


def _modal_document(model: HubBeam) -> dict[str, Any]:
    m = model.modes
    return {
        "n_modes": model.n_modes,
        "roots": _floats(m.roots),
        "omega": _floats(m.frequencies),
        "frequency_hz": _floats(m.frequencies_hz),
        "coupling": _floats(m.coupling),
        "tip": _floats(m.tip),
        "root_curvature": _floats(m.root_curvature),
        "zeta": _floats(_zeta(model)),
        "rigid_inertia": model.rigid_inertia,
    }


def _zeta(model: HubBeam) -> np.ndarray:
    """The modal damping ratios of ``model`` (zeros for an undamped one)."""
    zeta = getattr(model, "zeta", None)
    return np.zeros(model.n_modes) if zeta is None else np.asarray(zeta, dtype=float)


def spillover_truth_modes(n_modes: int) -> int:
    """Modes of the truth model used for the spillover report: ``max(60, N + 20)``."""
    from .spillover import default_truth_modes

    return default_truth_modes(n_modes)


def spillover_document(spill: Any) -> dict[str, Any] | None:
    """The ``spillover`` block from a :class:`hubbeam.spillover.Spillover` (None: not measured).

    Pure: the caller runs the truth-model simulation (:func:`hubbeam.spillover.spillover`,
    with :func:`spillover_truth_modes` modes for the command line) and passes its result.
    """
    if spill is None:
        return None
    return {
        "truth_modes": int(spill.truth_modes),
        "energy": float(spill.energy),
        "energy_unmodelled": float(spill.energy_unmodelled),
        "tip_amplitude": float(spill.tip_amplitude),
        "root_moment_amplitude": float(spill.root_moment_amplitude),
    }


def sensitivity_document(sens: Any, band: float) -> dict[str, Any] | None:
    """The ``sensitivity`` block from a :class:`hubbeam.sensitivity.Sensitivity` (or None)."""
    if sens is None:
        return None
    return {
        "band": float(band),
        "points": int(np.asarray(sens.errors).size),
        "truth_modes": int(sens.truth_modes),
        "worst_residual_energy": float(sens.worst_residual_energy),
        "worst_error": float(sens.worst_error),
        "worst_tip_amplitude": float(np.nanmax(sens.tip_amplitude)),
        "method": "independent simulation of the truth model with every frequency scaled by 1 + e",
    }


def results_document(
    maneuver: Any, samples: Samples, spill: Any = None, sens: Any = None, band: float = 0.0
) -> dict[str, Any]:
    """The ``results`` block: peaks (over the samples of ``trajectory.csv``) and energies.

    Nothing is simulated here: ``spill`` and ``sens`` are the caller's spillover and
    sensitivity results (or None).
    """
    return {
        "spillover": spillover_document(spill),
        "sensitivity": sensitivity_document(sens, band),
        "peak_control": float(maneuver.peak_control),
        "control_energy": float(maneuver.control_energy),
        "peak_torque": float(np.max(np.abs(samples.torque))),
        "peak_root_moment": float(np.max(np.abs(samples.root_moment))),
        "peak_tip_deflection": float(np.max(np.abs(samples.tip_deflection))),
        "peak_rate": float(np.max(np.abs(samples.theta_dot))),
        "samples": int(samples.t.shape[0]),
        "plan_time": float(maneuver.plan_time),
    }


def nonlinear_document(check: Any) -> dict[str, Any] | None:
    """The ``results.nonlinear`` block from a :class:`hubbeam.nonlinear.NonlinearCheck`.

    Absent from records written before it existed (readers treat it as optional).
    """
    if check is None:
        return None
    servo = check.servo
    return {
        "tip_vibration": _json_float(check.tip_vibration),
        "servo_residual_energy": None if servo is None else float(servo.residual_energy),
        "angle_error": _json_float(check.angle_error),
        "peak_tip_deflection": float(check.peak_tip_deflection),
        "deflection_ratio": float(check.deflection_ratio),
        "slew": float(check.slew),
        "within": bool(check.within),
        "reasons": list(check.reasons),
        "method": "consistent nonlinear model (centrifugal softening and stiffening, Coriolis): "
        "hub angle on an ideal servo, and the plan's torque open loop (hubbeam.nonlinear)",
    }


def verification_document(maneuver: Any) -> dict[str, Any]:
    """The ``verification`` block, from ``maneuver.verification``."""
    ver = maneuver.verification
    if getattr(ver, "method", None) == "none":
        raise ValueError(
            "this plan was not verified (steer(..., verify=False)) and a record states a "
            "verified plan: plan it again with verify=True before writing it"
        )
    out: dict[str, Any] = {
        "terminal_error": float(ver.terminal_error),
        "absolute_error": float(ver.absolute_error),
        "precision": str(ver.precision),
        "rtol": float(ver.rtol),
    }
    for key in ("scale", "simulator_error"):
        if hasattr(ver, key):
            out[key] = float(getattr(ver, key))
    if hasattr(ver, "attempts"):
        out["attempts"] = [[str(p), _json_float(e)] for p, e in ver.attempts]
    how = {
        "exact": "exact integration of its piecewise Chebyshev series, simulate_piecewise",
        "quadrature": "Gauss-Legendre quadrature, simulate",
    }.get(str(getattr(ver, "method", "quadrature")), "simulate")
    out["method"] = f"independent simulation of (2.1) under the planned control (hubbeam: {how})"
    return out


def _json_float(x: float) -> float | None:
    """``x``, or None where JSON has no number (inf, nan)."""
    x = float(x)
    return x if math.isfinite(x) else None


def jsonable(obj: Any) -> Any:
    """``obj`` with numpy scalars, tuples and paths made JSON-ready (non-finite floats as
    None, dictionary keys as strings), recursively."""
    if isinstance(obj, dict):
        return {str(k): jsonable(v) for k, v in obj.items()}
    if isinstance(obj, list | tuple):
        return [jsonable(v) for v in obj]
    if isinstance(obj, float | np.floating):
        return _json_float(obj)
    if isinstance(obj, np.integer):
        return int(obj)
    if isinstance(obj, np.bool_):
        return bool(obj)
    if isinstance(obj, Path):
        return str(obj)
    return obj


def maneuver_document(
    maneuver: Any,
    samples: Samples,
    *,
    command: str,
    inputs: Mapping[str, Any],
    files: Mapping[str, Any],
    version: str = "",
    spillover: Any = None,
    sensitivity: Any = None,
    band: float = 0.0,
) -> dict[str, Any]:
    """The content of ``maneuver.json`` (schema ``hubbeam.maneuver`` version 1).

    Parameters
    ----------
    maneuver : hubbeam.steer.Maneuver
        The planned and verified maneuver; its model must come from a :class:`Beam`.
    samples : Samples
        The maneuver sampled as in ``trajectory.csv``; peaks are taken over them.
    command : str
        ``"slew"`` or ``"steer"``.
    inputs : mapping
        The command's inputs as given (angles in the units the user gave them, files).
    files : mapping
        Names of the files written next to ``maneuver.json``.
    version : str
        The hubbeam version.
    spillover : hubbeam.spillover.Spillover, optional
        The truth-model check the caller ran; recorded in ``results.spillover`` (null when
        not given). Writing a record never simulates or plans.
    sensitivity : hubbeam.sensitivity.Sensitivity, optional
        The frequency-error check the caller ran over ``+-band``; recorded in
        ``results.sensitivity`` (null when not given).
    """
    model = maneuver.model
    return {
        "schema": SCHEMA,
        "schema_version": SCHEMA_VERSION,
        "hubbeam_version": version,
        "created": datetime.now(UTC).isoformat(timespec="seconds"),
        "command": command,
        "inputs": dict(inputs),
        "beam": _beam_document(model.beam),
        "modal": _modal_document(model),
        "maneuver": {
            "t0": float(maneuver.t0),
            "t1": float(maneuver.t1),
            "duration": float(maneuver.t1 - maneuver.t0),
            "trajectory": _family_name(maneuver.trajectory),
            **_family_parameters(maneuver.trajectory),
            "x0": _floats(maneuver.x0),
            "x1": _floats(maneuver.x1),
            "start": _physical_state(model, maneuver.x0),
            "end": _physical_state(model, maneuver.x1),
        },
        "results": results_document(maneuver, samples, spillover, sensitivity, band),
        "verification": verification_document(maneuver),
        "files": dict(files),
        "units": dict(UNITS),
    }


def _family_name(family: object) -> str | None:
    if family is None or isinstance(family, str):
        return family
    return str(getattr(family, "name", type(family).__name__))


def _family_parameters(family: object) -> dict[str, Any]:
    """``{"trajectory_parameters": ...}`` for a family its name does not rebuild: the
    transition points of a plan corrected for the nonlinear arm (``hubbeam slew
    --nonlinear``), as found; empty for every other family."""
    from .nonlinear_steer import NonlinearCorrected

    if not isinstance(family, NonlinearCorrected):
        return {}
    return {
        "trajectory_parameters": {"points": _floats(family.points), "order": int(family.order)}
    }


#: Most transition points a record's corrected plan may carry (its degree is ``4 N + 4``).
_MAX_RECORD_POINTS = 4 * 2000 + 8


def _corrected_family(name: str, parameters: object) -> object:
    """The :class:`~hubbeam.nonlinear_steer.NonlinearCorrected` family a record names, from
    its ``maneuver.trajectory_parameters`` (the points are taken as recorded: a plan exact
    for (2.1) whatever its interior points, which the record's checksums guard)."""
    from .nonlinear import HUBS
    from .nonlinear_steer import NonlinearCorrected

    found = re.fullmatch(r"nonlinear-corrected\(truth=(\w+),degree=(\d+)\)", name)
    if found is None or found.group(1) not in HUBS:
        raise ValueError(f"{name!r} is not a corrected plan's name")
    if not isinstance(parameters, dict):
        raise ValueError(
            f"{name!r} is a plan corrected for the nonlinear arm; it needs "
            "maneuver.trajectory_parameters (its transition points), which this record lacks: "
            "plan it again with hubbeam slew --nonlinear"
        )
    degree = int(found.group(2))
    points, order = parameters.get("points"), parameters.get("order")
    if not (isinstance(points, list) and len(points) == degree + 1 <= _MAX_RECORD_POINTS):
        raise ValueError(f"trajectory_parameters.points must be a list of {degree + 1} numbers")
    if any(isinstance(x, bool) or not isinstance(x, int | float) for x in points):
        raise ValueError("trajectory_parameters.points must be numbers")
    pts = np.asarray(points, dtype=float)
    if isinstance(order, bool) or not isinstance(order, int) or not 1 <= 2 * order <= pts.size:
        raise ValueError(f"trajectory_parameters.order must be an integer in [1, {pts.size // 2}]")
    if not np.all(np.isfinite(pts)) or np.any(pts[:order] != 0.0) or np.any(pts[-order:] != 1.0):
        raise ValueError(
            f"trajectory_parameters.points must be finite, the first and last {order} exactly "
            "0 and 1 (what makes the plan exact)"
        )
    return NonlinearCorrected(points=pts, order=order, truth=found.group(1))


#: Largest ``SmoothTransition.spread`` a record may name: its transition has degree
#: ``ceil(spread (4N + 4)) - 1``, so a tampered ``spread=1e6`` would ask for petabytes.
_MAX_RECORD_SPREAD = 16.0
#: Largest ``RobustPolynomial.order`` a record may name (degree ``4 order N + 3``).
_MAX_RECORD_ORDER = 8


def _family(name: str | None, parameters: object = None) -> object:
    """The flat-output family of ``hubbeam.trajectory`` called ``name`` (None: the default).

    Raises
    ------
    ValueError
        For an unknown name (never silently the default family), a name whose parameters
        exceed :data:`_MAX_RECORD_SPREAD` or :data:`_MAX_RECORD_ORDER`, or an ``optimal(...)``
        name that :mod:`hubbeam.optimal` cannot build (or that module missing).
    """
    from .trajectory import FreeMotionBlend, RobustPolynomial, SmoothTransition, family_from_name

    if isinstance(name, str) and name.startswith("nonlinear-corrected("):
        return _corrected_family(name, parameters)

    if name is None:
        return None
    if not isinstance(name, str):
        raise ValueError(f"must be a family name (a string), got {name!r}")
    try:
        family = family_from_name(name)
    except ValueError:
        raise  # family_from_name names the family
    except Exception as exc:  # optimal(...) is delegated: any failure there is a bad name
        raise ValueError(f"{name!r} cannot be built: {type(exc).__name__}: {exc}") from None
    transition = family.transition if isinstance(family, FreeMotionBlend) else None
    if isinstance(transition, SmoothTransition) and not transition.spread <= _MAX_RECORD_SPREAD:
        raise ValueError(
            f"{name!r}: spread {transition.spread:g} exceeds {_MAX_RECORD_SPREAD:g} "
            "(a record never needs more; larger spreads exhaust memory)"
        )
    if isinstance(family, RobustPolynomial) and not family.order <= _MAX_RECORD_ORDER:
        raise ValueError(
            f"{name!r}: order {family.order} exceeds {_MAX_RECORD_ORDER} "
            "(a record never needs more; larger orders exhaust memory)"
        )
    return family


def write_json(path: str | Path, document: Mapping[str, Any]) -> None:
    """Write ``document`` as indented JSON (strict: no NaN or infinity), atomically."""
    text = json.dumps(document, indent=2, allow_nan=False) + "\n"
    atomic_write_text(path, text)


@dataclass(frozen=True)
class ManeuverRecord:
    """A ``maneuver.json`` read back by :func:`read_maneuver`.

    Attributes
    ----------
    document : dict
        The whole JSON document.
    beam : Beam
        The beam, rebuilt from the ``beam`` block.
    model : HubBeam
        ``HubBeam(beam, n_modes)``.
    x0, x1 : ndarray
        Start and target states (normalized, as in :class:`HubBeam`).
    t0, t1 : float
        Start and end times [s].
    trajectory : str or None
        Name of the flat-output family used (:func:`read_maneuver` has checked that it is
        known and within bounds; None, only in a record built by hand, means the default).
    """

    document: dict[str, Any]
    beam: Beam
    model: HubBeam
    x0: np.ndarray
    x1: np.ndarray
    t0: float
    t1: float
    trajectory: str | None

    @property
    def results(self) -> dict[str, Any]:
        """The ``results`` block."""
        return self.document["results"]

    @property
    def verification(self) -> dict[str, Any]:
        """The ``verification`` block."""
        return self.document["verification"]

    def replan(self, **kw: Any) -> Any:
        """Plan the maneuver again with :func:`hubbeam.steer.steer` (same data and rtol).

        Keyword arguments override those of the original plan (``rtol``, ``precision``,
        ``trajectory``).

        Raises
        ------
        ValueError
            If :attr:`trajectory` names no known family or one beyond the bounds
            :func:`read_maneuver` enforces (never silently the default family).
        """
        from .steer import steer

        args: dict[str, Any] = {"rtol": float(self.verification["rtol"])}
        if "trajectory" not in kw:
            maneuver = self.document.get("maneuver", {})
            args["trajectory"] = _family(self.trajectory, maneuver.get("trajectory_parameters"))
        args.update(kw)
        return steer(self.model, self.x0, self.x1, self.t0, self.t1, **args)


def read_maneuver(path: str | Path) -> ManeuverRecord:
    """Read a ``maneuver.json`` and rebuild its beam and model.

    Parameters
    ----------
    path : str or Path
        A file written by ``hubbeam slew`` or ``hubbeam steer`` (or the directory holding
        it).

    Returns
    -------
    ManeuverRecord
        The document with the beam, the model and the boundary data rebuilt;
        :meth:`ManeuverRecord.replan` plans the maneuver again.

    Raises
    ------
    InputFileError
        If the file is missing, not JSON, of another schema or version, or incomplete; or if
        the record contradicts itself (:func:`_check_consistency`: its modal data are not
        those of its beam, ``x0``/``x1`` disagree with ``start``/``end``, ``duration`` with
        ``t1 - t0``, the verified error exceeds ``rtol``, ...) or names an unknown
        trajectory family, or sizes beyond what ``hubbeam slew`` accepts. The message names
        the file and the field.
    TypeError
        If ``path`` is not a path.
    """
    p = val.path_argument("path", path)
    if p.is_dir():
        p = p / "maneuver.json"
    doc = _load_json(p)
    if not isinstance(doc, dict) or doc.get("schema") != SCHEMA:
        raise InputFileError(f"{p}: not a hubbeam maneuver file (schema is not '{SCHEMA}')")
    if doc.get("schema_version") != SCHEMA_VERSION:
        raise InputFileError(
            f"{p}: schema_version {doc.get('schema_version')!r} is not supported "
            f"(this hubbeam reads version {SCHEMA_VERSION})"
        )
    try:
        beam = _record_beam(p, doc)
        n = _record_modes(p, _field(p, doc, "modal.n_modes"))
        try:
            model = HubBeam(beam, n)
        except ValueError as exc:
            raise InputFileError(f"{p}: beam with modal.n_modes = {n}: {exc}") from None
        x0 = _record_state(p, doc, model, "x0")
        x1 = _record_state(p, doc, model, "x1")
        t0 = _record_real(p, doc, "maneuver.t0")
        t1 = _record_real(p, doc, "maneuver.t1")
        trajectory = _field(p, doc, "maneuver.trajectory")
        try:
            if trajectory is None:  # every record names the family it was planned with
                raise ValueError("must be a family name (a string), got null")
            _family(trajectory, doc["maneuver"].get("trajectory_parameters"))
        except ValueError as exc:
            raise InputFileError(f"{p}: maneuver.trajectory: {exc}") from None
        _check_consistency(p, doc, model, x0, x1, t0, t1)
        return ManeuverRecord(
            document=doc,
            beam=beam,
            model=model,
            x0=x0,
            x1=x1,
            t0=t0,
            t1=t1,
            trajectory=trajectory,
        )
    except InputFileError:
        raise
    except KeyError as exc:
        raise InputFileError(f"{p}: missing field {exc}") from None
    except (TypeError, ValueError) as exc:
        raise InputFileError(f"{p}: invalid content: {exc}") from None


#: Relative tolerance between a redundant field of ``maneuver.json`` and its value
#: recomputed from the primary fields (``beam`` parameters, ``x0``, ``x1``, ``t0``, ``t1``).
#: JSON round-trips every float exactly (``json.dumps`` writes ``repr``, the shortest string
#: that parses back to the same double), so the only differences a genuine record can show
#: are those of recomputing derived values (``omega = sqrt(EI/rho) (B_j/l)^2``, the roots by
#: Newton's method, ``q = xi/omega``) with another numpy or libm: a few ulps, about 1e-15.
#: 1e-9 leaves six orders of margin for that, and is still far below any tampering that
#: matters (a doubled EI moves omega by 41%) and below every rtol the planner accepts.
_RECORD_RTOL = 1e-9


def _field(p: Path, doc: Mapping[str, Any], name: str) -> Any:
    """``doc[a][b]...`` for ``name = "a.b..."``, or an InputFileError naming the field."""
    obj: Any = doc
    seen: list[str] = []
    for key in name.split("."):
        if not isinstance(obj, dict):
            where = ".".join(seen)
            raise InputFileError(f"{p}: {where} must be a JSON object, got {obj!r:.60}")
        if key not in obj:
            raise InputFileError(f"{p}: missing field '{key}' ({name})")
        obj = obj[key]
        seen.append(key)
    return obj


def _record_real(p: Path, doc: Mapping[str, Any], name: str) -> float:
    """The field ``name`` as a finite float (not a bool, string or null)."""

    try:
        return val.real_float(name, _field(p, doc, name))
    except ValueError as exc:
        raise InputFileError(f"{p}: {exc}") from None


def _record_vector(p: Path, value: object, name: str, length: int) -> np.ndarray:
    """``value`` as a finite float vector of ``length`` entries, or an InputFileError."""

    _json_numbers(p, value, name)
    try:
        return val.finite_vector(name, value, length)
    except ValueError as exc:
        raise InputFileError(f"{p}: {exc}") from None


def _json_numbers(p: Path, value: object, name: str) -> None:
    """Refuse a JSON list that mixes booleans with numbers (numpy would read ``[0.5, true]``
    as ``[0.5, 1.0]``); other wrong types are left to the array checks, which name them."""
    if isinstance(value, list):
        for i, item in enumerate(value):
            if isinstance(item, bool):
                raise InputFileError(f"{p}: {name}[{i}] must be a number, got {item!r}")


def _record_state(p: Path, doc: Mapping[str, Any], model: HubBeam, key: str) -> np.ndarray:
    """``maneuver.x0`` or ``maneuver.x1``: ``2N + 2`` finite numbers."""
    name = f"maneuver.{key}"
    value = _field(p, doc, name)
    _json_numbers(p, value, name)
    try:
        return model.check_state(value, key)
    except ValueError as exc:
        raise InputFileError(f"{p}: {name}: {exc}") from None


def _record_beam(p: Path, doc: Mapping[str, Any]) -> Beam:
    """The beam of the ``beam`` block; each parameter checked, the error naming it."""

    b = _field(p, doc, "beam")
    values: dict[str, Any] = {}
    for key in ("length", "EI", "rho", "offset", "hub_inertia", "name"):
        value = _field(p, doc, f"beam.{key}")
        try:
            if key == "name":
                if not isinstance(value, str) or not value.strip():
                    raise ValueError(f"beam.name must be a non-empty string, got {value!r}")
            elif key == "offset":
                value = val.nonnegative_float("beam.offset", value)
            elif not (key == "hub_inertia" and value is None):
                value = val.positive_float(f"beam.{key}", value)
        except ValueError as exc:
            raise InputFileError(f"{p}: {exc}") from None
        values[key] = value
    # payload, damping and friction (records of earlier versions have none: zero)
    for key in ("tip_mass", "tip_inertia"):
        if key in b:
            try:
                values[key] = val.nonnegative_float(f"beam.{key}", b[key])
            except ValueError as exc:
                raise InputFileError(f"{p}: {exc}") from None
    for key in ("damping", "hub_friction"):
        if key in b:
            value = b[key]
            if isinstance(value, list):
                _json_numbers(p, value, f"beam.{key}")
                value = tuple(value)
            elif isinstance(value, bool) or not isinstance(value, int | float):
                raise InputFileError(f"{p}: beam.{key} must be a number or a list of numbers")
            values[key] = value
    try:
        beam = Beam(**values)
    except ValueError as exc:
        raise InputFileError(f"{p}: beam: {exc}") from None
    derived = {
        "mass": (beam.mass, "beam.rho * beam.length"),
        "wave_speed": (beam.wave_speed, "sqrt(beam.EI / beam.rho)"),
        "total_inertia": (beam.total_inertia, "beam.hub_inertia + rho int (x + offset)^2"),
    }
    for key, (expected, source) in derived.items():
        if key in b:
            _agree(p, f"beam.{key}", b[key], expected, source)
    return beam


def _record_modes(p: Path, value: object) -> int:
    """``modal.n_modes``: an integer (not 4.9, not true, not "4") that ``hubbeam slew``
    would accept for ``--modes`` (and within the library's :data:`_validate.MAX_MODES`).
    """

    try:
        n = val.count("modal.n_modes", value)
    except ValueError as exc:
        raise InputFileError(f"{p}: {exc}") from None
    accepts = _cli_modes_type()
    if accepts is not None:
        try:
            accepts(str(n))
        except Exception as exc:  # argparse.ArgumentTypeError, or whatever the type raises
            raise InputFileError(
                f"{p}: modal.n_modes = {n} is beyond what 'hubbeam slew --modes' accepts: {exc}"
            ) from None
    return n


def _cli_modes_type() -> Any:
    """The ``type`` of ``hubbeam slew --modes`` (whatever bound the command line sets), or
    None if it cannot be found. Looked up in the parser so that the record obeys the same
    limit as the command that writes it, without a second copy of that number.
    """
    import argparse

    try:
        from .cli import build_parser

        parser = build_parser(["slew"])
        for action in parser._actions:
            if isinstance(action, argparse._SubParsersAction):
                slew = action.choices["slew"]
                return slew._option_string_actions["--modes"].type
    except Exception:  # pragma: no cover - a broken CLI must not stop reading records
        return None
    return None  # pragma: no cover


def _agree(
    p: Path,
    name: str,
    given: object,
    expected: object,
    source: str,
    floor: float = 0.0,
) -> None:
    """Raise an InputFileError unless ``given`` equals ``expected`` within :data:`_RECORD_RTOL`.

    ``given`` is a field of the record (a number, a list or null), ``expected`` its value
    recomputed from ``source``. Each entry is compared relative to its own size (or to
    ``floor``, for a value that is a difference of larger ones); the smallest normal float
    is the absolute floor, so that a quotient in the subnormal range cannot fail on one ulp.
    """

    if expected is None or given is None:
        if given is not expected:
            raise InputFileError(
                f"{p}: {name} = {given!r} contradicts {source} (recomputed {expected!r})"
            )
        return
    e = np.ravel(np.asarray(expected, dtype=float))
    scalar = np.ndim(expected) == 0
    try:
        if scalar:
            g = np.array([val.real_float(name, given)])
        else:
            _json_numbers(p, given, name)
            g = val.finite_vector(name, given, e.size)
    except ValueError as exc:
        raise InputFileError(f"{p}: {exc}") from None
    tol = _RECORD_RTOL * np.maximum(np.maximum(np.abs(g), np.abs(e)), floor)
    with np.errstate(over="ignore"):  # 1e308 against -1e308: inf, which fails as it should
        bad = np.flatnonzero(~(np.abs(g - e) <= np.maximum(tol, np.finfo(float).tiny)))
    if bad.size:
        i = int(bad[0])
        where = name if scalar else f"{name}[{i}]"
        raise InputFileError(
            f"{p}: {where} = {float(g[i])!r} contradicts {source} (recomputed {float(e[i])!r})"
        )


#: The lists of the ``modal`` block and how each is recomputed from the model.
_MODAL_LISTS = {
    "roots": lambda m: m.modes.roots,
    "omega": lambda m: m.modes.frequencies,
    "frequency_hz": lambda m: m.modes.frequencies_hz,
    "coupling": lambda m: m.modes.coupling,
    "tip": lambda m: m.modes.tip,
    "root_curvature": lambda m: m.modes.root_curvature,
    "zeta": _zeta,
}


def _check_consistency(
    p: Path,
    doc: Mapping[str, Any],
    model: HubBeam,
    x0: np.ndarray,
    x1: np.ndarray,
    t0: float,
    t1: float,
) -> None:
    """Refuse a record whose redundant fields contradict its primary ones.

    The primary fields are the beam parameters, ``modal.n_modes``, ``maneuver.x0``/``x1``
    and ``maneuver.t0``/``t1`` (what :meth:`ManeuverRecord.replan` uses). Checked against
    them, within :data:`_RECORD_RTOL`: the derived beam fields (done in
    :func:`_record_beam`); ``modal.omega`` and ``coupling`` (required) and ``roots``,
    ``frequency_hz``, ``tip``, ``root_curvature``, ``zeta``, ``rigid_inertia`` (if
    present), all recomputed from the beam (payload and damping included);
    ``start``/``end`` (``theta``, ``theta_deg``, ``rate`` [rad, deg, rad/s],
    ``q = xi/omega``, ``qdot = eta``) against ``x0``/``x1``; ``t1 > t0`` and
    ``duration = t1 - t0``; ``verification.rtol`` in (0, 1) and
    ``0 <= terminal_error <= rtol``; and the ``inputs`` that repeat them (``modes``,
    ``rtol``, a slew's ``time``, a steer's ``t0``/``t1``), where present. The ``inputs``
    angles are the user's own words (degrees as typed) and the ``results`` block is not
    recomputed here (that needs the plan: :meth:`ManeuverRecord.replan`).
    """
    n = model.n_modes
    modal = _field(p, doc, "modal")
    beam_src = (
        "the beam block (beam.length, EI, rho, offset, hub_inertia, tip_mass, tip_inertia, "
        "damping)"
    )
    for key, recompute in _MODAL_LISTS.items():
        if key in ("omega", "coupling") or key in modal:
            _agree(p, f"modal.{key}", _field(p, doc, f"modal.{key}"), recompute(model), beam_src)
    if "rigid_inertia" in modal:
        _agree(
            p,
            "modal.rigid_inertia",
            modal["rigid_inertia"],
            model.rigid_inertia,
            beam_src,
            floor=model.beam.total_inertia or 0.0,  # J - rho sum b^2: relative to J
        )

    if not t1 > t0:
        raise InputFileError(f"{p}: maneuver.t1 = {t1!r} is not later than maneuver.t0 = {t0!r}")
    duration = _record_real(p, doc, "maneuver.duration")
    _agree(p, "maneuver.duration", duration, t1 - t0, "maneuver.t1 - maneuver.t0")

    for key, x in (("start", x0), ("end", x1)):
        block = f"maneuver.{key}"
        xname = "maneuver.x0" if key == "start" else "maneuver.x1"
        state = _field(p, doc, block)
        if not isinstance(state, dict):
            raise InputFileError(f"{p}: {block} must be a JSON object")
        theta = float(x[0])
        expected = {
            "theta": theta,
            "theta_deg": math.degrees(theta),
            "rate": float(x[1]),
            "q": x[2::2] / model.omega,
            "qdot": x[3::2],
        }
        for field, value in expected.items():
            given = _field(p, doc, f"{block}.{field}")
            if isinstance(value, np.ndarray):
                given = _record_vector(p, given, f"{block}.{field}", n)
            _agree(p, f"{block}.{field}", given, value, xname)

    rtol = _record_real(p, doc, "verification.rtol")
    if not 0.0 < rtol < 1.0:
        raise InputFileError(f"{p}: verification.rtol = {rtol!r} must lie in (0, 1)")
    error = _record_real(p, doc, "verification.terminal_error")
    if not 0.0 <= error <= rtol:
        raise InputFileError(
            f"{p}: verification.terminal_error = {error!r} exceeds verification.rtol = "
            f"{rtol!r}: the record claims a plan that its own verification refused"
            if error > rtol
            else f"{p}: verification.terminal_error = {error!r} must be >= 0"
        )
    verification = _field(p, doc, "verification")
    precision = verification.get("precision")
    if not isinstance(precision, str) or not re.fullmatch(r"float64|arb[1-9][0-9]*", precision):
        raise InputFileError(
            f"{p}: verification.precision must be 'float64' or 'arbNNN', got {precision!r}"
        )
    for key in ("absolute_error", "scale", "simulator_error"):
        if key in verification and verification[key] is not None:
            value = _record_real(p, doc, f"verification.{key}")
            if value < 0.0 or (key == "scale" and value == 0.0):
                raise InputFileError(f"{p}: verification.{key} = {value!r} is out of range")

    if doc.get("command") not in ("slew", "steer"):
        raise InputFileError(f"{p}: command must be 'slew' or 'steer', got {doc.get('command')!r}")
    inputs = doc.get("inputs")
    if not isinstance(inputs, dict):
        return
    repeated: dict[str, tuple[object, str]] = {
        "modes": (n, "modal.n_modes"),
        "rtol": (rtol, "verification.rtol"),
    }
    if doc.get("command") == "slew":
        repeated["time"] = (t1 - t0, "maneuver.duration")
        travel = float(x1[0] - x0[0])
        repeated["angle"] = (travel, "maneuver.x1[0] - maneuver.x0[0]")
        repeated["angle_deg"] = (math.degrees(travel), "maneuver.x1[0] - maneuver.x0[0]")
    elif doc.get("command") == "steer":
        repeated["t0"] = (t0, "maneuver.t0")
        repeated["t1"] = (t1, "maneuver.t1")
    for key, (value, source) in repeated.items():
        if key not in inputs:
            continue
        given = inputs[key]
        if key == "modes":
            if isinstance(given, bool) or not isinstance(given, int) or given != value:
                raise InputFileError(f"{p}: inputs.modes = {given!r} contradicts {source} = {n}")
            continue
        _agree(p, f"inputs.{key}", given, value, source)


def _load_json(p: Path) -> Any:
    try:
        text = p.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise InputFileError(f"{p}: file not found") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise InputFileError(f"{p}: cannot read: {exc}") from None
    if len(text) > MAX_JSON_BYTES:
        raise InputFileError(f"{p}: larger than {MAX_JSON_BYTES} bytes; not a hubbeam file")
    try:
        return json.loads(text, parse_int=_json_int, object_pairs_hook=_unique_keys)
    except json.JSONDecodeError as exc:
        raise InputFileError(f"{p}: invalid JSON: {exc}") from None
    except RecursionError:
        raise InputFileError(f"{p}: nested too deeply to be a hubbeam file") from None
    except ValueError as exc:  # from _json_int or _unique_keys
        raise InputFileError(f"{p}: {exc}") from None


def _unique_keys(pairs: list[tuple[str, Any]]) -> dict[str, Any]:
    """A JSON object as a dict, refusing a repeated key (``json`` would keep the last)."""
    out: dict[str, Any] = {}
    for key, value in pairs:
        if key in out:
            raise ValueError(f"duplicate key {key!r} in a JSON object")
        out[key] = value
    return out


def _json_int(text: str) -> int:
    """An integer of a JSON file, refused beyond float64's range (400-digit integers)."""
    if len(text.lstrip("-")) > 308:
        raise ValueError(
            f"the integer {text[:20]}... ({len(text)} digits) exceeds float64's range"
        )
    return int(text)


# -- state files for `hubbeam steer` ------------------------------------------------------

_STATE_KEYS = ("angle", "angle_deg", "rate", "rate_deg", "q", "qdot", "profile", "description")
_PROFILE_KEYS = ("positions", "deflection", "rate")


def read_state(path: str | Path, model: HubBeam) -> np.ndarray:
    """Read a state file (JSON of physical quantities) as a normalized state of ``model``.

    The file is one JSON object with these keys, all optional (zero if absent):

    - ``angle`` [rad] or ``angle_deg`` [deg]: the hub angle (not both);
    - ``rate`` [rad/s] or ``rate_deg`` [deg/s]: the hub rate (not both);
    - the beam, either as modal amplitudes ``q`` and rates ``qdot`` (lists of at most
      ``N`` numbers; missing trailing modes are zero), or as ``profile``: an object with
      ``positions`` [m] (increasing, from 0 to the beam length), ``deflection`` [m] and
      optionally ``rate`` [m/s] (the deflection rate), projected on the modes with
      :meth:`HubBeam.project`;
    - ``description``: free text, ignored.

    Raises
    ------
    InputFileError
        Naming the file and the key, for unknown keys, repeated keys, wrong types, or
        conflicts.
    TypeError
        If ``path`` is not a path or ``model`` not a :class:`HubBeam`.
    """
    p = val.path_argument("path", path)
    val.hub_beam(model)
    doc = _load_json(p)
    if not isinstance(doc, dict):
        raise InputFileError(f"{p}: a state file must hold a JSON object")
    for key in doc:
        if key not in _STATE_KEYS:
            raise InputFileError(f"{p}: unknown key '{key}'; known keys: {', '.join(_STATE_KEYS)}")
    theta = _angle(doc, p, "angle", "angle_deg")
    rate = _angle(doc, p, "rate", "rate_deg")
    n = model.n_modes
    if "profile" in doc:
        if "q" in doc or "qdot" in doc:
            raise InputFileError(f"{p}: give either 'profile' or 'q'/'qdot', not both")
        q, qdot = _profile(doc["profile"], p, model)
    else:
        q = _modal(doc, "q", p, n)
        qdot = _modal(doc, "qdot", p, n)
    return model.state(theta, rate, q, qdot)


def _scalar(value: object, p: Path, key: str) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(value):
        raise InputFileError(f"{p}: '{key}' must be a finite number, got {value!r}")
    return float(value)


def _angle(doc: Mapping[str, Any], p: Path, rad_key: str, deg_key: str) -> float:
    if rad_key in doc and deg_key in doc:
        raise InputFileError(f"{p}: give '{rad_key}' or '{deg_key}', not both")
    if deg_key in doc:
        return math.radians(_scalar(doc[deg_key], p, deg_key))
    return _scalar(doc.get(rad_key, 0.0), p, rad_key)


def _numbers(value: object, p: Path, key: str) -> np.ndarray:
    if not isinstance(value, list) or not all(
        not isinstance(x, bool) and isinstance(x, int | float) and math.isfinite(x) for x in value
    ):
        raise InputFileError(f"{p}: '{key}' must be a list of finite numbers")
    return np.asarray(value, dtype=float)


def _modal(doc: Mapping[str, Any], key: str, p: Path, n: int) -> np.ndarray:
    out = np.zeros(n)
    if key in doc:
        a = _numbers(doc[key], p, key)
        if a.size > n:
            raise InputFileError(
                f"{p}: '{key}' has {a.size} modal values but the model has {n} modes "
                "(raise --modes)"
            )
        out[: a.size] = a
    return out


def _profile(prof: object, p: Path, model: HubBeam) -> tuple[np.ndarray, np.ndarray]:
    if not isinstance(prof, dict):
        raise InputFileError(f"{p}: 'profile' must be an object with positions, deflection")
    for key in prof:
        if key not in _PROFILE_KEYS:
            raise InputFileError(
                f"{p}: unknown key 'profile.{key}'; known: {', '.join(_PROFILE_KEYS)}"
            )
    for key in ("positions", "deflection"):
        if key not in prof:
            raise InputFileError(f"{p}: missing key 'profile.{key}'")
    s = _numbers(prof["positions"], p, "profile.positions")
    w = _numbers(prof["deflection"], p, "profile.deflection")
    wd = _numbers(prof["rate"], p, "profile.rate") if "rate" in prof else None
    try:
        return model.project(s, w, wd)
    except ValueError as exc:
        raise InputFileError(f"{p}: profile: {exc}") from None
