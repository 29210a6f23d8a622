"""The ``hubbeam`` command line: plan, verify and plot maneuvers of a flexible arm.

Commands
--------
``hubbeam slew``   rest-to-rest slew of the hub (default: the lab arm, 90 degrees in 2 s)
``hubbeam steer``  steer between two states given as JSON files
``hubbeam modes``  the modal table of a beam
``hubbeam compare`` hubbeam's plan against other methods (:mod:`hubbeam.compare`)
``hubbeam export`` a maneuver.json at a fixed rate for a drive (:mod:`hubbeam.export`)
``hubbeam track``  a slew under feedback on a truth that differs (:mod:`hubbeam.track`)
``hubbeam sweep``  a plan against thousands of perturbed arms, on Dask (:mod:`hubbeam.sweep`)

Exit codes: 0 success, 1 the requested accuracy was not reached, 2 bad usage or input,
130 interrupted (SIGINT, Ctrl-C), 143 terminated (SIGTERM). An interrupted or terminated
run leaves no partial output and an earlier output as it was.
"""

from __future__ import annotations

import argparse
import functools
import importlib.util
import math
import signal
import sys
import threading
import time
from collections.abc import Callable, Iterator, Sequence
from contextlib import contextmanager
from pathlib import Path
from typing import Any, TextIO

import numpy as np

from . import __version__
from . import _validate as val
from .beam import Beam, lab_arm
from .beamfile import BeamFileError, beam_to_toml, load_beam
from .errors import PrecisionError
from .io import (
    CHECKSUMS,
    TRACK_SCHEMA,
    InputFileError,
    OutputExistsError,
    atomic_write_text,
    check_output_directory,
    check_parents,
    maneuver_document,
    nonlinear_document,
    output_directory,
    read_state,
    sample_maneuver,
    spillover_truth_modes,
    write_json,
    write_trajectory,
)
from .model import HubBeam
from .steer import DEFAULT_BUDGET
from .trajectory import FreeMotionBlend, MinimalPolynomial, RobustPolynomial, SmoothTransition

__all__ = ["add_compare_parser", "build_parser", "main", "run_compare"]

#: Figures written by ``slew`` and ``steer`` (key in ``maneuver.json`` -> file name).
FIGURES = {
    "hub": "hub.png",
    "control": "control.png",
    "tip": "tip.png",
    "shapes": "shapes.png",
}
ANIMATION = "beam.gif"
SNAPSHOTS = 9
ANIMATION_FRAMES = 60


class UsageError(ValueError):
    """Bad command-line input found after parsing (exit code 2)."""


# -- progress -----------------------------------------------------------------------------


class Progress:
    """A one-line progress bar on a terminal; silent when ``stream`` is not a TTY.

    Parameters
    ----------
    stream : file
        Where to draw (stderr).
    enabled : bool, optional
        Default: ``stream.isatty()``.
    """

    width = 28

    def __init__(self, stream: TextIO, enabled: bool | None = None) -> None:
        self.stream = stream
        self.enabled = _isatty(stream) if enabled is None else enabled
        self._shown = False

    def __call__(self, fraction: float, label: str) -> None:
        """Show ``label`` with the bar filled to ``fraction`` (0..1); ``fraction >= 1`` means
        done and erases the bar, so that whatever is printed next starts on a clean line.

        Each stage is also where a signal whose exception was lost stops the run
        (:func:`raise_if_signalled`)."""
        raise_if_signalled()
        if not self.enabled:
            return
        if fraction >= 1.0:
            self.clear()
            return
        f = max(fraction, 0.0)
        n = round(f * self.width)
        bar = "#" * n + "-" * (self.width - n)
        self.stream.write(f"\r[{bar}] {100 * f:3.0f}% {label:<40.40}")
        self.stream.flush()
        self._shown = True

    def run(self, fraction: float, label: str, fn: Callable[..., Any], *args: Any) -> Any:
        """Call ``fn(*args)`` while the bar shows ``label`` and the elapsed seconds.

        For long single calls (planning at high precision) that report no progress of their
        own; on a pipe this is just ``fn(*args)``.
        """
        if not self.enabled:
            return fn(*args)
        self(fraction, label)
        stop = threading.Event()
        start = time.monotonic()

        def tick() -> None:
            while not stop.wait(0.25):
                self(fraction, f"{label} {time.monotonic() - start:.0f} s")

        thread = threading.Thread(target=tick, daemon=True)
        thread.start()
        try:
            return fn(*args)
        finally:
            stop.set()
            thread.join()

    def clear(self) -> None:
        """Erase the bar (before printing the summary or an error)."""
        if self.enabled and self._shown:
            self.stream.write("\r" + " " * (self.width + 48) + "\r")
            self.stream.flush()
            self._shown = False


def _isatty(stream: TextIO) -> bool:
    try:
        return bool(stream.isatty())
    except (AttributeError, ValueError):
        return False


# -- argument types -----------------------------------------------------------------------


def _finite(text: str) -> float:
    try:
        x = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a number: {text!r}") from None
    if not math.isfinite(x):
        raise argparse.ArgumentTypeError(f"must be finite, got {text!r}")
    return x


def _percent(text: str) -> float:
    x = _finite(text)
    if not 0.0 <= x < 100.0:
        raise argparse.ArgumentTypeError(f"must be a percentage in [0, 100), got {text!r}")
    return x


def _smooth_order(text: str) -> int:
    n = _count(text) if text.strip() not in ("0", "+0") else 0
    if n > 16:
        raise argparse.ArgumentTypeError(f"must be at most 16, got {text!r}")
    return n


def _count(text: str) -> int:
    try:
        n = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not an integer: {text!r}") from None
    if n < 1:
        raise argparse.ArgumentTypeError(f"must be at least 1, got {text!r}")
    return n


def _rtol(text: str) -> float:
    x = _finite(text)
    if not 0.0 < x < 1.0:
        raise argparse.ArgumentTypeError(f"must lie in (0, 1), got {text!r}")
    return x


#: ``--trajectory`` choices and the flat-output families they select.
TRAJECTORIES = {
    "auto": lambda: None,
    "paper": lambda: MinimalPolynomial(),
    "smooth": lambda: FreeMotionBlend(SmoothTransition(3.0)),
    "robust": lambda: RobustPolynomial(2),
    "optimal": lambda: None,  # built from --objective, --robust, --max-residual, --smooth
}
#: Default of ``slew --trajectory``: the optimal member of the family (least peak torque,
#: the worst residual over ``--robust`` reported), for slews of at most
#: :data:`OPTIMAL_MAX_PERIODS` periods of the first mode; longer slews (quasi-static: every
#: family's peaks approach the rigid body's) and searches within limits use the paper's
#: polynomial, which costs far less there (measured: a 300 s slew of the lab arm runs
#: 1 min against 5.5 min), and ``--nonlinear`` (which corrects the paper's plan) use the
#: paper's polynomial. ``steer``'s default is ``auto``.
DEFAULT_TRAJECTORY = "optimal"
OPTIMAL_MAX_PERIODS = 50.0
#: Default of ``slew --robust`` [percent] where the optimal family is the default (0, no
#: band, otherwise and for ``steer``).
DEFAULT_ROBUST = 10.0


def _resolve_defaults(args: argparse.Namespace, model: HubBeam, duration: float | None) -> None:
    """Fill ``--trajectory`` and ``--robust`` when not given (see :data:`DEFAULT_TRAJECTORY`)."""
    # nonlinear_steer corrects the paper's plan (the blend it raises): never optimal there
    short = (
        args.command == "slew"
        and not getattr(args, "nonlinear", False)
        and duration is not None
        and duration * float(model.omega[0]) / (2 * math.pi) <= OPTIMAL_MAX_PERIODS
    )
    if args.trajectory is None:
        args.trajectory = (
            DEFAULT_TRAJECTORY if short else ("paper" if args.command == "slew" else "auto")
        )
    if args.robust is None:
        args.robust = DEFAULT_ROBUST if short else 0.0


