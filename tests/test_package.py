"""The package root: a lazy, fast import, the API by name, one version."""

from __future__ import annotations

import importlib.metadata
import subprocess
import sys

import pytest

import hubbeam

HEAVY = ("scipy.integrate", "scipy.special", "matplotlib", "flint", "cvxpy")


def _printed(code: str) -> list[str]:
    """The words ``code`` prints, run in a fresh interpreter."""
    out = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, check=True, timeout=120
    )
    return out.stdout.split()


def _loaded_after(code: str) -> list[str]:
    return _printed(
        f"{code}\nimport sys\nprint(' '.join(m for m in {HEAVY!r} if m in sys.modules))"
    )


def test_import_loads_none_of_the_heavy_libraries():
    assert _loaded_after("import hubbeam") == []


def test_help_loads_none_of_the_heavy_libraries():
    code = "import contextlib, io\nfrom hubbeam import cli\n"
    code += "with contextlib.suppress(SystemExit), contextlib.redirect_stdout(io.StringIO()):\n"
    code += "    cli.main(['--help'])"
    assert _loaded_after(code) == []


def test_every_public_name_resolves():
    for name in hubbeam.__all__:
        if name in ("Optimal", "sensitivity", "Sensitivity"):
            pytest.importorskip("hubbeam.optimal" if name == "Optimal" else "hubbeam.sensitivity")
        assert getattr(hubbeam, name) is not None, name
    assert set(hubbeam.__all__) <= set(dir(hubbeam))
    with pytest.raises(AttributeError, match="no attribute 'nonexistent'"):
        hubbeam.nonexistent  # noqa: B018


def test_functions_are_never_shadowed_by_their_modules():
    import hubbeam.simulate
    import hubbeam.spillover
    import hubbeam.steer

    for name in ("simulate", "steer", "spillover"):
        assert callable(getattr(hubbeam, name)) and not isinstance(
            getattr(hubbeam, name), type(sys)
        ), name
    assert hubbeam.simulation.simulate is hubbeam.simulate
    assert hubbeam.steering.steer is hubbeam.steer


def test_modules_are_reachable_by_their_own_names_in_a_fresh_interpreter():
    """``hubbeam.gramian`` raised AttributeError until another name had loaded the module."""
    code = (
        "import hubbeam, types\n"
        "names = ['gramian', 'optimal', 'io', 'limits', 'shaping', 'canonical', 'numerics']\n"
        "print(all(isinstance(getattr(hubbeam, n), types.ModuleType) for n in names))\n"
        "print(callable(hubbeam.steer), callable(hubbeam.simulate))"
    )
    assert _printed(code) == ["True", "True", "True"]
    assert not hasattr(hubbeam, "beam.x") and not hasattr(hubbeam, "a.b")  # raised ImportError


def test_version_is_single_sourced():
    assert hubbeam.__version__ == importlib.metadata.version("hubbeam")
