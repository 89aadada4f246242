"""Where a locomotion run's robot lies: the tube's length for the run, the robot laid in it
(``placement_for``), and the exact bore a running scene keeps under its links (``Bore``).
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from .mjcf import Placement
from .tube import MARGIN_MM, Wall, wall_for

#: The bore's planes are put under their spheres every this many physics steps (2 ms at
#: the default step: a rolling link moves a few microns in that time).
PLACE_EVERY = 4


if TYPE_CHECKING:
    from .robot import PhysicalRobot
    from .tether import TetherLoad
    from .tube import Tube

Array = NDArray[np.float64]


def placement_for(phys: PhysicalRobot, wall: Wall, pointing: int,
                  tether: TetherLoad | None, sense: int) -> Placement:
    """The robot straight in the middle of the tube, resting on the wall's bottom (down
    across the axis; centred in a vertical tube), ``pointing`` -1 tip first down the axis;
    the tether's entrance at the end of the tube behind the gait's ``sense``."""
    tube = wall.tube
    robot = phys.robot
    middle = (wall.length - pointing * robot.length_mm) / 2
    s = math.radians(tube.slope_deg)
    down = np.array([math.sin(s), 0.0, -math.cos(s)])  # across the axis, toward the ground
    rest = tube.radius - phys.contact_radius_mm - wall.radius_error_mm - 0.01
    offset = down * rest if math.cos(s) > 1e-2 else np.zeros(3)
    start = tube.axis * middle + offset
    entrance = 0.0 if sense > 0 else wall.length
    if tether is None or tether.is_inert:
        return Placement(wall, pointing, start, entrance)
    return Placement(wall, pointing, start, entrance, tether.drag_n(tube.slope_deg), True)


def tube_length(phys: PhysicalRobot, cycles: float) -> float:
    """A tube long enough for the robot and twice what the gait could carry it."""
    travel = 2 * 2 * math.pi * phys.contact_radius_mm * (cycles + 1)
    return phys.robot.length_mm + 2 * (travel + MARGIN_MM)


def wall_of(phys: PhysicalRobot, tube: Tube, cycles: float) -> Wall:
    return wall_for(tube, phys.contact_radius_mm, tube_length(phys, cycles))


class Bore:
    """The exact bore of a running scene: before a step, each body's plane (``bore<k>``,
    a mocap body) is put tangent to the bore under that body's contact sphere, its normal
    radial. A sphere and its plane then touch as the sphere and the cylinder would (the
    plane and the bore agree at the tangent point; between two placings a sphere moves by
    microns)."""

    def __init__(self, model: Any, data: Any, tube: Tube, spheres: list[int]) -> None:
        self.data, self.spheres = data, spheres
        self.mocap = np.array([model.body_mocapid[model.body(f"bore{k}").id]
                               for k in range(len(spheres))])
        self.axis = tube.axis
        self.radius = tube.radius * 1e-3
        self.ref = np.array([math.sin(math.radians(tube.slope_deg)), 0.0,
                             -math.cos(math.radians(tube.slope_deg))])
        if np.linalg.norm(self.ref) < 1e-9 or abs(self.ref @ self.axis) > 1e-6:
            self.ref = np.cross(self.axis, [0.0, 1.0, 0.0])
        self.ref /= np.linalg.norm(self.ref)
        frame = np.column_stack([self.axis, np.cross(-self.ref, self.axis), -self.ref])
        import mujoco

        self.q0 = np.zeros(4)
        mujoco.mju_mat2Quat(self.q0, frame.ravel())
        self.out = np.tile(self.ref, (len(spheres), 1))
        self.last: Array | None = None
        self.a_dot_q = float(self.axis @ self.q0[1:])
        self.a_q_sum = self.q0[0] * self.axis + np.cross(self.axis, self.q0[1:])

    def place(self) -> None:
        """Each plane under where its sphere will be, on average, over the steps until the
        next placing: ``geom_xpos`` is the state the last step started from, so the
        centres are carried ahead by their velocity (from the last placing) by
        ``(PLACE_EVERY + 1) / 2`` steps. A plane placed where the sphere was, not where it
        is, would lag it; the lag feeds a sideways rocking of the robot on the wall's
        bottom that nothing damps."""
        now = self.data.geom_xpos[self.spheres].copy()
        if self.last is None:
            c = now
        else:
            c = now + (now - self.last) * ((PLACE_EVERY + 1) / 2 / PLACE_EVERY)
        self.last = now
        a = self.axis
        along = c @ a
        radial = c - along[:, None] * a
        norm = np.sqrt((radial * radial).sum(axis=1))
        ok = norm > 1e-9
        self.out[ok] = radial[ok] / norm[ok, None]
        out = self.out
        ref = self.ref
        # the angle about the axis from the reference direction to each body's
        across = np.array([ref[1] * out[:, 2] - ref[2] * out[:, 1],
                           ref[2] * out[:, 0] - ref[0] * out[:, 2],
                           ref[0] * out[:, 1] - ref[1] * out[:, 0]]).T @ a
        half = 0.5 * np.arctan2(across, out @ ref)
        w, s = np.cos(half), np.sin(half)
        q0 = self.q0
        # (w, s a) * q0: the turn about the axis after the plane's frame at the reference
        self.data.mocap_pos[self.mocap] = along[:, None] * a + out * self.radius
        self.data.mocap_quat[self.mocap, 0] = w * q0[0] - s * self.a_dot_q
        self.data.mocap_quat[self.mocap, 1:] = (w[:, None] * q0[1:]
                                                + s[:, None] * self.a_q_sum)