#: ``--objective`` choices (hubbeam.optimal.OBJECTIVES) and the default.
OBJECTIVES = ("peak", "energy", "torque", "root_moment", "residual")
DEFAULT_OBJECTIVE = "torque"


#: Frequency errors on which the summary's worst residual is simulated (denser than the
#: optimal family's own band grid, as the figure must come from a denser check).
SENSITIVITY_POINTS = 61


def _band(args: argparse.Namespace) -> float:
    """The frequency-error band of ``--robust`` as a fraction (0: none)."""
    return 0.0 if not getattr(args, "robust", None) else args.robust / 100.0


#: Seconds of one truth-model simulation per unit of ``M omega_M T`` (measured: 72 s for
#: the 60-mode lab arm over 300 s, 2e-8; twice that as the margin).
TRUTH_SECONDS_PER_CYCLE = 4e-8


def _check_run_budget(
    model: HubBeam, duration: float, args: argparse.Namespace, why: str = ""
) -> None:
    """Refuse (exit 2) a run whose plan and truth-model checks would exceed --max-seconds.

    ``why`` (where the duration comes from, such as the limits' rigid-body bound) goes into
    the message.

    Besides the plan, a run simulates the spillover truth model (and, with ``--robust``, the
    band) over the whole duration; their cost grows with the duration times the truth's
    fastest frequency (:func:`hubbeam.steer.predicted_plan_seconds`).
    """
    from .steer import predicted_plan_seconds

    if model.beam is None or not duration > 0 or not math.isfinite(duration):
        return
    truth = spillover_truth_modes(model.n_modes)
    w_truth = float(HubBeam(model.beam, truth).omega[-1])
    checks = 1 + (SENSITIVITY_POINTS / 8 if _band(args) > 0 else 0)
    plan = predicted_plan_seconds(model.n_modes, float(model.omega.max()), duration)
    cost = plan + checks * TRUTH_SECONDS_PER_CYCLE * truth * w_truth * duration
    if cost > args.max_seconds:
        raise UsageError(
            f"a {duration:.4g} s maneuver{why} with {model.n_modes} modes is predicted to take "
            f"about {cost:.0f} s to plan and check on the {truth}-mode truth model (the "
            "simulations grow with the duration times the fastest truth frequency), more than "
            f"--max-seconds {args.max_seconds:g}: "
            + ("relax the limits" if why else "shorten the maneuver")
            + ", or raise --max-seconds"
        )


def _family(args: argparse.Namespace) -> Any:
    """The flat-output family the options ask for."""
    if args.trajectory != "optimal":
        return TRAJECTORIES[args.trajectory]()
    from .optimal import Optimal

    robust = None if not args.robust else args.robust / 100.0
    return Optimal(
        objective=args.objective,
        robust=robust,
        max_residual_energy=args.max_residual,
        smooth=args.smooth,
    )


def _plan_options(args: argparse.Namespace) -> dict[str, Any]:
    return {
        "trajectory": _family(args),
        "rtol": args.rtol,
        "budget": args.max_seconds,
    }


# -- the parser ---------------------------------------------------------------------------


def build_parser(argv: Sequence[str] | None = None) -> argparse.ArgumentParser:
    """The argument parser of ``hubbeam`` (all subcommands).

    ``compare`` comes from :mod:`hubbeam.compare` (``add_compare_parser``); that module is
    imported only when ``argv`` asks for it, so the other commands start faster.
    """
    parser = argparse.ArgumentParser(
        prog="hubbeam",
        description="Exact steering of a rotating hub with an elastic beam: plan a maneuver, "
        "verify it by an independent simulation, write numbers, files and figures.",
        epilog="Exit codes: 0 success, 1 accuracy not reached, 2 bad usage or input. "
        "See docs/cli.md.",
    )
    parser.add_argument("--version", action="version", version=f"hubbeam {__version__}")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")

    p = sub.add_parser(
        "slew",
        help="rest-to-rest slew of the hub",
        description="Plan a rest-to-rest slew of the hub by --angle in --time seconds, verify it "
        "by simulation and write maneuver.json, trajectory.csv and figures to --out.",
    )
    p.add_argument("--angle", type=_finite, default=90.0, help="slew angle [deg] (default 90)")
    p.add_argument("--time", type=_positive, default=None, help="duration [s] (default 2)")
    p.add_argument(
        "--max-torque",
        type=_positive,
        metavar="NM",
        help="instead of --time: the fastest slew whose hub torque stays within NM [N m]",
    )
    p.add_argument(
        "--max-moment",
        type=_positive,
        metavar="NM",
        help="instead of --time: keep the root bending moment within NM [N m]",
    )
    p.add_argument(
        "--max-tip",
        type=_positive,
        metavar="M",
        help="instead of --time: keep the tip deflection within M [m]",
    )
    p.add_argument(
        "--time-step",
        type=_positive,
        metavar="S",
        help="round the duration up to a multiple of S seconds (the drive's time grid)",
    )
    p.add_argument(
        "--nonlinear",
        action="store_true",
        help="correct the plan so that the consistent nonlinear arm (hub on an ideal servo) "
        "also ends at rest (hubbeam.nonlinear_steer)",
    )
    _common(p)
    p.set_defaults(func=_slew)

    p = sub.add_parser(
        "steer",
        help="steer between two states given as JSON files",
        description="Steer the hub and beam from the state in --from at --t0 to the state in "
        "--to at --t1 (or --t0 + --time). A state file is a JSON object with 'angle' [rad] or "
        "'angle_deg', 'rate' [rad/s] or 'rate_deg', and either modal amplitudes 'q', 'qdot' "
        "or a sampled 'profile' {positions, deflection, rate}; see docs/cli.md and examples/.",
    )
    p.add_argument(
        "--from", dest="start", required=True, metavar="STATE.json", help="start state (JSON)"
    )
    p.add_argument(
        "--to", dest="end", required=True, metavar="STATE.json", help="target state (JSON)"
    )
    p.add_argument("--t0", type=_finite, default=0.0, help="start time [s] (default 0)")
    g = p.add_mutually_exclusive_group()
    g.add_argument("--time", type=_positive, help="duration [s] (default 2)")
    g.add_argument("--t1", type=_finite, help="end time [s], instead of --time")
    _common(p, "-steer")
    p.set_defaults(func=_steer)

    p = sub.add_parser(
        "modes",
        help="print the modal table of a beam",
        description="Print j, the root B_j of cos B cosh B = -1, the natural frequency omega_j "
        "in rad/s and Hz, and the coupling b_j of the first N clamped-free modes.",
    )
    p.add_argument("--beam", metavar="FILE.toml", help="beam file (default: the lab arm)")
    p.add_argument("-n", type=_count, default=6, metavar="N", help="number of modes (default 6)")
    p.set_defaults(func=_modes)

    _add_drive_commands(sub)
    _add_compare(sub, argv)
    _add_sweep(sub)
    return parser


COMPARE_HELP = "compare hubbeam's plan with Gramian, ZV/ZVD shaping and python-control"


def _add_compare(sub: Any, argv: Sequence[str] | None) -> None:
    if importlib.util.find_spec("hubbeam.compare") is None:  # pragma: no cover
        return
    words = sys.argv[1:] if argv is None else argv
    command = next((a for a in words if not a.startswith("-")), None)
    if command == "compare":
        add_compare_parser(sub)
    else:  # listed in --help; never run (the real parser is used when asked for)
        sub.add_parser("compare", help=COMPARE_HELP)


