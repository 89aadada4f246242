"""Contacts and joint stops with physical numbers: a Hertz estimate of the wall's
compliance, and MuJoCo's soft constraints set from a stiffness in N/m (or N m/rad) rather
than from a time constant.

**MuJoCo's soft constraints in force terms.** MuJoCo gives a violated constraint the
reference acceleration ``a_ref = -B v - K d r`` and solves for the force with the
regularizer ``R = (1 - d) / d * A`` (``A``: the constraint's approximate inverse inertia,
``efc_diagApprox``, for a contact the sum of the two bodies' ``body_invweight0``, fixed at
compile time; ``d``: the impedance, ``solimp``). At rest ``R f = a_ref``, so a penetration r
carries the force ``f = K d^2 r / ((1 - d) A)``; with the direct form of ``solref`` (both
numbers negative, ``K = -solref[0] / d^2``, ``B = -solref[1] / d``) and a flat impedance
(``solimp[0] == solimp[1] == d``) that is::

    f = -solref[0] r / ((1 - d) A)   and the damping force  -solref[1] v / ((1 - d) A).

So a contact of stiffness k (N/m) and damping c (N s/m) has ``solref = (-k (1-d) A,
-c (1-d) A)``, whatever the bodies weigh: the force per millimetre of indentation is the
wall's, not a function of the links' mass. The same constraint moves, in its normal
direction, as if its inertia were ``1 / ((1 - d) A)``: with ``d`` near 1 the normal
mode is slow enough for the time step while the static compliance stays exact. That is
the one thing the impedance changes: slides and rolls are tangential, and the friction
rows' regularizer (``R / impratio``) shrinks with ``1 - d``, so the friction gets harder,
not softer. ``soft_constraint`` takes ``1 - d = 0.01``, smaller where a stiff wall needs
it to keep the normal mode's angular frequency ``sqrt(k (1 - d) A)`` within MuJoCo's own
safety bound (a time constant of at least two steps), and damps it critically.

**Hertz.** A link touches the bore through a sphere of its outer radius r (the MJCF's
contact sphere) inside a cylinder of radius R: the principal relative curvatures are
``1/r - 1/R`` round the bore and ``1/r`` along it, so the equivalent radius is
``R_e = ((1/r - 1/R) / r)^(-1/2)``. With the effective modulus
``1/E* = (1 - nu_wall^2)/E_wall + (1 - nu_link^2)/E_link`` a force F indents
``delta = (3 F / (4 E* sqrt(R_e)))^(2/3)`` (Johnson, *Contact Mechanics*, ch. 4). Hertz's
spring stiffens with the load; each link's contact is the secant ``F / delta(F)`` at the
force that link carries (``locomote`` updates it every control period).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

#: MuJoCo's largest impedance (mjMAXIMP).
MAX_IMPEDANCE = 0.9999
#: The most a soft constraint's impedance is lowered: 1 - d at most this, so that the
#: constraint's normal inertia 1 / ((1 - d) A) is at most twice the body's own.
MAX_SLACK = 0.35
#: A wall contact's impedance is raised no further than 1 - d = this (its normal inertia at
#: most ten times the body's): a wall stiffer than the time step then resolves is softened
#: to the stiffest it does (``SoftConstraint.capped``).
MIN_SLACK = 0.1
#: A soft constraint's normal mode turns at most this many radians per time step (MuJoCo's
#: own safety, a time constant of two steps, is 0.5).
OMEGA_STEPS = 0.5


@dataclass(frozen=True)
class Material:
    """A solid's elastic constants (Pa, dimensionless) and, for a tube's wall, the friction
    coefficient of printed links on it, with where the numbers come from."""

    name: str
    modulus_pa: float
    poisson: float
    wall_friction: float
    source: str


#: The printed links (PLA, ``manufacturing.link_density`` 1.2 g/cm^3).
LINK_MATERIAL = Material("pla", 3.5e9, 0.36, math.nan,
                         "printed PLA: E 2.7-4 GPa, nu 0.36 (supplier data sheets)")

#: Tube materials ``--tube-material`` offers (docs/locomote.md, "The wall").
MATERIALS: dict[str, Material] = {
    "rubber": Material("rubber", 3.0e6, 0.5, 0.8,
                       "natural or silicone rubber tubing of Shore 50-60 A: E 2-5 MPa, "
                       "incompressible; printed PLA on rubber grips at 0.6-1.0"),
    "pvc": Material("pvc", 3.0e9, 0.38, 0.4,
                    "rigid PVC pipe: E 2.4-4.1 GPa, nu 0.38; plastic on PVC 0.3-0.5"),
    "steel": Material("steel", 200e9, 0.29, 0.3,
                      "steel tube: E 190-210 GPa, nu 0.29; dry PLA on steel 0.2-0.4"),
}


def effective_modulus(wall: Material, link: Material = LINK_MATERIAL) -> float:
    """Hertz's E* (Pa) of a link on the wall."""
    return 1.0 / ((1 - wall.poisson ** 2) / wall.modulus_pa
                  + (1 - link.poisson ** 2) / link.modulus_pa)


