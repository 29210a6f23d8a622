"""The extension contract (hubbeam.family), run over every family and every transition.

In the manner of python-control's tests over its flatsys bases: each implementation is
checked against the written contract, and each plan it gives is verified by simulation.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from math import comb

import numpy as np
import pytest

from hubbeam import (
    Family,
    FreeMotionBlend,
    HubBeam,
    MinimalPolynomial,
    MinimalTransition,
    RobustPolynomial,
    SmoothTransition,
    Transition,
    lab_arm,
    simulate,
    steer,
)
from hubbeam.family import check_family, check_transition
from hubbeam.trajectory import family_from_name

MODEL = HubBeam(lab_arm(), 2)


@dataclass(frozen=True)
class CosineRamp:
    """A user's transition: the raised cosine through the interior control points."""

    name = "cosine-ramp"

    def degree(self, n_modes: int) -> int:
        return 6 * n_modes + 5

    def points(self, n_modes: int) -> np.ndarray:
        n, m = self.degree(n_modes), 2 * n_modes + 2
        c = np.zeros(n + 1)
        c[n - m + 1 :] = 1.0
        u = (np.arange(m, n - m + 1) - m + 1) / (n - 2 * m + 2)
        c[m : n - m + 1] = 0.5 - 0.5 * np.cos(np.pi * u)
        return c


TRANSITIONS = [MinimalTransition(), SmoothTransition(2.0), SmoothTransition(3.5), CosineRamp()]


def _optimal():
    from hubbeam.optimal import Optimal

    return Optimal(objective="energy")


FAMILIES = {
    "minimal-polynomial": MinimalPolynomial,
    "robust-polynomial": lambda: RobustPolynomial(2),
    "blend-minimal": lambda: FreeMotionBlend(MinimalTransition()),
    "blend-smooth": lambda: FreeMotionBlend(SmoothTransition(2.0)),
    "blend-user": lambda: FreeMotionBlend(CosineRamp()),
    "optimal": _optimal,
}
REST_ONLY = {"robust-polynomial"}


@pytest.mark.parametrize("transition", TRANSITIONS, ids=lambda t: t.name)
@pytest.mark.parametrize("n", [1, 3])
def test_transition_meets_the_contract(transition, n):
    assert isinstance(transition, Transition)
    pts = check_transition(transition, n)
    # s and its derivatives 1..2N+1 at both ends, from the Bernstein form directly:
    # s^(k)(0) = n!/(n-k)! sum_i (-1)^(k-i) C(k,i) P_i (and mirrored at 1)
    deg = pts.size - 1
    for k in range(2 * n + 2):
        scale = math.perm(deg, k)
        d0 = scale * sum((-1) ** (k - i) * comb(k, i) * pts[i] for i in range(k + 1))
        d1 = scale * sum((-1) ** i * comb(k, i) * pts[deg - i] for i in range(k + 1))
        assert d0 == 0.0 and d1 == (1.0 if k == 0 else 0.0), k


@pytest.mark.parametrize("name", sorted(FAMILIES))
def test_family_meets_the_contract_and_steers(name):
    family = FAMILIES[name]()
    check_family(family)
    assert isinstance(family, Family)
    if name != "blend-user":  # the library's own names read back (a user's class cannot)
        assert family_from_name(family.name).name == family.name
    x0 = MODEL.state()
    x1 = MODEL.state(theta=math.radians(30))
    if name not in REST_ONLY:  # a vibrating start and a moving end
        x0 = MODEL.state(q=[5e-4, -1e-4], qdot=[0.0, 2e-3])
        x1 = MODEL.state(theta=0.5, rate=0.2)
    m = steer(MODEL, x0, x1, 0.25, 2.25, trajectory=family)
    assert m.verification.passed
    sim = simulate(MODEL, m.control, x0, (0.25, 2.25), panels=4000)
    scale = max(np.linalg.norm(x0), np.linalg.norm(x1))
    assert np.linalg.norm(sim.x_final - x1) <= 1e-8 * scale


def test_an_incomplete_family_or_transition_is_named():
    class NoState:
        name = "half"

        def degree(self, n):
            return 7

        def control(self, be, problem):  # pragma: no cover - never reached
            raise AssertionError

    with pytest.raises(TypeError, match="'state', 'flat_output'"):
        steer(MODEL, MODEL.state(), MODEL.state(theta=1.0), 0.0, 2.0, trajectory=NoState())

    @dataclass(frozen=True)
    class Bad:
        name = "bad"

        def degree(self, n):
            return 4 * n + 3

        def points(self, n):
            p = np.r_[np.zeros(2 * n + 2), np.ones(2 * n + 2)]
            p[1] = 0.1
            return p

    with pytest.raises(ValueError, match="exactly 0"):
        steer(
            MODEL,
            MODEL.state(),
            MODEL.state(theta=1.0),
            0.0,
            2.0,
            trajectory=FreeMotionBlend(Bad()),
        )