def add_compare_parser(subparsers: Any) -> argparse.ArgumentParser:
    """Register ``compare`` on an ``argparse`` sub-parsers object; returns the parser.

    The parser's default ``func`` is :func:`run_compare`; ``args.func(args)`` or
    ``args.func(args, progress)`` runs it and returns the exit status. Bad values raise
    ``ValueError`` (a ``BeamFileError`` for a bad ``--beam`` file), which the caller maps to
    exit status 2.
    """
    p = subparsers.add_parser(
        "compare",
        help="compare hubbeam's plan with Gramian, ZV/ZVD shaping and python-control",
        description=(
            "Plan one rest-to-rest slew with hubbeam, the minimum-energy Gramian control, "
            "ZV/ZVD input shaping and python-control's flatsys, and measure all of them on the "
            "N-mode model and on a truth model."
        ),
    )
    p.add_argument("--beam", default=None, help="beam TOML file (default: the lab arm)")
    p.add_argument("--angle", type=float, default=90.0, help="slew angle [deg] (default 90)")
    p.add_argument(
        "--time",
        "--duration",
        dest="duration",
        type=float,
        default=2.0,
        help="duration [s] (default 2)",
    )
    p.add_argument("-n", "--modes", type=int, default=3, help="planned modes N (default 3)")
    p.add_argument("--truth-modes", type=int, default=60, help="truth modes M (default 60)")
    p.add_argument(
        "--errors", type=int, default=21, help="points of the -10%%..+10%% sensitivity (21)"
    )
    p.add_argument(
        "--profile", choices=_shaping_profiles(), default="smooth", help="shaping profile"
    )
    p.add_argument(
        "--methods", default=",".join(_compare_methods()), help="comma-separated methods"
    )
    p.add_argument("-o", "--out", default=None, help="directory for JSON, CSV and figures")
    p.add_argument("--no-plot", action="store_true", help="skip the figures")
    p.add_argument(
        "--force", action="store_true", help="replace earlier compare_N<N>.* files in --out"
    )
    p.add_argument(
        "--max-seconds",
        type=_positive,
        default=DEFAULT_BUDGET,
        metavar="S",
        help="refuse at once a comparison predicted to take longer than S seconds (default "
        f"{DEFAULT_BUDGET:g})",
    )
    p.set_defaults(func=run_compare)
    return p


#: Seconds of the multiprecision Gramian plan at N = 100 (measured 22 s; it grows like N^3).
GRAMIAN_SECONDS_AT_100 = 22.0
#: Seconds per unit of ``M omega_M T`` of compare's truth checks: its slews are short, and a
#: 200-mode truth over 2 s simulates in 1.4 s (1.5e-9), well below the long slews'
#: :data:`TRUTH_SECONDS_PER_CYCLE`; measured runs of 54 and 111 s are predicted 1.2 and 0.6 times
#: with this (``--truth-modes`` 120 and 200, 2 s).
COMPARE_TRUTH_SECONDS_PER_CYCLE = 1e-8


def _check_compare_budget(model: HubBeam, args: argparse.Namespace, methods: list) -> None:
    """Refuse (exit 2) a comparison predicted to exceed ``--max-seconds``: each method's plan
    (:func:`hubbeam.steer.predicted_plan_seconds`; the Gramian ``22 s (N / 100)^3``) and
    its checks on the truth model, one simulation and the ``--errors`` sensitivity points
    (an eighth of one each), which grow with ``M omega_M T``
    (:data:`COMPARE_TRUTH_SECONDS_PER_CYCLE`).
    """
    from .steer import predicted_plan_seconds

    n, duration = model.n_modes, float(args.duration)
    w_truth = float(HubBeam(model.beam, args.truth_modes).omega[-1])
    plan = predicted_plan_seconds(n, float(model.omega.max()), duration)
    checks = 1 + args.errors / 8
    truth = checks * COMPARE_TRUTH_SECONDS_PER_CYCLE * args.truth_modes * w_truth * duration
    cost = len(methods) * (plan + truth)
    if "gramian" in methods:
        cost += GRAMIAN_SECONDS_AT_100 * (n / 100) ** 3
    if cost > args.max_seconds:
        raise UsageError(
            f"comparing {len(methods)} methods with {n} modes on a {args.truth_modes}-mode truth "
            f"({args.errors} frequency errors) is predicted to take about {cost:.0f} s, more "
            f"than --max-seconds {args.max_seconds:g}: use fewer --modes, --truth-modes, "
            "--errors or --methods, or raise --max-seconds"
        )


def run_compare(args: argparse.Namespace, progress: Any = None) -> int:
    """Run ``hubbeam compare`` from parsed arguments; print the table; return 0.

    ``progress``, if given, is passed to :func:`compare` (``progress(fraction, label)``), so
    this is also the ``func(args, progress)`` of ``hubbeam``'s command-line dispatch.
    """
    from .compare import compare

    beam = lab_arm() if args.beam is None else load_beam(args.beam)
    if args.errors < 1:
        raise ValueError(f"--errors must be >= 1, got {args.errors}")
    if not 1 <= args.modes <= args.truth_modes <= val.MAX_MODES:
        raise UsageError(
            f"need 1 <= --modes ({args.modes}) <= --truth-modes ({args.truth_modes}) <= "
            f"{val.MAX_MODES}"
        )
    methods = [m.strip() for m in args.methods.split(",") if m.strip()]
    if args.out is not None:
        out = Path(args.out)
        if out.exists() and not out.is_dir():
            raise OutputExistsError(f"{out} exists and is not a directory: choose another --out")
        if not out.exists():
            check_parents(out)
    _check_compare_budget(HubBeam(beam, args.modes), args, methods)
    if args.out is not None and not getattr(args, "force", False):
        old = sorted(Path(args.out).glob(f"compare_N{args.modes}.*")) + sorted(
            Path(args.out).glob(f"compare_*_N{args.modes}.png")
        )
        if old:
            raise ValueError(
                f"{old[0]} exists; use --force to replace the earlier comparison files"
            )
    errors = np.linspace(-0.1, 0.1, args.errors) if args.errors > 1 else np.zeros(1)
    result = compare(
        beam,
        math.radians(args.angle),
        args.duration,
        args.modes,
        truth_modes=args.truth_modes,
        frequency_errors=errors,
        methods=methods,
        shaping_profile=args.profile,
        progress=progress,
    )
    print(result.to_table())
    if args.out is not None:
        out = Path(args.out)
        stem = f"compare_N{args.modes}"
        written = [result.to_json(out / f"{stem}.json"), result.to_csv(out / f"{stem}.csv")]
        if not args.no_plot:
            written += result.plot(out)
        for pth in written:
            print(f"wrote {pth}")
    return 0


def _add_sweep(sub: Any) -> None:
    """Register ``sweep`` (the sweep module, dask and pandas load only when it runs)."""
    p = sub.add_parser(
        "sweep",
        help="run a plan against thousands of perturbed arms (uncertainty and design studies)",
        description="Run the study in STUDY.toml (docs/sweep.md): plan each case on the nominal "
        "arm, apply it to every perturbed arm on a truth model, and write samples.parquet, "
        "summary.json and figures to --out. A rerun into the same --out resumes.",
    )
    p.add_argument("study", metavar="STUDY.toml", help="the study file")
    p.add_argument(
        "--scheduler",
        metavar="ADDRESS",
        default=None,
        help="a running Dask scheduler (tcp://host:8786); default: a LocalCluster on this machine",
    )
    p.add_argument(
        "--workers",
        type=_count,
        default=None,
        metavar="N",
        help="worker processes of the LocalCluster (default: one per core); 1 runs serially",
    )
    p.add_argument(
        "-o",
        "--out",
        default=None,
        metavar="DIR",
        help="output directory (default: <study>-sweep)",
    )
    p.add_argument(
        "--force",
        action="store_true",
        help="start over in --out, replacing an earlier sweep there",
    )
    p.add_argument("--no-plot", action="store_true", help="skip the figures")
    p.set_defaults(func=_sweep)


