"""Shared fixtures: bundled designs, the SPEC conformance cases."""

from __future__ import annotations

import json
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
