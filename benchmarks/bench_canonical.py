"""Benchmark of the Brunovsky canonical form for the unit beam (l = 1, c = 1, d = 0.5).

For each N it prints the precision chosen by ``precision="auto"``, the three residuals of
:meth:`BrunovskyForm.residuals` (exact rationals: exactly zero), the time to build the form
and to verify it, whether the form fits in float64, the similarity residual of the form
rounded to float64, and, as a baseline measured in the same run, python-control's
``canonical_form(sys, "reachable")`` in float64: its time, the ratio of our build time to it,
and the relative error of the characteristic-polynomial coefficients it returns (or the
exception it raises). Nothing is asserted; this is a measurement.

Usage::

    python benchmarks/bench_canonical.py            # N = 1..20, then every 5 up to 100
    python benchmarks/bench_canonical.py --all      # every N = 1..100 (slow: ~10 min)
    python benchmarks/bench_canonical.py --max-n 40 --step 2
"""

from __future__ import annotations

import argparse
import math
import time
import warnings

import numpy as np
from flint import fmpq

from hubbeam import Beam
from hubbeam.canonical import Float64RangeError, brunovsky, estimate_bits
from hubbeam.errors import PrecisionError
from hubbeam.model import HubBeam

BEAM = Beam(length=1.0, EI=1.0, rho=1.0, offset=0.5)


def timed(fn, *args, **kwargs):
    t = time.perf_counter()
    out = fn(*args, **kwargs)
    return out, time.perf_counter() - t


def best_time(fn, repeat: int = 3) -> float:
    best = math.inf
    for _ in range(repeat):
        t = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t)
    return best


def _float_or_inf(x: fmpq) -> float:
    try:
        return float(x)
    except OverflowError:
        return math.inf if x > 0 else -math.inf


def float64_formulas(omega: np.ndarray, b: np.ndarray) -> np.ndarray:
    """The same corrected closed formulas (c_j, Phi) evaluated naively in float64 numpy."""
    w2 = omega**2
    with np.errstate(all="ignore"):
        c0 = 1.0 / np.prod(w2)
        diff = w2[:, None] - w2[None, :]
        np.fill_diagonal(diff, 1.0)
        ratio = w2[:, None] / diff
        np.fill_diagonal(ratio, 1.0)
        c = -c0 / (omega * b) * np.prod(ratio, axis=0)
        n = 2 * omega.size + 2
        phi = np.zeros((n, n))
        phi[0, 0] = phi[1, 1] = c0
        powers = (-w2)[None, :] ** np.arange(omega.size + 1)[:, None] * c  # (N+1, N)
        phi[0::2, 2::2] = powers
        phi[1::2, 3::2] = powers * omega
    return phi


def float64_verdict(phi: np.ndarray, exact_nonzero: int) -> str:
    """inf/nan entries, and nonzero entries lost to underflow (exact count given)."""
    bad = int(np.sum(~np.isfinite(phi)))
    lost = exact_nonzero - bad - int(np.count_nonzero(phi[np.isfinite(phi)]))
    parts = [f"{bad} inf/nan"] if bad else []
    if lost > 0:
        parts.append(f"{lost} underflow")
    return ", ".join(parts) or "finite"


def max_relative_difference(balls, exact) -> str:
    """max_j |mid(ball_j) - exact_j| / |exact_j| over the nonzero exact entries, printed."""
    from flint import arb, ctx

    from hubbeam.canonical import _exact  # the exact midpoint of a ball

    worst = fmpq(0)
    for x, y in zip(balls, exact, strict=True):
        if y != 0:
            worst = max(worst, abs(_exact(x) - y) / abs(y))
    old, ctx.prec = ctx.prec, 64
    try:
        return "0" if worst == 0 else arb(worst).str(2, radius=False)
    finally:
        ctx.prec = old


