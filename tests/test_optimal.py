"""Optimal members of Theorem 2's family: exact, within their limits, not worse than the
members one can write down.

Every check is against an independent computation: the simulator (hubbeam.simulate), the
Gramian minimum-energy control (the least int v^2 of all controls), the paper's polynomial,
or closed forms; never against numbers produced by hubbeam.optimal itself.
"""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from hubbeam import HubBeam, lab_arm, rest_to_rest, simulate, steer
from hubbeam.gramian import minimum_energy
from hubbeam.optimal import InfeasibleError, Optimal, OptimalPlan, least_scaled_peak
from hubbeam.trajectory import Problem, family_from_name

TWO = HubBeam.from_modal([2.0, 7.5], [-0.8, 0.3], hub_inertia=0.5)
ARM = HubBeam(lab_arm(), 2)


def rest(model, angle):
    x1 = np.zeros(model.n_states)
    x1[0] = angle
    return np.zeros(model.n_states), x1


def sim_final(model, plan, x0):
    return simulate(model, plan.control, x0, (plan.t0, plan.t1)).x_final


def dense(m, f, n=20001):
    t = np.linspace(m.t0, m.t1, n)
    return float(np.max(np.abs(f(t))))


# -- names and arguments -------------------------------------------------------------------------


def test_name_round_trips_exactly():
    fams = [
        Optimal(),
        Optimal(objective="torque", robust=0.1, max_residual_energy=1e-10, smooth=3),
        Optimal(max_acceleration=0.1 + 0.2, max_torque=1.0, truth_modes=12, degree=77),
        Optimal(objective="residual", robust=1 / 3, band_points=31, grid=512),
    ]
    for fam in fams:
        assert fam.name.startswith("optimal(objective=")
        back = Optimal.from_name(fam.name)
        assert back == fam
        assert family_from_name(fam.name) == fam
    assert "robust=0.1" in fams[1].name


def test_bad_arguments_name_the_parameter():
    for kwargs, word in [
        ({"objective": "fast"}, "objective"),
        ({"robust": 1.5}, "robust"),
        ({"robust": -0.1}, "robust"),
        ({"max_residual_energy": 0.0}, "max_residual_energy"),
        ({"smooth": -1}, "smooth"),
        ({"smooth": 1.5}, "smooth"),
        ({"max_torque": float("nan")}, "max_torque"),
        ({"truth_modes": 0}, "truth_modes"),
        ({"degree": 2}, "degree"),
    ]:
        with pytest.raises(ValueError, match=word):
            Optimal(**kwargs)
    with pytest.raises(ValueError, match="degree"):
        Optimal(degree=12).degree(3)  # below 4N + 6 + 2 smooth
    with pytest.raises(ValueError):
        Optimal.from_name("optimal(objective=peak,speed=3)")


def test_prepare_refuses_data_too_large_for_float64():
    """``prepare`` called directly with 1e298 rad failed inside the convex program."""
    model = HubBeam(lab_arm(), 2)
    problem = Problem(model.omega, model.b, model.state(0.0), model.state(1e298), 0.0, 2.0)
    with pytest.raises(ValueError, match=r"^x0 and x1 are too large to be steered in float64"):
        Optimal().prepare(model, problem)


def test_unprepared_family_refuses_to_evaluate():
    with pytest.raises(TypeError, match="prepare"):
        Optimal().control(None, None)
    assert Optimal().degree(10) >= 4 * 10 + 6


def test_import_hubbeam_does_not_import_cvxpy():
    code = "import sys, hubbeam, hubbeam.optimal; print('cvxpy' in sys.modules)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "False"


# -- exactness ------------------------------------------------------------------------------------


