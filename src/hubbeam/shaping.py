"""Input shaping as practised in industry: ZV and ZVD shapers on a rigid-body profile.

A shaper is a short train of impulses ``sum_i A_i delta(t - t_i)`` with ``sum_i A_i = 1``.
Convolving any command with it leaves the rigid-body motion unchanged (the impulses sum to
one) and removes the response of a mode of frequency ``omega`` when
``sum_i A_i e^{i omega t_i} = 0``:

* **ZV** (zero vibration): ``A = [1/2, 1/2]`` at ``t = [0, pi/omega]``;
* **ZVD** (zero vibration and derivative): ``A = [1/4, 1/2, 1/4]`` at
  ``t = [0, pi/omega, 2 pi/omega]``; the residual's derivative with respect to ``omega``
  vanishes too, so a frequency error ``e`` leaves a residual amplitude ``O(e^2)`` instead of
  ``O(e)``.

(Both have the damped generalization for a damping ratio ``zeta``; the beam model (2.1) is
undamped, so ``zeta = 0`` by default.) Several modes are handled the industrial way: one shaper
per mode, convolved into one impulse train whose length is the sum of the shaper lengths.

The shaped maneuver (:func:`shaped_rest_to_rest`) convolves a rigid-body rest-to-rest hub
acceleration profile of duration ``D`` with that train, so it lasts ``D + shaper_length``.
Two base profiles are offered, both reaching exactly the requested angle at rest:

* ``"bang-bang"`` (default): ``v = +4 Theta/D^2`` on ``[0, D/2)``, ``-4 Theta/D^2`` on
  ``[D/2, D)``: the rigid body's time-optimal profile for a bounded ``|v|``, the classic command
  of the input-shaping literature (a trapezoidal velocity profile without the coast). It is
  discontinuous, so it excites every unshaped mode.
* ``"smooth"``: ``theta' = (8 Theta / (3 D)) sin^4(pi t / D)``, i.e.
  ``v = (4 pi Theta / (3 D^2)) (2 sin(2 pi t/D) - sin(4 pi t/D))``: ``v``, ``v'`` and ``v''``
  vanish at both ends (an S-curve), so unshaped high modes are excited far less.
"""

from __future__ import annotations

import math
import time
from collections.abc import Iterable
from dataclasses import dataclass, field

import numpy as np

from . import _validate as val
from .model import HubBeam
from .numerics import gauss_legendre, panel_edges, peak_abs
from .plan import SimulatedState

__all__ = [
    "PROFILES",
    "ShapedControl",
    "Shaper",
    "convolve_shapers",
    "rigid_profile",
    "shaped_rest_to_rest",
    "zv_shaper",
    "zvd_shaper",
]

#: The rigid-body rest-to-rest base profiles that :func:`shaped_rest_to_rest` accepts.
PROFILES = ("bang-bang", "smooth")
#: Longest rigid-body profile [s] :func:`shaped_rest_to_rest` accepts (its level
#: ``4 Theta / D^2`` must stay within float64).
MAX_DURATION = 1e150
#: Largest rounding of the break points (the spacing of float64 at ``t0`` and ``t1``),
#: relative to the profile's duration, that :func:`shaped_rest_to_rest` accepts: the rigid
#: body misses the angle by about as much (measured: 4e-5 at ``t0 = 1e12`` s for a 2 s
#: profile), and nothing verifies the plan.
TIME_RESOLUTION = 1e-6


@dataclass(frozen=True, eq=False)
class Shaper:
    """An impulse train ``sum_i A_i delta(t - t_i)`` with ``t_0 = 0`` and sorted times.

    Attributes
    ----------
    amplitudes : ndarray
        ``A_i``; they sum to one.
    times : ndarray
        ``t_i`` [s], increasing, starting at 0.
    """

    amplitudes: np.ndarray
    times: np.ndarray

    def __post_init__(self) -> None:
        a = np.array(self.amplitudes, dtype=float).ravel()
        t = np.array(self.times, dtype=float).ravel()
        if a.shape != t.shape or a.size == 0:
            raise ValueError("amplitudes and times must be non-empty and of the same length")
        if not (np.all(np.isfinite(a)) and np.all(np.isfinite(t))):
            raise ValueError("amplitudes and times must be finite")
        order = np.argsort(t, kind="stable")
        a, t = a[order], t[order]
        if t[0] < 0:
            raise ValueError(f"times must be >= 0, got {t[0]}")
        a.setflags(write=False)
        t.setflags(write=False)
        object.__setattr__(self, "amplitudes", a)
        object.__setattr__(self, "times", t)

    @property
    def length(self) -> float:
        """Time from the first to the last impulse [s]."""
        return float(self.times[-1] - self.times[0])

    @property
    def n_impulses(self) -> int:
        """Number of impulses."""
        return int(self.times.size)

    def residual(self, omega: object) -> np.ndarray:
        """``|sum_i A_i e^{i omega t_i}|``: the fraction of an undamped mode's vibration left.

        1 means the shaper does nothing at that frequency, 0 that it cancels it.
        """
        w = np.asarray(omega, dtype=float)
        ph = np.multiply.outer(w, self.times)
        return np.abs(np.exp(1j * ph) @ self.amplitudes)


