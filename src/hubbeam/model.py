"""The linear hub-beam model (2.1) and its physical outputs.

State order (the paper's): ``x = (xi_0, eta_0, xi_1, eta_1, ..., xi_N, eta_N)`` with
``xi_0 = theta``, ``eta_0 = theta'``, ``xi_j = omega_j q_j``, ``eta_j = q_j'``. The input is the
hub angular acceleration ``v = theta''``:

    xi_0' = eta_0,  eta_0' = v,  xi_j' = omega_j eta_j,  eta_j' = -omega_j xi_j + b_j v.

With modal damping ratios ``zeta_j`` (docs/theory.md section 12.4) the last equation is
``eta_j' = -omega_j xi_j - 2 zeta_j omega_j eta_j + b_j v``; hub friction enters only the
torque (section 12.5). A tip body changes only the modal data (section 12.1-12.3).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from . import _validate as val
from .beam import Beam, Modes
from .errors import UncontrollableError

__all__ = ["HubBeam", "check_modal_data"]


def check_modal_data(omega: object, b: object) -> tuple[np.ndarray, np.ndarray]:
    """Validate modal data for a controllable model; return them as float64 arrays.

    Raises
    ------
    UncontrollableError
        For mismatched lengths, non-finite values, non-positive or repeated frequencies,
        or zero couplings, naming the offending modes (1-based).
    """
    arrays = []
    for name, value in (("omega", omega), ("b", b)):
        try:
            arr = np.array(val.real_array(name, value), dtype=float, copy=True, ndmin=1)
        except ValueError as exc:
            raise UncontrollableError(str(exc)) from None
        arrays.append(arr)
    w, c = arrays
    if w.ndim != 1 or c.ndim != 1:
        raise UncontrollableError("omega and b must be one-dimensional")
    if w.shape != c.shape:
        raise UncontrollableError(
            f"omega and b must have the same length, got {w.shape[0]} and {c.shape[0]}"
        )
    if w.shape[0] == 0:
        raise UncontrollableError("at least one mode is needed")
    if w.shape[0] > val.MAX_MODES:
        raise UncontrollableError(f"at most {val.MAX_MODES} modes are supported")
    for name, arr in (("omega", w), ("b", c)):
        bad = tuple(int(i) + 1 for i in np.flatnonzero(~np.isfinite(arr)))
        if bad:
            raise UncontrollableError(f"{name} is not finite for modes {list(bad)}", bad)
    bad = tuple(int(i) + 1 for i in np.flatnonzero(w <= 0))
    if bad:
        raise UncontrollableError(
            f"omega must be positive; modes {list(bad)} have omega <= 0 (a zero frequency "
            "duplicates the rigid mode)",
            bad,
        )
    bad = tuple(int(i) + 1 for i in np.flatnonzero(c == 0))
    if bad:
        raise UncontrollableError(
            f"b_j = 0 for modes {list(bad)}: the input does not reach them", bad
        )
    with np.errstate(over="ignore", under="ignore"):
        w2 = w * w
    bad = tuple(int(i) + 1 for i in np.flatnonzero(~np.isfinite(w2) | (w2 < 1e-290)))
    if bad:
        raise UncontrollableError(
            f"omega is out of the range float64 can square for modes {list(bad)} "
            "(use units in which 1e-145 < omega < 1e154)",
            bad,
        )
    if w.max() / w.min() > 1e12:
        raise UncontrollableError(
            f"the frequencies span {w.max() / w.min():.1e}: more than 1e12 between the "
            "slowest and the fastest mode cannot be integrated or steered in float64 time"
        )
    order = np.argsort(w, kind="stable")
    ws = w[order]
    same = np.flatnonzero(np.diff(ws) <= 1e-12 * ws[1:])
    if same.size:
        pairs = sorted({int(order[i]) + 1 for i in same} | {int(order[i + 1]) + 1 for i in same})
        raise UncontrollableError(
            f"repeated frequencies for modes {pairs}: two modes with the same omega cannot "
            "be steered independently by one input",
            tuple(pairs),
        )
    return w, c


@dataclass(frozen=True, eq=False)
class HubBeam:
    """The linear model (2.1) with ``N`` beam modes.

    Build it from a :class:`~hubbeam.Beam` (``HubBeam(beam, n_modes)``) or from modal data
    (``HubBeam.from_modal(omega, b)``).

    Parameters
    ----------
    beam : Beam
        The physical beam.
    n_modes : int
        Number of modes ``N`` kept in the model.

    Attributes
    ----------
    omega : ndarray
        ``omega_1..omega_N`` [rad/s].
    b : ndarray
        ``b_1..b_N``, the couplings to the hub acceleration.
    modes : Modes or None
        Full modal data when built from a beam.
    """

    beam: Beam | None
    n_modes: int
    omega: np.ndarray = field(repr=False)
    b: np.ndarray = field(repr=False)
    modes: Modes | None = field(default=None, repr=False)
    hub_inertia: float | None = None
    rho: float = 1.0
    zeta: np.ndarray | None = field(default=None, repr=False)
    hub_friction: tuple[float, float] = (0.0, 0.0)

    def __init__(self, beam: Beam, n_modes: int) -> None:
        if not isinstance(beam, Beam):
            raise TypeError(
                f"beam must be a hubbeam.Beam, got {type(beam).__name__}; "
                "use HubBeam.from_modal(omega, b) for modal data"
            )
        n = val.count("n_modes", n_modes)
        modes = beam.modes(n)
        self._set(beam, n, modes.frequencies, modes.coupling, modes, beam.hub_inertia, beam.rho)
        self._set_losses(modes.damping, beam.hub_friction)

    def _set_losses(self, zeta: np.ndarray, friction: tuple[float, float]) -> None:
        z = np.array(zeta, dtype=float, copy=True)
        z.setflags(write=False)
        object.__setattr__(self, "zeta", z)
        object.__setattr__(self, "hub_friction", (float(friction[0]), float(friction[1])))

    @property
    def is_damped(self) -> bool:
        """Whether any mode has a nonzero damping ratio."""
        return bool(np.any(self.zeta != 0.0))

    def _set(self, beam, n, omega, b, modes, hub_inertia, rho) -> None:
        omega, b = check_modal_data(omega, b)
        omega.setflags(write=False)
        b.setflags(write=False)
        object.__setattr__(self, "zeta", np.zeros(n))
        for name, value in (
            ("beam", beam),
            ("n_modes", n),
            ("omega", omega),
            ("b", b),
            ("modes", modes),
            ("hub_inertia", hub_inertia),
            ("rho", rho),
        ):
            object.__setattr__(self, name, value)

    @classmethod
    def from_modal(
        cls,
        omega: object,
        b: object,
        hub_inertia: float | None = None,
        rho: float = 1.0,
        damping: object = 0.0,
        hub_friction: object = (0.0, 0.0),
    ) -> HubBeam:
        """A model from modal data (FEM, experiment or any other source).

        Parameters
        ----------
        omega : array_like
            Distinct positive natural frequencies [rad/s].
        b : array_like
            Nonzero couplings: ``q_j'' + omega_j^2 q_j = b_j theta''``.
        hub_inertia : float, optional
            ``J0`` [kg m^2]. With modal data the inertia of the modes not given is unknown, so
            the torque is ``tau = J0 v + rho sum_j b_j omega_j xi_j``.
        rho : float, optional
            Mass per unit length of the beam the modes are normalized against
            (``int u_j^2 dx = 1``); 1 if the modes are mass-normalized.
        damping : float or sequence, optional
            Modal damping ratios ``0 <= zeta_j < 1``: one for all modes or one per mode.
        hub_friction : (float, float), optional
            ``(viscous [N m s/rad], coulomb [N m])`` at the hub, both >= 0; torque only.

        Raises
        ------
        UncontrollableError
            For repeated or non-positive frequencies, zero couplings, non-finite values.
        ValueError
            For a damping ratio outside ``[0, 1)`` or bad friction, naming the parameter.
        """
        from .beam import damping_ratios
        from .beam import hub_friction as check_friction

        self = object.__new__(cls)
        w, c = check_modal_data(omega, b)
        j0 = None if hub_inertia is None else val.positive_float("hub_inertia", hub_inertia)
        zeta = damping_ratios("damping", damping)
        if isinstance(zeta, tuple):
            if len(zeta) != w.shape[0]:
                raise ValueError(
                    f"damping must have one ratio per mode ({w.shape[0]}), got {len(zeta)}"
                )
            z = np.array(zeta)
        else:
            z = np.full(w.shape[0], zeta)
        friction = check_friction("hub_friction", hub_friction)
        self._set(None, int(w.shape[0]), w, c, None, j0, val.positive_float("rho", rho))
        self._set_losses(z, friction)
        return self

    # -- the linear system ----------------------------------------------------------------

    @property
    def n_states(self) -> int:
        """``2 N + 2``."""
        return 2 * self.n_modes + 2

    @property
    def A(self) -> np.ndarray:
        """The system matrix of (2.1), block diagonal."""
        n = self.n_states
        a = np.zeros((n, n))
        a[0, 1] = 1.0
        idx = 2 + 2 * np.arange(self.n_modes)
        a[idx, idx + 1] = self.omega
        a[idx + 1, idx] = -self.omega
        a[idx + 1, idx + 1] = -2.0 * self.zeta * self.omega
        return a

    @property
    def B(self) -> np.ndarray:
        """The input matrix, shape ``(n_states, 1)``: ``(0, 1, 0, b_1, ..., 0, b_N)``."""
        return self.b_vector[:, None]

    @property
    def b_vector(self) -> np.ndarray:
        """The input vector as a 1-D array."""
        out = np.zeros(self.n_states)
        out[1] = 1.0
        out[3::2] = self.b
        return out

    def to_statespace(self, output: str = "state"):
        """The model as a python-control ``StateSpace``.

        Parameters
        ----------
        output : {"state", "angle"}
            ``"state"``: the full state is the output (``C = I``); ``"angle"``: the hub angle
            alone (single input, single output, as python-control's ``canonical_form`` and
            ``flatsys`` expect).

        Raises
        ------
        ImportError
            If python-control is not installed (``pip install "hubbeam[control]"``).
        ValueError
            For another ``output``.
        """
        if output not in ("state", "angle"):
            raise ValueError(f"output must be 'state' or 'angle', got {output!r}")
        try:
            import control
        except ImportError as exc:  # pragma: no cover - exercised only without the extra
            raise ImportError(
                "HubBeam.to_statespace needs python-control: pip install 'hubbeam[control]'"
            ) from exc
        n = self.n_states
        if output == "angle":
            c = np.zeros((1, n))
            c[0, 0] = 1.0
            return control.ss(self.A, self.B, c, np.zeros((1, 1)))
        return control.ss(self.A, self.B, np.eye(n), np.zeros((n, 1)))

    # -- state conversions ----------------------------------------------------------------

    def check_state(self, x: object, name: str = "x") -> np.ndarray:
        """Validate one state vector (length ``n_states``, finite) and return it."""
        return val.finite_vector(name, x, self.n_states)

    def state(self, theta: float = 0.0, rate: float = 0.0, q=None, qdot=None) -> np.ndarray:
        """The normalized state from physical coordinates.

        Parameters
        ----------
        theta, rate : float
            Hub angle [rad] and rate [rad/s].
        q, qdot : array_like, optional
            Modal amplitudes ``q_j`` [m^{3/2}, shapes being in m^{-1/2}] and rates;
            zero if omitted.
        """
        n = self.n_modes
        q = np.zeros(n) if q is None else val.finite_vector("q", q, n)
        qdot = np.zeros(n) if qdot is None else val.finite_vector("qdot", qdot, n)
        x = np.empty(self.n_states)
        x[0] = val.real_float("theta", theta)
        x[1] = val.real_float("rate", rate)
        x[2::2] = self.omega * q
        x[3::2] = qdot
        return x

    def physical(self, x: object) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """``(theta, rate, q, qdot)`` from states of shape ``(n_states,)`` or ``(n_states, M)``."""
        xs = self._states(x)
        return xs[0], xs[1], xs[2::2] / self._col(self.omega, xs), xs[3::2]

    def _states(self, x: object) -> np.ndarray:
        xs = np.asarray(x, dtype=float)
        if xs.ndim not in (1, 2) or xs.shape[0] != self.n_states:
            raise ValueError(
                f"states must have shape ({self.n_states},) or ({self.n_states}, M), "
                f"got {xs.shape}"
            )
        return xs

    def _finite_states(self, x: object) -> np.ndarray:
        """:meth:`_states`, refusing complex, boolean or non-finite entries (naming ``x``)."""
        xs = self._states(val.real_array("x", x))
        if not np.all(np.isfinite(xs)):
            raise ValueError("x must be finite: the states have NaN or infinite entries")
        return xs

    @staticmethod
    def _col(a: np.ndarray, xs: np.ndarray) -> np.ndarray:
        return a if xs.ndim == 1 else a[:, None]

    def _need_beam(self, what: str) -> Modes:
        if self.modes is None:
            raise ValueError(
                f"{what} needs mode shapes: build the model from a Beam, not from modal data"
            )
        return self.modes

    def deflection(self, x: object, positions: object) -> np.ndarray:
        """Beam deflection ``w(s) = sum_j q_j u_j(s)`` at positions ``s`` along the beam [m].

        Returns shape ``positions.shape`` for one state, ``(M,) + positions.shape`` for states
        of shape ``(n_states, M)``.
        """
        _, _, q, _ = self.physical(x)
        return self._synth(q, positions, "deflection")

    def deflection_rate(self, x: object, positions: object) -> np.ndarray:
        """``w_t(s) = sum_j q_j' u_j(s)`` [m/s], shaped like :meth:`deflection`."""
        _, _, _, qd = self.physical(x)
        return self._synth(qd, positions, "deflection_rate")

    def _synth(self, q: np.ndarray, positions: object, what: str) -> np.ndarray:
        self._need_beam(what)
        pos = val.finite_times("positions", positions)
        u = self.beam.shapes(self.n_modes, pos)  # (N,) + pos.shape
        return np.tensordot(q.T if q.ndim == 2 else q, u, axes=1)

    def project(self, positions: object, deflection: object, rate: object = None):
        """Modal amplitudes of a sampled deflection profile (and optionally its rate).

        The samples are interpolated by a cubic spline and projected on each shape with
        Gauss-Legendre quadrature: ``q_j = int_0^l w u_j dx``.

        Parameters
        ----------
        positions : array_like
            Increasing positions covering ``[0, l]`` (at least 4 samples).
        deflection : array_like
            ``w`` at those positions [m].
        rate : array_like, optional
            ``w_t`` at those positions [m/s].

        Returns
        -------
        (q, qdot) : tuple of ndarray
        """
        from scipy.interpolate import CubicSpline

        self._need_beam("project")
        s = val.finite_vector("positions", positions)
        if s.size < 4 or np.any(np.diff(s) <= 0):
            raise ValueError("positions must be at least 4 strictly increasing samples")
        l = self.beam.length
        if abs(s[0]) > 1e-9 * l or abs(s[-1] - l) > 1e-9 * l:
            raise ValueError(f"positions must run from 0 to the beam length {l}")
        w = val.finite_vector("deflection", deflection, s.size)
        wd = None if rate is None else val.finite_vector("rate", rate, s.size)
        nodes, weights = _gauss_panels(l, self.n_modes)
        u = self.beam.shapes(self.n_modes, nodes)
        q = u @ (weights * CubicSpline(s, w)(nodes))
        qd = np.zeros(self.n_modes) if wd is None else u @ (weights * CubicSpline(s, wd)(nodes))
        return q, qd

    def tip_deflection(self, x: object, v: object = None) -> np.ndarray:
        """Tip deflection ``w(l)`` [m]: ``sum_j q_j u_j(l)``, corrected when ``v`` is given.

        With the hub acceleration ``v`` (same shape as the states' time axis) the
        quasi-static share of the modes above ``N`` is added (the mode-acceleration method,
        docs/theory.md section 12.6): ``+ v (S_w - sum_{j<=N} b_j u_j(l)/omega_j^2)`` with the
        static tip deflection ``S_w`` of :attr:`Beam.tip_deflection_static`. What remains is
        the dynamic part of the unmodelled modes, about
        ``-sum_{j>N} b_j u_j(l) (v'' + 2 zeta_j omega_j v') / omega_j^4``
        (see :meth:`truncation_bound`), and the free vibration that jumps of ``v`` set off;
        plans add both (``Maneuver.tip_deflection``, docs/theory.md section 12.8).

        Raises
        ------
        ValueError
            If ``x`` or ``v`` is not finite real numbers, or ``v`` has the wrong shape.
        """
        modes = self._need_beam("tip_deflection")
        _, _, q, _ = self.physical(self._finite_states(x))
        out = modes.tip @ q
        if v is not None:
            out = out + self.static_correction("tip_deflection") * self._input(v, out)
        return out

    def root_moment(self, x: object, v: object = None) -> np.ndarray:
        """Root bending moment ``EI w_xx(0)`` [N m], corrected when ``v`` is given.

        Without ``v``: the modal sum ``EI sum_j q_j u_j''(0)``, which misses the quasi-static
        share of the modes above ``N`` (3.5% low at ``N = 1`` on the default slew). With the
        hub acceleration ``v``: ``+ EI v (S_M - sum_{j<=N} b_j u_j''(0)/omega_j^2)``, the
        mode-acceleration correction (docs/theory.md section 12.6), with the static root
        curvature ``S_M`` of :attr:`Beam.root_moment_static`. The remaining truncation error
        is the dynamic part of the unmodelled modes,
        ``-EI sum_{j>N} b_j u_j''(0) (v'' + 2 zeta_j omega_j v') / omega_j^4`` to leading order
        (:meth:`truncation_bound`). Plans pass ``v`` (``Maneuver.root_moment``) and add the
        dynamic share of those modes, which a jump of ``v`` at a plan's ends sets ringing
        (docs/theory.md section 12.8, :mod:`hubbeam.unmodelled`).

        Raises
        ------
        ValueError
            If ``x`` or ``v`` is not finite real numbers, or ``v`` has the wrong shape.
        """
        modes = self._need_beam("root_moment")
        _, _, q, _ = self.physical(self._finite_states(x))
        out = self.beam.EI * (modes.root_curvature @ q)
        if v is not None:
            out = out + self.beam.EI * self.static_correction("root_moment") * self._input(v, out)
        return out

    def root_stress(self, x: object, v: object = None, *, section_modulus: float) -> np.ndarray:
        """Bending stress at the root surface, ``M(0) / Z`` [Pa] (``Z = I / c`` [m^3]; a
        rectangle of width ``w`` and thickness ``t`` has ``Z = w t^2 / 6``); corrected like
        :meth:`root_moment` when ``v`` is given."""
        z = val.positive_float("section_modulus", section_modulus)
        return self.root_moment(x, v) / z

    @staticmethod
    def _input(v: object, like: np.ndarray) -> np.ndarray:
        vv = val.finite_times("v", v)
        if vv.shape != np.shape(like):
            raise ValueError(
                f"v must have the shape of the states' time axis {np.shape(like)}, got {vv.shape}"
            )
        return vv

    def static_correction(self, quantity: str) -> float:
        """The mode-acceleration coefficient of ``quantity`` per unit hub acceleration.

        ``"root_moment"``: ``S_M - sum_{j<=N} b_j u_j''(0)/omega_j^2`` [1/m per rad/s^2]
        (multiply by ``EI v``); ``"tip_deflection"``: ``S_w - sum_{j<=N} b_j u_j(l)/omega_j^2``
        [m per rad/s^2] (multiply by ``v``). It tends to 0 as ``N`` grows.
        """
        modes = self._need_beam(quantity)
        w2 = self.omega**2
        if quantity == "root_moment":
            return float(self.beam.root_moment_static - np.sum(self.b * modes.root_curvature / w2))
        if quantity == "tip_deflection":
            return float(self.beam.tip_deflection_static - np.sum(self.b * modes.tip / w2))
        raise ValueError(f"quantity must be 'root_moment' or 'tip_deflection', got {quantity!r}")

    def truncation_bound(
        self,
        quantity: str,
        v1: float,
        v2: float,
        modes: int = 2000,
        *,
        jump: tuple[float, float] = (0.0, 0.0),
    ) -> float:
        """Leading-order bound of what the quasi-static corrected ``quantity`` misses [N m or m].

        For the output of :meth:`root_moment` or :meth:`tip_deflection` with ``v``: the
        smooth part ``sum_{N<j<=modes} |b_j g_j| (|v2| + 2 zeta_j omega_j |v1|) / omega_j^4``
        with ``g_j = EI u_j''(0)`` (``"root_moment"``) or ``u_j(l)`` (``"tip_deflection"``),
        for bounds ``v1 >= |v'|`` and ``v2 >= |v''|`` of the plan's jerk and its derivative;
        the unmodelled modes take the damping ratio of the last modelled one. This holds for
        a ``v`` that starts and ends smoothly. Where ``v`` or ``v'`` jumps (a plan's ends:
        the paper's minimal polynomial jumps by ``v(t0)``), the modes above ``N`` ring, and
        ``jump = (d0, d1)``, bounds of the jumps of ``v`` and ``v'`` at each of the two ends,
        adds that free vibration, ``2 sum |b_j g_j| (d0 (1 + zeta_j / s_j) / omega_j^2 +
        d1 / (s_j omega_j^3))``, ``s_j = sqrt(1 - zeta_j^2)`` (docs/theory.md section 12.8).
        A plan's own :meth:`hubbeam.Maneuver.root_moment` adds both shares; what it still
        misses is :meth:`hubbeam.Maneuver.truncation_bound`.
        """
        self._need_beam(quantity)
        n = self.n_modes
        total = max(val.count("modes", modes), n + 1)
        if quantity not in ("root_moment", "tip_deflection"):
            raise ValueError(
                f"quantity must be 'root_moment' or 'tip_deflection', got {quantity!r}"
            )
        big = Beam(
            length=self.beam.length,
            EI=self.beam.EI,
            rho=self.beam.rho,
            offset=self.beam.offset,
            tip_mass=self.beam.tip_mass,
            tip_inertia=self.beam.tip_inertia,
        ).modes(total)
        sl = slice(n, total)
        g = self.beam.EI * big.root_curvature[sl] if quantity == "root_moment" else big.tip[sl]
        w = big.frequencies[sl]
        z = float(self.zeta[-1])
        a1, a2 = abs(val.real_float("v1", v1)), abs(val.real_float("v2", v2))
        gb = np.abs(big.coupling[sl] * g)
        out = float(np.sum(gb * (a2 + 2 * z * w * a1) / w**4))
        if jump is not None and tuple(jump) != (0.0, 0.0):
            if len(tuple(jump)) != 2:
                raise ValueError("jump must be (d0, d1): bounds of the jumps of v and v'")
            d0 = abs(val.real_float("jump[0]", jump[0]))
            d1 = abs(val.real_float("jump[1]", jump[1]))
            s = math.sqrt(1.0 - z * z)
            out += 2.0 * float(np.sum(gb * (d0 * (1.0 + z / s) / w**2 + d1 / (s * w**3))))
        return out

    def elastic_energy(self, x: object) -> np.ndarray:
        """Vibration energy ``sum_j (rho/2)(omega_j^2 q_j^2 + q_j'^2)`` [J]."""
        xs = self._states(x)
        return 0.5 * self.rho * (np.sum(xs[2::2] ** 2, axis=0) + np.sum(xs[3::2] ** 2, axis=0))

    @property
    def rigid_inertia(self) -> float | None:
        """``J - rho sum_j b_j^2``: the inertia the input sees directly [kg m^2].

        From a beam this is ``J0 + rho (int (x+d)^2 dx - sum_{j<=N} b_j^2)``, which tends to
        ``J0`` as ``N`` grows (Parseval). From modal data it is ``J0``.
        """
        if self.hub_inertia is None:
            return None
        if self.beam is None:
            return self.hub_inertia
        return self.beam.total_inertia - self.rho * float(np.sum(self.b**2))

    def torque(self, v: object, x: object) -> np.ndarray:
        """Hub torque realizing the input ``v`` in state ``x`` [N m].

        ``tau = (J - rho sum b_j^2) v + rho sum_j b_j omega_j (xi_j + 2 zeta_j eta_j)
        + c_v theta' + f_c sign(theta')``, from the hub equation
        ``J theta'' + rho int (x + d) w_tt dx + M_t (l + d) w_tt(l) + J_t w_xtt(l) = tau -
        friction`` (docs/theory.md sections 3.3, 12.3-12.5; ``J`` includes the tip body,
        the damping term comes from ``w_tt`` of the damped modes, ``(c_v, f_c)`` is
        ``hub_friction``).

        Raises
        ------
        ValueError
            If the model has no hub inertia, or ``v`` or ``x`` is not finite real numbers.
        """
        jr = self.rigid_inertia
        if jr is None:
            raise ValueError(
                "torque needs the hub inertia J0: give Beam(..., hub_inertia=J0) or "
                "HubBeam.from_modal(..., hub_inertia=J0)"
            )
        xs = self._finite_states(x)
        vv = val.finite_times("v", v)
        coupling = self.rho * (self.b * self.omega) @ xs[2::2]
        if self.is_damped:
            coupling = coupling + self.rho * (2.0 * self.zeta * self.b * self.omega) @ xs[3::2]
        viscous, coulomb = self.hub_friction
        if viscous or coulomb:
            coupling = coupling + viscous * xs[1] + coulomb * np.sign(xs[1])
        return jr * vv + coupling