def test_rest_to_rest_is_exact_and_smooth():
    fam = Optimal(objective="peak", smooth=2, degree=40)
    m = rest_to_rest(TWO, 1.3, 2.5, trajectory=fam)
    assert isinstance(m.trajectory, OptimalPlan) and m.trajectory.name == fam.name
    x0, x1 = rest(TWO, 1.3)
    xf = sim_final(TWO, m, x0)
    assert np.linalg.norm(xf - x1) <= 1e-9 * 1.3
    # v and v' vanish at both ends (smooth=2): compare with the peak
    h = 1e-6 * m.duration
    for t in (m.t0, m.t1):
        assert abs(m.control(np.array([t]))[0]) <= 1e-9 * m.peak_control
    ends = m.control(np.array([m.t0 + h, m.t1 - h]))
    assert np.all(np.abs(ends) <= 1e-6 * m.peak_control)


def test_general_boundary_data_vibrating_start_moving_end():
    x0 = TWO.state(theta=0.2, rate=0.1, q=[0.05, -0.01], qdot=[0.0, 0.08])
    x1 = TWO.state(theta=1.0, rate=-0.2, q=[-0.02, 0.0], qdot=[0.1, 0.0])
    for fam in (Optimal(objective="energy", degree=40), Optimal(smooth=0, degree=36)):
        m = steer(TWO, x0, x1, 0.0, 3.0, trajectory=fam)
        xf = sim_final(TWO, m, x0)
        assert np.linalg.norm(xf - x1) <= 1e-9 * max(np.linalg.norm(x0), np.linalg.norm(x1))


@settings(max_examples=6, deadline=None)
@given(
    w1=st.floats(0.5, 4.0),
    ratio=st.floats(1.5, 5.0),
    b=st.lists(st.floats(0.1, 1.0), min_size=2, max_size=2),
    sign=st.sampled_from([-1.0, 1.0]),
    angle=st.floats(-3.0, 3.0).filter(lambda a: abs(a) > 0.05),
    duration=st.floats(1.0, 6.0),
    smooth=st.integers(0, 2),
    objective=st.sampled_from(["peak", "energy"]),
)
def test_property_random_models_steer_exactly(
    w1, ratio, b, sign, angle, duration, smooth, objective
):
    model = HubBeam.from_modal([w1, w1 * ratio], [sign * b[0], b[1]])
    fam = Optimal(objective=objective, smooth=smooth, degree=30 + 2 * smooth)
    m = rest_to_rest(model, angle, duration, trajectory=fam)
    x0, x1 = rest(model, angle)
    xf = sim_final(model, m, x0)
    assert np.linalg.norm(xf - x1) <= 1e-8 * abs(angle)
    for k in range(smooth):  # v^(k) = 0 at the ends, by finite differences of v
        h = 1e-4 * duration
        t = m.t0 + h * np.arange(k + 2)
        vals = m.control(t)
        assert abs(vals[0]) <= 1e-7 * m.peak_control
    # never worse than the reference member (the minimal transition): energy is exact
    ref = rest_to_rest(model, angle, duration, trajectory=None) if smooth == 0 else None
    if ref is not None and objective == "energy":
        assert m.control_energy <= ref.control_energy * (1 + 1e-6)


# -- optimality against independent references ---------------------------------------------------


def test_energy_between_gramian_and_paper():
    """The Gramian is the least int v^2 of all controls; the paper's polynomial is a member."""
    fam = Optimal(objective="energy", smooth=0, degree=60)
    m = rest_to_rest(TWO, 1.0, 3.0, trajectory=fam)
    x0, x1 = rest(TWO, 1.0)
    g = minimum_energy(TWO, x0, x1, 0.0, 3.0)
    paper = rest_to_rest(TWO, 1.0, 3.0)
    assert g.control_energy <= m.control_energy * (1 + 1e-9)
    assert m.control_energy <= paper.control_energy * (1 + 1e-6)
    assert m.control_energy <= 1.2 * g.control_energy  # degree 60 is near the optimum