def _omega_zeta(omega: object, zeta: object) -> tuple[float, float]:
    w = val.positive_float("omega", omega)
    z = val.nonnegative_float("zeta", zeta)
    if not z < 1.0:
        raise ValueError(f"zeta must be < 1 (an underdamped mode), got {zeta!r}")
    return w, z


def zv_shaper(omega: float, zeta: float = 0.0) -> Shaper:
    """The ZV shaper of a mode of natural frequency ``omega`` [rad/s] and damping ``zeta``.

    Undamped: amplitudes ``[1/2, 1/2]`` at ``[0, pi/omega]``. Damped:
    ``K = exp(-zeta pi / sqrt(1 - zeta^2))``, amplitudes ``[1, K] / (1 + K)`` at
    ``[0, pi/omega_d]``, ``omega_d = omega sqrt(1 - zeta^2)``.

    Raises
    ------
    ValueError
        If ``omega <= 0`` or ``zeta`` is outside ``[0, 1)``.
    """
    w, z = _omega_zeta(omega, zeta)
    wd = w * math.sqrt(1.0 - z * z)
    K = math.exp(-z * math.pi / math.sqrt(1.0 - z * z))
    return Shaper(np.array([1.0, K]) / (1.0 + K), np.array([0.0, math.pi / wd]))


def zvd_shaper(omega: float, zeta: float = 0.0) -> Shaper:
    """The ZVD shaper: ``[1/4, 1/2, 1/4]`` at ``[0, pi/omega, 2 pi/omega]`` (undamped).

    Damped: amplitudes ``[1, 2K, K^2] / (1 + K)^2`` at ``[0, pi/omega_d, 2 pi/omega_d]``.
    It is the ZV shaper convolved with itself.

    Raises
    ------
    ValueError
        If ``omega <= 0`` or ``zeta`` is outside ``[0, 1)``.
    """
    zv = zv_shaper(omega, zeta)
    return convolve_shapers(zv, zv)


def convolve_shapers(*shapers: Shaper, merge_tol: float = 1e-12) -> Shaper:
    """Convolve impulse trains: the times add, the amplitudes multiply.

    Parameters
    ----------
    *shapers : Shaper
        One or more shapers (e.g. one per mode).
    merge_tol : float
        Impulses closer than ``merge_tol`` times the total length are merged (amplitudes
        added), so commensurate frequencies do not multiply the count needlessly.

    Returns
    -------
    Shaper
        The combined shaper; its length is the sum of the lengths.
    """
    if not shapers:
        raise ValueError("shapers must contain at least one Shaper")
    for k, s in enumerate(shapers):
        if not isinstance(s, Shaper):
            raise ValueError(f"shapers[{k}] must be a Shaper, got {type(s).__name__}")
    tol = val.nonnegative_float("merge_tol", merge_tol)
    a, t = shapers[0].amplitudes, shapers[0].times
    total = sum(s.length for s in shapers)
    for s in shapers[1:]:
        a = np.multiply.outer(a, s.amplitudes).ravel()
        t = np.add.outer(t, s.times).ravel()
        a, t = _merge(a, t, tol * max(total, 1e-300))
    return Shaper(a, t)


def _merge(a: np.ndarray, t: np.ndarray, tol: float) -> tuple[np.ndarray, np.ndarray]:
    order = np.argsort(t, kind="stable")
    a, t = a[order], t[order]
    if t.size < 2:
        return a, t
    new = np.concatenate(([True], np.diff(t) > tol))
    group = np.cumsum(new) - 1
    a_m = np.bincount(group, weights=a)
    t_m = t[new]
    keep = a_m != 0.0
    return a_m[keep], t_m[keep]


