"""The tube: its own checks, the capsule ring's groove against brute-force geometry, and
the exact bore's planes, tangent under each link."""

from __future__ import annotations

import math

import mujoco
import numpy as np
import pytest
from scipy.optimize import brentq

from ujtool.dynamics.tube import MAX_SEGMENTS, Tube, wall_error, wall_for


def _groove_brute_force(bore: float, n: int, sphere: float, rc: float) -> float:
    """The sphere on the bisector between capsules 0 and 1, pushed out until it touches:
    its centre's distance from the axis, minus R - r."""
    c = bore + rc
    half = math.pi / n
    centre = np.array([c, 0.0])
    along = np.array([math.cos(half), math.sin(half)])
    x = brentq(lambda x: np.linalg.norm(x * along - centre) - (sphere + rc), 0.0, c)
    return x - (bore - sphere)


@pytest.mark.parametrize(("bore", "n", "rc"), [(10.5, 20, 2.0), (35.0, 92, 7.0),
                                               (500.0, 524, 100.0)])
def test_the_groove_error_is_the_geometry(bore, n, rc):
    assert wall_error(bore, n, 7.5, rc) == pytest.approx(_groove_brute_force(bore, n, 7.5, rc),
                                                         abs=1e-9)


def test_a_sphere_that_falls_between_capsules_has_no_groove():
    assert wall_error(500.0, 12, 7.5, 2.0) == math.inf


@pytest.mark.parametrize("bore", [16.0, 21.0, 70.0, 1000.0])
def test_the_exported_ring_holds_the_tolerance(bore):
    wall = wall_for(Tube(bore), 7.5, 300.0, capsules=True)
    assert wall.segments <= MAX_SEGMENTS and wall.segments % 4 == 0
    assert wall.radius_error_mm <= 0.05
    assert wall_for(Tube(bore), 7.5, 300.0).radius_error_mm == 0.0  # the exact bore


def test_the_bundled_robots_ring_in_the_21_mm_tube():
    assert wall_for(Tube(21.0), 7.5, 300.0, capsules=True).segments == 20


def test_the_bore_planes_are_tangent_under_their_spheres():
    """Each plane passes through the bore under its sphere, its normal radial, toward the
    axis: a sphere's distance to its plane is R - (the centre's distance from the axis)."""
    from ujtool.dynamics.scene import Bore

    tube = Tube(21.0, 30.0)
    n = 6
    bodies = "".join(f'<body name="bore{k}" mocap="true"><geom name="bore{k}" type="plane" '
                     f'size="0 0 1" contype="0" conaffinity="0"/></body>' for k in range(n))
    rng = np.random.default_rng(3)
    angles, radii, alongs = rng.uniform(0, 2 * np.pi, n), rng.uniform(0, 3e-3, n), \
        rng.uniform(0.1, 0.3, n)
    axis = tube.axis
    u = np.cross(axis, [0.0, 1.0, 0.0])
    u /= np.linalg.norm(u)
    v = np.cross(axis, u)
    centres = [a * axis + r * (math.cos(t) * u + math.sin(t) * v)
               for a, r, t in zip(alongs, radii, angles, strict=True)]
    spheres = "".join(f'<geom name="s{k}" type="sphere" size="0.001" pos="{c[0]} {c[1]} '
                      f'{c[2]}" contype="0" conaffinity="0"/>' for k, c in enumerate(centres))
    model = mujoco.MjModel.from_xml_string(
        f"<mujoco><worldbody>{bodies}{spheres}</worldbody></mujoco>")
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    bore = Bore(model, data, tube, [model.geom(f"s{k}").id for k in range(n)])
    bore.place()
    mujoco.mj_forward(model, data)
    for k, c in enumerate(centres):
        g = model.geom(f"bore{k}").id
        normal = data.geom_xmat[g].reshape(3, 3)[:, 2]
        radial = c - (c @ axis) * axis
        assert normal @ axis == pytest.approx(0.0, abs=1e-9)
        assert normal == pytest.approx(-radial / np.linalg.norm(radial), abs=1e-9)
        distance = (c - data.geom_xpos[g]) @ normal
        assert distance == pytest.approx(tube.radius * 1e-3 - np.linalg.norm(radial), abs=1e-9)
