"""Plausibility: the likely unit mistake named, before any work."""

from __future__ import annotations

import warnings

import pytest

from hubbeam import Beam, lab_arm
from hubbeam.plausibility import (
    PlausibilityError,
    PlausibilityWarning,
    check_beam,
    check_deflection,
    check_material,
)

GOOD = {"length": 1.0, "E": 69e9, "density": 2700.0, "width": 0.05, "thickness": 0.004}


def test_engineering_beams_pass():
    check_material(**GOOD)
    check_beam(lab_arm())
    check_material(length=10.0, E=200e9, density=7850.0, width=0.1, thickness=0.01)  # steel
    check_material(length=0.3, E=3e6, density=1100.0, width=0.02, thickness=0.005)  # rubber
    check_beam(Beam(length=1.0, EI=1.0, rho=1.0, hub_inertia=0.3))


@pytest.mark.parametrize(
    ("changes", "words"),
    [
        ({"E": 69.0}, "GPa"),
        ({"E": 200.0}, "GPa"),
        ({"E": 69000.0}, "MPa"),
        ({"E": 1e14}, "diamond"),
        ({"density": 2.7}, "g/cm^3"),
        ({"density": 2.7e6}, "osmium"),
        ({"width": 50.0, "thickness": 4.0}, "millimetres"),
        ({"thickness": 4.0}, "millimetres"),
        ({"width": 50.0}, "millimetres"),
        ({"length": 1000.0, "width": 50.0, "thickness": 4.0}, "millimetres"),
        ({"thickness": 0.3}, "slender"),
    ],
)
def test_material_mistakes_name_the_unit(changes, words):
    with pytest.raises(PlausibilityError, match=words.replace("^", r"\^")):
        check_material(**{**GOOD, **changes})


def test_direct_form_off_by_orders_of_magnitude():
    arm = lab_arm()
    with pytest.raises(PlausibilityError, match="orders of magnitude"):
        check_beam(Beam(length=1.0, EI=arm.EI * 1e6, rho=arm.rho, hub_inertia=0.1))  # N mm^2
    with pytest.raises(PlausibilityError, match="GPa"):
        check_beam(Beam(length=1.0, EI=arm.EI / 1e9 * 1e-6, rho=arm.rho, hub_inertia=0.1))


def test_odd_hub_inertia_warns():
    with pytest.warns(PlausibilityWarning, match="hub_inertia"):
        check_beam(Beam(length=1.0, EI=18.4, rho=0.54, hub_inertia=1e-7))


def test_large_deflection_warns():
    with pytest.warns(PlausibilityWarning, match="small-deflection"):
        check_deflection(0.2, 1.0)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        check_deflection(0.05, 1.0)


@pytest.mark.parametrize("bad", [None, "lab_arm", {"EI": 1.0, "rho": 1.0, "length": 1.0}])
def test_check_beam_needs_a_beam(bad):
    with pytest.raises(TypeError, match="beam"):
        check_beam(bad)
