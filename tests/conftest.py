import os
import sys
from pathlib import Path

import pytest
from hypothesis import HealthCheck, settings

# the shared problem set (tests/problems.py) is imported by several test files
sys.path.insert(0, str(Path(__file__).parent))

# Hypothesis budgets: "ci" (the default) keeps the suite fast and is derandomised (the
# same examples every run, so a CI failure is reproduced by re-running it, and a pass
# is not luck of the draw); HYPOTHESIS_PROFILE=dev or =long draws new examples each
# run, on more of them, to search for failures.  The slow-marked long versions (more
# examples, real training) set their own budget and run with --run-slow.
_common = {"deadline": None, "suppress_health_check": [HealthCheck.too_slow]}
settings.register_profile("ci", max_examples=20, derandomize=True, database=None, **_common)
settings.register_profile("dev", max_examples=100, **_common)
settings.register_profile("long", max_examples=1000, **_common)
settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", "ci"))


def pytest_addoption(parser: pytest.Parser) -> None:
    parser.addoption(
        "--run-slow",
        action="store_true",
        default=False,
        help="also run the slow-marked tests (long property runs, real training; not in CI)",
    )


def pytest_collection_modifyitems(config: pytest.Config, items: list[pytest.Item]) -> None:
    if config.getoption("--run-slow"):
        return
    skip = pytest.mark.skip(reason="slow: run with --run-slow")
    for item in items:
        if "slow" in item.keywords:
            item.add_marker(skip)


@pytest.fixture(autouse=True, scope="session")
def _sb3_logs_in_the_session_tmp(tmp_path_factory: pytest.TempPathFactory) -> None:
    """SB3 makes a folder in the system's temp dir for every model that has no log
    folder; give it the session's own instead (pytest cleans it up)."""
    os.environ.setdefault("SB3_LOGDIR", str(tmp_path_factory.mktemp("sb3")))
