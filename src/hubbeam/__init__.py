"""hubbeam: exact steering of a rotating hub with an elastic beam.

An implementation of A. L. Zuev, "Control of elastic vibrations using the canonical form",
with the paper's errata corrected, extended to hundreds of modes.

The public API lives here; the modules behind it may move.
"""

from .beam import Beam, Modes, lab_arm
from .bernstein import Bernstein
from .canonical import BrunovskyForm, brunovsky
from .errors import PrecisionError, UncontrollableError
from .limits import fastest_slew
from .model import HubBeam
from .nonlinear import NonlinearMiss, nonlinear_miss, simulate_nonlinear
from .simulate import Simulation, simulate
from .spillover import Spillover, spillover
from .steer import Maneuver, Verification, rest_to_rest, steer
from .trajectory import (
    FreeMotionBlend,
    MinimalPolynomial,
    MinimalTransition,
    RobustPolynomial,
    SmoothTransition,
)

__all__ = [
    "Beam",
    "Bernstein",
    "BrunovskyForm",
    "FreeMotionBlend",
    "HubBeam",
    "Maneuver",
    "MinimalPolynomial",
    "MinimalTransition",
    "Modes",
    "NonlinearMiss",
    "PrecisionError",
    "RobustPolynomial",
    "Simulation",
    "SmoothTransition",
    "Spillover",
    "UncontrollableError",
    "Verification",
    "brunovsky",
    "fastest_slew",
    "lab_arm",
    "nonlinear_miss",
    "rest_to_rest",
    "simulate",
    "simulate_nonlinear",
    "spillover",
    "steer",
]
__version__ = "0.1.0"
