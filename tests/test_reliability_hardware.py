"""Bad input and faults of the descriptions and the servo runs, in the reliability table's
form (see test_reliability.py); filled by the description and actuate suites."""

from __future__ import annotations

HARDWARE_CASES: dict[str, object] = {}