def _gauss_panels(length: float, n_modes: int) -> tuple[np.ndarray, np.ndarray]:
    """Composite Gauss-Legendre rule on ``[0, length]`` resolving modes up to ``n_modes``."""
    from .numerics import gauss_legendre

    panels = max(8, 2 * n_modes)
    nodes, weights = gauss_legendre(np.linspace(0.0, length, panels + 1), 16)
    return nodes.ravel(), weights.ravel()


# -- the torque-driven arm ------------------------------------------------------------------
#
# With the hub torque ``tau`` as the input instead of the hub acceleration, the hub is free
# (pinned to its axis, not locked): ``J_r v = tau - rho sum_j b_j omega_j xi_j``. The methods
# below are written through the model's generic quantities (``omega``, ``b``, ``rho``,
# ``rigid_inertia`` and an optional modal ``damping``), attached to :class:`HubBeam` here so
# that they compose with any model that provides those.


def _torque_inertia(self: HubBeam, what: str) -> float:
    jr = self.rigid_inertia
    if jr is None:
        raise ValueError(
            f"{what} needs the hub inertia J0: give Beam(..., hub_inertia=J0) or "
            "HubBeam.from_modal(..., hub_inertia=J0)"
        )
    return float(jr)


def _torque_matrices(self: HubBeam, damping: object = None) -> tuple[np.ndarray, np.ndarray]:
    """``(A_tau, B_tau)``: the model (2.1) driven by the hub torque [N m].

    ``damping`` (a modal damping ratio in ``[0, 1)``, scalar or one per mode) replaces the
    model's own, in ``A`` and in the torque's coupling alike: the matrices are then those of
    the model built with it.

    ``x' = A_tau x + B_tau tau`` with ``v = (tau - k . x) / J_r``, ``k`` the coupling row of
    :meth:`HubBeam.torque` (``rho b_j omega_j`` on ``xi_j``, ``2 rho zeta_j b_j omega_j`` on
    ``eta_j`` with damping, the viscous friction ``c_v`` on ``theta'``), so
    ``A_tau = A - B k / J_r`` and ``B_tau = B / J_r``; the modal damping
    ``-2 zeta_j omega_j eta_j`` is already in ``A``. Coulomb friction is not linear and is
    not in these matrices.

    Raises
    ------
    ValueError
        If the model has no hub inertia, or ``damping`` is not such ratios.
    """
    jr = _torque_inertia(self, "the torque-driven model")
    a = self.A
    bvec = self.b_vector
    if damping is not None:
        zeta = _damping_override(damping, self.n_modes)
        idx = 3 + 2 * np.arange(self.n_modes)
        a[idx, idx] = -2.0 * zeta * self.omega
    else:
        zeta = getattr(self, "zeta", None)
    # the torque's state part (HubBeam.torque): rho b_j omega_j (xi_j + 2 zeta_j eta_j) and
    # the viscous friction c_v theta' (the damping itself is already in A; Coulomb friction
    # is not linear and is left to the nonlinear and sampled simulations)
    zeta = np.zeros(self.n_modes) if zeta is None else zeta
    k = np.zeros(self.n_states)
    k[2::2] = self.rho * self.b * self.omega
    k[3::2] = self.rho * 2.0 * zeta * self.b * self.omega
    k[1] = getattr(self, "hub_friction", (0.0, 0.0))[0]
    a_tau = a - np.outer(bvec, k) / jr
    return a_tau, (bvec / jr)[:, None]


