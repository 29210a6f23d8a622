"""Regenerate the comparison table: hubbeam against the baselines engineers use today.

For the lab arm (``hubbeam.beam.lab_arm()``), a 90 degree slew in 2 s, N = 1..10, it runs
:func:`hubbeam.compare.compare` (hubbeam's flat-output plan, the minimum-energy Gramian
control, ZV and ZVD input shaping, python-control's ``flatsys.point_to_point``), measures every
method with hubbeam's independent simulator on the N-mode model and on a 60-mode truth, and
prints ratios against hubbeam's plan measured in the same run (plan time, peak |v|, int v^2).

It prints a markdown table and writes it into ``docs/compare.md`` between the markers
``<!-- bench_compare:begin -->`` and ``<!-- bench_compare:end -->``.

    python benchmarks/bench_compare.py                  # the README table (a few minutes)
    python benchmarks/bench_compare.py --n-max 3 --errors 5 --no-docs   # a quick look

Plan times are wall-clock on the machine at hand and are reported, never asserted.
"""

from __future__ import annotations

import argparse
import math
import os
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from hubbeam.beam import lab_arm
from hubbeam.compare import METHODS, compare

ROOT = Path(__file__).resolve().parent.parent
DOC = ROOT / "docs" / "compare.md"
BEGIN = "<!-- bench_compare:begin -->"
END = "<!-- bench_compare:end -->"


def _e(x: float) -> str:
    return "-" if not math.isfinite(x) else f"{x:.1e}"


def _g(x: float) -> str:
    return "-" if not math.isfinite(x) else f"{x:.3g}"


def _r(x: float, ref: float) -> str:
    if not (math.isfinite(x) and math.isfinite(ref)) or ref == 0:
        return ""
    return f" ({x / ref:.2g}x)"


def markdown(results, profile: str, truth_modes: int, errors: np.ndarray) -> str:
    """The comparison as a markdown table, ratios against hubbeam in parentheses."""
    lines = [
        f"Lab arm, 90 deg in 2 s, truth model M = {truth_modes} modes, shaping profile "
        f"`{profile}`, sensitivity over {errors.size} frequency errors in "
        f"[{100 * errors.min():+.0f}%, {100 * errors.max():+.0f}%]. "
        "Ratios in parentheses are against hubbeam's plan in the same run.",
        "",
        "| N | method | T [s] | terminal error | residual E [J] | residual tip [m] | "
        "worst E over errors [J] | peak abs(v) [rad/s^2] | int v^2 | peak torque [N m] | "
        "peak root moment [N m] | plan time [s] |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for c in results:
        ref = c.row("hubbeam") if "hubbeam" in [r.method for r in c.rows] else None
        for r in c.rows:
            if not r.ok:
                msg = r.message.replace("|", "/")
                lines.append(f"| {c.n_modes} | {r.method} | {r.status}: {msg} |" + " |" * 9)
                continue

            def rr(key, r=r, ref=ref):
                return "" if ref is None or r is ref else _r(getattr(r, key), getattr(ref, key))

            worst = max(r.sensitivity) if r.sensitivity else float("nan")
            lines.append(
                f"| {c.n_modes} | {r.method} | {r.duration:.3f} | {_e(r.terminal_error)} | "
                f"{_e(r.residual_energy)} | {_e(r.residual_tip)} | {_e(worst)} | "
                f"{_g(r.peak_control)}{rr('peak_control')} | "
                f"{_g(r.control_energy)}{rr('control_energy')} | {_g(r.peak_torque)} | "
                f"{_g(r.peak_root_moment)} | {r.plan_time:.1e}{rr('plan_time')} |"
            )
    return "\n".join(lines)


def ratio_table(results) -> str:
    """Compact: per N and baseline, plan-time, peak and energy ratios against hubbeam."""
    base = [m for m in METHODS if m != "hubbeam"]
    head = "| N | " + " | ".join(f"{m}: plan / peak / energy" for m in base) + " |"
    lines = [head, "|---|" + "---|" * len(base)]
    for c in results:
        ratios = c.ratios("hubbeam")
        cells = []
        for m in base:
            q = ratios.get(m)
            r = next((x for x in c.rows if x.method == m), None)
            if q is None or r is None or not r.ok:
                cells.append(r.status if r is not None else "-")
                continue
            cells.append(
                " / ".join(
                    "-" if not math.isfinite(q[k]) else f"{q[k]:.2g}"
                    for k in ("plan_time", "peak_control", "control_energy")
                )
            )
        lines.append(f"| {c.n_modes} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def write_doc(block: str) -> None:
    """Replace the marked section of docs/compare.md (atomically)."""
    text = DOC.read_text(encoding="utf-8") if DOC.exists() else f"{BEGIN}\n{END}\n"
    if BEGIN not in text or END not in text:
        text = text.rstrip("\n") + f"\n\n{BEGIN}\n{END}\n"
    head, rest = text.split(BEGIN, 1)
    _, tail = rest.split(END, 1)
    new = f"{head}{BEGIN}\n{block}\n{END}{tail}"
    fd, tmp = tempfile.mkstemp(dir=DOC.parent, prefix=".compare.md.", suffix=".tmp")
    with os.fdopen(fd, "w", encoding="utf-8") as f:
        f.write(new)
    os.replace(tmp, DOC)


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--n-min", type=int, default=1)
    p.add_argument("--n-max", type=int, default=10)
    p.add_argument("--truth-modes", type=int, default=60)
    p.add_argument("--errors", type=int, default=21, help="points in -10%%..+10%% (21)")
    p.add_argument("--profile", default="smooth", choices=("smooth", "bang-bang"))
    p.add_argument("--repeats", type=int, default=3, help="plan-time repeats (best of)")
    p.add_argument("--out", default=None, help="directory for JSON/CSV/figures per N")
    p.add_argument("--no-docs", action="store_true", help="do not rewrite docs/compare.md")
    args = p.parse_args(argv)

    beam = lab_arm()
    errors = np.linspace(-0.1, 0.1, args.errors)
    results = []
    start = time.perf_counter()
    for n in range(args.n_min, args.n_max + 1):
        t = time.perf_counter()
        c = compare(
            beam,
            math.pi / 2,
            2.0,
            n,
            truth_modes=args.truth_modes,
            frequency_errors=errors,
            shaping_profile=args.profile,
            timing_repeats=args.repeats,
        )
        results.append(c)
        print(c.to_table())
        print(f"(N = {n}: {time.perf_counter() - t:.1f} s)\n", flush=True)
        if args.out:
            out = Path(args.out)
            c.to_json(out / f"compare_N{n}.json")
            c.to_csv(out / f"compare_N{n}.csv")
            c.plot(out)
    table = markdown(results, args.profile, args.truth_modes, errors)
    ratios = ratio_table(results)
    cmd = "python benchmarks/bench_compare.py" + (
        f" --profile {args.profile}" if args.profile != "smooth" else ""
    )
    block = (
        f"Regenerate with `{cmd}` ({time.perf_counter() - start:.0f} s on the machine that "
        "wrote this).\n\n"
        f"{table}\n\nRatios against hubbeam (plan time / peak abs(v) / int v^2):\n\n{ratios}"
    )
    print(block)
    if not args.no_docs and args.profile == "smooth" and args.n_min == 1:
        write_doc(block)
        print(f"\nwrote {DOC}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
