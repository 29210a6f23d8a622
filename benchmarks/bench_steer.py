"""Steering benchmark: accuracy, precision, peak control and plan time, with baselines.

Run ``python3 benchmarks/bench_steer.py`` (about ten minutes; ``--quick`` for a short run).
Every terminal error printed is measured by hubbeam's independent simulator. Times are
ratios against the minimum-energy Gramian control computed in the same run (scipy
``expm`` of the Van Loan block matrix), never absolute claims.

Beam: l = 1, EI = 1, rho = 1 (so c = 1), d = 0.5; the hub rotates theta: 0 -> 1 rad.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from hubbeam import Beam, HubBeam, rest_to_rest, simulate, steer
from hubbeam.gramian import gramian_van_loan, minimum_energy

BEAM = Beam(length=1.0, EI=1.0, rho=1.0, offset=0.5)


def timed(fn, repeat: int = 1):
    best = np.inf
    out = None
    for _ in range(repeat):
        t = time.perf_counter()
        out = fn()
        best = min(best, time.perf_counter() - t)
    return out, best


def rest_table(ns, durations) -> None:
    print("\n## Rest-to-rest theta 0 -> 1 rad (minimal polynomial of degree 4N+3)\n")
    print("| N | T [s] | verified error | precision | peak abs(v) | plan time [s] |")
    print("|---|---|---|---|---|---|")
    for n in ns:
        model = HubBeam(BEAM, n)
        for T in durations:
            m, dt = timed(lambda model=model, T=T: rest_to_rest(model, 1.0, T))
            v = m.verification
            print(
                f"| {n} | {T:g} | {v.terminal_error:.1e} | {v.precision} | "
                f"{m.peak_control:.3g} | {dt:.3f} |",
                flush=True,
            )


def vibrating(model: HubBeam) -> np.ndarray:
    j = np.arange(1, model.n_modes + 1)
    return model.state(0.0, 0.0, 0.01 / j**2, 0.01 * model.omega / j**2)


def general_cases(model: HubBeam, rng: np.random.Generator):
    yield "vibrating -> rest at 1 rad", vibrating(model), model.state(1.0, 0.0)
    yield "rest -> hub moving 0.5 rad/s", model.state(0.0), model.state(1.0, 0.5)
    x0 = rng.normal(size=model.n_states) * 0.01
    x1 = rng.normal(size=model.n_states) * 0.01
    x0[:2] = rng.normal(size=2)
    x1[:2] = rng.normal(size=2)
    yield "random pair", x0, x1


def general_table(ns, T: float = 2.0, t0: float = 0.75) -> None:
    print(f"\n## General boundary data, T = {T:g} s, t0 = {t0:g} (free-motion blend)\n")
    print(
        "| N | case | verified error | precision | peak abs(v) | Gramian peak | "
        "peak ratio | Gramian error | plan time [s] |"
    )
    print("|---|---|---|---|---|---|---|---|---|")
    rng = np.random.default_rng(2026)
    worst = 0.0
    for n in ns:
        model = HubBeam(BEAM, n)
        for name, x0, x1 in general_cases(model, rng):
            m, dt = timed(lambda model=model, x0=x0, x1=x1: steer(model, x0, x1, t0, t0 + T))
            g = minimum_energy(model, x0, x1, t0, t0 + T)
            gerr = np.linalg.norm(simulate(model, g.control, x0, (t0, t0 + T)).x_final - x1)
            gerr /= max(np.linalg.norm(x0), np.linalg.norm(x1))
            ratio = m.peak_control / g.peak_control
            worst = max(worst, ratio)
            print(
                f"| {n} | {name} | {m.verification.terminal_error:.1e} | {m.precision} | "
                f"{m.peak_control:.3g} | {g.peak_control:.3g} | {ratio:.2f} | {gerr:.1e} | "
                f"{dt:.3f} |",
                flush=True,
            )
    print(f"\nworst peak ratio (hubbeam / minimum energy): {worst:.2f}")


def plan_time_ratios(ns, T: float = 2.0) -> None:
    print("\n## Plan time against the Gramian (float64, same run)\n")
    print(
        "| N | case | hubbeam plan [ms] | hubbeam plan + verification [ms] | "
        "Van Loan Gramian [ms] | ratio plan/Gramian | ratio (plan+verify)/Gramian |"
    )
    print("|---|---|---|---|---|---|---|")
    from hubbeam.precision import Float64Backend
    from hubbeam.trajectory import Problem, default_family

    for n in ns:
        model = HubBeam(BEAM, n)
        _, gram = timed(lambda model=model: gramian_van_loan(model, T), 20)  # once per N
        for name, x0, x1 in (
            ("rest-to-rest", model.state(0.0), model.state(1.0)),
            ("vibrating", vibrating(model), model.state(1.0)),
        ):
            problem = Problem(model.omega, model.b, x0, x1, 0.0, T)
            fam = default_family(problem)  # what steer uses
            be = Float64Backend(fam.degree(n))
            _, plan = timed(lambda fam=fam, be=be, problem=problem: fam.control(be, problem), 5)
            _, full = timed(
                lambda model=model, x0=x0, x1=x1: steer(
                    model, x0, x1, 0.0, T, precision="float64", rtol=0.5
                ),
                3,
            )
            print(
                f"| {n} | {name} | {plan * 1e3:.2f} | {full * 1e3:.1f} | {gram * 1e3:.2f} | "
                f"{plan / gram:.2f} | {full / gram:.2f} |",
                flush=True,
            )


def evaluation_time() -> None:
    model = HubBeam(BEAM, 20)
    t = np.linspace(0.0, 1.0, 1000)
    print("\n## Evaluating v at 1000 points, N = 20\n")
    print("| data | hubbeam [ms] | Gramian control (sum of sinusoids) [ms] | ratio |")
    print("|---|---|---|---|")
    for name, x0, x1 in (
        ("rest-to-rest", model.state(0.0), model.state(1.0)),
        ("vibrating start", vibrating(model), model.state(1.0)),
    ):
        m = steer(model, x0, x1, 0.0, 1.0)
        m.control(t)
        _, dt = timed(lambda m=m: m.control(t), 50)
        g = minimum_energy(model, x0, x1, 0.0, 1.0)
        _, dg = timed(lambda g=g: g.control(t), 50)
        print(f"| {name} | {dt * 1e3:.3f} | {dg * 1e3:.3f} | {dt / dg:.2f} |")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--quick", action="store_true", help="a few sizes only")
    parser.add_argument("--timing", action="store_true", help="only the timing tables")
    args = parser.parse_args()
    if args.timing:
        plan_time_ratios([15, 40])
    elif args.quick:
        rest_table([1, 5, 10, 20], [1.0])
        general_table([1, 5, 10])
        plan_time_ratios([15])
    else:
        rest_table([*range(1, 41), 100, 200], [1.0, 2.0, 5.0])
        general_table(list(range(1, 41)))
        plan_time_ratios([15, 40])
    evaluation_time()


if __name__ == "__main__":
    main()
