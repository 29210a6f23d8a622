"""Study files of :func:`hubbeam.sweep`: the nominal arm, the plans, the dispersions.

A study is a TOML file. Every key is checked, and every mistake reported with the file and
the key, by :func:`load_study` before any work starts::

    seed = 20261215          # required: the samples come from this seed alone
    samples = 2000           # perturbed arms per plan
    truth_modes = 20         # modes M of the truth model (default max(60, N + 20))
    peak_samples = 401       # uniform times along the maneuver for the peaks (default 401)
    nonlinear = false        # also record the nonlinear miss (flat-output plans only)
    batch_size = 50          # samples per task (default: chosen from samples and workers)

    [beam]                   # builtin = "lab-arm" (default), file = "arm.toml" (relative
    builtin = "lab-arm"      # to the study), or the keys of a beam file; any other key is
    # tip_mass = 0.1         # a field of hubbeam.Beam, set with dataclasses.replace

    [plan]                   # shared by every plan
    n_modes = 10
    angle_deg = 90           # or angle [rad]
    duration = 2.0           # or max_torque / max_root_moment / max_tip_deflection /
                             # max_acceleration: the fastest slew within them
    [plans.paper]
    family = "paper"
    [plans.robust]
    family = "optimal"       # the options of hubbeam.Optimal
    robust = 0.1
    max_residual_energy = 1e-10
    [plans.zvd]
    family = "zvd"           # profile = "smooth" | "bang-bang", fit = false

    [dispersions]
    EI = { distribution = "uniform", percent = 10 }
    rho = { distribution = "normal", std_percent = 2, truncate = 3 }
    hub_inertia = { distribution = "fixed", value = 0.12 }

    [grid]                   # optional design grid, crossed with plans and samples
    duration = [1.5, 2.0, 2.5]

Families: ``paper`` (the paper's minimal polynomial, also ``minimal-polynomial``),
``robust-polynomial`` (``order``), ``free-motion-blend`` (``transition`` = ``smooth`` or
``minimal``, ``spread``), ``optimal`` (:class:`hubbeam.Optimal`'s options), ``zv`` and
``zvd`` (:func:`hubbeam.shaping.shaped_rest_to_rest`; ``fit = true`` shortens the rigid
profile so that the shaped maneuver ends at the duration, as ``compare``'s ``zvd-fit``) and
``gramian`` (:func:`hubbeam.gramian.minimum_energy`).

Dispersions (:data:`PARAMETERS`): ``normal`` (``std`` absolute or ``std_percent`` of the
nominal, ``mean`` default the nominal, ``truncate`` = k standard deviations, required
wherever the normal could reach an invalid value), ``uniform`` (``percent`` or
``half_width`` about the nominal, or ``low`` and ``high``) and ``fixed`` (``value``, or
``percent`` off the nominal). The parameters are the fields of :class:`hubbeam.Beam` named
in :data:`BEAM_FIELDS` (mapped generically: a field the installed ``Beam`` lacks is refused
by name) and ``frequency_scale``, a factor on every truth frequency (couplings and mode
shapes kept, as in :func:`hubbeam.sensitivity`).

Sampling: sample ``i``'s value of parameter ``p`` is drawn from
``numpy.random.SeedSequence(seed, spawn_key=(i, k_p))`` with ``k_p`` the position of ``p``
in :data:`PARAMETERS`. These are the children ``SeedSequence(seed).spawn(...)`` would give,
reached directly: a sample depends on the seed and its index alone (not on the workers, the
batches or their order), and adding a dispersion does not change the others' draws.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import math
import tomllib
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

__all__ = [
    "BEAM_FIELDS",
    "FAMILIES",
    "PARAMETERS",
    "Dispersion",
    "PlanSpec",
    "Study",
    "StudyError",
    "load_study",
    "perturbed_beam",
    "sample_parameters",
]

#: Dispersed parameter -> field of :class:`hubbeam.Beam` (``frequency_scale`` is not one).
BEAM_FIELDS: dict[str, str] = {
    "EI": "EI",
    "rho": "rho",
    "length": "length",
    "offset": "offset",
    "hub_inertia": "hub_inertia",
    "tip_mass": "tip_mass",
    "tip_inertia": "tip_inertia",
    "damping": "damping",
}
#: Every parameter a study may disperse, in the order that numbers their seed streams.
PARAMETERS: tuple[str, ...] = (*BEAM_FIELDS, "frequency_scale")
#: Parameters that must stay > 0 (the others must stay >= 0).
POSITIVE = ("EI", "rho", "length", "hub_inertia", "frequency_scale")

#: Plan families a study may name.
FAMILIES = (
    "paper",
    "minimal-polynomial",
    "robust-polynomial",
    "free-motion-blend",
    "optimal",
    "zv",
    "zvd",
    "gramian",
)
FLAT_FAMILIES = (
    "paper",
    "minimal-polynomial",
    "robust-polynomial",
    "free-motion-blend",
    "optimal",
)
LIMIT_KEYS = ("max_torque", "max_root_moment", "max_tip_deflection", "max_acceleration")
PLAN_KEYS = ("n_modes", "angle", "angle_deg", "duration", *LIMIT_KEYS)
_FAMILY_OPTIONS = {
    "paper": (),
    "minimal-polynomial": (),
    "robust-polynomial": ("order",),
    "free-motion-blend": ("transition", "spread"),
    "optimal": (
        "objective",
        "robust",
        "max_residual_energy",
        "smooth",
        "max_acceleration",
        "max_torque",
        "max_root_moment",
        "max_tip_deflection",
        "truth_modes",
        "degree",
        "band_points",
        "grid",
    ),
    "zv": ("profile", "fit"),
    "zvd": ("profile", "fit"),
    "gramian": (),
}
_TOP_KEYS = (
    "seed",
    "samples",
    "truth_modes",
    "peak_samples",
    "nonlinear",
    "batch_size",
    "name",
    "beam",
    "plan",
    "plans",
    "dispersions",
    "grid",
)
_DISPERSION_KEYS = {
    "normal": ("mean", "std", "std_percent", "truncate"),
    "uniform": ("percent", "half_width", "low", "high"),
    "fixed": ("value", "percent"),
}
#: Most samples and grid points a study may ask for (each sample costs milliseconds).
MAX_SAMPLES = 10**8


#: Narrowest truncation of a normal, in standard deviations: draws are kept by rejection,
#: 8% of them at this width (a narrower one would make a sample wait practically forever).
MIN_TRUNCATE = 0.1


class StudyError(ValueError):
    """A study file that cannot be run; the message names the file and the key."""


@dataclass(frozen=True)
class Dispersion:
    """How one parameter is drawn: ``normal``, ``uniform`` or ``fixed``, in absolute units.

    Attributes
    ----------
    parameter : str
        One of :data:`PARAMETERS`.
    distribution : str
        ``"normal"``, ``"uniform"`` or ``"fixed"``.
    a, b : float
        ``(mean, std)`` of a normal, ``(low, high)`` of a uniform, ``(value, value)`` fixed.
    truncate : float or None
        A normal's draws are kept within ``truncate`` standard deviations (by rejection).
    """

    parameter: str
    distribution: str
    a: float
    b: float
    truncate: float | None = None

    @property
    def bounds(self) -> tuple[float, float]:
        """The least and greatest value a draw can take."""
        if self.distribution == "normal":
            if self.truncate is None or self.b == 0.0:
                return (-math.inf, math.inf) if self.b > 0 else (self.a, self.a)
            return self.a - self.truncate * self.b, self.a + self.truncate * self.b
        return self.a, self.b

    def draw(self, rng: np.random.Generator) -> float:
        """One value from ``rng``."""
        if self.distribution == "fixed":
            return self.a
        if self.distribution == "uniform":
            return float(self.a + (self.b - self.a) * rng.random())
        while True:
            z = float(rng.standard_normal())
            if self.truncate is None or abs(z) <= self.truncate:
                return self.a + self.b * z


@dataclass(frozen=True)
class PlanSpec:
    """One plan of a study (after the design grid's values are put in).

    Attributes
    ----------
    name : str
        The study's name for it (``[plans.NAME]``).
    family : str
        One of :data:`FAMILIES`.
    options : tuple of (str, object)
        The family's options.
    n_modes : int
        ``N``.
    angle : float
        Slew angle [rad].
    duration : float or None
        Duration [s]; ``None`` with ``limits``.
    limits : tuple of (str, float)
        ``max_torque`` etc. for the fastest slew within them.
    """

    name: str
    family: str
    options: tuple[tuple[str, Any], ...]
    n_modes: int
    angle: float
    duration: float | None
    limits: tuple[tuple[str, float], ...] = ()


@dataclass(frozen=True)
class Study:
    """A parsed, checked study file (:func:`load_study`).

    Attributes
    ----------
    path : Path
        The file it came from.
    name : str
        A label (default: the file's stem).
    beam : Beam
        The nominal arm.
    plans : tuple of PlanSpec
        Every case: each plan at each design-grid point (plans vary fastest).
    grid : tuple of dict
        The grid point of each case (``{}`` without a grid), same order as ``plans``.
    grid_keys : tuple of str
        The keys of the design grid.
    dispersions : tuple of Dispersion
        In :data:`PARAMETERS` order.
    samples : int
        Perturbed arms per case.
    seed : int
        The study's seed.
    truth_modes : int or None
        ``M``; ``None`` for :func:`hubbeam.spillover.default_truth_modes` of each plan.
    peak_samples : int
        Times along the maneuver at which the peaks are taken.
    nonlinear : bool
        Whether to record the nonlinear miss.
    batch_size : int or None
        Samples per task, if the file fixes it.
    """

    path: Path
    name: str
    beam: Any
    plans: tuple[PlanSpec, ...]
    grid: tuple[dict, ...]
    grid_keys: tuple[str, ...]
    dispersions: tuple[Dispersion, ...]
    samples: int
    seed: int
    truth_modes: int | None = None
    peak_samples: int = 401
    nonlinear: bool = False
    batch_size: int | None = None

    @property
    def parameters(self) -> tuple[str, ...]:
        """The dispersed parameters, in :data:`PARAMETERS` order."""
        return tuple(d.parameter for d in self.dispersions)

    def truth_modes_for(self, n_modes: int) -> int:
        """``M`` for a plan of ``n_modes`` modes."""
        from .spillover import default_truth_modes

        return self.truth_modes if self.truth_modes is not None else default_truth_modes(n_modes)

    def fingerprint(self) -> str:
        """A hash of everything that decides the results (not of comments or key order)."""
        from . import __version__

        doc = {
            "version": __version__,
            "beam": _beam_fields(self.beam),
            "plans": [dataclasses.asdict(p) for p in self.plans],
            "grid": list(self.grid),
            "dispersions": [dataclasses.asdict(d) for d in self.dispersions],
            "samples": self.samples,
            "seed": self.seed,
            "truth_modes": self.truth_modes,
            "peak_samples": self.peak_samples,
            "nonlinear": self.nonlinear,
        }
        text = json.dumps(doc, sort_keys=True, default=repr)
        return hashlib.sha256(text.encode()).hexdigest()


def _beam_fields(beam) -> dict:
    return {f.name: getattr(beam, f.name) for f in dataclasses.fields(beam)}


# -- sampling -----------------------------------------------------------------------------------


def sample_parameters(study: Study, index: int) -> dict[str, float]:
    """The dispersed parameters of sample ``index`` (a function of the seed and index alone)."""
    out = {}
    for d in study.dispersions:
        k = PARAMETERS.index(d.parameter)
        rng = np.random.default_rng(np.random.SeedSequence(study.seed, spawn_key=(index, k)))
        out[d.parameter] = d.draw(rng)
    return out


def perturbed_beam(study: Study, params: dict[str, float]):
    """``(beam, frequency_scale)``: the nominal beam with the sampled fields replaced."""
    changes = {BEAM_FIELDS[p]: v for p, v in params.items() if p in BEAM_FIELDS}
    beam = dataclasses.replace(study.beam, **changes) if changes else study.beam
    return beam, float(params.get("frequency_scale", 1.0))


# -- parsing ------------------------------------------------------------------------------------


def load_study(path: str | Path) -> Study:
    """Read and check a study file (module docstring).

    Raises
    ------
    StudyError
        If the file is missing or not TOML, a key is unknown or missing, a value is out of
        range, or a distribution can reach an invalid value; the message starts with the
        file and names the key.
    """
    p = Path(path)
    try:
        text = p.read_text(encoding="utf-8")
    except OSError as exc:
        raise StudyError(f"{p}: cannot read the study file ({exc.strerror or exc})") from None
    try:
        doc = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise StudyError(f"{p}: not a valid TOML file: {exc}") from None
    return _parse(doc, p)


def _err(p: Path, key: str, message: str) -> StudyError:
    return StudyError(f"{p}: {key}: {message}")


def _unknown(p: Path, where: str, keys, allowed) -> None:
    bad = [k for k in keys if k not in allowed]
    if bad:
        key = f"{where}.{bad[0]}" if where else bad[0]
        raise _err(p, key, f"unknown key (expected one of {', '.join(allowed)})")


def _int(p: Path, key: str, value: object, lo: int, hi: int) -> int:
    if isinstance(value, bool) or not isinstance(value, int):
        raise _err(p, key, f"must be an integer, got {value!r}")
    if not lo <= value <= hi:
        raise _err(p, key, f"must lie in [{lo}, {hi}], got {value}")
    return int(value)


def _float(p: Path, key: str, value: object) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise _err(p, key, f"must be a number, got {value!r}")
    x = float(value)
    if not math.isfinite(x):
        raise _err(p, key, f"must be finite, got {value!r}")
    return x


def _positive(p: Path, key: str, value: object) -> float:
    x = _float(p, key, value)
    if not x > 0:
        raise _err(p, key, f"must be > 0, got {value!r}")
    return x


def _table(p: Path, key: str, value: object) -> dict:
    if not isinstance(value, dict):
        raise _err(p, key, f"must be a table, got {value!r}")
    return value


def _parse(doc: dict, p: Path) -> Study:
    _unknown(p, "", doc, _TOP_KEYS)
    if "seed" not in doc:
        raise _err(
            p,
            "seed",
            "missing: a study needs a seed (any integer >= 0), so that its "
            "samples can be reproduced",
        )
    seed = _int(p, "seed", doc["seed"], 0, 2**128 - 1)
    if "samples" not in doc:
        raise _err(p, "samples", "missing: the number of perturbed arms per plan")
    samples = _int(p, "samples", doc["samples"], 1, MAX_SAMPLES)
    truth = doc.get("truth_modes")
    truth = None if truth is None else _int(p, "truth_modes", truth, 2, 10_000)
    peak_samples = _int(p, "peak_samples", doc.get("peak_samples", 401), 2, 1_000_000)
    nonlinear = doc.get("nonlinear", False)
    if not isinstance(nonlinear, bool):
        raise _err(p, "nonlinear", f"must be true or false, got {nonlinear!r}")
    batch = doc.get("batch_size")
    batch = None if batch is None else _int(p, "batch_size", batch, 1, MAX_SAMPLES)
    name = doc.get("name", p.stem)
    if not isinstance(name, str) or not name.strip():
        raise _err(p, "name", f"must be a non-empty string, got {name!r}")

    beam = _beam(p, _table(p, "beam", doc.get("beam", {})))
    dispersions = _dispersions(p, _table(p, "dispersions", doc.get("dispersions", {})), beam)
    base = _table(p, "plan", doc.get("plan", {}))
    plans_doc = _table(p, "plans", doc.get("plans", {}))
    if plans_doc:
        _unknown(p, "plan", base, PLAN_KEYS)
        named = [(n, {**base, **_table(p, f"plans.{n}", t)}) for n, t in plans_doc.items()]
        where = [f"plans.{n}" for n, _ in named]
    else:
        if "family" not in base:
            raise _err(p, "plan.family", f"missing (one of {', '.join(FAMILIES)})")
        named = [(str(base["family"]), base)]
        where = ["plan"]
    grid_doc = _table(p, "grid", doc.get("grid", {}))
    _unknown(p, "grid", grid_doc, PLAN_KEYS)
    grid_keys = tuple(grid_doc)
    values = []
    for key, vals in grid_doc.items():
        if not isinstance(vals, list) or not vals:
            raise _err(p, f"grid.{key}", f"must be a non-empty list, got {vals!r}")
        values.append(vals)
    points = [dict(zip(grid_keys, combo, strict=True)) for combo in _product(values)]
    if len(points) * len(named) * samples > MAX_SAMPLES:
        raise _err(
            p,
            "grid",
            f"{len(points)} grid points x {len(named)} plans x {samples} "
            f"samples is more than {MAX_SAMPLES} rows",
        )
    specs, grid = [], []
    for point in points:
        for (plan_name, table), w in zip(named, where, strict=True):
            merged = {**table, **point}
            specs.append(_plan(p, w, plan_name, merged))
            grid.append(dict(point))
    short = [spec for spec in specs if truth is not None and truth < spec.n_modes]
    if short:
        raise _err(
            p,
            "truth_modes",
            f"{truth} is fewer than the {short[0].n_modes} modes of plan {short[0].name!r}: the "
            "truth model must hold the plan's own modes",
        )
    return Study(
        path=p,
        name=name,
        beam=beam,
        plans=tuple(specs),
        grid=tuple(grid),
        grid_keys=grid_keys,
        dispersions=dispersions,
        samples=samples,
        seed=seed,
        truth_modes=truth,
        peak_samples=peak_samples,
        nonlinear=nonlinear,
        batch_size=batch,
    )


def _product(values: list[list]) -> list[tuple]:
    import itertools

    return list(itertools.product(*values))


def _beam(p: Path, table: dict):
    from .beam import Beam, lab_arm
    from .beamfile import _KNOWN as BEAM_FILE_KEYS
    from .beamfile import BeamFileError, beam_from_mapping, load_beam

    table = dict(table)
    builtin = table.pop("builtin", None)
    file = table.pop("file", None)
    # keys that a beam file may carry but that also modify a built-in or file beam: alone,
    # they are modifiers (set with dataclasses.replace below), not a beam of their own
    modifiers = {"tip_mass", "tip_inertia", "damping", "hub_friction"}
    defining = [k for k in table if k in BEAM_FILE_KEYS and k not in modifiers]
    keys = BEAM_FILE_KEYS if defining else set(BEAM_FILE_KEYS) - modifiers
    file_keys = {k: table.pop(k) for k in list(table) if k in keys}
    sources = sum(x is not None for x in (builtin, file)) + bool(file_keys)
    if sources > 1:
        raise _err(p, "beam", "give one of builtin, file or the keys of a beam file")
    try:
        if file is not None:
            if not isinstance(file, str):
                raise _err(p, "beam.file", f"must be a path, got {file!r}")
            fp = Path(file)
            beam = load_beam(fp if fp.is_absolute() else p.parent / fp)
        elif file_keys:
            beam = beam_from_mapping(file_keys, source=f"{p} [beam]", default_name=p.stem)
        elif builtin in (None, "lab-arm", "lab_arm"):
            beam = lab_arm()
        else:
            raise _err(p, "beam.builtin", f"unknown built-in beam {builtin!r} (lab-arm)")
    except BeamFileError as exc:
        raise StudyError(f"{p}: beam: {exc}") from None
    fields = {f.name for f in dataclasses.fields(Beam)}
    extra = {}
    for key, value in table.items():
        if key not in fields:
            raise _err(
                p,
                f"beam.{key}",
                f"not a field of this hubbeam's Beam (fields: {', '.join(sorted(fields))})",
            )
        extra[key] = _float(p, f"beam.{key}", value)
    if extra:
        try:
            beam = dataclasses.replace(beam, **extra)
        except ValueError as exc:
            raise StudyError(f"{p}: beam: {exc}") from None
    return beam


def _dispersions(p: Path, table: dict, beam) -> tuple[Dispersion, ...]:
    _unknown(p, "dispersions", table, PARAMETERS)
    out = {}
    for param, spec in table.items():
        key = f"dispersions.{param}"
        spec = _table(p, key, spec)
        field = BEAM_FIELDS.get(param)
        if field is not None and not hasattr(beam, field):
            raise _err(
                p,
                key,
                f"this hubbeam's Beam has no field {field!r}, so {param} "
                "cannot be dispersed (it needs a version of hubbeam whose Beam has it)",
            )
        nominal = 1.0 if field is None else getattr(beam, field)
        kind = spec.get("distribution")
        if kind not in _DISPERSION_KEYS:
            raise _err(
                p,
                f"{key}.distribution",
                f"must be one of {', '.join(_DISPERSION_KEYS)}, got {kind!r}",
            )
        _unknown(p, key, [k for k in spec if k != "distribution"], _DISPERSION_KEYS[kind])
        vals = {k: _float(p, f"{key}.{k}", v) for k, v in spec.items() if k != "distribution"}

        def nominal_value(what: str, param=param, nominal=nominal, key=key) -> float:
            if (
                nominal is None
                or isinstance(nominal, bool)
                or not isinstance(nominal, int | float)
            ):
                raise _err(
                    p,
                    f"{key}.{what}",
                    f"the nominal {param} is {nominal!r}, not one known number (set it in "
                    "[beam]): give absolute values instead",
                )
            return float(nominal)

        def one_of(*names, key=key, vals=vals):
            given = [n for n in names if n in vals]
            if len(given) != 1:
                raise _err(p, key, f"give exactly one of {', '.join(names)}")
            return given[0]

        truncate = None
        if kind == "normal":
            which = one_of("std", "std_percent")
            mean = vals["mean"] if "mean" in vals else nominal_value("mean")
            std = vals[which]
            if std < 0:
                raise _err(p, f"{key}.{which}", f"a standard deviation must be >= 0, got {std}")
            if which == "std_percent":
                std = abs(nominal_value(which)) * std / 100.0
            if "truncate" in vals:
                truncate = vals["truncate"]
                if not truncate >= MIN_TRUNCATE:
                    raise _err(
                        p,
                        f"{key}.truncate",
                        f"must be at least {MIN_TRUNCATE:g} standard deviations, got "
                        f"{truncate} (draws are kept by rejection; a narrower normal is a "
                        "fixed value: use a smaller std or distribution = 'fixed')",
                    )
            d = Dispersion(param, kind, mean, std, truncate)
        elif kind == "uniform":
            if "low" in vals or "high" in vals:
                if "low" not in vals or "high" not in vals or "percent" in vals:
                    raise _err(p, key, "give low and high together (or percent/half_width)")
                lo, hi = vals["low"], vals["high"]
            else:
                which = one_of("percent", "half_width")
                c = nominal_value(which)
                w = vals[which]
                if w < 0:
                    raise _err(p, f"{key}.{which}", f"must be >= 0, got {w}")
                w = abs(c) * w / 100.0 if which == "percent" else w
                lo, hi = c - w, c + w
            if not lo <= hi:
                raise _err(p, key, f"low must be <= high, got {lo} > {hi}")
            d = Dispersion(param, kind, lo, hi)
        else:
            which = one_of("value", "percent")
            value = (
                vals["value"]
                if which == "value"
                else nominal_value(which) * (1.0 + vals["percent"] / 100.0)
            )
            d = Dispersion(param, kind, value, value)
        lo, hi = d.bounds
        positive = param in POSITIVE
        if (positive and not lo > 0) or (not positive and not lo >= 0):
            need = "> 0" if positive else ">= 0"
            if kind == "normal" and truncate is None:
                why = (
                    f"a normal distribution without truncation can make {param} negative; "
                    f"give truncate = k (standard deviations) with mean - k std {need}"
                )
            else:
                why = f"its least value {lo:g} is not {need}"
            raise _err(p, key, why)
        out[param] = d
    return tuple(out[k] for k in PARAMETERS if k in out)


def _plan(p: Path, where: str, name: str, table: dict) -> PlanSpec:
    family = table.get("family")
    if family not in FAMILIES:
        raise _err(p, f"{where}.family", f"must be one of {', '.join(FAMILIES)}, got {family!r}")
    allowed = ("family", *PLAN_KEYS, *_FAMILY_OPTIONS[family])
    _unknown(p, where, table, tuple(dict.fromkeys(allowed)))
    if "n_modes" not in table:
        raise _err(p, f"{where}.n_modes", "missing: the modes N the plan is made for")
    n = _int(p, f"{where}.n_modes", table["n_modes"], 1, 2000)
    if "angle" in table and "angle_deg" in table:
        raise _err(p, f"{where}.angle", "give angle [rad] or angle_deg, not both")
    if "angle" in table:
        angle = _float(p, f"{where}.angle", table["angle"])
    elif "angle_deg" in table:
        angle = math.radians(_float(p, f"{where}.angle_deg", table["angle_deg"]))
    else:
        raise _err(p, f"{where}.angle_deg", "missing: the slew angle (angle_deg or angle)")
    if angle == 0:
        raise _err(p, f"{where}.angle", "must be nonzero")
    limit_keys = LIMIT_KEYS if family != "optimal" else ()
    limits = tuple((k, _positive(p, f"{where}.{k}", table[k])) for k in limit_keys if k in table)
    duration = table.get("duration")
    if duration is not None:
        duration = _positive(p, f"{where}.duration", duration)
    if family == "optimal" and duration is None:
        opt_limits = [k for k in LIMIT_KEYS if k in table]
        if opt_limits:  # an optimal plan's limits are its own options; the duration is found
            limits = tuple((k, _positive(p, f"{where}.{k}", table[k])) for k in opt_limits)
    if (duration is None) == (not limits):
        raise _err(
            p,
            f"{where}.duration",
            "give a duration, or limits (max_torque, ...) for the fastest slew, not both",
        )
    if limits and family not in FLAT_FAMILIES:
        raise _err(
            p,
            f"{where}.{limits[0][0]}",
            f"limits are for the flat-output families; the {family} plan needs a duration",
        )
    options = tuple(
        (k, table[k])
        for k in _FAMILY_OPTIONS[family]
        if k in table and not (family == "optimal" and duration is None and k in LIMIT_KEYS)
    )
    spec = PlanSpec(name, family, options, n, angle, duration, limits)
    try:
        plan_family(spec)  # the options are checked here, before any work
    except (TypeError, ValueError) as exc:
        raise StudyError(f"{p}: {where}: {exc}") from None
    return spec


def plan_family(spec: PlanSpec):
    """The trajectory family of a flat-output plan (``None`` for the paper's default)."""
    from .trajectory import (
        FreeMotionBlend,
        MinimalPolynomial,
        MinimalTransition,
        RobustPolynomial,
        SmoothTransition,
    )

    o = dict(spec.options)
    if spec.family in ("paper", "minimal-polynomial"):
        return MinimalPolynomial()
    if spec.family == "robust-polynomial":
        order = o.get("order", 2)
        if isinstance(order, bool) or not isinstance(order, int) or order < 1:
            raise ValueError(f"order must be a positive integer, got {order!r}")
        return RobustPolynomial(order)
    if spec.family == "free-motion-blend":
        kind = o.get("transition", "smooth")
        if kind == "minimal":
            return FreeMotionBlend(MinimalTransition())
        if kind != "smooth":
            raise ValueError(f"transition must be 'smooth' or 'minimal', got {kind!r}")
        return FreeMotionBlend(SmoothTransition(float(o.get("spread", 2.0))))
    if spec.family == "optimal":
        from .optimal import Optimal

        return Optimal(**o)
    if spec.family in ("zv", "zvd"):
        from .shaping import PROFILES

        profile = o.get("profile", "smooth")
        if profile not in PROFILES:
            raise ValueError(f"profile must be one of {PROFILES}, got {profile!r}")
        if not isinstance(o.get("fit", False), bool):
            raise ValueError(f"fit must be true or false, got {o.get('fit')!r}")
    return None