# -- rigid-body profiles ---------------------------------------------------------------------


def rigid_profile(angle: float, duration: float, profile: str = "bang-bang"):
    """The rigid-body rest-to-rest hub acceleration ``v(t)`` on ``[0, duration]``.

    Parameters
    ----------
    angle : float
        Rotation ``Theta`` [rad]; ``int_0^D int_0^t v = Theta`` and ``int_0^D v = 0``.
    duration : float
        ``D`` > 0 [s].
    profile : {"bang-bang", "smooth"}
        See the module docstring.

    Returns
    -------
    callable
        Vectorized ``v(t)``, zero outside ``[0, D]``.
    """
    theta = val.real_float("angle", angle)
    D = val.positive_float("duration", duration)
    if profile not in PROFILES:
        raise ValueError(f"profile must be one of {PROFILES}, got {profile!r}")

    def v(t: object) -> np.ndarray:
        tt = val.finite_times("t", t)
        if profile == "bang-bang":
            c = 4.0 * theta / D**2
            return np.where((tt >= 0) & (tt < 0.5 * D), c, 0.0) - np.where(
                (tt >= 0.5 * D) & (tt < D), c, 0.0
            )
        c = 4.0 * math.pi * theta / (3.0 * D**2)
        x = 2.0 * math.pi * tt / D
        return np.where((tt >= 0) & (tt <= D), c * (2.0 * np.sin(x) - np.sin(2.0 * x)), 0.0)

    return v


@dataclass(frozen=True, eq=False)
class ShapedControl(SimulatedState):
    """A shaped rest-to-rest maneuver: a rigid-body profile convolved with an impulse train.

    A :class:`hubbeam.plan.Plan`: ``state``, ``torque``, ``tip_deflection`` and
    ``root_moment`` come from the independent simulator, with the profile's break points as
    panel edges.

    Attributes
    ----------
    t0, t1 : float
        Start and end of the shaped maneuver [s]; ``t1 = t0 + duration + shaper_length``.
    angle : float
        Hub rotation [rad].
    duration : float
        Duration of the unshaped rigid-body profile [s].
    shaper_length : float
        Length of the combined impulse train [s]: how much shaping extends the maneuver.
    impulses : Shaper
        The combined impulse train (times relative to ``t0``).
    shaper : str
        ``"zv"``, ``"zvd"`` or ``"none"``.
    profile : str
        The base profile, one of :data:`PROFILES`.
    shaped_frequencies : ndarray
        Frequencies the train was designed for [rad/s].
    breakpoints : ndarray
        Times where ``v`` (bang-bang) or its third derivative (smooth) jumps.
    plan_time : float
        Wall-clock time of the design [s] (the impulse train and the lookup tables; not the
        evaluation of ``peak_control`` and ``control_energy``).
    peak_control : float
        ``max |v|``.
    control_energy : float
        ``int v^2 dt``.
    """

    t0: float
    t1: float
    angle: float
    duration: float
    shaper_length: float
    impulses: Shaper = field(repr=False)
    shaper: str
    profile: str
    shaped_frequencies: np.ndarray = field(repr=False)
    breakpoints: np.ndarray = field(repr=False)
    plan_time: float
    peak_control: float = 0.0
    control_energy: float = 0.0
    _tables: tuple = field(default=(), repr=False)
    model: HubBeam | None = field(default=None, repr=False)
    x0: np.ndarray | None = field(default=None, repr=False)
    x1: np.ndarray | None = field(default=None, repr=False)

    #: Not verified by the planner: shaping is exact only for the rigid body and the shaped
    #: frequencies; :mod:`hubbeam.compare` measures what it leaves.
    verification = None

    @property
    def n_impulses(self) -> int:
        """Number of impulses in the combined train."""
        return self.impulses.n_impulses

    def control(self, t: object) -> np.ndarray:
        """``v(t) = sum_i A_i v_rigid(t - t0 - t_i)`` at an array of times (vectorized)."""
        tt = val.finite_times("t", t)
        flat = tt.ravel() - self.t0
        inside = (flat >= 0.0) & (flat <= self.t1 - self.t0)
        out = np.zeros(flat.shape)
        s = flat[inside]
        if self.profile == "bang-bang":
            breaks, levels = self._tables
            k = np.searchsorted(breaks, s, side="right") - 1
            out[inside] = np.where(k >= 0, levels[np.maximum(k, 0)], 0.0)
        else:
            starts, pre_start, ends, pre_end, c, D = self._tables
            i1 = np.searchsorted(starts, s, side="right")  # impulses started: t_i <= s
            i2 = np.searchsorted(ends, s, side="left")  # finished: t_i + D < s
            acc = pre_start[i1] - pre_end[i2]  # (n, 2) complex: sum A e^{-i k w t_i}
            x = 2.0 * math.pi * s / D
            z1 = np.exp(1j * x)
            val_ = 2.0 * (z1 * acc[:, 0]).imag - (z1 * z1 * acc[:, 1]).imag
            out[inside] = c * val_
        return out.reshape(tt.shape)

    __call__ = control


