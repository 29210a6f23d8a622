"""Plausibility: input the model cannot mean, caught before any work, with the likely unit
mistake named.

The model is a slender Euler-Bernoulli beam of an engineering material under small
deflections. Numbers far outside that are almost always a unit mistake (millimetres for
metres, GPa for Pa, g/cm^3 for kg/m^3), and the planner would otherwise spend minutes on a
meaningless arm or fail with an unrelated message. These checks are instantaneous:

- :func:`check_material` (``E``, ``density``, ``width``, ``thickness``, ``length``) and
  :func:`check_beam` (the beam's ``EI``, ``rho``, ``length``, ``hub_inertia``) raise
  :class:`PlausibilityError` for values no engineering material or slender section can
  have, and warn (:class:`PlausibilityWarning`) for odd but possible ones;
- :func:`check_deflection` warns when a planned or given tip deflection exceeds a tenth of
  the length (beyond small-deflection theory).

The bounds: Young's moduli from 1e5 Pa (soft elastomers) to 1.2e12 Pa (diamond); densities
from 10 kg/m^3 (foams) to 2.3e4 kg/m^3 (osmium); specific stiffness ``E / density`` from
1e2 to 3.5e8 m^2/s^2; a beam is slender when its thickness is at most a tenth of its length.
Beam files are checked when they are loaded (:func:`hubbeam.load_beam`); the command line
checks the built-in and the given beams the same way.
"""

from __future__ import annotations

import math
import warnings
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from .beam import Beam

__all__ = [
    "PlausibilityError",
    "PlausibilityWarning",
    "check_beam",
    "check_deflection",
    "check_material",
]

E_RANGE = (1e5, 1.2e12)
DENSITY_RANGE = (10.0, 2.3e4)
SPECIFIC_STIFFNESS_RANGE = (1e2, 3.5e8)
#: Thickness / length above which a beam is not slender.
SLENDER = 0.1
#: Tip deflection / length above which small-deflection theory does not hold.
SMALL_DEFLECTION = 0.1


class PlausibilityError(ValueError):
    """A value no engineering beam can have; the message names the likely unit mistake."""


class PlausibilityWarning(UserWarning):
    """A value outside what the model means, but possible."""


def _within(x: float, bounds: tuple[float, float]) -> bool:
    return bounds[0] <= x <= bounds[1]


def check_material(
    *, length: float, E: float, density: float, width: float, thickness: float
) -> None:
    """Refuse a material and section no engineering beam has (SI units expected).

    Raises
    ------
    PlausibilityError
        Naming the parameter and the likely unit mistake.
    """
    if E < E_RANGE[0]:
        hint = ""
        for unit, f in (("GPa", 1e9), ("MPa", 1e6)):
            if _within(E * f, E_RANGE):
                hint = f": did you give {unit}? E = {E:g} {unit} is {E * f:.3g} Pa"
                break
        raise PlausibilityError(
            f"E = {E:g} Pa is below any engineering material (soft elastomers start near "
            f"1e5 Pa; aluminium is 6.9e10 Pa){hint}"
        )
    if E > E_RANGE[1]:
        raise PlausibilityError(
            f"E = {E:g} Pa is above any material (diamond is about 1.2e12 Pa): give E in Pa"
        )
    if density < DENSITY_RANGE[0]:
        hint = ""
        if _within(density * 1e3, DENSITY_RANGE):
            hint = f": did you give g/cm^3? {density:g} g/cm^3 is {density * 1e3:g} kg/m^3"
        raise PlausibilityError(
            f"density = {density:g} kg/m^3 is below any engineering material (foams start "
            f"near 10 kg/m^3; aluminium is 2700){hint}"
        )
    if density > DENSITY_RANGE[1]:
        raise PlausibilityError(
            f"density = {density:g} kg/m^3 is above any material (osmium is 22600 kg/m^3): "
            "give the density in kg/m^3"
        )
    if length >= 100.0 and width >= 1.0 and thickness >= 0.1:
        raise PlausibilityError(
            f"length = {length:g} m, width = {width:g} m, thickness = {thickness:g} m: did you "
            f"give millimetres? ({length / 1e3:g} m x {width / 1e3:g} m x {thickness / 1e3:g} m)"
        )
    for name, value in (("thickness", thickness), ("width", width)):
        limit = SLENDER * length if name == "thickness" else length
        if value > limit:
            hint = (
                f": did you give millimetres? {value:g} mm is {value / 1e3:g} m"
                if value / 1e3 <= limit
                else ""
            )
            what = (
                "a beam is slender (thickness at most a tenth of the length)"
                if name == "thickness"
                else "a beam is longer than it is wide"
            )
            raise PlausibilityError(f"{name} = {value:g} m on a {length:g} m beam: {what}{hint}")