def test_peak_not_worse_than_paper_and_above_rigid_bound():
    T, angle = 2.0, 1.0
    m = rest_to_rest(TWO, angle, T, trajectory=Optimal(smooth=0, degree=60))
    paper = rest_to_rest(TWO, angle, T)
    assert m.peak_control <= paper.peak_control
    # no control moves a rigid body by `angle` in T from rest to rest with less than 4 angle/T^2
    assert m.peak_control >= 4 * angle / T**2 * (1 - 1e-9)


# -- limits hold on the simulated truth ----------------------------------------------------------


def truth_state(model, truth, m):
    x0 = np.zeros(truth.n_states)
    t = np.linspace(m.t0, m.t1, 20001)
    sim = simulate(truth, m.control, x0, (m.t0, m.t1), times=t)
    return t, sim.x


def test_torque_and_root_moment_limits_hold_on_the_truth():
    truth = HubBeam(lab_arm(), 8)
    free = rest_to_rest(ARM, np.pi / 2, 2.0, trajectory=Optimal(truth_modes=8, degree=50))
    t, x = truth_state(ARM, truth, free)
    tau_free = float(np.max(np.abs(truth.torque(free.control(t), x))))
    m_free = float(np.max(np.abs(truth.root_moment(x))))
    fam = Optimal(
        objective="energy",
        max_torque=0.9 * tau_free,
        max_root_moment=0.95 * m_free,
        truth_modes=8,
        degree=50,
    )
    m = rest_to_rest(ARM, np.pi / 2, 2.0, trajectory=fam)
    t, x = truth_state(ARM, truth, m)
    assert np.max(np.abs(truth.torque(m.control(t), x))) <= 0.9 * tau_free
    assert np.max(np.abs(truth.root_moment(x))) <= 0.95 * m_free
    x0, x1 = rest(ARM, np.pi / 2)
    assert np.linalg.norm(sim_final(ARM, m, x0) - x1) <= 1e-9 * np.pi / 2


def test_tip_deflection_limit_holds_on_the_truth():
    """``max_tip_deflection`` checked on the simulated truth (only its bad arguments were
    tested): the tip of the 8-mode truth under the plan, with that truth's quasi-static
    share, stays within the limit on 20001 points, where the free plan exceeds it."""
    truth = HubBeam(lab_arm(), 8)
    free = rest_to_rest(ARM, np.pi / 2, 2.0, trajectory=Optimal(truth_modes=8, degree=50))
    t, x = truth_state(ARM, truth, free)
    tip_free = float(np.max(np.abs(truth.tip_deflection(x, free.control(t)))))
    limit = 0.9 * tip_free
    fam = Optimal(objective="energy", max_tip_deflection=limit, truth_modes=8, degree=50)
    m = rest_to_rest(ARM, np.pi / 2, 2.0, trajectory=fam)
    t, x = truth_state(ARM, truth, m)
    assert np.max(np.abs(truth.tip_deflection(x, m.control(t)))) <= limit
    assert m.peak_tip_deflection <= limit * (1 + 1e-6)


def test_acceleration_limit_holds_densely():
    least = rest_to_rest(TWO, 1.0, 3.0, trajectory=Optimal(degree=40)).peak_control
    energy = rest_to_rest(TWO, 1.0, 3.0, trajectory=Optimal(objective="energy", degree=40))
    bound = 0.5 * (least + energy.peak_control)  # between the least and the free peak
    fam = Optimal(objective="energy", max_acceleration=bound, degree=40)
    m = rest_to_rest(TWO, 1.0, 3.0, trajectory=fam)
    assert dense(m, m.control, 200001) <= bound
    assert m.control_energy >= energy.control_energy * (1 - 1e-9)