def equivalent_radius_mm(link_radius_mm: float, bore_radius_mm: float) -> float:
    """R_e (mm) of a sphere of the link's radius inside the bore."""
    across = 1.0 / link_radius_mm - 1.0 / bore_radius_mm
    return 1.0 / math.sqrt(across / link_radius_mm)


def hertz_indentation_mm(force_n: float, modulus_pa: float, radius_mm: float) -> float:
    """Hertz's indentation (mm) under ``force_n`` for E* (Pa) and R_e (mm)."""
    if force_n <= 0:
        return 0.0
    depth_m = (3 * force_n / (4 * modulus_pa * math.sqrt(radius_mm * 1e-3))) ** (2 / 3)
    return depth_m * 1e3


def hertz_secant(force_n: float, modulus_pa: float, radius_mm: float) -> float:
    """The linear spring (N/m) that indents as Hertz's does at ``force_n``."""
    return force_n / (hertz_indentation_mm(force_n, modulus_pa, radius_mm) * 1e-3)


@dataclass(frozen=True)
class SoftConstraint:
    """MuJoCo's ``solref`` and ``solimp`` for a physical stiffness, and what they give."""

    solref: tuple[float, float]
    solimp: tuple[float, float, float, float, float]
    stiffness: float     # as simulated (N/m or N m/rad): the one asked, unless capped
    capped: bool         # the time step could not resolve the stiffness asked


def soft_constraint(stiffness: float, invweight: float, timestep: float,
                    damping_ratio: float = 1.0, min_slack: float | None = None,
                    omega_steps: float = OMEGA_STEPS) -> SoftConstraint:
    """``solref``/``solimp`` of a constraint of ``stiffness`` (force per unit of violation)
    on a degree of freedom of inverse inertia ``invweight`` (MuJoCo's diagApprox), critically
    damped at ``damping_ratio`` 1, resolvable at ``timestep``."""
    omega_max = omega_steps / timestep
    slack = min(MAX_SLACK, omega_max ** 2 / (stiffness * invweight))
    floor = min_slack if min_slack is not None else 1.0 - MAX_IMPEDANCE
    capped = slack < floor
    if capped:
        slack = floor
        stiffness = omega_max ** 2 / (slack * invweight)
    d = 1.0 - slack
    k = stiffness * slack * invweight
    b = 2.0 * damping_ratio * math.sqrt(k)
    return SoftConstraint((-k, -b), (d, d, 0.001, 0.5, 2.0), stiffness, capped)


@dataclass(frozen=True)
class Hertz:
    """A wall's Hertz law for the robot's links: E* (Pa) and R_e (mm)."""

    modulus_pa: float
    radius_mm: float

    @classmethod
    def of(cls, wall: Material, bore_radius_mm: float, link_radius_mm: float) -> Hertz:
        return cls(effective_modulus(wall), equivalent_radius_mm(link_radius_mm,
                                                                 bore_radius_mm))

    def secant(self, force_n: float) -> float:
        return hertz_secant(force_n, self.modulus_pa, self.radius_mm)

    def indentation_mm(self, force_n: float) -> float:
        return hertz_indentation_mm(force_n, self.modulus_pa, self.radius_mm)

    def contact(self, force_n: float, invweight: float, timestep: float) -> SoftConstraint:
        """One body's wall contact: the secant at ``force_n`` (N), no stiffer than the
        step resolves (``MIN_SLACK``)."""
        return soft_constraint(self.secant(force_n), invweight, timestep, min_slack=MIN_SLACK)
