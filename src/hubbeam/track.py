"""Feedback tracking of a plan on an arm that differs from the plan's model.

Every real slew runs under feedback, because the arm is never exactly the model.
:func:`track` runs the plan as the feedforward and closes a discrete-time loop at ``rate``
around it:

- **controller** (``"lqr"``): a discrete-time LQR on the plan's own ``N``-mode model driven
  by the hub torque (:meth:`hubbeam.HubBeam.torque_matrices`, exact zero-order-hold
  discretization), acting on the error from the planned state; it weighs the tip's position
  error against ``band``, the vibration energy and the torque against the plan's peak;
- **observer**: a steady-state Kalman filter (current estimator) on the same model, from a
  hub **encoder** (``counts`` per turn, quantized) and a **root strain** gauge (Gaussian
  noise of ``strain_noise`` times the plan's peak strain);
- optional torque **saturation** (``max_torque``).

It is simulated on a **truth** (:class:`Truth`): the same beam with more modes, its
stiffness scaled (``EI`` by ``stiffness``), a payload at the tip and modal damping where
the beam supports them (``dataclasses.replace`` on the :class:`~hubbeam.Beam` when it has a
``tip_mass`` field), integrated exactly between samples (:mod:`hubbeam.torquesim`). With
``Truth(nonlinear=True)`` the truth is the consistent nonlinear torque-driven model instead
(:mod:`hubbeam.nonlinear`, docs/theory.md section 10.6: centrifugal softening, geometric
stiffening, Coriolis, with the tip body, the damping and the hub friction), integrated by
scipy's DOP853 over each step with the step's torque held and its state carried from step to
step; its tip deflection is ``w(l) = sum_j u_j(l) q_j``, as :mod:`hubbeam.nonlinear` reports
it. The linear truth stays the default: it costs 0.2-0.3 s on 60 modes, the nonlinear one
3-4 s on 8 modes and about 30 s on 24 (explicit steps of at most ``2 / omega_max``; a loaded
2-core machine), and on the lab arm's slews the two differ by tens of micrometres at the tip
(docs/drive.md). The same run is
repeated without feedback (the feedforward alone) for comparison.

The tip **error** is the tip's position error along its path, ``(l + d)(theta - theta_ref)
+ w(l) - w_ref(l)`` [m]; it has *settled* once it stays within ``+-band``. The report
(:class:`Tracking`) gives the settling time after ``t1``, the peak torque, the vibration
energy left after ``t1 + window``, and the loop's stability margins on the nominal model
(broken at the plant input; python-control, optional).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from . import _validate as val
from .model import HubBeam
from .torquesim import discretize

__all__ = ["SENSORS", "Run", "Tracking", "Truth", "track", "truth_model"]

#: Sensors a loop can use.
SENSORS = ("encoder", "root_strain")
#: Controllers.
CONTROLLERS = ("lqr",)

# The loop's design weights (measured on the lab arm over EI +-10% and payloads emulated by
# a heavier hub and a softer beam; benchmarks/track_corners.py): the LQR weighs the tip
# position error against TIP_WEIGHT / band^2, the vibration energy against ENERGY_WEIGHT /
# the plan's peak energy and the torque against the plan's peak torque; the Kalman filter
# assumes a torque disturbance of PROCESS_NOISE times the plan's peak torque and trusts the
# strain gauge STRAIN_TRUST times less than its noise says (the model's modes are not the
# arm's: a gauge trusted at its noise level makes the loop fragile to frequency errors).
TIP_WEIGHT = 0.03
ENERGY_WEIGHT = 10.0
PROCESS_NOISE = 0.05
STRAIN_TRUST = 30.0

#: Most loop samples a run may take (``(t1 - t0 + duration_after) rate``): each is a step of
#: a Python loop on the full truth state, stored for the report, and there are two runs.
MAX_STEPS = 2_000_000
#: Largest ``strain_noise`` (relative to the plan's peak strain): a gauge a million times
#: noisier than what it measures carries no information (leave it out of ``sensors``).
MAX_STRAIN_NOISE = 1e6
#: Thinnest section ``thickness`` accepted, relative to the beam's length (thinner ones make
#: the observer's strain units unresolvable in float64).
MIN_THICKNESS = 1e-9


@dataclass(frozen=True)
class Truth:
    """The arm the loop runs on, relative to the plan's.

    Attributes
    ----------
    modes : int
        Modes of the truth model (default 60).
    stiffness : float
        ``EI`` scale (1.1: 10% stiffer; frequencies scale by its square root).
    payload : float
        Tip mass [kg]; needs a :class:`~hubbeam.Beam` with a ``tip_mass`` field.
    damping : float
        Modal damping ratio of every mode.
    nonlinear : bool
        Simulate the consistent nonlinear model (:mod:`hubbeam.nonlinear`, torque-driven hub:
        centrifugal softening, geometric stiffening, Coriolis, the tip body, damping and hub
        friction) instead of the linear one (default False: see the module docstring for the
        cost). Its ``modes`` are all nonlinear and integrated by scipy's DOP853 between
        samples, so the cost grows with the fastest mode: 24 modes give the lab arm's figures
        to 0.6% or better (docs/drive.md), 60 take minutes.
    """

    modes: int = 60
    stiffness: float = 1.0
    payload: float = 0.0
    damping: float = 0.0
    nonlinear: bool = False

    def __post_init__(self) -> None:
        object.__setattr__(self, "modes", val.count("modes", self.modes))
        object.__setattr__(self, "stiffness", val.positive_float("stiffness", self.stiffness))
        object.__setattr__(self, "payload", val.nonnegative_float("payload", self.payload))
        object.__setattr__(self, "damping", val.nonnegative_float("damping", self.damping))
        if not self.damping < 1.0:
            raise ValueError(f"damping must be below 1, got {self.damping!r}")
        if not isinstance(self.nonlinear, (bool, np.bool_)):
            raise TypeError(f"nonlinear must be True or False, got {self.nonlinear!r}")
        object.__setattr__(self, "nonlinear", bool(self.nonlinear))


def truth_model(model: HubBeam, truth: Truth) -> HubBeam:
    """The truth :class:`~hubbeam.HubBeam` for a plan's model."""
    beam = model.beam
    if beam is None:
        raise ValueError("track needs a model built from a Beam (the truth model's modes)")
    changes: dict[str, float] = {"EI": beam.EI * truth.stiffness}
    if truth.payload > 0.0:
        if "tip_mass" not in {f.name for f in dataclasses.fields(beam)}:
            raise ValueError(
                "a payload needs a Beam with a tip mass (Beam.tip_mass); this version of "
                "hubbeam has none"
            )
        changes["tip_mass"] = truth.payload
    return HubBeam(dataclasses.replace(beam, **changes), truth.modes)


