"""The mode-acceleration correction of the root moment and the tip deflection.

Reference: the plan's control simulated on a 200-mode truth model of the same beam (the
independent simulator), whose root moment is converged (its own quasi-static remainder,
with 200 modes, is below 2e-7 of the peak).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from hubbeam import Beam, lab_arm
from hubbeam.model import HubBeam
from hubbeam.simulate import simulate
from hubbeam.steer import steer

T = np.linspace(0.0, 2.0, 2001)


@pytest.fixture(scope="module")
def truth():
    return HubBeam(lab_arm(), 200)


def _default_slew(n):
    m = HubBeam(lab_arm(), n)
    x1 = np.zeros(m.n_states)
    x1[0] = math.pi / 2
    return m, steer(m, np.zeros(m.n_states), x1, 0.0, 2.0)


@pytest.mark.parametrize("n", range(1, 9))
def test_root_moment_and_tip_against_converged_reference(truth, n):
    m, man = _default_slew(n)
    ts = simulate(truth, man.control, np.zeros(truth.n_states), (0.0, 2.0), times=T)
    v = man.control(T)
    ref = truth.root_moment(ts.x, v)
    ref_tip = truth.tip_deflection(ts.x, v)
    scale = np.max(np.abs(ref))
    err = np.max(np.abs(man.root_moment(T) - ref)) / scale
    raw = np.max(np.abs(m.root_moment(man.state(T)) - ref)) / scale
    tip = np.max(np.abs(man.tip_deflection(T) - ref_tip)) / np.max(np.abs(ref_tip))
    # N = 1: the minimal polynomial's acceleration steps at both ends set the unmodelled
    # modes vibrating, a dynamic response no quasi-static correction holds (2.2e-3 measured)
    limit = 3e-3 if n == 1 else 1e-4
    assert err <= limit
    assert err < raw / 10  # the uncorrected moment is 3.5% low at N = 1, 0.58% at N = 2
    assert tip <= (1e-3 if n == 1 else 1e-6)
    peak = man.peak_root_moment
    assert abs(peak / scale - 1) <= limit


def test_static_correction_vanishes_with_many_modes():
    beam = Beam(length=1.0, EI=1.0, rho=1.0, offset=0.3, tip_mass=0.2)
    few, many = HubBeam(beam, 2), HubBeam(beam, 2000)
    assert abs(many.static_correction("root_moment")) < 1e-3 * abs(
        few.static_correction("root_moment")
    )
    assert abs(many.static_correction("tip_deflection")) < 1e-9
    assert few.truncation_bound("root_moment", 1.0, 1.0) > few.truncation_bound(
        "root_moment", 0.1, 0.1
    )


def test_root_stress():
    m, man = _default_slew(3)
    x = man.state(T)
    v = man.control(T)
    z = 0.05 * 0.004**2 / 6
    assert np.allclose(m.root_stress(x, v, section_modulus=z), m.root_moment(x, v) / z)
    with pytest.raises(ValueError, match="section_modulus"):
        m.root_stress(x, v, section_modulus=-1.0)
