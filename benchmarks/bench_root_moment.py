"""Root moment and tip deflection of a plan against a converged reference, and their cost.

For the default slew (lab arm, pi/2 in 2 s from rest to rest) planned with N modes, the plan's
root moment and tip deflection are compared with the control simulated on a truth model of
many modes (the independent simulator, the truth's own quasi-static share of the modes above
it): first with the quasi-static share only (``HubBeam.root_moment(x, v)``, docs/theory.md
section 12.6), then as the plan reports them (with the dynamic share, section 12.8).

The cost: ``Maneuver.root_moment`` over 1e5 points against the quasi-static route on the
same points (the plan's state and control, then ``HubBeam.root_moment(x, v)``), measured in
the same run (best of 5), as a ratio; and the one-off time to build the dynamic share.

Run: ``python benchmarks/bench_root_moment.py [--truth 200] [--check-reference]``
(``--check-reference`` also simulates a truth of twice as many modes at N = 1).
"""

from __future__ import annotations

import argparse
import math
import time

import numpy as np

from hubbeam import lab_arm
from hubbeam.model import HubBeam
from hubbeam.simulate import simulate
from hubbeam.steer import steer

T = np.linspace(0.0, 2.0, 2001)


def plan(n: int, family: str):
    m = HubBeam(lab_arm(), n)
    x1 = np.zeros(m.n_states)
    x1[0] = math.pi / 2
    kw = {}
    if family == "optimal":
        from hubbeam.optimal import Optimal

        kw["trajectory"] = Optimal()
    return m, steer(m, np.zeros(m.n_states), x1, 0.0, 2.0, **kw)


def reference(truth, man):
    ts = simulate(truth, man.control, np.zeros(truth.n_states), (0.0, 2.0), times=T)
    v = man.control(T)
    return truth.root_moment(ts.x, v), truth.tip_deflection(ts.x, v)


def best(f, repeat: int = 5) -> float:
    out = math.inf
    for _ in range(repeat):
        t = time.perf_counter()
        f()
        out = min(out, time.perf_counter() - t)
    return out


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--truth", type=int, default=200)
    ap.add_argument("--check-reference", action="store_true")
    args = ap.parse_args()
    truth = HubBeam(lab_arm(), args.truth)
    if args.check_reference:
        _, man = plan(1, "paper")
        a, at = reference(truth, man)
        b, bt = reference(HubBeam(lab_arm(), 2 * args.truth), man)
        print(
            f"reference {args.truth} vs {2 * args.truth} modes (N = 1): root moment "
            f"{np.max(np.abs(a - b)) / np.max(np.abs(b)):.1e}, tip "
            f"{np.max(np.abs(at - bt)) / np.max(np.abs(bt)):.1e} of the peak"
        )
    print(
        "family   N | moment 12.6 | with 12.8 | bound  | tip 12.6 | with 12.8 | "
        "modes (block) | build s | 1e5 pts s | quasi s | ratio"
    )
    cases = [("paper", n) for n in range(1, 9)] + [("optimal", 1), ("optimal", 2)]
    big = np.linspace(0.0, 2.0, 100_000)
    for family, n in cases:
        m, man = plan(n, family)
        ref, ref_tip = reference(truth, man)
        sc, sct = np.max(np.abs(ref)), np.max(np.abs(ref_tip))
        x, v = man.state(T), man.control(T)
        quasi = np.max(np.abs(m.root_moment(x, v) - ref)) / sc
        quasi_tip = np.max(np.abs(m.tip_deflection(x, v) - ref_tip)) / sct
        t = time.perf_counter()
        share = man.unmodelled
        build = time.perf_counter() - t
        err = np.max(np.abs(man.root_moment(T) - ref)) / sc
        tip = np.max(np.abs(man.tip_deflection(T) - ref_tip)) / sct
        bound = man.truncation_bound("root_moment") / sc
        block = "-" if share.block is None else f"{n + 1}..{n + share.block.last}"
        fast = best(lambda man=man: man.root_moment(big))
        slow = best(lambda m=m, man=man: m.root_moment(man.state(big), man.control(big)))
        print(
            f"{family:8s} {n} | {quasi:11.1e} | {err:9.1e} | {bound:6.1e} | {quasi_tip:8.1e} | "
            f"{tip:9.1e} | {share.modes_used:5d} ({block:>6s}) | {build:7.3f} | {fast:9.3f} | "
            f"{slow:7.3f} | {fast / slow:5.1f}",
            flush=True,
        )


if __name__ == "__main__":
    main()
