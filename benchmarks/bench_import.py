"""Start-up cost: ``import hubbeam`` and ``hubbeam --help`` against ``python -c pass``.

Each command runs in a fresh interpreter ``--repeat`` times (default 7); the minimum is
reported, with its ratio to the bare interpreter's minimum measured in the same run, and
the heavy libraries each command leaves loaded.

    python benchmarks/bench_import.py [--repeat 7]
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import time

HEAVY = ("scipy.integrate", "scipy.special", "matplotlib", "flint", "cvxpy", "scipy")

CASES = {
    "python -c pass": [sys.executable, "-c", "pass"],
    "import numpy": [sys.executable, "-c", "import numpy"],
    "import hubbeam": [sys.executable, "-c", "import hubbeam"],
    "hubbeam --help": [sys.executable, "-m", "hubbeam", "--help"],
    "import hubbeam; steer ready": [
        sys.executable,
        "-c",
        "import hubbeam; hubbeam.steer; hubbeam.HubBeam",
    ],
}


def _time(cmd: list[str], repeat: int) -> float:
    best = float("inf")
    for _ in range(repeat):
        start = time.perf_counter()
        subprocess.run(cmd, check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        best = min(best, time.perf_counter() - start)
    return best


def _loaded(code: str) -> str:
    probe = f"{code}\nimport sys\nprint(','.join(m for m in {HEAVY!r} if m in sys.modules))"
    out = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True)
    return out.stdout.strip() or "-"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=7)
    args = ap.parse_args()
    times = {name: _time(cmd, args.repeat) for name, cmd in CASES.items()}
    base = times["python -c pass"]
    print(f"{'command':<30} {'min [ms]':>9} {'x python':>9}  heavy modules loaded")
    for name, t in times.items():
        code = {
            "import hubbeam": "import hubbeam",
            "import hubbeam; steer ready": "import hubbeam; hubbeam.steer; hubbeam.HubBeam",
            "import numpy": "import numpy",
        }.get(name)
        heavy = _loaded(code) if code else ""
        print(f"{name:<30} {1e3 * t:9.1f} {t / base:9.2f}  {heavy}")


if __name__ == "__main__":
    main()