def shaped_rest_to_rest(
    model: HubBeam,
    angle: float,
    duration: float,
    t0: float = 0.0,
    shaper: str | Shaper = "zv",
    modes: Iterable[int] | None = None,
    *,
    profile: str = "bang-bang",
    zeta: float = 0.0,
) -> ShapedControl:
    """A rest-to-rest hub rotation by a shaped rigid-body profile.

    Parameters
    ----------
    model : HubBeam
        Supplies the frequencies of the modes to shape.
    angle : float
        Rotation [rad] (reached exactly: the impulses sum to one).
    duration : float
        Duration of the rigid-body profile before shaping, > 0 [s] (the slowest mode must
        turn by at least :data:`hubbeam._validate.MIN_PHASE` in it) and at most
        :data:`MAX_DURATION`.
    t0 : float
        Start time [s]. float64 must resolve the maneuver's absolute times to
        :data:`TIME_RESOLUTION` of ``duration`` (``|t0|`` up to about ``4e9 duration``).
    shaper : {"zv", "zvd", "none"} or Shaper
        One shaper of this kind per shaped mode, convolved; or a ready impulse train.
    modes : iterable of int, optional
        1-based numbers of the modes to shape; all modes of ``model`` by default.
    profile : {"bang-bang", "smooth"}
        The rigid-body profile (module docstring).
    zeta : float
        Modal damping ratio assumed by the shapers (0 for the model (2.1)).

    Returns
    -------
    ShapedControl
        Its ``t1 = t0 + duration + shaper_length``.

    Raises
    ------
    ValueError
        For bad arguments; the message names the parameter.
    """
    start = time.perf_counter()
    val.hub_beam(model)
    theta = val.real_float("angle", angle)
    D = val.positive_float("duration", duration)
    val.plan_duration(model.omega, 0.0, D, "duration")
    if not D <= MAX_DURATION:
        raise ValueError(
            f"duration must be at most {MAX_DURATION:g} s (the duration^2 of the profile's "
            f"level 4 angle / duration^2 would overflow float64), got {duration!r}"
        )
    if not abs(theta) <= 1e150:
        raise ValueError(f"angle must be at most 1e150 rad in size, got {angle!r}")
    t0 = val.real_float("t0", t0)
    if profile not in PROFILES:
        raise ValueError(f"profile must be one of {PROFILES}, got {profile!r}")
    if modes is None:
        idx = list(range(1, model.n_modes + 1))
    else:
        idx = [val.count("modes", j, maximum=model.n_modes) for j in modes]
        if len(set(idx)) != len(idx):
            raise ValueError(f"modes must not repeat, got {idx}")
    freqs = np.array([model.omega[j - 1] for j in idx], dtype=float)
    if isinstance(shaper, Shaper):
        train, name = shaper, "custom"
    elif shaper in ("zv", "zvd"):
        make = zv_shaper if shaper == "zv" else zvd_shaper
        train = (
            convolve_shapers(*(make(w, zeta) for w in freqs))
            if freqs.size
            else Shaper(np.ones(1), np.zeros(1))
        )
        name = shaper
    elif shaper == "none":
        train, name = Shaper(np.ones(1), np.zeros(1)), "none"
    else:
        raise ValueError(f"shaper must be 'zv', 'zvd', 'none' or a Shaper, got {shaper!r}")
    A, ti = train.amplitudes, train.times - train.times[0]
    L = float(ti[-1])
    t1 = _end_time(model, t0, D, L)
    if profile == "bang-bang":
        c = 4.0 * theta / D**2
        b = np.concatenate((ti, ti + 0.5 * D, ti + D))
        w = np.concatenate((c * A, -2.0 * c * A, c * A))
        order = np.argsort(b, kind="stable")
        b, w = b[order], w[order]
        levels = np.cumsum(w)
        # merge coincident breakpoints so a lookup never lands between two of them
        last = np.concatenate((np.diff(b) > 0, [True]))
        b, levels = b[last], levels[last]
        levels[-1] = 0.0
        tables = (b, levels)
        breaks = b
        durations = np.diff(np.concatenate((b, [b[-1]])))
        energy = float(np.sum(levels**2 * durations))
        peak = float(np.max(np.abs(levels)))
    else:
        c = 4.0 * math.pi * theta / (3.0 * D**2)
        k = np.array([1.0, 2.0])
        ph = np.exp(-1j * 2.0 * math.pi * np.outer(ti, k) / D) * A[:, None]
        zero = np.zeros((1, 2), dtype=complex)
        pre_start = np.concatenate((zero, np.cumsum(ph, axis=0)))
        ends = ti + D
        pre_end = pre_start  # ends are sorted in the same order as the starts
        tables = (ti, pre_start, ends, pre_end, c, D)
        breaks = np.unique(np.concatenate((ti, ends)))
        energy, peak = 0.0, 0.0
    x0 = np.zeros(model.n_states)
    x0[0] = 0.0
    x1 = np.zeros(model.n_states)
    x1[0] = theta
    for x in (x0, x1):
        x.setflags(write=False)
    ctrl = ShapedControl(
        model=model,
        x0=x0,
        x1=x1,
        t0=t0,
        t1=t1,
        angle=theta,
        duration=D,
        shaper_length=L,
        impulses=train,
        shaper=name,
        profile=profile,
        shaped_frequencies=freqs,
        breakpoints=t0 + breaks,
        plan_time=0.0,
        _tables=tables,
    )
    object.__setattr__(ctrl, "plan_time", time.perf_counter() - start)
    if profile == "smooth":
        energy, peak = _smooth_stats(ctrl)
    object.__setattr__(ctrl, "peak_control", peak)
    object.__setattr__(ctrl, "control_energy", energy)
    return ctrl


