"""The lab arm with a payload: plan the slew for the arm that is really there.

A 0.1 kg body at the tip of the lab arm (``dataclasses.replace(lab_arm(), tip_mass=0.1)``,
docs/theory.md sections 10.1 and 12.1-12.3) lowers its first frequency. The 90 degree slew
in 2 s is planned with 4 modes twice: once for the bare arm (the plan ignores the payload)
and once for the loaded arm. Each control is then applied to a 60-mode truth model of the
loaded arm by the independent simulator (:func:`hubbeam.simulate`), and what is left after
the slew is printed: the amplitude of the tip vibration and the elastic energy.

Run: ``python examples/payload_slew.py``. It prints the first frequency with and without the
payload and the two residuals, and exits 0 (1 if the plan that includes the payload does not
leave less than a thousandth of the vibration the other one leaves).
"""

from __future__ import annotations

import dataclasses
import math
import sys

import numpy as np

from hubbeam import HubBeam, lab_arm, simulate, steer

ANGLE, DURATION, MODES, TRUTH_MODES = math.pi / 2, 2.0, 4, 60


def residual(truth: HubBeam, plan) -> tuple[float, float]:
    """Tip amplitude [m] and elastic energy [J] left on ``truth`` after ``plan``."""
    sim = simulate(truth, plan.control, np.zeros(truth.n_states), (plan.t0, plan.t1))
    xi, eta = sim.x_final[2::2], sim.x_final[3::2]
    amplitude = np.hypot(xi, eta) / truth.omega  # of each q_j in the free vibration after t1
    tip = float(np.abs(truth.modes.tip) @ amplitude)
    return tip, float(truth.elastic_energy(sim.x_final))


def slew(beam) -> object:
    model = HubBeam(beam, MODES)
    target = model.state(theta=ANGLE)
    return steer(model, model.state(), target, 0.0, DURATION)


def main() -> int:
    bare = lab_arm()
    loaded = dataclasses.replace(bare, tip_mass=0.1)
    w_bare, w_loaded = bare.modes(1).frequencies[0], loaded.modes(1).frequencies[0]
    print(
        f"first frequency: {w_bare:.3f} rad/s bare, {w_loaded:.3f} rad/s with 0.1 kg at the "
        f"tip ({100 * (w_loaded / w_bare - 1):+.1f}%)"
    )
    truth = HubBeam(loaded, TRUTH_MODES)
    results = {}
    for label, beam in (("ignores the payload", bare), ("includes the payload", loaded)):
        plan = slew(beam)
        tip, energy = residual(truth, plan)
        results[label] = tip
        print(
            f"plan that {label}: tip vibration left {tip:.2e} m, energy {energy:.2e} J "
            f"(on a {TRUTH_MODES}-mode truth of the loaded arm)"
        )
    ok = results["includes the payload"] < 1e-3 * results["ignores the payload"]
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