def _damping_override(damping: object, n_modes: int) -> np.ndarray:
    """``damping`` as ``n_modes`` ratios in ``[0, 1)``, or a ``ValueError`` naming it."""
    zeta = val.real_array("damping", damping)
    if zeta.ndim > 1 or zeta.size not in (1, n_modes):
        raise ValueError(
            f"damping must be a scalar or one ratio per mode ({n_modes}), got shape {zeta.shape}"
        )
    if not np.all(np.isfinite(zeta)) or np.any(zeta < 0) or np.any(zeta >= 1):
        raise ValueError(f"damping must be finite ratios in [0, 1), got {damping!r}")
    return np.broadcast_to(zeta, (n_modes,)).astype(float)


def _free_hub_frequencies(self: HubBeam, n: int | None = None) -> np.ndarray:
    """Natural frequencies of the torque-driven arm (free hub, pinned to its axis) [rad/s].

    The hub-locked frequencies ``omega_j`` (:attr:`HubBeam.omega`) are those of the beam on
    a hub held still; a motor driven by a torque lets the hub turn, and the arm rings at
    these instead. They are the nonzero roots ``w`` of the torque-driven eigenproblem of
    this model, i.e. of the secular equation

        J_r + rho sum_j b_j^2 omega_j^2 / (omega_j^2 - w^2) = 0,

    one in each interval ``(omega_j, omega_{j+1})`` and one above ``omega_N``, found by
    bracketed root finding (``scipy.optimize.brentq``) in ``s = w^2 / omega_j^2``.

    Parameters
    ----------
    n : int, optional
        How many (the lowest ``n``, at most ``N``); default all ``N``. The highest ones
        depend on the modes kept: for the physical arm use a model with many more modes
        than frequencies asked for (``hubbeam modes`` uses 60).

    Raises
    ------
    ValueError
        If the model has no hub inertia or ``n > N``.
    """
    from scipy.optimize import brentq

    count = self.n_modes if n is None else val.count("n", n, maximum=self.n_modes)
    jr = _torque_inertia(self, "free_hub_frequencies")
    w = np.sort(np.asarray(self.omega, dtype=float))
    order = np.argsort(self.omega, kind="stable")
    c = self.rho * np.asarray(self.b, dtype=float)[order] ** 2  # rho b_j^2
    out = np.empty(count)
    for j in range(count):
        wj = w[j]
        r2 = (w / wj) ** 2  # omega_i^2 / omega_j^2

        def f(s: float, r2=r2) -> float:
            return jr + float(np.sum(c * r2 / (r2 - s)))

        lo = 1.0
        if j + 1 < w.size:
            hi = r2[j + 1]
        else:  # above the last frequency: f rises from -inf to J_r
            hi = 2.0
            while f(hi) < 0.0:
                hi *= 2.0
        eps = np.finfo(float).eps
        a, b = lo * (1.0 + 8 * eps), hi * (1.0 - 8 * eps)
        if not (f(a) < 0.0 < f(b)):  # pragma: no cover - the poles make this impossible
            raise ValueError(f"free-hub frequency {j + 1} could not be bracketed")
        s = brentq(f, a, b, xtol=1e-300, rtol=4 * np.finfo(float).eps, maxiter=500)
        out[j] = wj * np.sqrt(s)
    return out


