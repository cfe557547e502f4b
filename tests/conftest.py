"""Shared test settings: hypothesis's "ci" profile, loaded when the environment says CI.

``CI=true`` (as CI services set it) makes every property test derandomised: the same
examples on every run, so a CI failure reproduces and CI time is stable. Locally the default
profile draws new examples each run.
"""

from __future__ import annotations

import os

from hypothesis import settings

settings.register_profile("ci", derandomize=True, deadline=None, print_blob=True)

if os.environ.get("CI", "").strip().lower() in ("1", "true", "yes"):
    settings.load_profile("ci")
