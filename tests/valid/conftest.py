"""Every case of tests/valid carries the ``valid`` marker: the generated suite over the
product of valid features (a pairwise sample here; benchmarks/valid_full.py runs the
full product)."""
from pathlib import Path

import pytest

_HERE = Path(__file__).resolve().parent


def pytest_collection_modifyitems(config: pytest.Config, items: list[pytest.Item]) -> None:
    for item in items:
        if _HERE in Path(str(item.fspath)).resolve().parents:
            item.add_marker(pytest.mark.valid)
