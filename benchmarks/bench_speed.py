"""Speed of planning, verification and evaluation, as ratios against baselines in the same run.

Run ``python3 benchmarks/bench_speed.py`` (a few minutes; ``--quick`` for fewer sizes).
BLAS runs on one thread. Every figure is the minimum over repeats (40 for calls below 5 ms),
and every claim is a ratio of minima measured in this run:

- plans (rest-to-rest, vibrating start; verification included) against the controllability
  Gramian by Van Loan's block exponential and a solve (scipy ``expm`` then
  ``numpy.linalg.solve``, as an engineer writes it), for the same model and horizon;
- rest-to-rest plans with ``steer(verify=False)`` against the same Van Loan Gramian and the
  verified plan (what the verification costs, by difference);
- ``Maneuver.control`` at 1000 points against numpy's Chebyshev evaluation
  (``chebval``) of one series of the same degree;
- ``Maneuver.state`` at 10^5 points against numpy's ``chebval`` of the same coefficients
  in chunks of 8192 points.

Models: the unit beam (l = EI = rho = 1, d = 0.5) and the built-in lab arm
(:func:`hubbeam.lab_arm`); the hub turns by 1 rad; the vibrating start has
``q_j = 0.01/j^2`` and ``q_j' = 0.01 omega_j/j^2``.
"""

from __future__ import annotations

import os

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ[_var] = "1"

import argparse  # noqa: E402
import statistics  # noqa: E402
import time  # noqa: E402

import numpy as np  # noqa: E402
import scipy.linalg  # noqa: E402

from hubbeam import Beam, HubBeam, PrecisionError, lab_arm, rest_to_rest, steer  # noqa: E402
from hubbeam.trajectory import MinimalPolynomial, Problem  # noqa: E402

UNIT = Beam(length=1.0, EI=1.0, rho=1.0, offset=0.5)


def best(fn, repeat: int = 3) -> float:
    """Minimum wall time of ``fn()`` over ``repeat`` calls [s]."""
    return best_with_result(fn, repeat)[0]


def best_with_result(fn, repeat: int = 3):
    """Minimum wall time of ``fn()`` over ``repeat`` calls [s], and that call's result."""
    out, result = np.inf, None
    for _ in range(repeat):
        t = time.perf_counter()
        r = fn()
        dt = time.perf_counter() - t
        if dt < out:
            out, result = dt, r
    return out, result


def van_loan(model: HubBeam, x0: np.ndarray, x1: np.ndarray, T: float) -> np.ndarray:
    """Minimum-energy multiplier: Gramian by ``expm`` of the Van Loan block, then a solve."""
    a, b = model.A, model.b_vector
    n = a.shape[0]
    m = np.zeros((2 * n, 2 * n))
    m[:n, :n] = -a
    m[:n, n:] = np.outer(b, b)
    m[n:, n:] = a.T
    e = scipy.linalg.expm(m * T)
    f = e[n:, n:]
    w = f.T @ e[:n, n:]
    return np.linalg.solve(w, x1 - f.T @ x0)


def vibrating(model: HubBeam) -> np.ndarray:
    j = np.arange(1, model.n_modes + 1)
    return model.state(0.0, 0.0, 0.01 / j**2, 0.01 * model.omega / j**2)


def repeats(seconds: float) -> int:
    """Repeats for a call of about ``seconds``: many for sub-millisecond calls, whose minimum
    over a few runs still carries the machine's scheduling noise."""
    if seconds < 0.005:
        return 40
    return 5 if seconds < 0.05 else (3 if seconds < 1.0 else 1)


def plan_row(model, x0, x1, T, **kw):
    """(hubbeam seconds, Van Loan seconds, maneuver or the error's text)."""
    try:
        m = steer(model, x0, x1, 0.0, T, **kw)
    except PrecisionError as exc:
        return np.nan, np.nan, str(exc).split(";")[0]
    t_h, m = best_with_result(lambda: steer(model, x0, x1, 0.0, T, **kw), repeats(m.plan_time))
    t_v = best(lambda: van_loan(model, x0, x1, T), 40)
    return t_h, t_v, m


def split(m) -> str:
    """``synthesis / verification`` [ms] of the fastest run (``Maneuver.timing``)."""
    tm = getattr(m, "timing", None)
    if tm is None:
        return "-"
    return f"{tm.synthesis * 1e3:.1f} / {tm.verification * 1e3:.1f}"


