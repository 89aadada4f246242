"""The wall's contact: Hertz's law against its closed form, and MuJoCo's soft constraints
set from a physical stiffness, read back off MuJoCo's own statics: a sphere resting on a
plane sinks by its weight over the stiffness, whatever it weighs."""

from __future__ import annotations

import math

import mujoco
import numpy as np
import pytest

from ujtool.dynamics.contact import (
    LINK_MATERIAL,
    MATERIALS,
    MIN_SLACK,
    Hertz,
    effective_modulus,
    equivalent_radius_mm,
    hertz_indentation_mm,
    soft_constraint,
)


def test_hertz_against_its_closed_form():
    """A 7.5 mm sphere in a 10.5 mm bore of rubber (E 3 MPa, nu 0.5) on PLA: R_e =
    (1/7.5 - 1/10.5)^-1/2 7.5^1/2 = 14.03 mm, E* = 4.0 MPa, and at 1 N
    delta = (3 / (4 E* sqrt(R_e)))^(2/3) = 0.136 mm; it grows as F^(2/3)."""
    re = equivalent_radius_mm(7.5, 10.5)
    assert re == pytest.approx(1 / math.sqrt((1 / 7.5 - 1 / 10.5) / 7.5))
    assert re == pytest.approx(14.03, abs=0.01)
    e = effective_modulus(MATERIALS["rubber"])
    expected_e = 1 / (0.75 / 3e6 + (1 - LINK_MATERIAL.poisson ** 2) / LINK_MATERIAL.modulus_pa)
    assert e == pytest.approx(expected_e) and e == pytest.approx(4.0e6, rel=0.01)
    delta = hertz_indentation_mm(1.0, e, re)
    assert delta == pytest.approx((3 / (4 * e * math.sqrt(re * 1e-3))) ** (2 / 3) * 1e3)
    assert delta == pytest.approx(0.136, abs=0.001)
    assert hertz_indentation_mm(2.0, e, re) / delta == pytest.approx(2 ** (2 / 3))
    h = Hertz(e, re)
    assert h.secant(1.0) == pytest.approx(1.0 / (delta * 1e-3))
    assert hertz_indentation_mm(0.0, e, re) == 0.0


def test_softer_walls_indent_more():
    depths = [Hertz.of(MATERIALS[m], 10.5, 7.5).indentation_mm(1.0)
              for m in ("rubber", "pvc", "steel")]
    assert depths[0] > 10 * depths[1] > 10 * depths[2] > 0


def _resting(mass_kg: float, stiffness: float, timestep: float = 5e-4) -> tuple[float, float]:
    """A sphere of ``mass_kg`` at rest on a plane through a pair contact set from
    ``stiffness`` (N/m): its penetration (m) and the contact's force (N)."""
    xml = f"""<mujoco><option timestep="{timestep}" integrator="implicitfast"/>
      <worldbody><geom name="floor" type="plane" size="0 0 1" contype="0" conaffinity="0"/>
        <body name="ball" pos="0 0 0.01"><freejoint/>
          <geom name="ball" type="sphere" size="0.0075" mass="{mass_kg}" contype="0"
                conaffinity="0"/></body></worldbody>
      <contact><pair name="p" geom1="ball" geom2="floor" condim="1"/></contact></mujoco>"""
    model = mujoco.MjModel.from_xml_string(xml)
    c = soft_constraint(stiffness, float(model.body_invweight0[1, 0]), timestep)
    model.pair_solref[0], model.pair_solimp[0] = c.solref, c.solimp
    data = mujoco.MjData(model)
    for _ in range(8000):
        mujoco.mj_step(model, data)
    return -float(data.contact.dist[0]), float(data.efc_force[data.contact.efc_address[0]])


@pytest.mark.parametrize("mass_kg", [1e-3, 1e-1])
def test_the_soft_constraint_has_the_stiffness_asked_whatever_the_body_weighs(mass_kg):
    k = 2e4
    depth, force = _resting(mass_kg, k)
    assert force == pytest.approx(mass_kg * 9.81, rel=1e-3)
    assert depth == pytest.approx(mass_kg * 9.81 / k, rel=0.02)


def test_a_wall_stiffer_than_the_step_resolves_is_capped_and_says_so():
    invweight, dt = 300.0, 5e-4
    soft = soft_constraint(1e4, invweight, dt, min_slack=MIN_SLACK)
    assert not soft.capped and soft.stiffness == 1e4
    stiff = soft_constraint(1e9, invweight, dt, min_slack=MIN_SLACK)
    assert stiff.capped and stiff.stiffness < 1e9
    # the mode of what is simulated turns at most half a radian per step
    k = -stiff.solref[0]
    assert math.sqrt(k) * dt == pytest.approx(0.5)
    depth, _ = _resting(1e-3, stiff.stiffness)
    assert depth == pytest.approx(1e-3 * 9.81 / stiff.stiffness, rel=0.05)
    assert np.isclose(stiff.solimp[0], 1 - MIN_SLACK)
