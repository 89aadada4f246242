"""Shared fixtures: bundled designs, the SPEC conformance cases."""

from __future__ import annotations

import json
import multiprocessing
import os
from pathlib import Path

import pytest

import ujtool

ROOT = Path(__file__).resolve().parents[1]
DESIGNS = ROOT / "designs"
_SHARED = ROOT.parent / "shared" / "conformance" / "estimate.json"
# The contract lives in ../shared; a copy is kept for checkouts without it.
_COPY = ROOT / "tests" / "data" / "conformance_estimate.json"
CONFORMANCE = _SHARED if _SHARED.is_file() else _COPY


@pytest.fixture(scope="session")
def prototype() -> ujtool.Robot:
    return ujtool.load(DESIGNS / "ujtdcr-170.yaml")


@pytest.fixture(scope="session")
def locomotion() -> ujtool.Robot:
    return ujtool.load(DESIGNS / "locomotion-helix.yaml")


@pytest.fixture(scope="session")
def conformance() -> dict:
    return json.loads(CONFORMANCE.read_text())


@pytest.hookimpl(tryfirst=True)  # before -m deselection
def pytest_itemcollected(item: pytest.Item) -> None:
    """The confusion matrix's tests read whole diagnoses: slow (make test-fast leaves them
    out)."""
    if "confusion" in getattr(item, "fixturenames", ()):
        item.add_marker(pytest.mark.slow)


@pytest.hookimpl(trylast=True)  # after -k/-m deselection: only tests that will run count
def pytest_collection_modifyitems(config: pytest.Config, items: list[pytest.Item]) -> None:
    """Tests that read the confusion matrix run last, so every other test runs while its
    diagnoses do (see ``confusion_runs``)."""
    waits = [item for item in items if "confusion" in getattr(item, "fixturenames", ())]
    config.stash[_WANTS_CONFUSION] = bool(waits)
    items[:] = [item for item in items if item not in waits] + waits


_WANTS_CONFUSION = pytest.StashKey[bool]()


@pytest.fixture(scope="session", autouse=True)
def confusion_runs(request: pytest.FixtureRequest, tmp_path_factory: pytest.TempPathFactory):
    """The discrepancy confusion matrix (eighteen whole diagnoses, tests/support/diagnose.py),
    started in two worker processes as the session begins, when a selected test needs
    it: they run at a lower priority while the other tests do, so the suite takes about
    the longer of the two instead of their sum, and timing-sensitive tests (the servo
    runs) keep the processor they need. test_diagnose's ``confusion`` collects them."""
    if not request.config.stash.get(_WANTS_CONFUSION, False):
        yield {}
        return
    from tests.support.diagnose import case, jobs

    root = tmp_path_factory.mktemp("confusion")
    pool = multiprocessing.get_context("fork").Pool(2, initializer=os.nice, initargs=(10,))
    try:
        yield {name: pool.apply_async(case, (job,)) for name, job in jobs(root).items()}
    finally:
        pool.terminate()  # a run stopped early does not wait for diagnoses nobody reads
        pool.join()