def _sweep(args: argparse.Namespace, progress: Progress) -> int:
    from .study import load_study
    from .sweep import sweep

    if args.out is not None and not args.out.strip():
        raise UsageError("--out must name a directory, got an empty string")
    if args.scheduler is not None and args.workers is not None:
        raise UsageError(
            "--workers is for the local cluster; with --scheduler the cluster's "
            "own workers are used"
        )
    study = load_study(args.study)  # every error in the file, before any work
    result = sweep(
        study,
        args.out,
        scheduler=args.scheduler,
        workers=args.workers,
        force=args.force,
        plot=not args.no_plot,
        progress=progress.enabled,
    )
    from .sweepplot import summary_table

    print(summary_table(result.summary))
    print(
        f"{result.batches_run} batches run, {result.batches_resumed} resumed, "
        f"{result.seconds:.1f} s; results in {result.directory}"
    )
    return 0


def _shaping_profiles() -> tuple[str, ...]:
    from .shaping import PROFILES

    return PROFILES


def _compare_methods() -> tuple[str, ...]:
    from .compare import METHODS

    return METHODS


def _mode_count(text: str) -> int:
    """``--modes`` of slew and steer: at most ``MAX_MODES - 20`` (the spillover check plans
    on a truth model of ``max(60, N + 20)`` modes)."""
    n = _count(text)
    if n > val.MAX_MODES - 20:
        raise argparse.ArgumentTypeError(
            f"must be at most {val.MAX_MODES - 20} (the spillover check uses N + 20 modes), "
            f"got {text!r}"
        )
    return n


def _common(p: argparse.ArgumentParser, suffix: str = "") -> None:
    p.add_argument(
        "--modes",
        type=_mode_count,
        default=4,
        metavar="N",
        help="number of beam modes in the model (default 4)",
    )
    p.add_argument("--beam", metavar="FILE.toml", help="beam file (default: the built-in lab arm)")
    p.add_argument(
        "--out",
        metavar="DIR",
        help=f"output directory (default ./hubbeam-out/<beam name>{suffix})",
    )
    p.add_argument("--force", action="store_true", help="replace DIR if it exists")
    p.add_argument(
        "--trajectory",
        choices=sorted(TRAJECTORIES),
        default=None,
        help="flat-output family: 'optimal' (hubbeam.Optimal: the member of Theorem 2's "
        "family that is best for --objective within --robust/--max-residual/--smooth; the "
        f"default of a slew of at most {OPTIMAL_MAX_PERIODS:g} first-mode periods), 'paper' "
        "(the minimal polynomial of Theorem 2; the default of longer slews and of slews "
        "within limits), 'smooth' "
        "(free-motion blend with SmoothTransition(3): lower peaks for many modes), 'robust' "
        "(rest-to-rest only: RobustPolynomial(2), insensitive to frequency errors) or 'auto' "
        "(the library's default: paper for rest-to-rest, the blend with SmoothTransition(2) "
        "otherwise; the default of steer)",
    )
    p.add_argument(
        "--objective",
        choices=OBJECTIVES,
        default=DEFAULT_OBJECTIVE,
        help="with --trajectory optimal: what the plan minimizes: peak |v|, int v^2, peak hub "
        f"torque, peak root moment, or the worst residual over the band (default "
        f"{DEFAULT_OBJECTIVE})",
    )
    p.add_argument(
        "--robust",
        type=_percent,
        default=None,
        metavar="PCT",
        help="frequency error band [percent]: the summary reports the worst residual "
        "vibration over +-PCT (simulated); with --trajectory optimal and --max-residual the "
        f"plan keeps it below that bound over the band (default {DEFAULT_ROBUST:g} where "
        "the optimal family is the default, otherwise 0: none)",
    )
    p.add_argument(
        "--max-residual",
        type=_positive,
        default=None,
        metavar="J",
        help="with --trajectory optimal: bound on the residual vibration energy [J] over the "
        "--robust band (nominal without it)",
    )
    p.add_argument(
        "--smooth",
        type=_smooth_order,
        default=2,
        metavar="K",
        help="with --trajectory optimal: v and its first K-1 derivatives vanish at both ends, "
        "so the torque starts and ends without a jump (0 allows jumps; default 2)",
    )
    p.add_argument(
        "--rtol",
        type=_rtol,
        default=1e-9,
        help="required verified terminal accuracy, relative (default 1e-9)",
    )
    p.add_argument(
        "--animate", action="store_true", help=f"also write {ANIMATION}, an animation of the beam"
    )
    p.add_argument(
        "--accept-nonlinear",
        action="store_true",
        help="exit 0 even when the plan crosses a nonlinear threshold (docs/theory.md 10.7)",
    )
    p.add_argument(
        "--max-seconds",
        type=_positive,
        default=DEFAULT_BUDGET,
        metavar="S",
        help="refuse at once a plan predicted to take longer than S seconds (default "
        f"{DEFAULT_BUDGET:g}; the time grows like N^2.8, about 32 s at N = 100)",
    )


def _positive(text: str) -> float:
    x = _finite(text)
    if not x > 0.0:
        raise argparse.ArgumentTypeError(f"must be positive, got {text!r}")
    return x


# -- commands -----------------------------------------------------------------------------


def _beam(path: str | None) -> Beam:
    return lab_arm() if path is None else load_beam(path)


def _model(beam: Beam, args: argparse.Namespace) -> HubBeam:
    """``HubBeam(beam, args.modes)``; an error there, with ``--modes`` already checked, is
    the beam file's per-mode data (its damping ratios): it names the file."""
    try:
        return HubBeam(beam, args.modes)
    except ValueError as exc:
        if args.beam is None:
            raise
        raise BeamFileError(f"{args.beam}: {exc} (--modes {args.modes})") from None


def _out_dir(args: argparse.Namespace, beam: Beam, suffix: str = "") -> Path:
    if args.out is not None and not args.out.strip():
        raise UsageError("--out must name a directory, got an empty string")
    return Path(args.out) if args.out else Path("hubbeam-out") / f"{beam.name}{suffix}"


def _slew(args: argparse.Namespace, progress: Progress) -> int:
    from .steer import rest_to_rest

    beam = _beam(args.beam)
    out = _out_dir(args, beam)
    check_output_directory(out, args.force)
    model = _model(beam, args)
    limits = {
        "max_torque": args.max_torque,
        "max_root_moment": args.max_moment,
        "max_tip_deflection": args.max_tip,
    }
    limits = {k: v for k, v in limits.items() if v is not None}
    if limits and args.time is not None:
        raise UsageError("give either --time or limits (--max-torque/--max-moment/--max-tip)")
    angle = math.radians(args.angle)
    _check_slew_numbers(model, angle, args)
    _resolve_defaults(args, model, None if limits else (args.time or 2.0))
    if limits:
        from .limits import fastest_slew, rigid_lower_bound

        bounded = {k.removeprefix("max_"): v for k, v in limits.items()}
        least = rigid_lower_bound(model, angle, bounded)
        option = {"max_torque": "--max-torque", "max_root_moment": "--max-moment"}
        given = ", ".join(f"{option.get(k, '--max-tip')} {v:g}" for k, v in limits.items())
        why = f" (a lower bound of any slew within {given})"
        _check_run_budget(model, max(least, 1e-3), args, why if least >= 1e-3 else "")

        label = f"searching the fastest slew within the limits ({args.modes} modes)"
        step = {"time_step": args.time_step} if args.time_step else {}
        plan = functools.partial(fastest_slew, **limits, **step, **_plan_options(args))
        maneuver = progress.run(0.05, label, plan, model, angle)
        args.time = maneuver.duration
    else:
        args.time = 2.0 if args.time is None else args.time
        if args.time_step:
            args.time = math.ceil(args.time / args.time_step - 1e-9) * args.time_step
        _check_run_budget(model, args.time, args)
        label = f"planning and verifying ({args.modes} modes)"
        plan = functools.partial(rest_to_rest, **_plan_options(args))
        maneuver = progress.run(0.05, label, plan, model, angle, args.time)
    if getattr(args, "nonlinear", False):
        from .nonlinear_steer import nonlinear_steer

        label = "correcting the plan for the nonlinear arm (servo-driven hub)"
        maneuver = progress.run(0.3, label, nonlinear_steer, maneuver, "servo")
    inputs = {
        "angle_deg": args.angle,
        "angle": math.radians(args.angle),
        "time": args.time,
        "limits": limits,
        "modes": args.modes,
        "beam_file": args.beam,
        "trajectory": args.trajectory,
        "rtol": args.rtol,
    }
    headline = f"{beam.name}: slew by {args.angle:g} deg in {args.time:g} s, {args.modes} modes"
    return _finish("slew", maneuver, inputs, out, args, headline, progress)


