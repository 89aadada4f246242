"""The tether: the tendons' bundle that leaves the robot's base and runs down the tube to the
servos. Three loads on the base come from it (docs/locomote.md, "The tether"):

- its **weight along the slope**, ``m' L g sin(slope)``, down the tube (``m'`` the mass per
  length, ``L`` the length in the tube): in a vertical tube the whole tether hangs from the
  base;
- its **drag**: dry friction of the length lying on the wall, at most
  ``mu_t m' L g cos(slope)``, against the base's motion along the axis. In the scene it is a
  spatial tendon from the tube's entrance to the base with that ``frictionloss``, so MuJoCo
  resolves the stick and the slip;
- its **twist**: the base's roll winds it up, and it returns ``k_t / L`` per radian (``k_t``
  the torque a metre of it returns per radian).

Defaults (``ujtool.io.description.Tether``): three PTFE Bowden liners of 1 mm bore and 2 mm
outside (PTFE 2.2 g/cm^3: 5.2 g/m each) with their braided lines, 16 g/m; PTFE on the wall
0.3; torsion: three tubes of GJ = G pi (D^4 - d^4) / 32 = 0.2 GPa x 1.47 mm^4 = 0.29 N m^2
each (x 1000 mm / 1 m: 0.29 N mm/rad for a metre), 0.9 for the bundle.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from ..io.description import Robot

G = 9.81


@dataclass(frozen=True)
class TetherLoad:
    """One tether in one tube: its length (mm), mass per length (g/m), friction on the wall
    and torsional stiffness (N mm/rad for a metre)."""

    length_mm: float
    mass_per_length_g_m: float
    friction: float
    torsional_stiffness: float

    @property
    def weight_n(self) -> float:
        return self.mass_per_length_g_m * 1e-3 * self.length_mm * 1e-3 * G

    def along_slope_n(self, slope_deg: float) -> float:
        """Its weight's pull down the tube (N)."""
        return self.weight_n * math.sin(math.radians(slope_deg))

    def drag_n(self, slope_deg: float) -> float:
        """The most its friction on the wall holds against the base's motion (N)."""
        return self.friction * self.weight_n * math.cos(math.radians(slope_deg))

    @property
    def torsion_nm_per_rad(self) -> float:
        """The torque (N m) it returns per radian of the base's roll."""
        if self.length_mm <= 0:
            return 0.0
        return self.torsional_stiffness * 1e-3 * (1000.0 / self.length_mm)

    @property
    def is_inert(self) -> bool:
        """No weight, no drag, no twist: as if there were none."""
        return self.weight_n == 0.0 and self.torsional_stiffness == 0.0 or self.length_mm == 0

    def to_json(self) -> dict[str, float]:
        return {"length_mm": round(self.length_mm, 3),
                "mass_per_length_g_m": self.mass_per_length_g_m, "friction": self.friction,
                "torsional_stiffness_nmm_per_rad_m": self.torsional_stiffness,
                "weight_n": round(self.weight_n, 6)}


def tether_of(robot: Robot, behind_mm: float) -> TetherLoad:
    """The description's tether; its length, unless given, the ``behind_mm`` of tube behind
    the robot."""
    t = robot.tether
    return TetherLoad(behind_mm if t.length is None else float(t.length),
                      float(t.mass_per_length), float(t.friction), float(t.torsional_stiffness))