def _end_time(model: HubBeam, t0: float, D: float, L: float) -> float:
    """``t1 = t0 + D + L``, refused (naming ``t0``) unless float64 resolves the break points.

    The plan is not verified: its break points ``t0 + t_i + {0, D/2, D}`` are absolute
    times, each rounded to the spacing of float64 at ``max(|t0|, |t1|)``, and the rigid
    body misses the angle by about that spacing over ``D``. It must stay within
    :data:`TIME_RESOLUTION`; then :func:`hubbeam._validate.plan_duration` checks the whole
    maneuver as :func:`hubbeam.steer` does.
    """
    t1 = t0 + D + L
    if not math.isfinite(t1):
        raise ValueError(f"t0 + duration + shaper_length is beyond float64's range (t0={t0!r})")
    spacing = float(np.spacing(max(abs(t0), abs(t1))))
    if not spacing <= TIME_RESOLUTION * D:
        raise ValueError(
            f"t0={t0!r} (and t1 = t0 + duration + shaper_length = {t1!r}) is too far from 0 "
            f"against duration={D:g} s: float64 resolves absolute times there only to "
            f"{spacing:.1e} s, which would move the break points of this "
            f"unverified plan by {spacing / D:.1e} of the duration (at most "
            f"{TIME_RESOLUTION:g}); measure time from a nearer origin"
        )
    val.plan_duration(model.omega, t0, t1, "duration + shaper_length")
    return t1


def _smooth_stats(ctrl: ShapedControl) -> tuple[float, float]:
    """``int v^2`` (Gauss-Legendre between breakpoints, exact for these trig pieces) and peak."""
    # each piece between break points is a trigonometric polynomial of period D/2 at most:
    # panels of D/16 with 12 points integrate v^2 to rounding
    edges = panel_edges(ctrl.t0, ctrl.t1, ctrl.duration / 16, ctrl.breakpoints)
    nodes, weights = gauss_legendre(edges, 12)
    v = ctrl.control(nodes)
    energy = float(np.sum(weights * v**2))
    peak = max(
        float(np.max(np.abs(v))), peak_abs(ctrl.control, np.linspace(ctrl.t0, ctrl.t1, 20001))
    )
    return energy, peak
