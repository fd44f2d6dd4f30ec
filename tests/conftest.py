import sys
from pathlib import Path

# the shared problem set (tests/problems.py) is imported by several test files
sys.path.insert(0, str(Path(__file__).parent))


def pytest_addoption(parser):
    parser.addoption(
        "--run-slow", action="store_true", default=False,
        help="also run the tests marked slow (real training; not in CI)",
    )  # fmt: skip


def pytest_collection_modifyitems(config, items):
    if config.getoption("--run-slow"):
        return
    import pytest

    skip = pytest.mark.skip(reason="slow (real training): run with --run-slow")
    for item in items:
        if "slow" in item.keywords:
            item.add_marker(skip)
