"""Pareto front: peak hub torque against the worst residual over +-10% (lab arm, 90 deg, 2 s).

Each point of the front is ``Optimal(objective="torque", robust=0.10, max_residual_energy=E)``
for one bound ``E`` (1e-4 to 1e-10 J; at 1e-12 J Clarabel fails on this scaling, see
docs/optimal.md); the Gramian, ZV and ZVD (fitted into the same 2 s), the paper's
minimal polynomial and the smooth blend are drawn as single points. Every number is measured
by the independent simulator on a 60-mode truth: the torque on 20001 points of the simulated
trajectory, the residual by :func:`hubbeam.sensitivity.sensitivity`.

Writes ``docs/figures/pareto.png`` and prints the table behind it.
Run: ``python benchmarks/pareto.py [--points 101]``.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from hubbeam import FreeMotionBlend, HubBeam, SmoothTransition, lab_arm, rest_to_rest, simulate
from hubbeam.gramian import minimum_energy
from hubbeam.optimal import Optimal
from hubbeam.sensitivity import sensitivity
from hubbeam.shaping import shaped_rest_to_rest

ANGLE, T, N, TRUTH, BAND = np.pi / 2, 2.0, 10, 60, 0.10
OUT = Path(__file__).resolve().parent.parent / "docs" / "figures" / "pareto.png"


def shaped(model, kind):
    length = shaped_rest_to_rest(model, ANGLE, T, shaper=kind).shaper_length
    return shaped_rest_to_rest(model, ANGLE, T - length, shaper=kind, profile="smooth")


def peak_torque(plan, truth) -> float:
    t = np.linspace(plan.t0, plan.t1, 20001)
    brk = getattr(plan, "breakpoints", None)
    if brk is not None:
        brk = brk[(brk > plan.t0) & (brk < plan.t1)]
        brk = brk[~np.isin(brk, t)] if brk.size else None
    sim = simulate(
        truth, plan.control, np.zeros(truth.n_states), (plan.t0, plan.t1), times=t, breakpoints=brk
    )
    return float(np.max(np.abs(truth.torque(plan.control(t), sim.x))))


def main() -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--points", type=int, default=101, help="frequency errors (default 101)")
    args = ap.parse_args()
    model = HubBeam(lab_arm(), N)
    truth = HubBeam(lab_arm(), TRUTH)
    x1 = np.zeros(model.n_states)
    x1[0] = ANGLE

    def measure(plan):
        s = sensitivity(plan, band=BAND, points=args.points, truth_modes=TRUTH, model=model)
        return peak_torque(plan, truth), s.worst_residual_energy

    front = []
    print("| plan | peak torque [N m] | worst residual +-10% [J] |")
    print("|---|---|---|")
    for bound in (1e-4, 1e-6, 1e-8, 1e-10):
        fam = Optimal(objective="torque", robust=BAND, max_residual_energy=bound)
        tau, res = measure(rest_to_rest(model, ANGLE, T, trajectory=fam))
        front.append((tau, res))
        print(f"| optimal torque, E <= {bound:g} | {tau:.4g} | {res:.3g} |")
    tau0, res0 = measure(rest_to_rest(model, ANGLE, T, trajectory=Optimal(objective="torque")))
    front.insert(0, (tau0, res0))
    print(f"| optimal torque, no band | {tau0:.4g} | {res0:.3g} |")
    others = {
        "paper": rest_to_rest(model, ANGLE, T),
        "smooth": rest_to_rest(model, ANGLE, T, trajectory=FreeMotionBlend(SmoothTransition(3.0))),
        "Gramian": minimum_energy(model, np.zeros(model.n_states), x1, 0.0, T),
        "ZV": shaped(model, "zv"),
        "ZVD": shaped(model, "zvd"),
    }
    points = {}
    for name, plan in others.items():
        points[name] = measure(plan)
        print(f"| {name} | {points[name][0]:.4g} | {points[name][1]:.3g} |")

    fig, ax = plt.subplots(figsize=(6.4, 4.4))
    f = np.array(front)
    ax.plot(f[:, 1], f[:, 0], "o-", color="C0", label="hubbeam optimal (torque, robust 10%)")
    for (name, (tau, res)), mk in zip(points.items(), "sD^vP", strict=True):
        ax.plot(res, tau, mk, ms=8, label=name)
    ax.set_xscale("log")
    ax.set_xlabel("worst residual energy over +-10% frequency error [J]")
    ax.set_ylabel("peak hub torque [N m]")
    ax.set_title("lab arm, 90 deg in 2 s, N = 10, 60-mode truth")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    OUT.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(OUT, dpi=120)
    print(f"\nwrote {OUT}")


if __name__ == "__main__":
    main()
