"""Exudyn for the tests that drive it as a live client (marker ``exudyn``): skipped when
it is not installed, a failure under CI=true (.ci/setup.sh installs it)."""
import os

import pytest


def _exudyn():
    try:
        import exudyn
    except ImportError as exc:
        if os.environ.get("CI") == "true":
            pytest.fail(f"exudyn is required under CI=true (.ci/setup.sh installs it): {exc}")
        pytest.skip(f"exudyn not installed: {exc}")
    return exudyn
