"""The ``hubbeam`` command line."""

from __future__ import annotations

import argparse
import sys

from .beam import lab_arm


def _modes(args: argparse.Namespace) -> int:
    beam = lab_arm()
    m = beam.modes(args.n)
    print(f"{'j':>4} {'B_j':>20} {'omega_j [rad/s]':>18} {'f_j [Hz]':>14} {'b_j':>14}")
    for j in range(m.n):
        print(
            f"{j + 1:>4} {m.roots[j]:>20.15f} {m.frequencies[j]:>18.6f} "
            f"{m.frequencies_hz[j]:>14.6f} {m.coupling[j]:>14.6e}"
        )
    return 0


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="hubbeam", description=__doc__)
    sub = parser.add_subparsers(dest="command", required=True)
    p = sub.add_parser("modes", help="print the modal table of a beam")
    p.add_argument("-n", type=int, default=6, help="number of modes (default 6)")
    p.set_defaults(func=_modes)
    args = parser.parse_args(argv)
    return args.func(args)


if __name__ == "__main__":
    sys.exit(main())
