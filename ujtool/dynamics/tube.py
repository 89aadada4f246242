"""The tube a robot rolls in: its bore, slope and wall (``Tube``, which checks its own
numbers), and the wall as a scene has it (``Wall``).

MuJoCo collides a mesh as its convex hull, so the inside of a hollow cylinder needs
another form. ``locomote`` gives each link a plane of its own, tangent to the bore under
the link and moved there before every physics step (``scene.Bore``): the contact is the
exact bore's, one per link, with a radial normal. A scene that must stand on its own (the
exported MJCF) has a ring of ``segments`` capsules along the axis instead, each tangent to
the bore and overlapping its neighbours, each a static body of its own. A link's contact
sphere of radius r touches that ring's bore exactly on a capsule and sits ``wall_error``
further out in the groove between two; the ring takes the fewest capsules (a multiple of
4) whose groove error is within ``TOLERANCE_MM``, of a radius that grows with the bore (a
fifth of its radius, at least 2 mm). In the groove a link touches two capsules, whose
normals lean about 180/N degrees either side of the radial: a soft wall, into which the
links sink deeper than the groove, then holds each link at two points, which rolling
drives against each other. That is why the simulation does not use the ring.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from ..errors import ArgumentError, InfeasibleArgumentError
from .contact import MATERIALS, Material

Array = NDArray[np.float64]

#: The widest bore simulated (mm).
MAX_BORE_MM = 1000.0
#: Wall friction coefficients accepted (0: frictionless).
MAX_WALL_FRICTION = 100.0
#: Largest radial error of the capsule ring for a link's contact sphere (mm).
TOLERANCE_MM = 0.05
#: Smallest capsule radius (mm).
MIN_CAPSULE_MM = 2.0
#: Most capsules in a ring.
MAX_SEGMENTS = 1024
#: Room in the tube beyond the robot at each end (mm), plus what the gait could travel.
MARGIN_MM = 40.0


@dataclass(frozen=True)
class Tube:
    """A straight tube (mm, deg): its bore, its slope (its axis rises from the world origin
    along ``(cos slope, 0, sin slope)``; negative: downhill), the wall's material (one of
    ``MATERIALS``: its modulus sets the contact's stiffness) and friction coefficient
    (default: the material's). Refuses, with one-line errors, numbers that are not a tube."""

    inner_diameter: float
    slope_deg: float = 0.0
    material: str = "rubber"
    wall_friction: float | None = None

    def __post_init__(self) -> None:
        d = self.inner_diameter
        if not math.isfinite(d) or not 0 < d <= MAX_BORE_MM:
            raise ArgumentError("tube_inner_diameter", f"must be a bore of more than 0 and "
                                f"at most {MAX_BORE_MM:g} mm, got {d:.6g}")
        s = self.slope_deg
        if not math.isfinite(s) or not -90.0 <= s <= 90.0:
            raise ArgumentError("slope_deg", f"must be within -90..90 deg (0 horizontal, 90 "
                                f"vertical up), got {s:.6g}")
        if self.material not in MATERIALS:
            raise ArgumentError("tube_material", f"must be one of {', '.join(MATERIALS)}, "
                                f"got {self.material!r}")
        mu = self.wall.wall_friction if self.wall_friction is None else self.wall_friction
        if not math.isfinite(mu) or not 0.0 <= mu <= MAX_WALL_FRICTION:
            raise ArgumentError("wall_friction", f"must be within 0..{MAX_WALL_FRICTION:g} "
                                f"(0: frictionless), got {mu:.6g}")
        object.__setattr__(self, "wall_friction", float(mu))

    @property
    def wall(self) -> Material:
        return MATERIALS[self.material]

    @property
    def friction(self) -> float:
        """The wall friction coefficient in force (given or the material's)."""
        return float(self.wall_friction)  # type: ignore[arg-type]

    @property
    def radius(self) -> float:
        return self.inner_diameter / 2

    @property
    def axis(self) -> Array:
        s = math.radians(self.slope_deg)
        return np.array([math.cos(s), 0.0, math.sin(s)])

    def check_fits(self, robot_diameter_mm: float) -> None:
        """Refuse a bore no wider than the robot."""
        if self.inner_diameter <= robot_diameter_mm:
            raise InfeasibleArgumentError(
                "tube_inner_diameter", f"must be wider than the robot ({robot_diameter_mm:g}"
                " mm across its links)", f"{self.inner_diameter:g} mm")

    def to_json(self) -> dict[str, object]:
        return {"inner_diameter_mm": self.inner_diameter, "slope_deg": self.slope_deg,
                "material": self.material, "wall_friction": self.friction}


@dataclass(frozen=True)
class Wall:
    """A tube's wall as a scene has it (mm): its length along the axis and, for a ring of
    capsules (``capsules`` True: the exported scene), their number and radius; else
    (``locomote``) an exact bore, one plane tangent to it under each link."""

    tube: Tube
    length: float
    contact_radius_mm: float
    capsules: bool = False
    segments: int = 0
    capsule_radius_mm: float = 0.0

    @property
    def radius_error_mm(self) -> float:
        """How much further from the axis than on a true bore a link's sphere gets (in the
        groove between two capsules; 0 on the exact bore)."""
        if not self.capsules:
            return 0.0
        return wall_error(self.tube.radius, self.segments, self.contact_radius_mm,
                          self.capsule_radius_mm)


def wall_for(tube: Tube, contact_radius_mm: float, length_mm: float,
             capsules: bool = False) -> Wall:
    """The wall of ``tube`` for a link's contact sphere of ``contact_radius_mm``,
    ``length_mm`` long (``capsules``: as a ring of capsules); a bore the robot does not fit
    in is refused."""
    tube.check_fits(2 * contact_radius_mm)
    if not capsules:
        return Wall(tube, length_mm, contact_radius_mm)
    rc = max(MIN_CAPSULE_MM, tube.radius / 5)
    n = segments_for(tube.radius, contact_radius_mm, TOLERANCE_MM, rc)
    return Wall(tube, length_mm, contact_radius_mm, True, n, rc)


def wall_error(bore_radius: float, segments: int, sphere_radius: float,
               capsule_radius: float) -> float:
    """The groove error of a capsule ring (mm): with capsule centres at C = R + rc, a sphere
    touching two neighbours sits on their bisector at x = C cos(pi/N) - sqrt((r + rc)^2 -
    C^2 sin(pi/N)^2) from the axis, instead of R - r on a true bore. Infinite when the
    sphere would pass between two capsules."""
    half = math.pi / segments
    rc = capsule_radius
    c = bore_radius + rc
    reach = (sphere_radius + rc) ** 2 - (c * math.sin(half)) ** 2
    if reach <= 0:
        return math.inf
    x = c * math.cos(half) - math.sqrt(reach)
    return x - (bore_radius - sphere_radius)


def segments_for(bore_radius: float, sphere_radius: float, tolerance_mm: float,
                 capsule_radius: float) -> int:
    """Fewest capsules (a multiple of 4, at least 12, each overlapping its neighbours) whose
    groove error is within tolerance for a contact sphere of ``sphere_radius``."""
    n = 12
    while n < MAX_SEGMENTS and (
            wall_error(bore_radius, n, sphere_radius, capsule_radius) > tolerance_mm
            or (bore_radius + capsule_radius) * math.sin(math.pi / n) >= capsule_radius):
        n += 4
    if wall_error(bore_radius, n, sphere_radius, capsule_radius) > tolerance_mm:
        raise ArgumentError("tube_inner_diameter", f"a bore of {2 * bore_radius:g} mm would "
                            f"need more than {MAX_SEGMENTS} wall capsules for links of "
                            f"{2 * sphere_radius:g} mm; export a narrower tube")
    return n