def test_infeasible_limits_raise_and_name_the_limit():
    with pytest.raises(InfeasibleError, match="max_acceleration") as err:
        rest_to_rest(TWO, 1.0, 2.0, trajectory=Optimal(max_acceleration=0.9, degree=40))
    assert err.value.limits == ("max_acceleration",)
    assert isinstance(err.value, ValueError)
    # the least peak reported is at least the rigid-body bound 4 angle / T^2 = 1
    assert err.value.least["max_acceleration"] >= 1.0 * (1 - 1e-6)
    with pytest.raises(InfeasibleError, match="max_residual_energy"):
        rest_to_rest(
            ARM,
            np.pi / 2,
            0.3,
            trajectory=Optimal(robust=0.3, max_residual_energy=1e-30, truth_modes=6, degree=40),
        )


def test_limits_need_model_data():
    model = HubBeam.from_modal([2.0, 7.5], [-0.8, 0.3])  # no hub inertia, no shapes
    with pytest.raises(ValueError, match="hub inertia"):
        rest_to_rest(model, 1.0, 2.0, trajectory=Optimal(max_torque=1.0, degree=40))
    with pytest.raises(ValueError, match="mode shapes"):
        rest_to_rest(model, 1.0, 2.0, trajectory=Optimal(objective="root_moment", degree=40))


# -- robustness -------------------------------------------------------------------------------


def test_robust_band_cuts_the_worst_residual():
    from hubbeam.sensitivity import sensitivity

    plain = rest_to_rest(ARM, np.pi / 2, 2.0, trajectory=Optimal(truth_modes=6, degree=50))
    fam = Optimal(robust=0.1, max_residual_energy=1e-8, truth_modes=6, degree=50)
    robust = rest_to_rest(ARM, np.pi / 2, 2.0, trajectory=fam)
    s_plain = sensitivity(plain, band=0.1, points=61, truth_modes=6)
    s_rob = sensitivity(robust, band=0.1, points=61, truth_modes=6)
    assert s_rob.worst_residual_energy <= 3e-8
    assert s_rob.worst_residual_energy < 1e-3 * s_plain.worst_residual_energy
    rep = robust.trajectory.report
    assert rep.band == 0.1 and rep.band_points > robust.trajectory.band_grid.size
    assert rep.worst_residual_energy <= 3e-8
    # the robust plan pays with a larger peak than the plain least-peak plan
    assert robust.peak_control >= plain.peak_control


@pytest.mark.parametrize("robust", [None, 0.1])
def test_least_residual_within_a_torque_limit(robust):
    """The residual objective with a peak limit (the solver failed on it when the reference
    member was already near-exact on the truth: its rows were scaled by that residual)."""
    from hubbeam.sensitivity import sensitivity

    band = robust or 0.0
    truth = HubBeam(lab_arm(), 4)
    plain = rest_to_rest(ARM, np.pi / 2, 2.0, trajectory=Optimal(truth_modes=4, degree=40))
    t, x = truth_state(ARM, truth, plain)
    limit = 0.9 * float(np.max(np.abs(truth.torque(plain.control(t), x))))
    fam = Optimal(objective="residual", robust=robust, max_torque=limit, truth_modes=4, degree=40)
    quiet = rest_to_rest(ARM, np.pi / 2, 2.0, trajectory=fam)
    t, x = truth_state(ARM, truth, quiet)
    assert np.max(np.abs(truth.torque(quiet.control(t), x))) <= limit
    other = Optimal(objective="torque", robust=robust, max_torque=limit, truth_modes=4, degree=40)
    loud = rest_to_rest(ARM, np.pi / 2, 2.0, trajectory=other)
    s_quiet = sensitivity(quiet, band=band, points=41, truth_modes=4)
    s_loud = sensitivity(loud, band=band, points=41, truth_modes=4)
    assert s_quiet.worst_residual_energy < 1e-3 * s_loud.worst_residual_energy
    x0, x1 = rest(ARM, np.pi / 2)
    assert np.linalg.norm(sim_final(ARM, quiet, x0) - x1) <= 1e-9 * np.pi / 2