def summary(name: str, ratios: list[float]) -> None:
    r = [x for x in ratios if np.isfinite(x)]
    if r:
        print(
            f"\n{name}: ratio to Van Loan min {min(r):.2f}x, median {statistics.median(r):.2f}x, "
            f"max {max(r):.2f}x over {len(r)} plans\n",
            flush=True,
        )


def rest_rows(ns, T: float = 1.0) -> None:
    print(f"\n## Rest-to-rest, plan including verification (unit beam, T = {T:g} s)\n")
    print(
        "| N | hubbeam [ms] | synthesis / verification [ms] | Van Loan [ms] | ratio | precision |"
    )
    print("|---|---|---|---|---|---|")
    ratios = []
    for n in ns:
        model = HubBeam(UNIT, n)
        x0, x1 = model.state(0.0), model.state(1.0)
        t_h, t_v, m = plan_row(model, x0, x1, T)
        ratios.append(t_h / t_v)
        prec = m.precision if hasattr(m, "precision") else m
        print(
            f"| {n} | {t_h * 1e3:.2f} | {split(m)} | {t_v * 1e3:.2f} | {t_h / t_v:.2f} | {prec} |",
            flush=True,
        )
    summary("rest-to-rest", ratios)


def vibrating_rows(ns) -> None:
    print("\n## Vibrating start to rest at 1 rad, plan including verification\n")
    print(
        "| beam | T [s] | N | hubbeam [ms] | synthesis / verification [ms] | Van Loan [ms] | "
        "ratio | verified error | precision |"
    )
    print("|---|---|---|---|---|---|---|---|---|")
    ratios = []
    for beam_name, beam in (("unit", UNIT), ("lab arm", lab_arm())):
        for T in (1.0, 2.0):
            for n in ns:
                model = HubBeam(beam, n)
                x0, x1 = vibrating(model), model.state(1.0)
                t_h, t_v, m = plan_row(model, x0, x1, T)
                if isinstance(m, str):
                    print(f"| {beam_name} | {T:g} | {n} | refused: {m} | | | | | |", flush=True)
                    continue
                ratios.append(t_h / t_v)
                v = m.verification
                print(
                    f"| {beam_name} | {T:g} | {n} | {t_h * 1e3:.1f} | {split(m)} | "
                    f"{t_v * 1e3:.2f} | {t_h / t_v:.1f} | {v.terminal_error:.1e} | "
                    f"{v.precision} |",
                    flush=True,
                )
    summary("vibrating start", ratios)


def synthesis_rows(ns, T: float = 1.0) -> None:
    from hubbeam.steer import _in_backend

    print("\n## Rest-to-rest, synthesis alone (float64 control series)\n")
    print("| N | synthesis [ms] | Van Loan [ms] | ratio |")
    print("|---|---|---|---|")
    for n in ns:
        model = HubBeam(UNIT, n)
        x0, x1 = model.state(0.0), model.state(1.0)
        problem = Problem(model.omega, model.b, x0, x1, 0.0, T)
        fam = MinimalPolynomial()
        t_s = best(lambda f=fam, p=problem: _in_backend("float64", f, p, "control"), 40)
        t_v = best(lambda m=model, a=x0, b=x1: van_loan(m, a, b, T), 40)
        print(f"| {n} | {t_s * 1e3:.2f} | {t_v * 1e3:.2f} | {t_s / t_v:.2f} |", flush=True)


def unverified_rows(ns, T: float = 1.0) -> None:
    """``steer(verify=False)``: the whole call without the simulation (what the verification
    and everything around synthesis cost, by difference with the rows above)."""
    print(f"\n## Rest-to-rest, steer(verify=False) (unit beam, T = {T:g} s)\n")
    print("| N | hubbeam, verify=False [ms] | verify=True [ms] | Van Loan [ms] | ratio |")
    print("|---|---|---|---|---|")
    for n in ns:
        model = HubBeam(UNIT, n)
        x0, x1 = model.state(0.0), model.state(1.0)
        t_q = best(lambda m=model, a=x0, b=x1: steer(m, a, b, 0.0, T, verify=False), 40)
        t_h = best(lambda m=model, a=x0, b=x1: steer(m, a, b, 0.0, T), 40)
        t_v = best(lambda m=model, a=x0, b=x1: van_loan(m, a, b, T), 40)
        print(
            f"| {n} | {t_q * 1e3:.2f} | {t_h * 1e3:.2f} | {t_v * 1e3:.2f} | {t_q / t_v:.2f} |",
            flush=True,
        )