def _to_statespace_input(self: HubBeam, output: str = "state", input: str = "acceleration"):
    """The model as a python-control ``StateSpace``, driven by ``input``.

    Parameters
    ----------
    output : {"state", "angle"}
        As for the acceleration-driven form.
    input : {"acceleration", "torque"}
        ``"acceleration"``: the hub acceleration ``v`` (the paper's (2.1));
        ``"torque"``: the hub torque [N m] (:meth:`HubBeam.torque_matrices`).
    """
    if input not in ("acceleration", "torque"):
        raise ValueError(f"input must be 'acceleration' or 'torque', got {input!r}")
    if input == "acceleration":
        return _ACCELERATION_STATESPACE(self, output)
    if output not in ("state", "angle"):
        raise ValueError(f"output must be 'state' or 'angle', got {output!r}")
    try:
        import control
    except ImportError as exc:  # pragma: no cover - exercised only without the extra
        raise ImportError(
            "HubBeam.to_statespace needs python-control: pip install 'hubbeam[control]'"
        ) from exc
    a, b = self.torque_matrices()
    n = self.n_states
    c = np.eye(n) if output == "state" else np.eye(1, n)
    return control.ss(a, b, c, np.zeros((c.shape[0], 1)))


_ACCELERATION_STATESPACE = HubBeam.to_statespace
HubBeam.torque_matrices = _torque_matrices
HubBeam.free_hub_frequencies = _free_hub_frequencies
HubBeam.to_statespace = _to_statespace_input