def test_prepare_uses_the_problem_given():
    x0, x1 = rest(TWO, 0.5)
    plan = Optimal(degree=40).prepare(TWO, Problem(TWO.omega, TWO.b, x0, x1, 0.0, 2.0))
    assert plan.degree(2) == 40 and plan.s_points()[0] == 0.0 and plan.s_points()[-1] == 1.0
    m = steer(TWO, x0, x1, 0.0, 2.0, trajectory=plan)
    assert m.verification.passed


# -- damped models ------------------------------------------------------------------------------


def damped_arm(zeta, n=2, friction=(0.0, 0.0)):
    import dataclasses

    return HubBeam(dataclasses.replace(lab_arm(), damping=zeta, hub_friction=friction), n)


@pytest.mark.parametrize("zeta", [0.005, 0.05])
def test_damped_model_is_steered_exactly(zeta):
    """Rest to rest and a vibrating start on the damped model, checked by the simulator."""
    arm = damped_arm(zeta)
    m = rest_to_rest(arm, np.pi / 2, 2.0, trajectory=Optimal(truth_modes=4, degree=40))
    x0, x1 = rest(arm, np.pi / 2)
    assert np.linalg.norm(sim_final(arm, m, x0) - x1) <= 1e-9 * np.pi / 2
    assert m.verification.passed
    xa = arm.state(theta=0.1, rate=0.2, q=[0.01, -0.002], qdot=[0.05, 0.0])
    xb = arm.state(theta=1.0, rate=0.0, q=[0.0, 0.003], qdot=[-0.02, 0.0])
    for fam in (Optimal(objective="energy", truth_modes=4, degree=40), Optimal(degree=40)):
        m = steer(arm, xa, xb, 0.0, 2.0, trajectory=fam)
        err = np.linalg.norm(sim_final(arm, m, xa) - xb)
        assert err <= 1e-9 * max(np.linalg.norm(xa), np.linalg.norm(xb))


def test_damped_torque_limit_holds_on_the_damped_truth():
    """The torque with damping (2 zeta eta terms) and viscous hub friction, simulated."""
    arm = damped_arm(0.05, friction=(0.015, 0.0))
    truth = HubBeam(arm.beam, 5)
    free = rest_to_rest(arm, np.pi / 2, 2.0, trajectory=Optimal(truth_modes=5, degree=40))
    t, x = truth_state(arm, truth, free)
    limit = 0.9 * float(np.max(np.abs(truth.torque(free.control(t), x))))
    fam = Optimal(objective="energy", max_torque=limit, truth_modes=5, degree=40)
    m = rest_to_rest(arm, np.pi / 2, 2.0, trajectory=fam)
    t, x = truth_state(arm, truth, m)
    assert np.max(np.abs(truth.torque(m.control(t), x))) <= limit
    x0, x1 = rest(arm, np.pi / 2)
    assert np.linalg.norm(sim_final(arm, m, x0) - x1) <= 1e-9 * np.pi / 2


def test_damped_residual_kernel_matches_the_simulator():
    """The optimizer's residual of a member on the damped truth against the simulator's
    (hubbeam.sensitivity), for several frequency errors; and the residual optimum."""
    from hubbeam.optimal import _build_maps
    from hubbeam.sensitivity import sensitivity

    arm = damped_arm(0.05)
    plain = rest_to_rest(arm, np.pi / 2, 2.0, trajectory=Optimal(truth_modes=5, degree=40))
    x0, x1 = rest(arm, np.pi / 2)
    problem = Problem(arm.omega, arm.b, x0, x1, 0.0, 2.0, arm.zeta)
    maps = _build_maps(Optimal(truth_modes=5, degree=40), arm, problem)
    c = np.array(plain.trajectory.s_interior) - maps.s_ref
    sens = sensitivity(plain, band=0.08, points=5, truth_modes=5)
    predicted = maps.solution_residual(c, np.asarray(sens.errors))
    assert np.all(predicted > 0)
    assert np.allclose(predicted, sens.residual_energy, rtol=1e-6, atol=0)
    quiet = rest_to_rest(
        arm, np.pi / 2, 2.0, trajectory=Optimal(objective="residual", truth_modes=5, degree=40)
    )
    s_quiet = sensitivity(quiet, band=0.0, points=1, truth_modes=5)
    s_plain = sensitivity(plain, band=0.0, points=1, truth_modes=5)
    assert s_quiet.worst_residual_energy < 1e-6 * s_plain.worst_residual_energy
    assert np.linalg.norm(sim_final(arm, quiet, x0) - x1) <= 1e-9 * np.pi / 2