def multiprecision_row(n: int = 40, T: float = 2.0, bits: int = 896) -> None:
    print(f"\n## Multiprecision, vibrating start, N = {n}, unit beam, T = {T:g} s, arb{bits}\n")
    model = HubBeam(UNIT, n)
    x0, x1 = vibrating(model), model.state(1.0)
    t_h, t_v, m = plan_row(model, x0, x1, T, precision=bits)
    if isinstance(m, str):
        print(f"refused: {m}")
        return
    print(
        f"plan {t_h:.3f} s (synthesis / verification [ms] {split(m)}), Van Loan "
        f"{t_v * 1e3:.2f} ms, ratio {t_h / t_v:.0f}x, verified error "
        f"{m.verification.terminal_error:.1e}\n",
        flush=True,
    )


def control_row(n: int = 20, T: float = 2.0, points: int = 1000) -> None:
    model = HubBeam(UNIT, n)
    m = steer(model, vibrating(model), model.state(1.0), 0.0, T)
    t = np.linspace(0.0, T, points)
    m.control(t)  # coefficients cached once per plan
    coef = m._control.rigid[:, 0]
    x = np.linspace(-1.0, 1.0, points)
    t_c = best(lambda: m.control(t), 20)
    t_n = best(lambda: np.polynomial.chebyshev.chebval(x, coef), 20)
    print(
        f"\n## Maneuver.control at {points} points, N = {n}, vibrating start (degree "
        f"{coef.size - 1}, {n} oscillating parts)\n\ncontrol {t_c * 1e3:.3f} ms, numpy chebval of "
        f"the same degree {t_n * 1e3:.3f} ms, ratio {t_c / t_n:.2f}x\n",
        flush=True,
    )


def state_row(n: int = 20, T: float = 1.0, points: int = 100_000) -> None:
    model = HubBeam(UNIT, n)
    m = rest_to_rest(model, 1.0, T)
    t = np.linspace(0.0, T, points)
    m.state(t[:10])  # the state series is formed once per plan
    series = m._state_series[0]
    coef = series.rigid
    x = 2.0 * t / T - 1.0

    def numpy_chunked():
        out = np.empty((coef.shape[1], points))
        for a in range(0, points, 8192):
            out[:, a : a + 8192] = np.polynomial.chebyshev.chebval(x[a : a + 8192], coef)
        return out

    t_s = best(lambda: m.state(t), 3)
    t_n = best(numpy_chunked, 3)
    print(
        f"\n## Maneuver.state at {points} points, N = {n}, rest-to-rest ({coef.shape[1]} series "
        f"of degree {coef.shape[0] - 1})\n\nstate {t_s * 1e3:.1f} ms, chunked numpy chebval "
        f"{t_n * 1e3:.1f} ms, ratio {t_s / t_n:.2f}x\n",
        flush=True,
    )


def large_row(n: int = 200, T: float = 1.0) -> None:
    model = HubBeam(UNIT, n)
    x0, x1 = model.state(0.0), model.state(1.0)
    t0 = time.perf_counter()
    m = steer(model, x0, x1, 0.0, T, budget=None)
    t_h = time.perf_counter() - t0
    t_v = best(lambda: van_loan(model, x0, x1, T), 3)
    print(
        f"\n## Rest-to-rest, N = {n}, T = {T:g} s\n\nplan {t_h:.2f} s (synthesis / verification "
        f"[ms] {split(m)}, {m.precision}), Van Loan {t_v:.3f} s, ratio {t_h / t_v:.1f}x\n",
        flush=True,
    )


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="fewer sizes, no N = 200 row")
    args = ap.parse_args()
    rest_ns = [1, 5, 10, 20, 30, 40] if args.quick else list(range(1, 41))
    vib_ns = [1, 5, 10, 20, 40] if args.quick else [1, 2, 3, 5, 8, 10, 12, 15, 20, 25, 30, 40]
    rest_rows(rest_ns)
    vibrating_rows(vib_ns)
    synthesis_rows([1, 5, 10, 20, 40])
    unverified_rows([1, 5, 10, 20])
    multiprecision_row()
    control_row()
    state_row()
    if not args.quick:
        large_row()


if __name__ == "__main__":
    main()