@dataclass(frozen=True, eq=False)
class Run:
    """One closed- or open-loop run on the truth.

    Attributes
    ----------
    t : ndarray
        Sample times [s].
    torque : ndarray
        Torque applied over each step [N m].
    deflection_error : ndarray
        ``w(l) - w_ref(l)``, the truth's tip deflection off the planned one [m].
    tip_error : ndarray
        Tip position error along the path [m] (module docstring).
    tip_deflection : ndarray
        ``w(l)`` of the truth [m].
    hub_error : ndarray
        ``theta - theta_ref`` [rad].
    energy : ndarray
        Vibration energy of the truth [J].
    """

    t: np.ndarray
    torque: np.ndarray
    deflection_error: np.ndarray
    tip_error: np.ndarray
    tip_deflection: np.ndarray
    hub_error: np.ndarray
    energy: np.ndarray


@dataclass(frozen=True, eq=False)
class Tracking:
    """The report of :func:`track` (module docstring).

    Attributes
    ----------
    band : float
        The settling band of the tip error [m].
    t1, window : float
        End of the plan and the time after it by which the tip should have settled [s].
    settling_time : float
        Time after ``t1`` from which the tip error stays within ``band`` (closed loop) [s];
        ``inf`` if it never does within the run.
    settled : bool
        ``settling_time <= window``.
    peak_torque : float
        ``max |tau|`` applied [N m] (closed loop).
    residual_energy : float
        Largest vibration energy of the truth after ``t1 + window`` (closed loop) [J].
    peak_tip_error_after : float
        Largest ``|tip error|`` after ``t1 + window`` (closed loop) [m].
    open_loop_settling_time, open_loop_residual_energy, open_loop_peak_tip_error_after
        The same for the feedforward alone.
    margins : dict or None
        ``gain_margin`` (ratio), ``phase_margin`` [deg], ``gain_crossover``,
        ``phase_crossover`` [rad/s] and ``stability_margin`` of the nominal loop broken at the
        plant input (python-control); None without python-control.
    closed, open : Run
        The two runs.
    """

    band: float
    t1: float
    window: float
    settling_time: float
    settled: bool
    peak_torque: float
    residual_energy: float
    peak_tip_error_after: float
    open_loop_settling_time: float
    open_loop_residual_energy: float
    open_loop_peak_tip_error_after: float
    margins: dict | None
    closed: Run
    open: Run


