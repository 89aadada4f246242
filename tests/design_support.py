"""The bundled prototype as `design parts` can build it, for the design tests.

The joint module is a ring cut through the tube's whole wall, so a tendon can cross a joint
only through the module's open centre (a laser slot from edge to edge would cut the ring
apart). The bundled descriptions route their tendons inside the wall, and the description
validator rejects helical radii below the tube's inner radius. So this variant is built in
code: the bundled geometry (tube, joint, links) with the three tendons moved to radius
4.0 mm, where they cross inside the 4.5 mm bore, and 6 mm link bores that give their
channels a printed wall.
"""

from __future__ import annotations

from pathlib import Path

import ujtool

ROOT = Path(__file__).resolve().parents[1]
PROTOTYPE = ROOT / "designs" / "ujtdcr-170.yaml"
BORE_TENDONS = [dict(radius=4.0, azimuth=0.0, twist=0.0),
                dict(radius=4.0, azimuth=20.0, twist=12.0),
                dict(radius=4.0, azimuth=340.0, twist=-12.0)]


def bore_routed(robot: ujtool.Robot | None = None, **manufacturing) -> ujtool.Robot:
    """The prototype (or ``robot``) with tendons through the joint modules' open centre."""
    robot = robot or ujtool.load(PROTOTYPE)
    if robot.joint.half_gap < 5.25:  # the bundled file's 1.5 mm cannot hold a 25 deg relief
        robot = robot.model_copy(update={"joint": robot.joint.model_copy(
            update={"half_gap": 5.25})})
    tendons = [t.model_copy(update=u) for t, u in zip(robot.tendons, BORE_TENDONS, strict=True)]
    man = robot.manufacturing.model_copy(update={"link_inner_diameter": 6.0, **manufacturing})
    return robot.model_copy(update={"tendons": tendons, "manufacturing": man})


def with_tendon(robot: ujtool.Robot, i: int, **update) -> ujtool.Robot:
    tendons = list(robot.tendons)
    tendons[i] = tendons[i].model_copy(update=update)
    return robot.model_copy(update={"tendons": tendons})
