"""hubbeam: exact steering of a rotating hub with an elastic beam.

An implementation of A. L. Zuev, "Control of elastic vibrations using the canonical form",
with the paper's errata corrected, extended to hundreds of modes.
"""

from .beam import Beam, Modes, lab_arm

__all__ = ["Beam", "Modes", "lab_arm"]
__version__ = "0.1.0"