def _settling(t: np.ndarray, err: np.ndarray, t1: float, band: float) -> float:
    out = np.flatnonzero(np.abs(err) > band)
    if out.size == 0:
        return 0.0
    last = int(out[-1])
    if last == t.size - 1:
        return math.inf
    return max(0.0, float(t[last + 1]) - t1)


def track(
    maneuver,
    truth: Truth | HubBeam | None = None,
    rate: float = 1000.0,
    sensors: tuple[str, ...] = ("encoder", "root_strain"),
    controller: str = "lqr",
    *,
    counts: int = 4096,
    strain_noise: float = 0.01,
    thickness: float | None = None,
    max_torque: float | None = None,
    band: float = 1e-3,
    window: float = 0.5,
    duration_after: float = 1.0,
    seed: int = 0,
    margins: bool = True,
    progress: Callable[[float, str], None] | None = None,
) -> Tracking:
    """Track a plan with discrete-time feedback on a truth that differs from its model.

    Parameters
    ----------
    maneuver : hubbeam.plan.Plan
        The plan (the feedforward), on a model built from a Beam with a hub inertia.
    truth : Truth or HubBeam, optional
        The arm simulated (default ``Truth()``: 60 modes, nominal stiffness); at least as
        many modes as the plan's model.
    rate : float
        Loop rate [Hz] (default 1000).
    sensors : tuple of str
        Any of ``"encoder"`` and ``"root_strain"`` (default both).
    controller : {"lqr"}
        The feedback law.
    counts : int
        Encoder counts per turn (default 4096).
    strain_noise : float
        Standard deviation of the strain reading, relative to the plan's peak strain; at
        most :data:`MAX_STRAIN_NOISE`.
    thickness : float, optional
        Section thickness [m], to report the strain itself (default: curvature units; the
        loop is the same); between :data:`MIN_THICKNESS` and 1 times the beam's length.
    max_torque : float, optional
        Torque saturation [N m].
    band, window : float
        Settling band of the tip error [m] (default 1 mm; at most the arm's reach
        ``length + offset``) and the time after ``t1`` by which it should be met [s]
        (default 0.5).
    duration_after : float
        How long the run continues after ``t1`` [s] (at least ``window``; default 1). The
        whole run may take at most :data:`MAX_STEPS` steps of the loop.
    seed : int
        Seed of the strain noise, ``0 <= seed < 2**128``.
    margins : bool
        Compute the loop's stability margins (needs python-control).
    progress : callable, optional
        ``progress(fraction, label)``.

    Raises
    ------
    ValueError
        For bad arguments; the message names the parameter.
    TypeError
        For ``truth``, ``margins``, ``progress`` or ``sensors`` of the wrong type.
    """
    from scipy.linalg import solve_discrete_are

    from .export import sample
    from .plan import check_plan

    check_plan(maneuver)
    model = maneuver.model
    if model.beam is None or model.rigid_inertia is None:
        raise ValueError("track needs a model built from a Beam with a hub inertia")
    if controller not in CONTROLLERS:
        raise ValueError(f"controller must be one of {CONTROLLERS}, got {controller!r}")
    if isinstance(sensors, str):
        raise ValueError(f"sensors must be a tuple of names among {SENSORS}, got {sensors!r}")
    try:
        sensors = tuple(sensors)
    except TypeError:
        raise TypeError(
            f"sensors must be a tuple of names among {SENSORS}, got {type(sensors).__name__}"
        ) from None
    if not sensors or any(s not in SENSORS for s in sensors) or len(set(sensors)) < len(sensors):
        raise ValueError(f"sensors must be distinct names among {SENSORS}, got {sensors!r}")
    hz = val.positive_float("rate", rate)
    n_counts = val.count("counts", counts, minimum=2, maximum=2**40)
    noise = val.nonnegative_float("strain_noise", strain_noise)
    if not noise <= MAX_STRAIN_NOISE:
        raise ValueError(
            f"strain_noise must be at most {MAX_STRAIN_NOISE:g} (relative to the plan's peak "
            f"strain: such a gauge carries no information; leave 'root_strain' out of "
            f"sensors), got {strain_noise!r}"
        )
    lt = model.beam.length + model.beam.offset
    band = val.positive_float("band", band)
    if not band <= lt:
        raise ValueError(
            f"band must be at most the arm's reach length + offset = {lt:g} m (a wider band "
            f"on the tip's position bounds nothing), got {band!r}"
        )
    window = val.positive_float("window", window)
    after = max(val.positive_float("duration_after", duration_after), window)
    steps = (maneuver.t1 - maneuver.t0 + after) * hz
    if not steps <= MAX_STEPS:
        name = "window" if window > duration_after else "duration_after"
        name = "rate" if (maneuver.t1 - maneuver.t0) * hz > MAX_STEPS else name
        raise ValueError(
            f"{name}: a plan of {maneuver.t1 - maneuver.t0:g} s and {after:g} s after it "
            f"(max(window, duration_after)) at rate={hz:g} Hz need {steps:.3g} loop steps, "
            f"more than {MAX_STEPS} (each a step of the truth, stored for the report); "
            "shorten window or duration_after, or lower the rate"
        )
    h = 1.0 if thickness is None else val.positive_float("thickness", thickness)
    length = model.beam.length
    if thickness is not None and not MIN_THICKNESS * length <= h <= length:
        raise ValueError(
            f"thickness must lie in [{MIN_THICKNESS:g}, 1] times the beam's length "
            f"{length:g} m (an Euler-Bernoulli section is thin against the length, and "
            f"thinner ones leave the observer's strain units unresolvable), got {thickness!r}"
        )
    sat = None if max_torque is None else val.positive_float("max_torque", max_torque)
    seed = val.count("seed", seed, minimum=0, maximum=2**128 - 1)
    margins = val.flag("margins", margins)
    if progress is not None and not callable(progress):
        raise TypeError(f"progress must be a callable or None, got {type(progress).__name__}")
    if truth is None:
        truth = Truth()
    nonlinear = False
    if isinstance(truth, Truth):
        zeta = truth.damping
        true = truth_model(model, truth)
        nonlinear = truth.nonlinear
    elif isinstance(truth, HubBeam):
        zeta, true = None, truth
        if true.beam is None or true.rigid_inertia is None:
            raise ValueError("truth must be built from a Beam with a hub inertia")
    else:
        raise TypeError(f"truth must be a hubbeam.track.Truth or a HubBeam, got {type(truth)}")
    if true.n_modes < model.n_modes:
        raise ValueError(
            f"truth must have at least as many modes as the plan's model ({model.n_modes}), "
            f"got {true.n_modes}"
        )

    dt = 1.0 / hz
    t1 = maneuver.t1
    ff = sample(maneuver, hz, "zoh")  # feedforward: the step means of the planned torque
    steps_after = math.ceil(after * hz)
    t = maneuver.t0 + np.arange(ff.t.size + steps_after) / hz
    u_ff = np.concatenate([ff.torque, maneuver.torque(t[ff.t.size :])])
    x_ref = np.asarray(maneuver.state(t))
    if progress is not None:
        progress(0.1, "designing the loop")

    # nominal torque-driven model, its sensors and the loop
    phi, gam, _ = discretize(model, dt)
    gam = gam[:, None]
    n = model.n_states
    c_tip = np.zeros(n)
    c_tip[0] = lt
    c_tip[2::2] = model.modes.tip / model.omega
    c_strain = np.zeros(n)
    c_strain[2::2] = 0.5 * h * model.modes.root_curvature / model.omega
    rows, var = [], []
    q_enc = 2.0 * math.pi / n_counts
    peak_strain = float(np.max(np.abs(c_strain @ x_ref))) or 1.0
    sigma_strain = max(noise, 1e-6) * peak_strain
    if "encoder" in sensors:
        rows.append(np.eye(1, n)[0])
        var.append(q_enc**2 / 12.0)
    if "root_strain" in sensors:
        rows.append(c_strain)
        var.append((STRAIN_TRUST * sigma_strain) ** 2)
    c = np.array(rows)
    tau_scale = float(np.max(np.abs(u_ff))) or 1.0
    energy_w = np.zeros(n)
    energy_w[2:] = 0.5 * model.rho
    e_scale = max(float(np.max(model.elastic_energy(x_ref))), 1e-12)
    qx = TIP_WEIGHT * np.outer(c_tip, c_tip) / band**2
    qx = qx + ENERGY_WEIGHT * np.diag(energy_w) / e_scale
    r = np.array([[1.0 / tau_scale**2]])
    try:
        p = solve_discrete_are(phi, gam, qx, r)
    except (ValueError, np.linalg.LinAlgError) as exc:
        raise ValueError(
            f"the LQR design failed for this plan and rate ({exc}); try another rate or band"
        ) from None
    k_lqr = np.linalg.solve(r + gam.T @ p @ gam, gam.T @ p @ phi)
    # Kalman: torque disturbance (a fraction of the plan's torque) and the sensors' noise
    w_proc = (PROCESS_NOISE * tau_scale) ** 2 * (gam @ gam.T) + 1e-18 * np.eye(n)
    rv = np.diag(var)
    try:
        pk = solve_discrete_are(phi.T, c.T, w_proc, rv)
    except (ValueError, np.linalg.LinAlgError) as exc:
        # measured: counts = 2**20 with strain_noise = 0 on a 0.05-0.1 rad slew
        raise ValueError(
            f"the Kalman observer's design failed ({exc}): the sensors' noise is too small "
            f"against the process noise to be resolved in float64; use fewer encoder counts "
            f"(counts={n_counts}) or a larger strain_noise (now {noise:g})"
        ) from None
    l_kal = pk @ c.T @ np.linalg.inv(c @ pk @ c.T + rv)
    w_low = 0.1 * float(model.free_hub_frequencies(1)[0])
    loop_margins = _margins(phi, gam, c, k_lqr, l_kal, dt, w_low) if margins else None
    if progress is not None:
        progress(0.3, "simulating the truth with feedback")

    # truth
    if nonlinear:
        advance = _nonlinear_stepper(true, dt, zeta, np.asarray(maneuver.x1, dtype=float))
    else:
        phi_t, gam_t, _ = discretize(true, dt, damping=zeta)

        def advance(x: np.ndarray, u: float) -> np.ndarray:
            return phi_t @ x + gam_t * u

    th0, rt0, q0, qd0 = model.physical(np.asarray(maneuver.x0, dtype=float))
    nm = model.n_modes
    q_t = np.zeros(true.n_modes)
    qd_t = np.zeros(true.n_modes)
    q_t[:nm], qd_t[:nm] = q0, qd0
    xt0 = true.state(float(th0), float(rt0), q_t, qd_t)
    tip_ref = c_tip @ x_ref
    w_ref = np.asarray(model.tip_deflection(x_ref))
    strain_t = 0.5 * h * true.modes.root_curvature / true.omega
    rng = np.random.default_rng(seed)
    noise_seq = rng.standard_normal(t.size) * sigma_strain

    def run(feedback: bool, start: float, share: float) -> Run:
        x = xt0.copy()
        xh = np.asarray(maneuver.x0, dtype=float).copy()
        xs = np.empty((true.n_states, t.size))
        us = np.empty(t.size)
        label = "simulating the nonlinear truth " + ("with" if feedback else "without")
        for k in range(t.size):
            if nonlinear and progress is not None and k % 250 == 0:
                progress(start + share * k / t.size, f"{label} feedback (t = {t[k]:.2f} s)")
            xs[:, k] = x
            u = u_ff[k]
            if feedback:
                y = []
                if "encoder" in sensors:
                    y.append(q_enc * np.round(x[0] / q_enc))
                if "root_strain" in sensors:
                    y.append(strain_t @ x[2::2] + noise_seq[k])
                xh = xh + l_kal @ (np.array(y) - c @ xh)
                u = u - float(k_lqr[0] @ (xh - x_ref[:, k]))
            if sat is not None:
                u = min(max(u, -sat), sat)
            us[k] = u
            if k + 1 < t.size:
                x = advance(x, u)
            if feedback:
                xh = phi @ xh + gam[:, 0] * u
        theta = xs[0]
        tip_w = np.asarray(true.tip_deflection(xs))
        tip_err = lt * theta + tip_w - tip_ref
        return Run(
            deflection_error=tip_w - w_ref,
            t=t,
            torque=us,
            tip_error=tip_err,
            tip_deflection=tip_w,
            hub_error=theta - x_ref[0],
            energy=np.asarray(true.elastic_energy(xs)),
        )

    closed = run(True, 0.3, 0.4)
    if progress is not None:
        progress(0.7, "simulating the truth without feedback")
    opened = run(False, 0.7, 0.3)
    late = t >= t1 + window - 1e-12

    def figures(rn: Run) -> tuple[float, float, float]:
        return (
            _settling(t, rn.tip_error, t1, band),
            float(np.max(rn.energy[late])),
            float(np.max(np.abs(rn.tip_error[late]))),
        )

    s_c, e_c, p_c = figures(closed)
    s_o, e_o, p_o = figures(opened)
    if progress is not None:
        progress(1.0, "tracked")
    return Tracking(
        band=band,
        t1=t1,
        window=window,
        settling_time=s_c,
        settled=s_c <= window,
        peak_torque=float(np.max(np.abs(closed.torque))),
        residual_energy=e_c,
        peak_tip_error_after=p_c,
        open_loop_settling_time=s_o,
        open_loop_residual_energy=e_o,
        open_loop_peak_tip_error_after=p_o,
        margins=loop_margins,
        closed=closed,
        open=opened,
    )


