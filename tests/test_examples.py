"""The example scripts in ``examples/``, run as a user runs them (a subprocess)."""

from __future__ import annotations

import os
import re
import subprocess
import sys
from pathlib import Path

import hubbeam

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"


def run_example(name: str) -> subprocess.CompletedProcess:
    src = str(Path(hubbeam.__file__).resolve().parents[1])  # the hubbeam under test
    path = os.pathsep.join(p for p in (src, os.environ.get("PYTHONPATH", "")) if p)
    env = {**os.environ, "MPLBACKEND": "Agg", "PYTHONPATH": path}
    return subprocess.run(
        [sys.executable, str(EXAMPLES / name)],
        capture_output=True,
        text=True,
        env=env,
        timeout=300,
    )


def test_payload_slew():
    proc = run_example("payload_slew.py")
    assert proc.returncode == 0, proc.stderr
    out = proc.stdout
    bare, loaded = map(float, re.search(r"([\d.]+) rad/s bare, ([\d.]+) rad/s", out).groups())
    assert loaded < bare  # the payload lowers the first frequency
    left = [float(x) for x in re.findall(r"tip vibration left ([\d.e+-]+) m", out)]
    assert len(left) == 2
    ignores, includes = left
    assert ignores > 1e-5  # the plan for the bare arm leaves the loaded one vibrating
    assert includes < 1e-12  # the plan for the loaded arm does not


def test_wie_bernstein():
    """The documented example runs as shipped: within 1% of the bang-bang optimum T*, the
    force within its limit and the terminal state reached (an independent simulation)."""
    proc = run_example("wie_bernstein.py")
    assert proc.returncode == 0, proc.stderr
    rows = re.findall(
        r"degree (\d+): T = ([\d.]+) s = ([\d.]+) T\*, max \|u\| = ([\d.]+), terminal error (\S+)",
        proc.stdout,
    )
    assert [r[0] for r in rows] == ["40", "80"]
    for _, duration, ratio, force, error in rows:
        assert 1.0 <= float(ratio) <= 1.01
        assert abs(float(duration) / 4.2179 - float(ratio)) < 1e-4
        assert float(force) <= 1.0 + 1e-6
        assert float(error) <= 1e-9
