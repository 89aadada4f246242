"""The rigid bodies of a designed robot: mass, centre of mass and inertia of the base and
every link, from the parts `design parts` makes (their solids and densities, design.json's
volumes and masses), with each joint module's mass split between its two links.

Each body is expressed in its ujtool link frame (docs/model.md): link k's origin at joint k's
centre, its z axis along the link. A joint module sits at its joint centre; half of its mass
and inertia (about that centre, in the straight pose) goes to the link before the joint and
half to the link after it, so the bodies' masses add up to design.json's total exactly.
Units: mm, g and g mm^2 here; the exporters convert to SI.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from ..design.parts import Design, Part

Array = NDArray[np.float64]


@dataclass(frozen=True)
class MassProperties:
    """Mass (g), centre of mass (3,) mm and inertia (3, 3) g mm^2 about it, in a body frame."""

    mass_g: float
    com_mm: Array
    inertia_gmm2: Array

    def shifted(self, offset_mm: Array) -> MassProperties:
        """The same solid moved by ``offset_mm`` in the body frame."""
        return MassProperties(self.mass_g, self.com_mm + offset_mm, self.inertia_gmm2)

    def scaled(self, share: float) -> MassProperties:
        return MassProperties(self.mass_g * share, self.com_mm, self.inertia_gmm2 * share)

    def si(self, scale: float = 1.0) -> tuple[float, Array, tuple[float, ...]]:
        """Mass (kg), centre of mass (m) and the inertia's six entries (kg m^2: xx, yy, zz,
        xy, xz, yz), mass and inertia times ``scale``."""
        i = self.inertia_gmm2 * 1e-9 * scale  # g mm^2 -> kg m^2
        return (self.mass_g * 1e-3 * scale, self.com_mm * 1e-3,
                (i[0, 0], i[1, 1], i[2, 2], i[0, 1], i[0, 2], i[1, 2]))


def combine(items: list[MassProperties]) -> MassProperties:
    """One body of several solids: masses add, the centre is the mass-weighted mean and the
    inertias are moved to it by the parallel-axis theorem."""
    mass = sum(p.mass_g for p in items)
    com = sum(p.mass_g * p.com_mm for p in items) / mass
    inertia = np.zeros((3, 3))
    for p in items:
        d = p.com_mm - com
        inertia += p.inertia_gmm2 + p.mass_g * (d @ d * np.eye(3) - np.outer(d, d))
    return MassProperties(float(mass), np.asarray(com, dtype=float), inertia)


def part_properties(part: Part) -> MassProperties:
    """Mass properties of one part's solid (its own frame) at its density, from the closed
    mesh's volume integrals (trimesh)."""
    from ..design.export import to_trimesh

    props = to_trimesh(part.solid).mass_properties  # at unit density
    rho = part.density / 1000.0  # g/mm^3
    return MassProperties(float(props["volume"]) * rho,
                          np.asarray(props["center_mass"], dtype=float),
                          np.asarray(props["inertia"], dtype=float) * rho)


@dataclass(frozen=True)
class Bodies:
    """The base (index 0) and links 1..n as rigid bodies, each in its own frame."""

    properties: list[MassProperties]
    link_lengths: Array

    @property
    def total_mass_g(self) -> float:
        return float(sum(p.mass_g for p in self.properties))


def bodies_of(design: Design) -> Bodies:
    """The bodies of a built design (``ujtool.design.parts.build_design``)."""
    lengths = design.robot.link_lengths
    n = len(lengths)
    module = part_properties(design.joint).scaled(0.5)
    links = [part_properties(p) for p in design.links]
    out = [combine([part_properties(design.base), module])]
    for k in range(n):
        items = [links[design.link_of[k]], module]
        if k + 1 < n:
            items.append(module.shifted(np.array([0.0, 0.0, lengths[k]])))
        out.append(combine(items))
    return Bodies(out, np.asarray(lengths, dtype=float))