def _check_slew_numbers(model: HubBeam, angle: float, args: argparse.Namespace) -> None:
    """Refuse an ``--angle`` or ``--time`` that no plan can take, naming the option (the
    library names its own arguments: ``x1``, ``t1 - t0``)."""
    try:
        val.data_scale(abs(angle))
    except ValueError:
        raise UsageError(
            f"--angle {args.angle:g} deg is beyond what float64 can steer (0, or between "
            "1e-150 and 1e150 rad); give the angle in degrees"
        ) from None
    if args.time is not None:
        try:
            val.plan_duration(model.omega, 0.0, args.time, name="--time")
        except ValueError as exc:
            raise UsageError(str(exc)) from None


def _steer(args: argparse.Namespace, progress: Progress) -> int:
    from .steer import steer

    beam = _beam(args.beam)
    out = _out_dir(args, beam, "-steer")
    check_output_directory(out, args.force)
    model = _model(beam, args)
    x0 = read_state(args.start, model)
    x1 = read_state(args.end, model)
    t0 = args.t0
    t1 = args.t1 if args.t1 is not None else t0 + (2.0 if args.time is None else args.time)
    if not t1 > t0:
        raise UsageError(f"--t1 ({t1:g}) must be later than --t0 ({t0:g})")
    _resolve_defaults(args, model, t1 - t0)
    label = f"planning and verifying ({args.modes} modes)"
    maneuver = progress.run(
        0.05, label, functools.partial(steer, **_plan_options(args)), model, x0, x1, t0, t1
    )
    inputs = {
        "from": args.start,
        "to": args.end,
        "t0": t0,
        "t1": t1,
        "modes": args.modes,
        "beam_file": args.beam,
        "trajectory": args.trajectory,
        "rtol": args.rtol,
    }
    headline = (
        f"{beam.name}: steer {args.start} -> {args.end} on [{t0:g}, {t1:g}] s, {args.modes} modes"
    )
    return _finish("steer", maneuver, inputs, out, args, headline, progress)


def _finish(
    command: str,
    maneuver: Any,
    inputs: dict[str, Any],
    out: Path,
    args: argparse.Namespace,
    headline: str,
    progress: Progress,
) -> int:
    animate = args.animate
    if maneuver.model.beam is not None:
        from .plausibility import check_deflection

        check_deflection(maneuver.peak_tip_deflection, maneuver.model.beam.length)
    progress(0.4, "sampling the maneuver")
    samples = sample_maneuver(maneuver)
    files: dict[str, Any] = {
        "trajectory": "trajectory.csv",
        "beam": "beam.toml",
        "figures": dict(FIGURES),
        "animation": ANIMATION if animate else None,
        "checksums": CHECKSUMS,
    }
    progress(0.45, "spillover on the truth model")
    spill = None
    if maneuver.model.beam is not None:
        from .spillover import spillover

        spill = spillover(maneuver, spillover_truth_modes(maneuver.model.n_modes))
    sens, band = None, _band(args)
    if band > 0.0 and maneuver.model.beam is not None:
        from .sensitivity import sensitivity

        progress(0.47, f"residuals over +-{100 * band:g}% frequency errors")
        sens = sensitivity(
            maneuver, band, SENSITIVITY_POINTS, spillover_truth_modes(maneuver.model.n_modes)
        )
    progress(0.48, "the consistent nonlinear model (servo and open-loop torque)")
    check = maneuver.nonlinear
    doc = maneuver_document(
        maneuver,
        samples,
        command=command,
        inputs=inputs,
        files=files,
        version=__version__,
        spillover=spill,
        sensitivity=sens,
        band=band,
    )
    doc["results"]["nonlinear"] = nonlinear_document(check)
    with output_directory(out, force=args.force) as tmp:
        progress(0.5, "writing trajectory.csv")
        write_trajectory(tmp / "trajectory.csv", samples)
        atomic_write_text(tmp / "beam.toml", beam_to_toml(maneuver.model.beam))
        write_figures(tmp, maneuver, samples, progress, animate)
        write_json(tmp / "maneuver.json", doc)
        raise_if_signalled()
    progress.clear()
    beam = maneuver.model.beam
    free = None if beam is None else _free_hub_hz(beam, min(8, maneuver.model.n_modes))
    print(summary(doc, headline, out, free_hub_hz=free))
    if check is not None and not check.within and not getattr(args, "accept_nonlinear", False):
        return 1
    return 0


def write_figures(
    out: Path,
    maneuver: Any,
    samples: Any,
    progress: Callable[[float, str], None],
    animate: bool,
) -> None:
    """Write the PNG figures (and the GIF with ``animate``) of a maneuver into ``out``."""
    from . import plot

    beam = maneuver.model.beam
    title = f"{beam.name}, {maneuver.model.n_modes} modes"
    progress(0.6, "figures")
    s = samples
    plot.save_figure(
        plot.hub_figure(s.t, s.theta, s.theta_dot, title=f"Hub angle and rate: {title}"),
        out / FIGURES["hub"],
    )
    plot.save_figure(
        plot.control_figure(s.t, s.v, s.torque, title=f"Control and hub torque: {title}"),
        out / FIGURES["control"],
    )
    plot.save_figure(
        plot.tip_figure(
            s.t, s.tip_deflection, s.root_moment, title=f"Tip deflection and root moment: {title}"
        ),
        out / FIGURES["tip"],
    )
    positions = np.linspace(0.0, beam.length, 121)
    times = np.linspace(maneuver.t0, maneuver.t1, SNAPSHOTS)
    _, shapes = _beam_motion(maneuver, times, positions)
    plot.save_figure(
        plot.shapes_figure(
            positions, times, shapes, title=f"Beam shape in the rotating hub frame: {title}"
        ),
        out / FIGURES["shapes"],
    )
    if not animate:
        return
    times = np.linspace(maneuver.t0, maneuver.t1, ANIMATION_FRAMES)
    theta, shapes = _beam_motion(maneuver, times, positions)

    def tick(i: int, n: int) -> None:
        progress(0.7 + 0.3 * (i + 1) / n, f"animation frame {i + 1}/{n}")

    plot.save_animation(
        out / ANIMATION,
        times,
        theta,
        positions,
        shapes,
        offset=beam.offset,
        title=title,
        progress=tick,
    )