def _margins(phi, gam, c, k, l, dt, w_low) -> dict | None:
    """Stability margins of the nominal loop broken at the plant input (python-control).

    The loop's frequency response is evaluated from ``w_low`` (below the first vibration
    mode; the rigid body's double integrator makes every loop look marginal at DC) up to
    the Nyquist frequency, on 4000 logarithmic points.
    """
    try:
        import control
    except ImportError:  # pragma: no cover - exercised only without the extra
        return None
    n = phi.shape[0]
    i_lc = np.eye(n) - l @ c
    a_c = (phi - gam @ k) @ i_lc
    b_c = (phi - gam @ k) @ l
    c_c = -k @ i_lc
    d_c = -k @ l
    plant = control.ss(phi, gam, c, np.zeros((c.shape[0], 1)), dt)
    ctrl = control.ss(a_c, b_c, c_c, d_c, dt)
    loop = -ctrl * plant  # u -> y -> u, negative-feedback convention
    w = np.logspace(math.log10(w_low), math.log10(0.999 * math.pi / dt), 4000)
    gm, pm, sm, wpc, wgc, _ = control.stability_margins(control.frd(loop, w))
    closed = control.feedback(plant, ctrl, sign=1)
    return {
        "gain_margin": float(gm),
        "phase_margin": float(pm),
        "stability_margin": float(sm),
        "phase_crossover": float(wpc),
        "gain_crossover": float(wgc),
        "closed_loop_stable": bool(np.max(np.abs(closed.poles())) < 1.0),
    }


