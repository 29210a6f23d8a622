"""Test configuration: Hypothesis profiles.

``ci`` (chosen when the environment has ``CI`` set, as ``.ci/run`` does) is derandomized:
every run draws the same examples, so a failure in CI replays exactly on a developer's
machine with ``HYPOTHESIS_PROFILE=ci``; it also prints the blob that reproduces a failing
example. ``dev`` (the default elsewhere) draws new examples each run to find new failures.
Per-test ``@settings(max_examples=...)`` still apply on top of either profile.
"""

from __future__ import annotations

import os

from hypothesis import HealthCheck, settings

settings.register_profile(
    "ci",
    derandomize=True,
    deadline=None,
    print_blob=True,
    suppress_health_check=[HealthCheck.too_slow],
)
settings.register_profile("dev", deadline=None, print_blob=True)
settings.load_profile(
    os.environ.get("HYPOTHESIS_PROFILE", "ci" if os.environ.get("CI") else "dev")
)