def test_damped_robust_band_meets_its_bound():
    from hubbeam.sensitivity import sensitivity

    arm = damped_arm(0.02)
    plain = rest_to_rest(arm, np.pi / 2, 2.0, trajectory=Optimal(truth_modes=5, degree=50))
    fam = Optimal(robust=0.1, max_residual_energy=1e-8, truth_modes=5, degree=50)
    robust = rest_to_rest(arm, np.pi / 2, 2.0, trajectory=fam)
    s_plain = sensitivity(plain, band=0.1, points=61, truth_modes=5)
    s_rob = sensitivity(robust, band=0.1, points=61, truth_modes=5)
    assert s_rob.worst_residual_energy <= 1e-8
    assert s_rob.worst_residual_energy < 1e-3 * s_plain.worst_residual_energy
    assert robust.trajectory.report.worst_residual_energy <= 1e-8


def test_fourier_with_a_decaying_complex_argument():
    """Both branches (Gauss-Legendre, integration by parts) for complex ``a`` with
    ``Im a >= 0``, against the lower incomplete gamma function (mpmath)."""
    from hubbeam.optimal import _fourier

    K = 6
    P = np.zeros((1, K + 1))
    P[0, K] = 1.0  # Bernstein points of tau^6
    for a in (3.0 + 2.0j, 40.0 + 30.0j, 900.0 + 50.0j, 1e4j, 2e3 + 1e3j):
        exact = e_poly(1j * a, K)
        got = _fourier(np.array([a]), P)[0, 0]
        assert abs(got - exact) <= 1e-12 * abs(exact)
    with pytest.raises(ValueError, match="Im a"):
        _fourier(np.array([1.0 - 1.0j]), P)


def e_poly(z, k):
    """``int_0^1 e^{z t} t^k dt = (-z)^-(k+1) gamma(k + 1, -z)`` (lower incomplete gamma)."""
    import mpmath

    with mpmath.workdps(40):
        zz = mpmath.mpc(z.real, z.imag)
        return complex(mpmath.gammainc(k + 1, 0, -zz) / (-zz) ** (k + 1))


def test_problem_without_the_models_damping_is_refused():
    arm = damped_arm(0.05)
    x0, x1 = rest(arm, 1.0)
    undamped = Problem(arm.omega, arm.b, x0, x1, 0.0, 2.0)
    with pytest.raises(ValueError, match="zeta"):
        Optimal(degree=40).prepare(arm, undamped)
    with pytest.raises(ValueError, match="zeta"):
        least_scaled_peak(Optimal(max_acceleration=1.0, degree=40), arm, undamped)


def test_acceleration_limit_holds_on_a_dense_grid():
    """A plan's acceleration peak is refined at every near maximum (numerics.peak_abs): the
    limit then holds on 100001 points (it was exceeded by 3.8e-4 when only the top sixteen
    sampled maxima were refined: found by a review session)."""
    model = HubBeam.from_modal([4.037506838339455], [-1.5763709062719347])
    angle, T, limit = -37.644669660009164, 8.224620136396634, 2.5
    m = rest_to_rest(
        model, angle, T, trajectory=Optimal(objective="energy", max_acceleration=limit)
    )
    t = np.linspace(m.t0, m.t1, 100001)
    assert np.max(np.abs(m.control(t))) <= limit
    assert np.max(np.abs(m.control(t))) <= m.peak_control * (1 + 1e-12)
    x0, x1 = rest(model, angle)
    assert np.linalg.norm(sim_final(model, m, x0) - x1) <= 1e-8 * abs(angle)