def check_beam(beam: Beam) -> None:
    """Refuse a beam whose ``EI``, ``rho`` and length no slender beam of any material has;
    warn for an odd hub inertia.

    With ``E / density`` between 1e2 and 3.5e8 m^2/s^2 for every engineering material, the
    section's radius of gyration is ``sqrt(EI / rho / (E / density))``; a slender beam of
    length ``l`` needs it below ``l / 10`` (at most ``thickness / sqrt(12)``), and any real
    section has it above a micrometre.

    Raises
    ------
    TypeError
        If ``beam`` is not a :class:`hubbeam.Beam`.
    PlausibilityError
        Naming the parameters and the likely factor.
    """
    from .beam import Beam

    if not isinstance(beam, Beam):
        raise TypeError(f"beam must be a hubbeam.Beam, got {type(beam).__name__}")
    ratio = beam.EI / beam.rho  # m^4/s^2
    smallest = math.sqrt(ratio / SPECIFIC_STIFFNESS_RANGE[1])
    largest = math.sqrt(ratio / SPECIFIC_STIFFNESS_RANGE[0])
    length = beam.length
    if smallest > SLENDER * length / math.sqrt(12.0):
        raise PlausibilityError(
            f"EI = {beam.EI:.4g} N m^2 with rho = {beam.rho:.4g} kg/m needs a section at least "
            f"{math.sqrt(12.0) * smallest:.3g} m thick even in the stiffest material, on a "
            f"{length:g} m beam: EI or rho is off by orders of magnitude (a width and "
            "thickness in millimetres make EI 1e12 times too large and rho 1e6 times; EI in "
            "N mm^2 is 1e6 times too large)"
        )
    if largest < 1e-6:
        raise PlausibilityError(
            f"EI = {beam.EI:.4g} N m^2 with rho = {beam.rho:.4g} kg/m is a section thinner "
            "than a micrometre in any material: EI or rho is off by orders of magnitude (E in "
            "GPa makes EI 1e9 times too small; rho in g/m is 1000 times too large)"
        )
    j0 = beam.hub_inertia
    if j0 is not None:
        jb = beam.rho * beam.second_moment
        if not 1e-4 <= j0 / jb <= 1e4:
            warnings.warn(
                f"hub_inertia = {j0:.4g} kg m^2 is {j0 / jb:.3g} times the beam's inertia "
                f"about the axis ({jb:.4g} kg m^2): check its units (kg m^2; 1 g cm^2 is "
                "1e-7 kg m^2)",
                PlausibilityWarning,
                stacklevel=2,
            )


def check_deflection(deflection: float, length: float, what: str = "the tip deflection") -> None:
    """Warn when ``|deflection|`` exceeds a tenth of ``length`` (small-deflection theory)."""
    if abs(deflection) > SMALL_DEFLECTION * length:
        warnings.warn(
            f"{what} reaches {abs(deflection):.3g} m, more than a tenth of the {length:g} m "
            "beam: beyond the small-deflection theory the model rests on (a faster slew than "
            "the arm can take, or a unit mistake: check lengths in m and E in Pa)",
            PlausibilityWarning,
            stacklevel=2,
        )
