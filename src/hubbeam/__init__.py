"""hubbeam: exact steering of a rotating hub with an elastic beam.

An implementation of A. L. Zuev, "Control of elastic vibrations using the canonical form",
with the paper's errata corrected (docs/theory.md section 4), extended to hundreds of modes.

The public API is this namespace: every name in ``__all__`` is importable from here, and
the modules behind it are reachable by their own names (``hubbeam.steering``,
``hubbeam.simulation``, ...). Names load on first use (PEP 562), so ``import hubbeam``
stays fast and pulls in neither scipy.integrate, scipy.special, matplotlib, python-flint
nor cvxpy until a function that needs them is called.
"""

from __future__ import annotations

import importlib
import importlib.util
import sys
import types
from importlib import metadata as _metadata
from typing import Any

try:
    __version__ = _metadata.version("hubbeam")
except _metadata.PackageNotFoundError:  # pragma: no cover - run from a source tree
    __version__ = "0+unknown"

#: Public name -> module that defines it.
_EXPORTS: dict[str, str] = {
    # beam modal data and the model (2.1)
    "Beam": "beam",
    "Modes": "beam",
    "lab_arm": "beam",
    "rotary_flexible_link": "beam",
    "HubBeam": "model",
    "load_beam": "beamfile",
    "beam_to_toml": "beamfile",
    # Theorem 1
    "BrunovskyForm": "canonical",
    "brunovsky": "canonical",
    "Bernstein": "bernstein",
    # Theorem 2: steering and its extension contract
    "Maneuver": "steer",
    "Verification": "steer",
    "rest_to_rest": "steer",
    "steer": "steer",
    "Family": "family",
    "Transition": "family",
    "FreeMotionBlend": "trajectory",
    "MinimalPolynomial": "trajectory",
    "MinimalTransition": "trajectory",
    "RobustPolynomial": "trajectory",
    "SmoothTransition": "trajectory",
    "Optimal": "optimal",
    "InfeasibleError": "optimal",
    # one result contract for every planner, one precision vocabulary
    "Plan": "plan",
    "check_plan": "plan",
    "Precision": "policy",
    # verification and analysis
    "Simulation": "simulate",
    "simulate": "simulate",
    "free_response": "simulate",
    "simulate_piecewise": "simulate",
    "piecewise_obstacle": "simulate",
    "Spillover": "spillover",
    "spillover": "spillover",
    "sensitivity": "sensitivity",
    "Sensitivity": "sensitivity",
    "NonlinearMiss": "nonlinear",
    "nonlinear_miss": "nonlinear",
    "simulate_nonlinear": "nonlinear",
    "NonlinearCheck": "nonlinear",
    "nonlinear_check": "nonlinear",
    "spinning_frequencies": "nonlinear",
    "nonlinear_steer": "nonlinear_steer",
    "fastest_slew": "limits",
    # uncertainty and design studies (module and function)
    "sweep": "sweep",
    "load_study": "study",
    # baselines
    "MinimumEnergyControl": "gramian",
    "minimum_energy": "gramian",
    "ShapedControl": "shaping",
    "shaped_rest_to_rest": "shaping",
    "zv_shaper": "shaping",
    "zvd_shaper": "shaping",
    # files
    "read_maneuver": "io",
    "read_state": "io",
    "read_trajectory": "io",
    # the drive: fixed-rate export, the torque-driven arm, feedback tracking
    "DriveSamples": "export",
    "TorqueSimulation": "torquesim",
    "simulate_torque": "torquesim",
    "track": "track",
    "Truth": "track",
    "Tracking": "track",
    "check_beam": "plausibility",
    "PlausibilityWarning": "plausibility",
    # errors
    "PrecisionError": "errors",
    "UncontrollableError": "errors",
    # where a plan's time goes
    "Timing": "steer",
}

#: Modules whose name is also a public function (``hubbeam.simulate`` is the function)
#: are reachable as attributes under these names.
_MODULE_ALIASES: dict[str, str] = {
    "simulation": "simulate",
    "steering": "steer",
    "spillover_module": "spillover",
    "sensitivity_module": "sensitivity",
    "track_module": "track",
    "sweep_module": "sweep",
}


class _Package(types.ModuleType):
    """The package object: a submodule import never replaces a public function.

    Importing a submodule binds it as an attribute of its package. Four modules share the
    name of the function they define (``simulate``, ``steer``, ``spillover``,
    ``sensitivity``); without this, ``import hubbeam.simulate`` anywhere would turn
    ``hubbeam.simulate`` from the function into the module. The module stays in
    ``sys.modules`` (``from hubbeam.simulate import simulate`` works) and under its alias
    (``hubbeam.simulation``).
    """

    def __setattr__(self, name: str, value: Any) -> None:
        if isinstance(value, types.ModuleType) and _EXPORTS.get(name) == name:
            return
        super().__setattr__(name, value)


sys.modules[__name__].__class__ = _Package

__all__ = sorted(_EXPORTS)


def __getattr__(name: str) -> Any:
    """Load a public name (or a module alias) on first access."""
    if name in _EXPORTS:
        module = importlib.import_module(f".{_EXPORTS[name]}", __name__)
        value = getattr(module, name)
        globals()[name] = value  # later accesses skip this function
        return value
    if name in _MODULE_ALIASES:
        module = importlib.import_module(f".{_MODULE_ALIASES[name]}", __name__)
        globals()[name] = module
        return module
    if name.isidentifier() and not name.startswith("_"):  # a module by its own name
        if importlib.util.find_spec(f"{__name__}.{name}") is not None:
            return importlib.import_module(f".{name}", __name__)
    raise AttributeError(f"module 'hubbeam' has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(_EXPORTS) | set(_MODULE_ALIASES))