def test_infeasible_after_refinement_says_the_grid_least_is_not_dense():
    """The dense check tightened the limit below what the program can meet: the error says
    so, not only 'no plan meets 2.27 (the least is 2.267)', which contradicts itself."""
    model = HubBeam.from_modal([4.037506838339455], [-1.5763709062719347])
    fam = Optimal(objective="energy", smooth=2, max_acceleration=2.27)
    with pytest.raises(InfeasibleError, match="once checked densely") as err:
        rest_to_rest(model, -37.644669660009164, 8.224620136396634, trajectory=fam)
    assert err.value.limits == ("max_acceleration",)


def test_least_scaled_peak_does_not_depend_on_the_units_of_the_limit():
    """The problem is linear: least_scaled_peak(limit) * limit is one number (it drifted by
    25% at 1e9 and 17x at 1e12, the solver's absolute tolerance acting on a tiny value)."""
    model = HubBeam.from_modal([2.0, 7.5], [-0.8, 0.3], hub_inertia=0.5)
    x0 = np.zeros(model.n_states)
    x1 = x0.copy()
    x1[0] = 1.0
    problem = Problem(model.omega, model.b, x0, x1, 0.0, 2.0)
    for key in ("max_acceleration", "max_torque"):
        values = [
            least_scaled_peak(Optimal(**{key: lim}), model, problem) * lim
            for lim in (1.0, 1e9, 1e12)
        ]
        assert max(values) <= min(values) * (1 + 1e-6), (key, values)


def test_slow_modes_in_a_short_time_plan_at_least_peak():
    """Slow modes over a short time (w = 0.5, 1 rad/s, T = 1 s): the reference member peaks at
    1.3e6, far above amp / T^2 = 1. The program's unit of acceleration is the reference's rms
    there, so the least-peak program solves (with amp / T^2 as its unit the solver called it
    infeasible with no limit set) and lowers the peak; the plan steers exactly."""
    model = HubBeam.from_modal([0.5, 1.0], [-1.0, 1.0])
    fam = Optimal(objective="peak", smooth=0, degree=30)
    ref = rest_to_rest(model, 1.0, 1.0)
    x0, x1 = rest(model, 1.0)
    for T in (1.0, 1.5):
        m = rest_to_rest(model, 1.0, T, trajectory=fam)
        assert np.linalg.norm(sim_final(model, m, x0) - x1) <= 1e-8
        paper = ref if T == 1.0 else rest_to_rest(model, 1.0, T)
        assert m.peak_control <= 0.5 * paper.peak_control


def test_a_numerical_failure_without_limits_says_so(monkeypatch):
    """A program the solver cannot solve with no limit set: the error says that, not an
    empty list of limits."""
    import hubbeam.optimal as optimal

    monkeypatch.setattr(optimal, "_solve_program", lambda *args, **kwargs: None)
    model = HubBeam.from_modal([0.5, 1.0], [-1.0, 1.0])
    fam = Optimal(objective="peak", smooth=0, degree=30)
    with pytest.raises(InfeasibleError, match="failed numerically with no limit set") as err:
        rest_to_rest(model, 1.0, 2.0, trajectory=fam)
    assert err.value.limits == ()


@pytest.mark.parametrize(
    "name",
    [
        "robust",
        "max_residual_energy",
        "max_acceleration",
        "max_torque",
        "max_root_moment",
        "max_tip_deflection",
    ],
)
def test_integers_beyond_float64_are_refused_naming_the_option(name):
    # float(10**400) raised an OverflowError that named nothing (Beam names it already)
    with pytest.raises(ValueError, match=rf"^{name} is beyond float64's range"):
        Optimal(**{name: 10**400})