def _beam_motion(
    maneuver: Any, times: np.ndarray, positions: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Hub angle [rad] at ``times`` and deflection [m], shape ``(len(times), len(positions))``."""
    x = np.asarray(maneuver.state(times))
    return maneuver.model.physical(x)[0], maneuver.model.deflection(x, positions)


def summary(
    doc: dict[str, Any], headline: str, out: Path, free_hub_hz: Sequence[float] | None = None
) -> str:
    """The short report printed after ``slew`` and ``steer`` (from ``maneuver.json``), with
    the free-hub frequencies of the torque-driven arm when given."""
    r, ver = doc["results"], doc["verification"]
    hz = doc["modal"]["frequency_hz"]
    freqs = " ".join(f"{f:.4g}" for f in hz[:8]) + (" ..." if len(hz) > 8 else "")
    figs = [*doc["files"]["figures"].values()]
    if doc["files"]["animation"]:
        figs.append(doc["files"]["animation"])
    spill_label = f"left in modes {len(hz) + 1}-{r['spillover']['truth_modes']}"
    free = []
    if free_hub_hz is not None:
        text = " ".join(f"{f:.4g}" for f in free_hub_hz[:8]) + (" ..." if len(hz) > 8 else "")
        free = [f"  free-hub frequencies  {text} Hz (torque-driven motor)"]
    lines = [
        headline,
        f"  modal frequencies     {freqs} Hz (hub locked)",
        *free,
        f"  peak hub torque       {r['peak_torque']:.4g} N m",
        f"  peak root moment      {r['peak_root_moment']:.4g} N m",
        f"  peak tip deflection   {1e3 * r['peak_tip_deflection']:.4g} mm",
        f"  control energy        {r['control_energy']:.4g} rad^2/s^3 (integral of v^2)",
        f"  terminal error        {ver['terminal_error']:.2e} relative, verified by simulation "
        f"(rtol {ver['rtol']:.0e})",
        f"  precision             {ver['precision']}",
        f"  {spill_label:<22}tip {r['spillover']['tip_amplitude']:.2e} m, "
        f"{r['spillover']['energy_unmodelled']:.2e} J (unmodelled modes, simulated)",
    ]
    sens = r.get("sensitivity")
    if sens:
        band = f"worst over +-{100 * sens['band']:g}%"
        lines.append(
            f"  {band:<22}{sens['worst_residual_energy']:.2e} J at e = "
            f"{100 * sens['worst_error']:+.1f}% (frequencies off, {sens['points']} errors, "
            f"{sens['truth_modes']}-mode truth, simulated)"
        )
    nl = r.get("nonlinear")
    if nl:
        ang = nl["angle_error"]
        lines.append(
            f"  nonlinear arm         tip {nl['tip_vibration']:.2e} m left (servo), angle "
            + ("n/a" if ang is None else f"{ang:+.2e} rad")
            + f" (open-loop torque); peak tip {100 * nl['deflection_ratio']:.2g}% of the length"
        )
        for reason in nl["reasons"]:
            lines.append(f"  NOT CLAIMED BY THE LINEAR PLAN: {reason}")
        if nl["reasons"]:
            lines.append(
                "  the linear verification above does not hold for the real arm; "
                "hubbeam slew --nonlinear corrects the plan (--accept-nonlinear: exit 0)"
            )
    lines.append(f"  wrote {out}/: maneuver.json trajectory.csv beam.toml {' '.join(figs)}")
    return "\n".join(lines)


def _modes(args: argparse.Namespace, progress: Progress) -> int:
    beam = _beam(args.beam)
    m = beam.modes(args.n)
    print(
        f"# {beam.name}: length {beam.length:g} m, EI {beam.EI:.4g} N m^2, "
        f"rho {beam.rho:.4g} kg/m, offset {beam.offset:g} m"
    )
    free = _free_hub_hz(beam, args.n)
    print(
        "# hub locked (held hub): omega_j, f_j; free hub (torque-driven, the motor's arm): "
        + (
            f"f_free_j from a {FREE_HUB_MODES(args.n)}-mode model"
            if free is not None
            else "needs hub_inertia"
        )
    )
    print(
        f"{'j':>4} {'B_j':>20} {'omega_j [rad/s]':>18} {'f_j [Hz]':>14} {'b_j':>14}"
        + (f" {'f_free_j [Hz]':>14}" if free is not None else "")
    )
    for j in range(m.n):
        print(
            f"{j + 1:>4} {m.roots[j]:>20.15f} {m.frequencies[j]:>18.6f} "
            f"{m.frequencies_hz[j]:>14.6f} {m.coupling[j]:>14.6e}"
            + (f" {free[j]:>14.6f}" if free is not None else "")
        )
    return 0


# -- entry point --------------------------------------------------------------------------


class Terminated(BaseException):
    """Raised in the main thread when the process receives SIGTERM (exit code 143)."""


#: Signals received during the current command (set by the handlers of
#: :func:`_signals_as_exceptions`). CPython drops an exception raised by a signal handler
#: while a finalizer runs ("Exception ignored in ..."); the flag makes sure such a signal
#: still stops the run at its next stage (:func:`raise_if_signalled`).
_RECEIVED: list[int] = []


def raise_if_signalled() -> None:
    """Raise the exception of a signal received earlier whose first raise was lost."""
    if _RECEIVED:
        raise Terminated if _RECEIVED[0] == signal.SIGTERM else KeyboardInterrupt


@contextmanager
def _signals_as_exceptions() -> Iterator[None]:
    """Turn SIGTERM into :class:`Terminated` and SIGINT into ``KeyboardInterrupt``.

    A batch system or ``timeout`` stops a run with SIGTERM; raised as an exception, it
    unwinds like Ctrl-C (SIGINT), so every temporary file and directory is removed and an
    earlier output is left as it was.
    """
    if threading.current_thread() is not threading.main_thread():
        yield
        return

    def handler(signum: int, frame: object) -> None:
        _RECEIVED.append(signum)
        raise Terminated if signum == signal.SIGTERM else KeyboardInterrupt

    _RECEIVED.clear()
    previous = {sig: signal.signal(sig, handler) for sig in (signal.SIGTERM, signal.SIGINT)}
    try:
        yield
    finally:
        for sig, old in previous.items():
            signal.signal(sig, old)
        _RECEIVED.clear()


def _silence_stdout() -> None:
    """Point stdout at the null device, so that the interpreter's final flush of a closed
    pipe raises nothing more."""
    import os

    try:
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
    except (OSError, ValueError):  # pragma: no cover - no file descriptor behind stdout
        pass


def _error(message: str) -> None:
    print(f"hubbeam: error: {message}", file=sys.stderr)


def main(argv: Sequence[str] | None = None) -> int:
    """Run ``hubbeam`` with ``argv`` (default ``sys.argv[1:]``); return the exit code."""
    parser = build_parser(argv)
    args = parser.parse_args(argv)
    progress = Progress(sys.stderr)
    try:
        with _signals_as_exceptions(), _plausibility_warnings(progress):
            code = args.func(args, progress)
        progress.clear()
        return code
    except Terminated:
        progress.clear()
        _error("terminated (SIGTERM)")
        return 143
    except PrecisionError as exc:
        progress.clear()
        _error(str(exc))
        return 1
    except (BeamFileError, InputFileError, OutputExistsError, UsageError) as exc:
        progress.clear()
        _error(str(exc))
        return 2
    except ValueError as exc:  # invalid data found by the library (it names the argument)
        progress.clear()
        _error(str(exc))
        return 2
    except BrokenPipeError:  # stdout closed early (``hubbeam modes | head``): quietly
        _silence_stdout()
        return 141  # 128 + SIGPIPE, as a shell reports a pipe's writer
    except OSError as exc:
        progress.clear()
        _error(f"{exc.filename or ''}: {exc.strerror or exc}")
        return 2
    except KeyboardInterrupt:
        progress.clear()
        _error("interrupted")
        return 130
    except Exception as exc:
        # a library's clean-up may fail while unwinding from a signal (matplotlib's GIF
        # writer does when stopped before its first frame): the signal decides the outcome
        signal_exc = _interruption(exc)
        if signal_exc is None:
            raise
        progress.clear()
        if isinstance(signal_exc, Terminated):
            _error("terminated (SIGTERM)")
            return 143
        _error("interrupted")
        return 130


def _interruption(exc: BaseException) -> BaseException | None:
    """The SIGINT/SIGTERM exception among ``exc``'s causes and contexts, if any."""
    seen: set[int] = set()
    current: BaseException | None = exc
    while current is not None and id(current) not in seen:
        if isinstance(current, (KeyboardInterrupt, Terminated)):
            return current
        seen.add(id(current))
        current = current.__cause__ or current.__context__
    return None


# -- the drive: free-hub frequencies, export, tracking --------------------------------------


def FREE_HUB_MODES(n: int) -> int:
    """Modes of the model whose free-hub frequencies the CLI prints: ``max(60, n + 20)``."""
    return max(60, n + 20)


def _free_hub_hz(beam: Beam, n: int) -> np.ndarray | None:
    """The first ``n`` free-hub frequencies [Hz] of the beam (None without a hub inertia)."""
    if beam.hub_inertia is None:
        return None
    model = HubBeam(beam, FREE_HUB_MODES(n))
    return model.free_hub_frequencies(n) / (2.0 * math.pi)


@contextmanager
def _plausibility_warnings(progress: Progress) -> Iterator[None]:
    """Print hubbeam's plausibility warnings as ``hubbeam: warning: ...`` on stderr."""
    import warnings

    from .plausibility import PlausibilityWarning

    def show(message, category, filename, lineno, file=None, line=None):
        if issubclass(category, PlausibilityWarning):
            progress.clear()
            print(f"hubbeam: warning: {message}", file=sys.stderr)
        else:  # pragma: no cover - other warnings keep Python's display
            previous(message, category, filename, lineno, file, line)

    with warnings.catch_warnings():
        previous = warnings.showwarning
        warnings.simplefilter("always", PlausibilityWarning)
        warnings.showwarning = show
        yield


EXPORT_SUFFIX = {"csv": "csv", "json": "json", "mat": "mat", "ros2": "yaml"}
#: Largest replay (steps) the export command checks on the torque-driven truth model.
EXPORT_REPLAY_STEPS = 1_000_000


def _section_thickness(path: str | None) -> float | None:
    """The thickness of a material-form beam file (None for the direct form); the lab
    arm's when no file is given."""
    if path is None:
        return 0.004
    import tomllib

    try:
        data = tomllib.loads(Path(path).read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, tomllib.TOMLDecodeError) as exc:
        raise BeamFileError(f"{path}: cannot read the section: {exc}") from None
    value = data.get("thickness")
    return (
        float(value) if isinstance(value, (int, float)) and not isinstance(value, bool) else None
    )


def _add_drive_commands(sub: Any) -> None:
    p = sub.add_parser(
        "export",
        help="a maneuver.json at a fixed rate for a drive or a simulator",
        description="Sample the maneuver of MANEUVER.json (planned again and verified) at "
        "--rate Hz and write t, theta, theta', v, torque, tip deflection and root moment (and "
        "the root strain when the section is known) as CSV, JSON, a MAT-file for Simulink or a "
        "ROS 2 trajectory_msgs/JointTrajectory in YAML. The torque is replayed on the 60-mode "
        "torque-driven model and what it leaves is printed. See docs/drive.md.",
    )
    p.add_argument("maneuver", metavar="MANEUVER.json", help="a file written by slew or steer")
    p.add_argument("--rate", type=_positive, required=True, metavar="HZ", help="sample rate [Hz]")
    p.add_argument("--format", choices=("csv", "json", "mat", "ros2"), default="csv")
    p.add_argument(
        "--hold",
        choices=("zoh", "linear"),
        default="zoh",
        help="how the drive holds the torque between samples (zoh: the step means)",
    )
    p.add_argument("--out", metavar="FILE", help="output file (default next to MANEUVER.json)")
    p.add_argument("--force", action="store_true", help="replace FILE if it exists")
    p.add_argument(
        "--beam",
        metavar="FILE.toml",
        help="a material-form beam file giving the section thickness (adds root_strain)",
    )
    p.add_argument("--thickness", type=_positive, metavar="M", help="section thickness [m]")
    p.add_argument(
        "--gauge", type=_finite, default=0.0, metavar="M", help="strain gauge position [m]"
    )
    p.set_defaults(func=_export)

    p = sub.add_parser(
        "track",
        help="a slew under feedback on an arm that differs from the model",
        description="Plan a rest-to-rest slew, then run it as the feedforward of a discrete-time "
        "LQR with a Kalman observer (hub encoder, root strain gauge) on a truth model with more "
        "modes and a scaled stiffness (and a payload or damping); report the tip's settling, "
        "the torque, the vibration left and the loop margins, with figures with and without "
        "feedback. See docs/drive.md.",
    )
    p.add_argument("--angle", type=_finite, default=90.0, help="slew angle [deg] (default 90)")
    p.add_argument("--time", type=_positive, default=2.0, help="duration [s] (default 2)")
    p.add_argument("--modes", type=_count, default=4, metavar="N", help="planned modes (4)")
    p.add_argument("--beam", metavar="FILE.toml", help="beam file (default: the lab arm)")
    p.add_argument("--rate", type=_positive, default=1000.0, metavar="HZ", help="loop rate (1000)")
    p.add_argument(
        "--truth-modes",
        type=_count,
        default=None,
        metavar="M",
        help="truth modes (60; 24 with --nonlinear, converged there, see docs/drive.md)",
    )
    p.add_argument(
        "--stiffness", type=_positive, default=1.0, help="truth EI / planned EI (default 1)"
    )
    p.add_argument("--payload", type=_finite, default=0.0, metavar="KG", help="truth tip mass")
    p.add_argument("--damping", type=_finite, default=0.0, help="truth modal damping ratio")
    nonlinear = p.add_mutually_exclusive_group()
    nonlinear.add_argument(
        "--nonlinear",
        dest="nonlinear",
        action="store_true",
        help="the truth is the consistent nonlinear torque-driven model (slower)",
    )
    nonlinear.add_argument(
        "--linear-truth",
        dest="nonlinear",
        action="store_false",
        help="the truth is the linear torque-driven model (the default)",
    )
    p.set_defaults(nonlinear=False)
    p.add_argument("--counts", type=_count, default=4096, help="encoder counts per turn (4096)")
    p.add_argument(
        "--strain-noise",
        type=_percent,
        default=1.0,
        metavar="PCT",
        help="strain gauge noise, percent of the plan's peak strain (default 1)",
    )
    p.add_argument(
        "--sensors",
        default="encoder,root_strain",
        help="comma-separated: encoder, root_strain (default both)",
    )
    p.add_argument("--max-torque", type=_positive, metavar="NM", help="torque saturation [N m]")
    p.add_argument("--band", type=_positive, default=1.0, metavar="MM", help="tip band [mm] (1)")
    p.add_argument("--seed", type=int, default=0, help="seed of the strain noise (default 0)")
    p.add_argument(
        "--out", metavar="DIR", help="output directory (default ./hubbeam-out/<beam>-track)"
    )
    p.add_argument("--force", action="store_true", help="replace DIR if it exists")
    p.add_argument(
        "--max-seconds",
        type=_positive,
        default=DEFAULT_BUDGET,
        metavar="S",
        help=f"refuse a plan predicted to take longer (default {DEFAULT_BUDGET:g})",
    )
    p.set_defaults(func=_track)


def _export(args: argparse.Namespace, progress: Progress) -> int:
    from .export import export
    from .io import read_maneuver
    from .torquesim import simulate_torque

    record = read_maneuver(args.maneuver)
    src = Path(args.maneuver)
    base = src if src.is_dir() else src.parent
    if args.out is not None and not args.out.strip():
        raise UsageError("--out must name a file, got an empty string")
    rate_txt = f"{args.rate:g}".replace(".", "p")
    out = Path(args.out) if args.out else base / f"drive-{rate_txt}hz.{EXPORT_SUFFIX[args.format]}"
    if (out.exists() or out.is_symlink()) and not args.force:
        raise OutputExistsError(f"{out} exists: give --force to replace it")
    thickness = args.thickness
    if thickness is None and args.beam is not None:
        load_beam(args.beam)  # checked like any beam file
        thickness = _section_thickness(args.beam)
    if thickness is None:  # the section of the beam the maneuver was planned for, if known
        given = record.document.get("inputs", {}).get("beam_file")
        lab = lab_arm()
        if given is None and (record.beam.EI, record.beam.rho) == (lab.EI, lab.rho):
            thickness = _section_thickness(None)
        elif isinstance(given, str) and Path(given).is_file():
            thickness = _section_thickness(given)
    steps = (record.t1 - record.t0) * args.rate
    if steps > 20_000_000:
        raise UsageError(
            f"--rate {args.rate:g} over {record.t1 - record.t0:g} s is {steps:.3g} samples: "
            "lower the rate"
        )
    maneuver = progress.run(0.05, "planning and verifying again", record.replan)
    samples = export(
        maneuver,
        out,
        args.rate,
        args.format,
        args.hold,
        thickness=thickness,
        gauge=args.gauge,
        force=args.force,
        progress=lambda f, label: progress(0.2 + 0.5 * f, label),
    )
    lines = [
        f"{record.beam.name}: {samples.t.size} samples at {args.rate:g} Hz "
        f"({args.hold}) of [{record.t0:g}, {record.t1:g}] s",
        f"  columns               {', '.join(samples.names)}",
    ]
    if record.model.beam is not None and record.model.rigid_inertia is not None:
        from .torquesim import MAX_VALUES

        truth_modes = spillover_truth_modes(record.model.n_modes)
        kept = (samples.t.size + 1) * (2 * truth_modes + 2)  # the replay's states
        if samples.t.size <= EXPORT_REPLAY_STEPS and kept <= MAX_VALUES:
            truth = HubBeam(record.model.beam, truth_modes)
            label = f"replaying on the {truth.n_modes}-mode torque-driven model"
            sim = progress.run(
                0.8,
                label,
                lambda: simulate_torque(
                    truth,
                    samples.torque,
                    args.rate,
                    t0=samples.t[0],
                    hold=args.hold,
                    extra_steps=1,
                ),
            )
            x = sim.x_final
            x1 = np.zeros(truth.n_states)
            x1[: record.x1.size] = record.x1
            lines.append(
                f"  replayed ({args.hold})       {float(truth.elastic_energy(x)):.2e} J left, "
                f"hub {abs(x[0] - x1[0]):.1e} rad / {abs(x[1] - x1[1]):.1e} rad/s off "
                f"({truth.n_modes}-mode torque-driven model)"
            )
        else:
            lines.append(
                f"  replay check skipped: {samples.t.size} steps of the {truth_modes}-mode "
                f"model (at most {EXPORT_REPLAY_STEPS} steps and {MAX_VALUES:g} states)"
            )
    lines.append(f"  wrote {out}")
    progress.clear()
    print("\n".join(lines))
    return 0


#: Modes of ``hubbeam track --nonlinear``'s truth unless ``--truth-modes`` is given (the lab
#: arm's figures are converged there: benchmarks/track_corners.py --convergence).
NONLINEAR_TRUTH_MODES = 24


def _track(args: argparse.Namespace, progress: Progress) -> int:
    import json

    from . import plot
    from .steer import rest_to_rest
    from .track import Truth, track

    beam = _beam(args.beam)
    out = _out_dir(args, beam, "-track")
    check_output_directory(out, args.force)
    sensors = tuple(s.strip() for s in args.sensors.split(",") if s.strip())
    truth_modes = args.truth_modes or (NONLINEAR_TRUTH_MODES if args.nonlinear else 60)
    truth = Truth(
        modes=truth_modes,
        stiffness=args.stiffness,
        payload=args.payload,
        damping=args.damping,
        nonlinear=args.nonlinear,
    )
    model = _model(beam, args)
    _check_run_budget(
        model, args.time, argparse.Namespace(max_seconds=args.max_seconds, robust=None)
    )
    angle = math.radians(args.angle)
    plan = functools.partial(rest_to_rest, budget=args.max_seconds)
    maneuver = progress.run(
        0.02, f"planning and verifying ({args.modes} modes)", plan, model, angle, args.time
    )
    result = track(
        maneuver,
        truth,
        rate=args.rate,
        sensors=sensors,
        counts=args.counts,
        strain_noise=args.strain_noise / 100.0,
        thickness=_section_thickness(args.beam),
        max_torque=args.max_torque,
        band=args.band / 1e3,
        seed=args.seed,
        progress=lambda f, label: progress(0.1 + 0.8 * f, label),
    )
    r = result
    doc = {
        "schema": TRACK_SCHEMA,
        "schema_version": 1,
        "version": __version__,
        "inputs": {k: v for k, v in vars(args).items() if k != "func"},
        "truth": {
            "modes": truth.modes,
            "stiffness": truth.stiffness,
            "payload": truth.payload,
            "damping": truth.damping,
            "nonlinear": truth.nonlinear,
        },
        "results": {
            "band": r.band,
            "settling_time": r.settling_time if math.isfinite(r.settling_time) else None,
            "settled": r.settled,
            "peak_torque": r.peak_torque,
            "residual_energy": r.residual_energy,
            "peak_tip_error_after": r.peak_tip_error_after,
            "open_loop_settling_time": r.open_loop_settling_time
            if math.isfinite(r.open_loop_settling_time)
            else None,
            "open_loop_residual_energy": r.open_loop_residual_energy,
            "open_loop_peak_tip_error_after": r.open_loop_peak_tip_error_after,
            "margins": r.margins,
        },
        "files": {
            "figures": {"tip_error": "tip_error.png", "tip_deflection": "tip_deflection.png"},
            "checksums": CHECKSUMS,
        },
    }
    title = (
        f"{beam.name}, {args.modes} modes planned, {truth.modes}-mode "
        f"{'nonlinear ' if truth.nonlinear else ''}truth, "
        f"EI x{truth.stiffness:g}"
    )
    with output_directory(out, force=args.force) as tmp:
        progress(0.92, "figures")
        plot.save_figure(
            plot.tracking_figure(
                r.closed.t,
                r.closed.tip_error,
                r.open.tip_error,
                t1=r.t1,
                band=r.band,
                ylabel="tip position error [mm]",
                title=f"Tip tracking error: {title}",
            ),
            tmp / "tip_error.png",
        )
        plot.save_figure(
            plot.tracking_figure(
                r.closed.t,
                r.closed.tip_deflection,
                r.open.tip_deflection,
                t1=r.t1,
                band=r.band,
                ylabel="tip deflection w(l) [mm]",
                title=f"Tip deflection: {title}",
            ),
            tmp / "tip_deflection.png",
        )
        atomic_write_text(tmp / "track.json", json.dumps(doc, indent=2, allow_nan=False) + "\n")
        raise_if_signalled()
    progress.clear()

    def settle(x: float) -> str:
        return f"{x:.3f} s after t1" if math.isfinite(x) else "not within the run"

    m = r.margins
    lines = [
        f"{beam.name}: {args.angle:g} deg in {args.time:g} s, {args.modes} modes planned, "
        f"tracked at {args.rate:g} Hz on a {truth.modes}-mode "
        f"{'nonlinear' if truth.nonlinear else 'linear'} truth (EI "
        f"x{truth.stiffness:g}, payload {truth.payload:g} kg, damping {truth.damping:g})",
        f"  tip settles (+-{1e3 * r.band:g} mm)  {settle(r.settling_time)} with feedback; "
        f"{settle(r.open_loop_settling_time)} without",
        f"  tip error after t1+{r.window:g}s  {1e3 * r.peak_tip_error_after:.3g} mm with "
        "feedback; "
        f"{1e3 * r.open_loop_peak_tip_error_after:.3g} mm without",
        f"  energy after t1+{r.window:g}s     {r.residual_energy:.2e} J with feedback; "
        f"{r.open_loop_residual_energy:.2e} J without",
        f"  peak torque           {r.peak_torque:.4g} N m",
    ]
    if m is not None:
        lines.append(
            f"  loop margins          gain {m['gain_margin']:.3g}, phase "
            f"{m['phase_margin']:.3g} deg, stability {m['stability_margin']:.3g} (nominal "
            f"{args.modes}-mode model, at the plant input)"
        )
    lines.append(f"  wrote {out}/: track.json tip_error.png tip_deflection.png")
    print("\n".join(lines))
    return 0


if __name__ == "__main__":
    sys.exit(main())