def control_baseline(model: HubBeam, charpoly: tuple[fmpq, ...]) -> tuple[float | None, str]:
    """python-control's reachable canonical form in float64: (time, verdict)."""
    try:
        import control
    except ImportError:
        return None, "python-control not installed"
    n = model.n_states
    sys = control.ss(model.A, model.B, np.eye(1, n), np.zeros((1, 1)))  # SISO: output theta
    t = time.perf_counter()
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            zsys, _ = control.canonical_form(sys, "reachable")
    except Exception as exc:
        return time.perf_counter() - t, f"raises {type(exc).__name__}: {str(exc)[:48]}"
    dt = time.perf_counter() - t
    top = -np.asarray(zsys.A)[0]  # reachable form: first row is -(a_{n-1}, ..., a_0)
    exact = np.array([_float_or_inf(x) for x in reversed(charpoly)])
    if not np.all(np.isfinite(top)):
        return dt, "non-finite coefficients"
    scale = np.maximum(np.abs(exact), 1.0)
    err = float(np.max(np.abs(top - exact) / scale))
    return dt, f"coefficient error {err:.1e}"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--all", action="store_true", help="every N = 1..max-n")
    parser.add_argument("--max-n", type=int, default=100)
    parser.add_argument("--step", type=int, default=5, help="step beyond N = 20")
    parser.add_argument(
        "--ball-n",
        type=int,
        nargs="*",
        default=[10, 40, 100],
        help="N values also built in ball arithmetic at estimate_bits(omega)",
    )
    args = parser.parse_args()
    if args.all:
        ns = list(range(1, args.max_n + 1))
    else:
        ns = list(range(1, min(20, args.max_n) + 1)) + list(
            range(20 + args.step, args.max_n + 1, args.step)
        )

    print("Brunovsky form of the unit beam (l = 1, c = 1, d = 0.5), explicit corrected formulas")
    print(
        f"{'N':>4} {'precision':>9} {'similarity':>10} {'input':>8} {'conds':>8} "
        f"{'build s':>8} {'verify s':>8} {'fits':>4} {'rounded':>8} "
        f"{'np64 s':>8} {'ratio':>6} {'np64 Phi':>14} {'ctrl s':>7} {'ratio':>6}  python-control"
    )
    first_unrepresentable = None
    first_rounded_bad = None
    for n in ns:
        model = HubBeam(BEAM, n)
        form, t_build = timed(brunovsky, model)
        if t_build < 0.05:
            t_build = best_time(lambda model=model: brunovsky(model))
        res, t_res = timed(form.residuals)
        fits = form.fits_float64()
        if not fits and first_unrepresentable is None:
            first_unrepresentable = n
        rounded = "-"
        if fits:
            try:
                rs = form.rounded_float64().residuals().similarity
                rounded = f"{rs:8.1e}"
                if rs > 1e-6 and first_rounded_bad is None:
                    first_rounded_bad = n
            except (Float64RangeError, PrecisionError) as exc:
                rounded = type(exc).__name__
        t_np = best_time(lambda model=model: float64_formulas(model.omega, model.b))
        nonzero = 2 + 2 * n * (n + 1)  # nonzero entries of the exact Phi
        np_verdict = float64_verdict(float64_formulas(model.omega, model.b), nonzero)
        t_ctrl, verdict = control_baseline(model, form.charpoly)
        ok = verdict.startswith("coefficient")
        ratio = f"{t_build / t_ctrl:6.1f}" if ok and t_ctrl else "     -"
        ctrl = f"{t_ctrl:7.4f}" if t_ctrl is not None else "      -"
        print(
            f"{n:4d} {form.precision!s:>9} {res.similarity:10.1e} {res.input:8.1e} "
            f"{res.conditions:8.1e} {t_build:8.4f} {t_res:8.3f} {'yes' if fits else 'no':>4} "
            f"{rounded:>8} {t_np:8.5f} {t_build / t_np:6.0f} {np_verdict:>14} {ctrl} {ratio}  "
            f"{verdict}",
            flush=True,
        )

    print()
    print(f"first N whose form does not fit in float64 (alpha = 1): {first_unrepresentable}")
    print(
        f"first N whose float64-rounded form has similarity residual > 1e-6: {first_rounded_bad}"
    )

    print()
    print("ball arithmetic at estimate_bits(omega), explicit and generic routes")
    print(
        f"{'N':>4} {'method':>8} {'bits':>5} {'worst residual':>14} {'build s':>8} "
        f"{'verify s':>8} {'h vs exact':>10}"
    )
    for n in args.ball_n:
        if n > args.max_n:
            continue
        model = HubBeam(BEAM, n)
        bits = estimate_bits(model.omega)
        exact = brunovsky(model, precision="exact")
        for method in ("explicit", "generic"):
            form, t_build = timed(brunovsky, model, precision=bits, method=method)
            res, t_res = timed(form.residuals)
            diff = max_relative_difference(form.h, exact.h)
            print(
                f"{n:4d} {method:>8} {form.precision!s:>5} {res.worst:14.1e} "
                f"{t_build:8.3f} {t_res:8.2f} {diff:>10}",
                flush=True,
            )

    print()
    print("generic route with precision='auto' (exact up to N = 30), agreement with explicit")
    for n in (5, 10, 20, 30):
        if n > args.max_n:
            continue
        model = HubBeam(BEAM, n)
        ge, t_gen = timed(brunovsky, model, method="generic")
        ex = brunovsky(model)
        same = ge.h == ex.h and ge.Phi == ex.Phi and ge.gamma == ex.gamma
        print(f"{n:4d} generic {ge.precision!s:>6} {t_gen:8.3f} s  identical to explicit: {same}")


if __name__ == "__main__":
    main()
