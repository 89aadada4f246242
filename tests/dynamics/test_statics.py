"""The exported chain at rest against ujtool's estimator."""

from __future__ import annotations

import numpy as np
import pytest

from ujtool.dynamics.statics import frictionless_model, settle
from ujtool.model.estimate import solve

from .conftest import built

#: Every bundled single-segment design. ujtdcr-170's joints cannot be cut as described
#: (`design parts` refuses its half gap), so its parts are built unchecked for the statics.
SINGLE_SEGMENT = [("ujtdcr-170", False), ("ujtdcr-170-fab", True), ("locomotion-helix", True)]


def _displacement_sets(chain, rng: np.random.Generator, count: int = 20) -> list[np.ndarray]:
    """Half from constant-curvature bends up to 70 % of the bend limit in a random
    direction, half from random joint states within half the limit: displacements the
    chain can reach."""
    n = chain.n_joints
    sets = []
    for k in range(count):
        if k % 2 == 0:
            mag, direction = rng.uniform(0.2, 0.7) * chain.bend_limit, rng.uniform(0, 2 * np.pi)
            q = np.tile([mag * np.cos(direction), mag * np.sin(direction)], n)
        else:
            q = rng.uniform(-0.5, 0.5, 2 * n) * chain.bend_limit
        sets.append(chain.displacement(q))
    return sets


@pytest.mark.slow
@pytest.mark.parametrize(("name", "check"), SINGLE_SEGMENT)
def test_statics_agree_with_the_estimator(name: str, check: bool) -> None:
    """Gravity off, tendons frictionless: the chain MuJoCo settles to has the tip ujtool's
    estimate gives (friction 0, the export's tendon compliance) within 1 % of the length,
    for 20 random displacement sets."""
    phys = built(name, check)
    chain = frictionless_model(phys)
    servo = [phys.robot.tendon_names.index(t) for t in phys.physical.max_tension]
    assert len(servo) == chain.n_tendons  # every tendon of these designs has a servo
    worst = 0.0
    for d in _displacement_sets(chain, np.random.default_rng(7)):
        eq = solve(chain, d)
        rest = settle(phys, d[servo])
        assert rest.residual_speed < 1e-3
        error = float(np.linalg.norm(rest.tip_mm - chain.tip(eq.joint_angles)))
        worst = max(worst, error)
        # the tendons reach what the model says they reach (taut) or stay slack
        taut = ~eq.slack
        assert np.allclose(rest.displacement_mm[taut], eq.reached[taut], atol=0.02)
    assert worst < 0.01 * phys.robot.length_mm, worst


@pytest.mark.slow
def test_a_set_bend_settles_where_the_estimator_has_it() -> None:
    """A described rest bend (each hinge's spring reference in the export): with the tendons
    paid out the chain rests in its set bend, pulled it bends from there, as ujtool's
    estimate has it (within 1 % of the length)."""
    from dataclasses import replace

    from ujtool.dynamics.mjcf import physical

    phys = built("ujtdcr-170-fab")
    robot = phys.robot.with_updates({"model.effects": {"rest_bend": {"x": -0.6, "y": 0.3}}})
    bent = replace(phys, robot=robot, physical=physical(robot, phys.design.findings.bend_limit))
    chain = frictionless_model(bent)
    servo = [robot.tendon_names.index(t) for t in bent.physical.max_tension]
    straight = float(np.linalg.norm(chain.tip(np.zeros(2 * chain.n_joints))[:2]))
    for d in (np.full(chain.n_tendons, -3.0), _displacement_sets(chain, np.random.default_rng(3),
                                                                   2)[0]):
        eq = solve(chain, d)
        rest = settle(bent, d[servo])
        assert rest.residual_speed < 1e-3
        assert np.linalg.norm(rest.tip_mm - eq.tip) < 0.01 * robot.length_mm
    slack = solve(chain, np.full(chain.n_tendons, -3.0))
    assert np.linalg.norm(slack.tip[:2]) > straight + 5.0  # the set bend shows