#: Relative tolerance of the nonlinear truth's integration between samples (scipy's DOP853;
#: the absolute tolerance is NONLINEAR_ATOL times the state's scale).
NONLINEAR_RTOL = 1e-10
NONLINEAR_ATOL = 1e-12


def _nonlinear_stepper(
    true: HubBeam, dt: float, zeta: float | None, target: np.ndarray
) -> Callable[[np.ndarray, float], np.ndarray]:
    """The step map of the consistent nonlinear torque-driven truth under a held torque.

    ``advance(x, u)`` integrates the equations of docs/theory.md section 10.6 (through
    :class:`hubbeam.nonlinear.NonlinearModel`'s ``hub_acceleration`` and
    ``beam_acceleration``) over one step ``dt`` with the torque ``u`` held, from the
    normalized state ``x`` (the paper's order) to the next; ``zeta`` (if not None) replaces
    the modes' damping ratios. scipy's DOP853 at :data:`NONLINEAR_RTOL`, steps at most
    ``2 / omega_max`` (as :func:`hubbeam.nonlinear.simulate_nonlinear`), each step starting
    with the previous one's last step size.
    """
    from scipy.integrate import solve_ivp

    from .nonlinear import NonlinearModel

    nm = NonlinearModel.of(true)
    n = nm.n
    if zeta is not None:
        nm = dataclasses.replace(nm, zeta=np.full(n, float(zeta)))
    omega = nm.omega
    max_step = 2.0 / float(np.max(omega))
    scale = max(float(np.max(np.abs(target[1:]))), float(np.max(np.abs(target[:1]))), 1e-3)
    atol = NONLINEAR_ATOL * scale
    last = [min(dt, max_step)]

    # the equations of NonlinearModel.hub_acceleration and .beam_acceleration, inlined
    w2, damp, b, e, rho = omega**2, 2.0 * nm.zeta * omega, nm.b, nm.centrifugal, nm.rho
    j_r = nm.inertia - rho * float(b @ b)
    viscous, coulomb = nm.friction

    def rhs(_t: float, y: np.ndarray, tau: float) -> np.ndarray:
        rate, q, qd = y[1], y[2 : 2 + n], y[2 + n :]
        net = tau - viscous * rate - (coulomb * math.copysign(1.0, rate) if rate else 0.0)
        eq = e @ q
        free = (rate * rate) * eq - damp * qd - w2 * q  # q'' without the hub acceleration
        acc = (net - 2.0 * rho * rate * (eq @ qd) + rho * (b @ free)) / (j_r + rho * (q @ eq))
        out = np.empty_like(y)
        out[0], out[1] = rate, acc
        out[2 : 2 + n] = qd
        out[2 + n :] = free + b * acc
        return out

    def advance(x: np.ndarray, u: float) -> np.ndarray:
        y0 = np.concatenate((x[:2], x[2::2] / omega, x[3::2]))
        sol = solve_ivp(
            rhs,
            (0.0, dt),
            y0,
            method="DOP853",
            rtol=NONLINEAR_RTOL,
            atol=atol,
            max_step=max_step,
            first_step=last[0],
            args=(float(u),),
        )
        if not sol.success:
            raise RuntimeError(f"the nonlinear truth's integration failed: {sol.message}")
        if sol.t.size > 1:
            last[0] = min(float(np.max(np.diff(sol.t))), dt)
        y = sol.y[:, -1]
        out = np.empty_like(x)
        out[:2] = y[:2]
        out[2::2] = omega * y[2 : 2 + n]
        out[3::2] = y[2 + n :]
        return out

    return advance
