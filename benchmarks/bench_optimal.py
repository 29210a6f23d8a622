"""Optimal flat outputs against the paper's plan, the smooth blend, the Gramian and ZVD.

Lab arm, 90 deg in 2 s, N = 10 planned modes, a 60-mode truth, frequencies off by up to
+-10%. Every figure is measured in this run: peaks and energies from the verified plans,
residuals by :func:`hubbeam.sensitivity.sensitivity` (the independent simulator) on
``--points`` frequency errors, and the fastest slews within a 1 N m torque limit with the
torque re-checked on 100001 points of the simulated truth.

Run: ``python benchmarks/bench_optimal.py [--points 401] [--quick]``.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from hubbeam import FreeMotionBlend, HubBeam, SmoothTransition, lab_arm, rest_to_rest, simulate
from hubbeam.gramian import minimum_energy
from hubbeam.limits import fastest_slew
from hubbeam.optimal import Optimal
from hubbeam.sensitivity import sensitivity
from hubbeam.shaping import shaped_rest_to_rest

ANGLE, T, N, TRUTH, BAND = np.pi / 2, 2.0, 10, 60, 0.10


def timed(f, *args, **kwargs):
    start = time.perf_counter()
    out = f(*args, **kwargs)
    return out, time.perf_counter() - start


def zvd_fit(model):
    length = shaped_rest_to_rest(model, ANGLE, T, shaper="zvd").shaper_length
    return shaped_rest_to_rest(model, ANGLE, T - length, shaper="zvd", profile="smooth")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--points", type=int, default=401, help="frequency errors (default 401)")
    ap.add_argument("--quick", action="store_true", help="skip the fastest slews")
    args = ap.parse_args()

    model = HubBeam(lab_arm(), N)
    x1 = np.zeros(model.n_states)
    x1[0] = ANGLE
    # warm-up: imports cvxpy and Clarabel once (about 1 s), not counted in the plan times
    rest_to_rest(HubBeam(lab_arm(), 1), 0.1, 1.0, trajectory=Optimal(truth_modes=2, degree=20))

    plans = {}
    plans["optimal peak, robust 10%, E <= 1e-10"] = timed(
        rest_to_rest,
        model,
        ANGLE,
        T,
        trajectory=Optimal(objective="peak", robust=BAND, max_residual_energy=1e-10),
    )
    plans["optimal energy"] = timed(rest_to_rest, model, ANGLE, T, trajectory=Optimal("energy"))
    plans["optimal peak"] = timed(rest_to_rest, model, ANGLE, T, trajectory=Optimal())
    plans["paper (minimal polynomial)"] = timed(rest_to_rest, model, ANGLE, T)
    plans["smooth (FreeMotionBlend, spread 3)"] = timed(
        rest_to_rest, model, ANGLE, T, trajectory=FreeMotionBlend(SmoothTransition(3.0))
    )
    plans["Gramian minimum energy"] = timed(
        minimum_energy, model, np.zeros(model.n_states), x1, 0.0, T
    )
    plans["ZVD fitted into 2 s"] = timed(zvd_fit, model)

    print(f"lab arm, 90 deg in {T:g} s, N = {N}, truth {TRUTH} modes, +-{BAND:.0%} on")
    print(f"{args.points} frequency errors (simulator)\n")
    head = (
        "| plan | peak abs(v) [rad/s^2] | int v^2 | worst residual +-10% [J] | "
        "nominal residual [J] | plan time [s] |"
    )
    print(head)
    print("|---|---|---|---|---|---|")
    times = {}
    for name, (plan, seconds) in plans.items():
        s = sensitivity(plan, band=BAND, points=args.points, truth_modes=TRUTH, model=model)
        nom = sensitivity(plan, band=0.0, points=1, truth_modes=TRUTH, model=model)
        times[name] = seconds
        print(
            f"| {name} | {plan.peak_control:.3g} | {plan.control_energy:.3g} | "
            f"{s.worst_residual_energy:.2g} | {nom.residual_energy[0]:.2g} | {seconds:.3f} |"
        )
    opt = "optimal peak, robust 10%, E <= 1e-10"
    print(
        f"\nplan time of the robust peak problem (with verification): {times[opt]:.2f} s; "
        f"{times[opt] / times['paper (minimal polynomial)']:.1f}x the paper's plan, "
        f"{times[opt] / times['Gramian minimum energy']:.1f}x the Gramian"
    )
    rep = plans[opt][0].trajectory.report
    print(
        f"its own report: worst residual {rep.worst_residual_energy:.3g} J on "
        f"{rep.band_points} errors (optimizer used {plans[opt][0].trajectory.band_grid.size})"
    )
    if args.quick:
        return

    small = HubBeam(lab_arm(), 4)
    truth = HubBeam(lab_arm(), TRUTH)
    print("\nfastest 90 deg slew within |tau| <= 1 N m (lab arm, N = 4):")
    print("| family | duration [s] | nominal residual [J] | peak torque, 100001 points [N m] |")
    print("|---|---|---|---|")
    cases = {
        "optimal torque": Optimal(objective="torque"),
        "optimal torque, robust 10%, E <= 1e-8": Optimal(
            objective="torque", robust=BAND, max_residual_energy=1e-8
        ),
        "paper (minimal polynomial)": None,
    }
    for name, fam in cases.items():
        kw = {} if fam is None else {"trajectory": fam}
        m, seconds = timed(fastest_slew, small, ANGLE, max_torque=1.0, **kw)
        t = np.linspace(m.t0, m.t1, 100001)
        sim = simulate(truth, m.control, np.zeros(truth.n_states), (m.t0, m.t1), times=t)
        tau = float(np.max(np.abs(truth.torque(m.control(t), sim.x))))
        nom = sensitivity(m, band=0.0, points=1, truth_modes=TRUTH)
        print(
            f"| {name} | {m.duration:.4f} | {nom.residual_energy[0]:.2g} | {tau:.6f} |"
            f" ({seconds:.1f} s to find)"
        )


if __name__ == "__main__":
    main()
