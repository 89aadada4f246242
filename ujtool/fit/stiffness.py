"""The joint stiffness in N mm/rad from the servos' currents (`calibrate`, docs/calibrate.md).

The shape model knows each tendon's tension only as its *tension scale* t = T / k (rad/mm):
tension over joint stiffness. A servo's current gives the tension itself. Its torque is
taken as proportional to the current above its idle draw: `(I - I0) * stall_torque /
stall_current`, the XC330-T288-T's 0.92 N m at 800 mA (11.1 V, ROBOTIS e-Manual) unless
the description says otherwise. Over the spool that is the tendon's tension,

    T = (I - I0) * (stall_torque / stall_current) / spool_radius,

so that each taut sample gives k = T / t. The fit is the least-squares k over all taut
samples of all servo tendons, `k = sum(T t) / sum(t^2)`, with the idle draw I0 of each
servo taken as the median current of the samples where the calibrated model has its
tendon slack (the smallest current when it never is). Friction in the spool, the
gearbox and the tether between the servo and the robot's base add to the current; the
fitted k absorbs them, and its scatter says how much.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..io.dataset import Dataset
from ..io.description import Robot

#: Tension scale (rad/mm) below which a tendon counts as slack for the fit.
TAUT = 1e-4


@dataclass(frozen=True)
class StiffnessFit:
    """The fitted joint stiffness (N mm/rad) with its standard error, the samples and
    tendons it rests on, the idle current found per servo (mA), and the relative scatter of
    the per-sample ratios T / t about the fit."""

    joint_stiffness_nmm: float
    std_nmm: float
    samples: int
    tendons: tuple[str, ...]
    idle_ma: dict[str, float]
    scatter: float

    def to_json(self) -> dict[str, object]:
        return {"joint_stiffness_nmm_per_rad": round(self.joint_stiffness_nmm, 3),
                "std_nmm_per_rad": round(self.std_nmm, 3), "samples": self.samples,
                "tendons": list(self.tendons),
                "idle_current_ma": {k: round(v, 1) for k, v in self.idle_ma.items()},
                "relative_scatter": round(self.scatter, 4)}


def stiffness_from_currents(robot: Robot, dataset: Dataset) -> StiffnessFit | None:
    """Fit the joint stiffness of ``robot`` (a calibrated description) from the currents
    of ``dataset`` (``<tendon>.current``, mA); None when the data holds no currents for a
    servo tendon or no taut sample."""
    from ..shapes.forward import Estimator

    servos = {s.tendon: s for s in (robot.actuators.servos if robot.actuators else [])}
    extras = dataset.actuation.extras
    tendons = [t for t in robot.tendon_names if t in servos and f"{t}.current" in extras]
    if not tendons:
        return None
    est = Estimator(robot)
    scales = np.array([shape.equilibrium.tension_scale for shape in
                       est.estimate_sequence(dataset.actuation.displacement)])
    index = {t: i for i, t in enumerate(robot.tendon_names)}
    t_all, tension_all = [], []
    idle: dict[str, float] = {}
    for name in tendons:
        s = servos[name]
        current = extras[f"{name}.current"].to_numpy(float)
        scale = scales[:, index[name]]
        ok = np.isfinite(current) & np.isfinite(scale)
        slack = ok & (scale < TAUT)
        idle[name] = float(np.median(current[slack]) if slack.any() else current[ok].min())
        taut = ok & (scale >= TAUT)
        per_ma = s.stall_torque / s.stall_current / (s.spool_radius * 1e-3)  # N per mA
        t_all.append(scale[taut])
        tension_all.append((current[taut] - idle[name]) * per_ma)
    t = np.concatenate(t_all)
    tension = np.concatenate(tension_all)
    if len(t) < 2 or not np.any(t > 0):
        return None
    k = float(tension @ t / (t @ t))
    residual = tension - k * t
    dof = max(len(t) - 1, 1)
    std = float(math.sqrt(residual @ residual / dof / (t @ t)))
    ratio = tension / (k * t)
    return StiffnessFit(k, std, int(len(t)), tuple(tendons), idle,
                        float(np.std(ratio - 1.0)))
