"""Stepping MuJoCo without being fooled by it.

When an integration blows up (a non-finite or huge acceleration, position or velocity),
MuJoCo does not stop: ``mj_step`` resets the state to the model's initial pose, counts a
warning in ``data.warning`` and carries on, and its default warning handler prints the
message and appends it to ``MUJOCO_LOG.TXT`` in the working directory. A simulation that
only looks at its state afterwards sees a finite, perfectly ordinary robot that has simply
jumped back to where it started. So every loop here steps inside ``caught_warnings`` (the
messages go to the ``ujtool.mujoco`` logger instead of the user's folder) and asks
``divergence`` after each batch of steps whether the state it reads is still the one it
integrated.
"""

from __future__ import annotations

import logging
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass, fields
from typing import Any

import numpy as np
from numpy.typing import NDArray

Array = NDArray[np.float64]

log = logging.getLogger("ujtool.mujoco")


@contextmanager
def caught_warnings() -> Iterator[None]:
    """MuJoCo's warnings go to the ``ujtool.mujoco`` logger while this lasts (none is
    printed, no MUJOCO_LOG.TXT is written); the previous handler comes back afterwards."""
    import mujoco

    previous = mujoco.get_mju_user_warning()
    mujoco.set_mju_user_warning(lambda message: log.debug("%s", message))
    try:
        yield
    finally:
        mujoco.set_mju_user_warning(previous)


def divergence(data: Any) -> str | None:
    """Why the integration of ``data`` was reset, in MuJoCo's words, or None while it never
    was (``data.warning``'s bad-position, -velocity and -acceleration counters are all
    zero). The time is the caller's to add: after the reset ``data.time`` restarted."""
    import mujoco

    w = mujoco.mjtWarning
    for kind in (w.mjWARN_BADQACC, w.mjWARN_BADQVEL, w.mjWARN_BADQPOS):
        stat = data.warning[kind]
        if stat.number:
            return "MuJoCo: " + mujoco.mju_warningText(kind, stat.lastinfo).rstrip(". ")
    return None


# -- the run's loop ------------------------------------------------------------------------


@dataclass
class Periods:
    """What every physics step of each control period measured (sums and peaks, one entry
    per period): the wall's total normal force, each tendon's tension, the tether's drag,
    the contacts, their indentation and the joint stops reached."""

    steps: Array            # (N,) physics steps in the period
    normal_sum: Array       # (N,) N
    normal_max: Array       # (N,) N
    tension_sum: Array      # (N, k) N
    tension_max: Array      # (N, k) N
    drag_sum: Array         # (N,) N, the tether's friction force (magnitude)
    contacts_sum: Array     # (N,) contacts
    indentation_sum: Array  # (N,) mm, over the contacts that carry force
    indented: Array         # (N,) such contacts
    at_limit: Array         # (N,) steps with a joint at its stop

    @classmethod
    def empty(cls, n: int, k: int) -> Periods:
        z = np.zeros
        return cls(z(n), z(n), z(n), z((n, k)), z((n, k)), z(n), z(n), z(n), z(n), z(n))

    def cut(self, n: int) -> Periods:
        return Periods(*(getattr(self, f.name)[:n] for f in fields(self)))


#: Each body's force, the indentation and the joint stops are sampled every this many
#: physics steps (2 ms at the default step).
SAMPLE_EVERY = 4


class StepMeter:
    """Steps a MuJoCo scene one physics step at a time, with each step's servo controls, and
    measures every step: the wall's normal force (the normal rows of the contacts'
    constraint forces, elliptic cones), per body, the tendons' tensions, the tether's drag
    and the joint stops. ``body_of_geom`` maps a geom id to its robot body's index (-1 for
    the wall)."""

    def __init__(self, model: Any, data: Any, actuators: list[int], body_of_geom: Array,
                 bodies: int, tether_row: int | None,
                 before: Callable[[int], None] | None = None) -> None:
        import mujoco

        self.model, self.data, self.act = model, data, actuators
        self.body_of_geom = body_of_geom.astype(np.int64)
        self.bodies = bodies
        self.tether_row = tether_row
        self.before = before
        self.count = 0
        self.step = mujoco.mj_step
        self.limit_type = int(mujoco.mjtConstraint.mjCNSTR_LIMIT_JOINT)
        self.body_force = np.zeros(bodies)
        self.body_contacts = np.zeros(bodies)

    def period(self, controls: Array, into: Periods, j: int) -> None:
        """Run the physics steps of control period ``j``: ``controls`` (s, k) the actuators'
        controls at each step. The wall force, the tensions and the tether's drag are summed
        over every step; each body's force (for its contact's stiffness), the indentation
        and the joint stops are sampled every ``SAMPLE_EVERY`` steps."""
        m, d, act, step = self.model, self.data, self.act, self.step
        before, count = self.before, self.count
        normal = normal_max = drag = contacts = depth = indented = at_limit = 0.0
        tensions = np.zeros(len(act))
        tension_min = np.zeros(len(act))  # actuator forces are negative: pulls
        row = self.tether_row
        for ctrl in controls:
            if before is not None:
                before(count)
            d.ctrl[act] = ctrl
            step(m, d)
            force = d.actuator_force[act]
            tensions += force
            np.minimum(tension_min, force, out=tension_min)
            if row is not None:  # among the friction rows, after the equalities
                drag += abs(float(d.efc_force[d.ne + row]))
            if d.ncon:
                con = d.contact
                f = d.efc_force[con.efc_address]
                total = float(f.sum())
                normal += total
                if total > normal_max:
                    normal_max = total
                if count % SAMPLE_EVERY == 0:
                    carrying = f > 0
                    body = self.body_of_geom[con.geom].max(axis=1)
                    self.body_force += np.bincount(body, weights=f, minlength=self.bodies)
                    self.body_contacts += np.bincount(body, weights=carrying,
                                                      minlength=self.bodies)
                    n = float(carrying.sum())
                    contacts += n
                    depth += float(np.clip(-con.dist[carrying], 0.0, None).sum()) * 1e3
                    indented += n
            if count % SAMPLE_EVERY == 0 and d.nefc and (d.efc_type == self.limit_type).any():
                at_limit += 1
            count += 1
        self.count = count
        sampled = max(1, len(controls) // SAMPLE_EVERY)
        into.steps[j] = len(controls)
        into.normal_sum[j], into.normal_max[j] = normal, normal_max
        into.tension_sum[j], into.tension_max[j] = -tensions, -tension_min
        into.drag_sum[j] = drag
        # the sampled ones, as sums over every step of the period
        scale = len(controls) / sampled
        into.contacts_sum[j] = contacts * scale
        into.indentation_sum[j], into.indented[j] = depth, indented
        into.at_limit[j] = at_limit * scale

    def take_body_forces(self) -> tuple[Array, Array]:
        """Each body's summed normal force and contact count since the last call."""
        out = (self.body_force.copy(), self.body_contacts.copy())
        self.body_force[:] = 0.0
        self.body_contacts[:] = 0.0
        return out
