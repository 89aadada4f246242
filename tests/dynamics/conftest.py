"""Built robots shared by the dynamics tests (building the parts takes seconds)."""

from __future__ import annotations

from functools import cache
from pathlib import Path

from ujtool.dynamics.robot import PhysicalRobot, physical_robot
from ujtool.io.description import load

DESIGNS = Path(__file__).resolve().parents[2] / "designs"


@cache
def built(name: str, check: bool = True) -> PhysicalRobot:
    return physical_robot(load(DESIGNS / f"{name}.yaml"), check=check)
