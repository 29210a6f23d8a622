"""What the consistent nonlinear check and ``nonlinear_steer`` cost, against the plan itself.

For the lab arm (90 deg, N modes, duration T) it prints, measured in the same run: the time of
``rest_to_rest`` (the baseline), of ``Maneuver.nonlinear`` (servo and open-loop torque
simulations, the peak tip deflection) and of ``nonlinear_steer(truth="servo")``, each as a
ratio to the plan's time, with the tip vibration before and after the correction and the number
of corrections. Nothing is asserted; this is a measurement (the machine's load shows in it).

Usage::

    python benchmarks/bench_nonlinear.py                 # N = 2, 4, 6 at T = 2 s and 1 s
    python benchmarks/bench_nonlinear.py --modes 4 --time 2
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from hubbeam import HubBeam, lab_arm, nonlinear_steer, rest_to_rest


def timed(fn, *args, **kwargs):
    t = time.perf_counter()
    out = fn(*args, **kwargs)
    return out, time.perf_counter() - t


def row(n: int, duration: float) -> str:
    model = HubBeam(lab_arm(), n)
    plan, t_plan = timed(rest_to_rest, model, np.pi / 2, duration)
    check, t_check = timed(lambda: plan.nonlinear)
    fixed, t_fix = timed(nonlinear_steer, plan, "servo")
    rep = fixed.trajectory.report
    return (
        f"{n:>3} {duration:>5g} {t_plan:>9.3f} {t_check:>9.3f} {t_check / t_plan:>9.1f} "
        f"{t_fix:>9.2f} {t_fix / t_plan:>9.0f} {check.tip_vibration:>11.2e} "
        f"{rep.miss.tip_vibration:>11.2e} {rep.corrections:>5}"
    )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--modes", type=int, nargs="*", default=[2, 4, 6])
    parser.add_argument("--time", type=float, nargs="*", default=[2.0, 1.0])
    args = parser.parse_args()
    row(2, 2.0)  # warm-up: imports and caches are not the check's cost
    print(
        f"{'N':>3} {'T':>5} {'plan [s]':>9} {'check':>9} {'x plan':>9} {'steer':>9} "
        f"{'x plan':>9} {'tip before':>11} {'tip after':>11} {'corr':>5}"
    )
    for duration in args.time:
        for n in args.modes:
            print(row(n, duration), flush=True)


if __name__ == "__main__":
    main()
