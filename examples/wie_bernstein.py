"""The Wie-Bernstein benchmark: the fastest rest-to-rest move of two masses on a spring.

Two unit masses joined by a unit spring; a force ``u``, ``|u| <= 1``, acts on the first;
both must move a distance 1 from rest to rest (B. Wie and D. S. Bernstein, "Benchmark
problems for robust control design", 1992). The bang-bang time optimum is T* = 4.2179 s,
a lower bound for every admissible control.

In the terms of (2.1) the rigid coordinate is the mean position, so ``v = u / 2``; the
stretch of the spring is one mode of frequency ``sqrt(2)`` with coupling ``b = 2``. Thus the
model is ``HubBeam.from_modal([sqrt(2)], [2.0])``, the limit ``max_acceleration = 0.5``, and
the fastest exact polynomial plan is found by :func:`hubbeam.limits.fastest_slew` with the
optimal family (``smooth=0``: the force may jump at the ends, as the bang-bang one does).

Run: ``python examples/wie_bernstein.py``. It prints the duration found, its ratio to T*,
the peak force and the terminal error measured by the independent simulator.
"""

from __future__ import annotations

import numpy as np

from hubbeam import HubBeam, simulate
from hubbeam.limits import fastest_slew
from hubbeam.optimal import Optimal

T_STAR = 4.2179  # s, the bang-bang time optimum


def main() -> None:
    model = HubBeam.from_modal([np.sqrt(2.0)], [2.0])
    for degree in (40, 80):
        plan = fastest_slew(
            model, 1.0, max_acceleration=0.5, trajectory=Optimal(smooth=0, degree=degree)
        )
        t = np.linspace(plan.t0, plan.t1, 200001)
        force = 2.0 * plan.control(t)  # u = 2 v
        sim = simulate(model, plan.control, np.zeros(4), (plan.t0, plan.t1))
        error = float(np.linalg.norm(sim.x_final - np.array([1.0, 0.0, 0.0, 0.0])))
        print(
            f"degree {degree}: T = {plan.duration:.4f} s = {plan.duration / T_STAR:.4f} T*, "
            f"max |u| = {np.max(np.abs(force)):.6f}, terminal error {error:.1e}"
        )


if __name__ == "__main__":
    main()
