"""Regenerate the worked study of docs/sweep.md: its figures and its table.

Runs (or resumes) the sweep of a study file and copies its figures to docs/figures/sweep/,
then prints the Markdown table of the residual tip amplitude (50th, 95th and 99.9th
percentile) and the peak torque per plan.

Usage::

    python examples/sweep_study.py                      # examples/study_ei.toml
    python examples/sweep_study.py examples/study_payload.toml --workers 2
"""

from __future__ import annotations

import argparse
import shutil
from pathlib import Path

import hubbeam

ROOT = Path(__file__).resolve().parents[1]


def table(summary: dict) -> str:
    """The Markdown table of docs/sweep.md."""
    lines = [
        "| plan | residual tip p50 [m] | p95 [m] | p99.9 [m] | worst [m] | peak torque p50 [N m] "
        "| p99.9 [N m] |",
        "| --- | --- | --- | --- | --- | --- | --- |",
    ]
    for case in summary["cases"]:
        tip = case["metrics"]["residual_tip"]
        tau = case["metrics"]["peak_torque"]
        p, q = tip["percentiles"], tau["percentiles"]
        lines.append(
            f"| {case['plan']} | {p['50']:.2e} | {p['95']:.2e} | {p['99.9']:.2e} "
            f"| {tip['max']:.2e} | {q['50']:.3f} | {q['99.9']:.3f} |"
        )
    return "\n".join(lines)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("study", nargs="?", default=str(ROOT / "examples" / "study_ei.toml"))
    parser.add_argument("--out", default=None, help="sweep directory (default: study_<name>)")
    parser.add_argument("--workers", type=int, default=None)
    parser.add_argument("--figures", default=str(ROOT / "docs" / "figures" / "sweep"))
    args = parser.parse_args()

    study = hubbeam.load_study(args.study)
    out = Path(args.out or f"study_{study.name}")
    result = hubbeam.sweep(study, out, workers=args.workers)
    figures = Path(args.figures)
    figures.mkdir(parents=True, exist_ok=True)
    for path in result.files:
        if path.suffix == ".png":
            shutil.copyfile(path, figures / f"{study.name}_{path.name}")
    print(table(result.summary))
    for case in result.summary["cases"]:
        v = case["verification"]
        print(
            f"{case['plan']}: duration {v['duration']:.3f} s, planned in {v['plan_time']:.2f} s, "
            f"nominal residual tip {v['nominal']['residual_tip']:.2e} m"
        )
    print(
        f"{result.batches_run} batches run, {result.batches_resumed} resumed, "
        f"{result.seconds:.0f} s"
    )


if __name__ == "__main__":
    main()
