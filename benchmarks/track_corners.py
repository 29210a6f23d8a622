"""Tracking corners and the export bound: the tables of docs/drive.md.

Run ``python3 benchmarks/track_corners.py`` (about a minute; ``--export`` adds the export
table; ``--truth nonlinear`` runs the corners on the consistent nonlinear torque-driven truth
of ``--nonlinear-modes`` modes, ``--truth both`` on both in the same run; ``--convergence``
measures how the nonlinear truth's figures converge with its number of modes). The lab arm,
4 modes planned for 90 deg in 2 s, tracked at 1 kHz with a 4096-count encoder and a 1% root
strain gauge noise on a 60-mode truth, in 9 corners: payload 0, 0.05, 0.1 kg (where ``Beam``
has a ``tip_mass``) x EI -10%/0/+10%. Without a tip mass, the payload rows are emulated by a
heavier hub (``m (l + d)^2`` added to ``J0``) and a softer beam (EI scaled by ``1 - 3.5 m``),
and are labelled so. Every figure comes from the truth simulation (``hubbeam.torquesim``,
or the nonlinear truth integrated between samples), with feedback and without it (the
feedforward alone, in the same run).
"""

from __future__ import annotations

import argparse
import dataclasses
import math
import time
import warnings

import numpy as np

import hubbeam as hb
from hubbeam.torquesim import simulate_torque
from hubbeam.track import Truth, track

HAS_TIP_MASS = "tip_mass" in {f.name for f in dataclasses.fields(hb.Beam)}


def emulated(payload: float, stiffness: float) -> hb.HubBeam:
    beam = hb.lab_arm()
    lt = beam.length + beam.offset
    heavier = dataclasses.replace(
        beam,
        EI=beam.EI * stiffness * (1.0 - 3.5 * payload),
        hub_inertia=beam.hub_inertia + payload * lt**2,
    )
    return hb.HubBeam(heavier, 60)


def corners(nonlinear: bool = False, modes: int = 60) -> float:
    plan = hb.rest_to_rest(hb.HubBeam(hb.lab_arm(), 4), math.pi / 2, 2.0)
    kind = "consistent nonlinear" if nonlinear else "linear"
    print(f"\n{kind} torque-driven truth, {modes} modes")
    print(
        "| payload [kg] | EI | settles (+-1 mm) after t1 | tip error after t1+0.5 s "
        "| energy after t1+0.5 s | peak torque | without feedback: tip error, energy |"
    )
    print("|---|---|---|---|---|---|---|")
    margins = None
    start = time.perf_counter()
    worst = 0.0
    for payload in (0.0, 0.05, 0.1):
        for stiffness in (0.9, 1.0, 1.1):
            if payload == 0.0 or HAS_TIP_MASS:
                truth, label = (
                    Truth(modes=modes, stiffness=stiffness, payload=payload, nonlinear=nonlinear),
                    f"{payload:g}",
                )
            else:
                truth, label = emulated(payload, stiffness), f"{payload:g} (emulated)"
            r = track(
                plan,
                truth,
                rate=1000,
                counts=4096,
                strain_noise=0.01,
                thickness=0.004,
                margins=margins is None,
            )
            margins = margins or r.margins
            worst = max(worst, r.peak_tip_error_after)
            settle = f"{r.settling_time:.3f} s" if math.isfinite(r.settling_time) else "never"
            print(
                f"| {label} | {stiffness - 1:+.0%} | {settle} | "
                f"{1e3 * r.peak_tip_error_after:.3f} mm | {r.residual_energy:.2e} J | "
                f"{r.peak_torque:.3f} N m | {1e3 * r.open_loop_peak_tip_error_after:.3g} mm, "
                f"{r.open_loop_residual_energy:.2e} J |"
            )
    print(
        f"\nnominal loop margins: gain {margins['gain_margin']:.2f}, phase "
        f"{margins['phase_margin']:.1f} deg, stability margin {margins['stability_margin']:.2f}, "
        f"closed loop stable: {margins['closed_loop_stable']}"
    )
    elapsed = time.perf_counter() - start
    print(f"worst tip error after t1+0.5 s: {1e3 * worst:.3f} mm")
    print(f"({elapsed:.1f} s for the 9 corners)")
    return elapsed


def convergence(counts: tuple[int, ...] = (4, 6, 8, 12, 16, 24, 32)) -> None:
    """The nonlinear truth's figures against its number of modes (two corners)."""
    plan = hb.rest_to_rest(hb.HubBeam(hb.lab_arm(), 4), math.pi / 2, 2.0)
    print("\nconsistent nonlinear truth against its number of modes (the linear 60-mode truth")
    print("is the baseline of the time ratio)")
    print(
        "| payload [kg] | EI | truth modes | without feedback: tip error after t1+0.5 s, "
        "energy | with feedback: tip error after t1+0.5 s | time [s] | time / linear 60 |"
    )
    print("|---|---|---|---|---|---|---|")
    for payload, stiffness in ((0.0, 1.0), (0.1, 0.9)):
        t = time.perf_counter()
        track(plan, Truth(modes=60, stiffness=stiffness, payload=payload), margins=False)
        base = time.perf_counter() - t
        for m in counts:
            t = time.perf_counter()
            r = track(
                plan,
                Truth(modes=m, stiffness=stiffness, payload=payload, nonlinear=True),
                margins=False,
                thickness=0.004,
            )
            took = time.perf_counter() - t
            print(
                f"| {payload:g} | {stiffness - 1:+.0%} | {m} | "
                f"{1e3 * r.open_loop_peak_tip_error_after:.6g} mm, "
                f"{r.open_loop_residual_energy:.6e} J | {1e3 * r.peak_tip_error_after:.6g} mm | "
                f"{took:.1f} | {took / base:.0f} |",
                flush=True,
            )


def export_bound() -> None:
    plan = hb.rest_to_rest(hb.HubBeam(hb.lab_arm(), 4), math.pi / 2, 2.0)
    truth = hb.HubBeam(hb.lab_arm(), 60)
    print(
        "\n| rate [Hz] | hold | residual energy [J] | hub angle off [rad] | hub rate off [rad/s] |"
    )
    print("|---|---|---|---|---|")
    for rate in (100, 200, 500, 1000, 2000, 5000, 10000):
        for hold in ("zoh", "linear"):
            s = plan.sample(rate, hold)
            x = simulate_torque(truth, s.torque, rate, hold=hold, extra_steps=1).x_final
            print(
                f"| {rate} | {hold} | {float(truth.elastic_energy(x)):.2e} | "
                f"{abs(x[0] - math.pi / 2):.1e} | {abs(x[1]):.1e} |"
            )


if __name__ == "__main__":
    warnings.simplefilter("ignore")
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--export", action="store_true", help="also the export bound table")
    ap.add_argument(
        "--truth",
        choices=("linear", "nonlinear", "both"),
        default="linear",
        help="the truth of the corners (default linear)",
    )
    ap.add_argument(
        "--nonlinear-modes",
        type=int,
        default=24,
        help="modes of the nonlinear truth (default 24: converged, see --convergence)",
    )
    ap.add_argument(
        "--convergence",
        action="store_true",
        help="only the nonlinear truth's convergence with its number of modes",
    )
    a = ap.parse_args()
    if a.convergence:
        convergence()
        raise SystemExit(0)
    base = corners() if a.truth in ("linear", "both") else None
    if a.truth in ("nonlinear", "both"):
        took = corners(nonlinear=True, modes=a.nonlinear_modes)
        if base:
            print(f"nonlinear / linear time: {took / base:.0f}x")
    if a.export:
        export_bound()
    np.set_printoptions()
