"""How a servo's spool follows a stream of goal positions: the motion `locomote` simulates
for each tendon instead of the goal itself.

`actuate` sends a goal position every control period (1/50 s). A Dynamixel in position
control does not jump there: it moves toward the goal through the period, no faster than
its speed limit (Profile Velocity when ``actuators.profile_velocity`` is set, else its
Velocity Limit: ``plan.speed_limit_mm_s``) and with a finite acceleration. ``follow`` models
that at the physics rate:

- the goal is interpolated linearly between the samples (the servo spreads each step of
  the goal over its period rather than taking it at once);
- the spool tracks that line with its velocity as feed-forward and a proportional
  correction of time constant ``TRACKING_S``, its speed held within the limit and its
  change of speed within ``acceleration`` per second (``ACCELERATION_TIME_S``: the XC330
  reaches its speed limit within one control period, an estimate from its geared motor's
  response, not a datasheet figure).

A gait within the servo's speed is followed to a small fraction of a millimetre; one beyond
it is followed at the limit, the spool lagging behind the goal: ``Follow.lag_mm`` says by
how much at the worst.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

Array = NDArray[np.float64]

#: Time constant of the spool's correction toward the interpolated goal (s).
TRACKING_S = 0.01
#: The servo reaches its speed limit from rest in this time (s): the acceleration limit is
#: the speed limit over it.
ACCELERATION_TIME_S = 0.02


@dataclass(frozen=True)
class Follow:
    """The spool positions at the physics rate and how far they lagged the goal."""

    time_s: Array        # (M,) physics steps
    goal_mm: Array       # (M, k) the goal, interpolated
    spool_mm: Array      # (M, k) where each spool is
    lag_mm: Array        # (k,) the largest |goal - spool| of each servo

    @property
    def max_lag_mm(self) -> float:
        return float(self.lag_mm.max(initial=0.0))


def follow(time_s: Array, goal_mm: Array, speed_limit_mm_s: Array, timestep: float) -> Follow:
    """Spool positions (mm) at every ``timestep`` from the first goal sample to the last,
    for goals ``goal_mm`` (N, k) sampled at ``time_s`` (N,) and per-servo speed limits
    (k,) mm/s. The spools start at rest at the first goal."""
    time_s = np.asarray(time_s, dtype=float)
    goal_mm = np.asarray(goal_mm, dtype=float)
    limits = np.asarray(speed_limit_mm_s, dtype=float)
    steps = int(round((time_s[-1] - time_s[0]) / timestep)) + 1
    t = time_s[0] + np.arange(steps) * timestep
    goal = np.stack([np.interp(t, time_s, goal_mm[:, i]) for i in range(goal_mm.shape[1])],
                    axis=1)
    rate = np.vstack([np.diff(goal, axis=0) / timestep, np.zeros((1, goal.shape[1]))])
    spool = np.empty_like(goal)
    for i in range(goal.shape[1]):
        spool[:, i] = _track(goal[:, i].tolist(), rate[:, i].tolist(), float(limits[i]),
                             timestep)
    lag = np.abs(goal - spool).max(axis=0) if steps else np.zeros(goal.shape[1])
    return Follow(t, goal, spool, lag)


def _track(goal: list[float], rate: list[float], vmax: float, dt: float) -> list[float]:
    """One spool: velocity toward the goal (feed-forward plus correction), clipped to
    ``vmax`` and changed by at most ``vmax / ACCELERATION_TIME_S`` per second. Plain
    floats: a few microseconds a step, sequential by nature."""
    dv = vmax / ACCELERATION_TIME_S * dt
    gain = dt / max(TRACKING_S, dt)
    x, v = goal[0], 0.0
    out = [x] * len(goal)
    for j in range(1, len(goal)):
        want = rate[j - 1] + (goal[j - 1] - x) * gain / dt
        want = max(-vmax, min(vmax, want))
        v += max(-dv, min(dv, want - v))
        x += v * dt
        out[j] = x
    return out
