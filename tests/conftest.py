"""Shared test settings: hypothesis's "ci" profile, rerun's analytics off, optional extras.

``CI=true`` (as CI services set it) makes every property test derandomised: the same
examples on every run, so a CI failure reproduces and CI time is stable. Locally the default
profile draws new examples each run.

Rerun's usage analytics are off for the whole run, in this process and every process it
starts (``pgpp``, the ``rerun`` viewer and ``rerun rrd``): rerun turns them off when the
variable ``CI`` exists, whatever its value, so a local run gets ``CI=""`` (which leaves the
"ci" profile above unloaded) and ``FORCE_RERUN_ANALYTICS`` is removed.
tests/test_docs_rerun.py checks that ``rerun`` says so.

Two tiers: ``pytest -m "not slow"`` (``make test-fast``) leaves out the tests marked
``slow``; ``make test`` runs everything.

The extras: a test marked ``@pytest.mark.ompl`` (the OMPL peers, ``.[peers]``) or
``@pytest.mark.matplotlib`` (pictures, ``.[plot]``) is skipped, with the reason, where that
package is not installed; each test needing one says so with the marker, not by failing.
"""

from __future__ import annotations

import importlib.util
import os

import pytest
from hypothesis import settings

settings.register_profile("ci", derandomize=True, deadline=None, print_blob=True)

if os.environ.get("CI", "").strip().lower() in ("1", "true", "yes"):
    settings.load_profile("ci")

# After the profile: hypothesis read CI at its import already.
os.environ.setdefault("CI", "")
os.environ.pop("FORCE_RERUN_ANALYTICS", None)

EXTRAS = {"ompl": "peers", "matplotlib": "plot"}


def installed(module: str) -> bool:
    """``module`` can be imported (found without importing it)."""
    try:
        return importlib.util.find_spec(module) is not None
    except (ImportError, ValueError):  # a parent package missing, or a None in sys.modules
        return False


# Whole modules of the slow tier, marked here (their files are another's to edit):
# tests/test_sweep.py's 100-run sweep fixture and its Dask clusters.
SLOW_MODULES = {"test_sweep.py"}


def pytest_collection_modifyitems(items: list[pytest.Item]) -> None:
    for item in items:
        if item.path.name in SLOW_MODULES:
            item.add_marker(pytest.mark.slow)


def pytest_runtest_setup(item: pytest.Item) -> None:
    for module, extra in EXTRAS.items():
        if item.get_closest_marker(module) is not None and not installed(module):
            pytest.skip(f"needs {module}: pip install -e '.[{extra}]'")
