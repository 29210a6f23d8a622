"""The ``hubbeam`` console entry point: quiet on a signal even before the CLI has loaded.

Until :func:`hubbeam.cli.main` installs its own handlers, Ctrl-C or SIGTERM would print a
Python traceback from whatever module is being imported (numpy, at start-up). The handlers
installed here end the process with one line and the documented exit code instead.
"""

from __future__ import annotations

import os
import signal
import sys


def _quit(signum: int, frame: object) -> None:
    """End at once: nothing has been written yet, so there is nothing to clean up."""
    interrupted = signum == signal.SIGINT
    message = "interrupted" if interrupted else "terminated (SIGTERM)"
    sys.stderr.write(f"hubbeam: error: {message}\n")
    sys.stderr.flush()
    os._exit(130 if interrupted else 143)


def main() -> None:
    """Install the early handlers, then run :func:`hubbeam.cli.main`."""
    signal.signal(signal.SIGINT, _quit)
    signal.signal(signal.SIGTERM, _quit)
    from .cli import main as cli_main

    raise SystemExit(cli_main())
