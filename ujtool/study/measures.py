"""What a sweep measures of one design, from a fixed menu; each measure returns its columns
(``<measure>.<name>``), with the same names and types for every design.

- ``workspace``: ``ujtool workspace``'s sampling (``reach.workspace``), fewer samples.
- ``buildable``: the checks ``ujtool design parts`` runs before it writes a file (joint
  geometry, link specs, ``design.checks.check_design``); the first that fails, by name.
- ``helix``: the helix the robot bends into in a tube, as ``design routing`` aims for it:
  the helical-roll gait's lead tendon pulled until the outermost vertex (routing's smooth
  upper bound of it) is 0.05 mm inside the bore, then the helix fitted to the backbone
  there (``design.helix.fit_helix``).
- ``locomotion``: ``ujtool locomote``'s simulation of the helical-roll gait in the tube
  (MuJoCo), at ``amplitude_scale`` times the ``helix`` measure's pull (the one whose helix
  just touches the bore: 1.28 presses it on the wall as docs/locomote.md's example does);
  with ``max_slope`` also the steepest slope it climbs.
- ``tip_spread``: the tip for each of a fixed list of commands, and its distance from the
  nominal design's (the grid point with every drawn key at its centre); the spread over
  the samples of a grid point is ``summarize``'s.
"""

from __future__ import annotations

import math
import traceback
from collections.abc import Mapping
from typing import Any

import numpy as np
import pandas as pd

from ..errors import UjtoolError
from ..io.description import Robot

#: Column -> type of every measure's columns (for the results' schema), in order.
COLUMNS: dict[str, dict[str, str]] = {
    "workspace": {"reach_mm": "float", "lateral_reach_mm": "float", "volume_mm3": "float",
                  "on_stop_fraction": "float", "samples": "int"},
    "buildable": {"ok": "bool", "check": "str", "first_failure": "str"},
    "helix": {"fits": "bool", "pitch_deg": "float", "radius_mm": "float",
              "envelope_mm": "float", "lead_mm": "float", "turns": "float", "note": "str"},
    "locomotion": {"amplitude_mm": "float", "outcome": "str", "advance_per_cycle_mm": "float",
                   "speed_mm_s": "float", "slip_ratio": "float", "roll_deg_per_cycle": "float",
                   "wall_normal_force_n": "float", "grip_margin": "float",
                   "max_tendon_tension_n": "float", "max_servo_torque_nm": "float",
                   "servo_torque_limit_nm": "float", "servo_feasible": "bool",
                   "servo_lag_mm": "float", "stable": "bool", "max_slope_deg": "float",
                   "note": "str"},
}
TIP_COLUMNS = {"x_mm": "float", "y_mm": "float", "z_mm": "float", "deviation_mm": "float",
               "nominal_x_mm": "float", "nominal_y_mm": "float", "nominal_z_mm": "float"}
LEAD_MAX_MM = 50.0  # the helix's lead pull searched up to this (or the lead servo's range)


def columns(measure: str, settings: Mapping[str, Any]) -> dict[str, str]:
    """``<measure>.<name>`` -> type for ``measure`` with its ``settings``."""
    if measure == "tip_spread":
        return {f"tip_spread.c{k}.{name}": kind
                for k in range(len(settings["commands"])) for name, kind in TIP_COLUMNS.items()}
    return {f"{measure}.{name}": kind for name, kind in COLUMNS[measure].items()}


def measure(name: str, robot: Robot, settings: Mapping[str, Any],
            nominal: Robot | None = None, cache: dict[Any, Any] | None = None,
            key: Any = None, design: dict[Any, Any] | None = None) -> dict[str, Any]:
    """The columns of measure ``name`` for ``robot``; ``nominal`` (tip_spread): the design
    the spread is measured from, ``key`` naming it in ``cache`` (kept between the designs
    of one task); ``design``: what this design's measures share (kept between the measures
    of one design: the helix that both ``helix`` and ``locomotion`` need, found once)."""
    design = {} if design is None else design
    if name == "workspace":
        return _workspace(robot, settings)
    if name == "buildable":
        return _buildable(robot)
    if name == "helix":
        return _helix_once(robot, float(settings["tube"]), design)
    if name == "locomotion":
        return _locomotion(robot, settings, design)
    if name == "tip_spread":
        return _tip_spread(robot, settings, nominal, cache if cache is not None else {}, key)
    raise ValueError(f"unknown measure {name!r}")


def _workspace(robot: Robot, settings: Mapping[str, Any]) -> dict[str, Any]:
    from ..shapes.workspace import workspace

    ws = workspace(robot, int(settings["samples"]), seed=int(settings["seed"]))
    if ws.samples == 0:
        return {"workspace.reach_mm": math.nan, "workspace.lateral_reach_mm": math.nan,
                "workspace.volume_mm3": math.nan, "workspace.on_stop_fraction": math.nan,
                "workspace.samples": 0}
    return {"workspace.reach_mm": ws.reach_mm, "workspace.lateral_reach_mm":
            ws.lateral_reach_mm, "workspace.volume_mm3": ws.volume_mm3,
            "workspace.on_stop_fraction": ws.on_stop_fraction, "workspace.samples": ws.samples}


def design_failure(robot: Robot) -> Any:
    """The first of `design parts`' checks that fails (its ``DescriptionError``), or None."""
    from ..design.checks import check_design
    from ..design.joint import JointGeometry
    from ..design.links import link_specs
    from ..errors import DescriptionError

    try:
        geom = JointGeometry.from_robot(robot)
        check_design(robot, geom, link_specs(robot, geom), "<design>")
    except DescriptionError as exc:
        return exc
    return None


def _buildable(robot: Robot) -> dict[str, Any]:
    exc = design_failure(robot)
    if exc is not None:
        # the check is the function that raised (a key alone is shared by several checks)
        frames = [f.name for f in traceback.extract_tb(exc.__traceback__)
                  if f.name not in ("fail", "_fail")]
        return {"buildable.ok": False, "buildable.check": frames[-1] if frames else "check",
                "buildable.first_failure": f"{exc.key}: {exc.message}"}
    return {"buildable.ok": True, "buildable.check": None, "buildable.first_failure": None}


def _helix(robot: Robot, tube_mm: float) -> dict[str, Any]:
    from scipy.optimize import brentq

    from ..design.helix import fit_helix
    from ..design.routing import ENVELOPE_CLEARANCE, gait_displacements, soft_max
    from ..model.estimate import solve

    chain = robot.to_model()
    k = len(robot.tendons)
    width = robot.outer_diameter
    target = tube_mm - 2 * ENVELOPE_CLEARANCE

    def at(lead: float) -> tuple[float, Any]:
        # routing's condition: the smooth upper bound of the outermost vertex 0.05 mm
        # inside the bore (the true outermost vertex a little further in)
        eq = solve(chain, gait_displacements(lead, k))
        fit = fit_helix(eq.backbone)
        return 2 * soft_max(fit.radial_mm) + width - target, fit

    def missing(note: str) -> dict[str, Any]:
        return {"helix.fits": False, "helix.pitch_deg": math.nan, "helix.radius_mm": math.nan,
                "helix.envelope_mm": math.nan, "helix.lead_mm": math.nan,
                "helix.turns": math.nan, "helix.note": note}

    if width > target:
        return missing(f"the robot ({width:g} mm) is wider than the tube")
    servos = robot.actuators.servos if robot.actuators else []
    lead_max = min([s.max_displacement for s in servos], default=LEAD_MAX_MM)
    lo, hi = 1e-2, min(1.0, lead_max)
    while at(hi)[0] < 0:  # the envelope grows with the pull (until the joints stop it)
        if hi >= lead_max:
            return missing(f"no pull within {lead_max:g} mm bends the robot to the wall")
        lo, hi = hi, min(hi * 1.6, lead_max)
    lead = float(brentq(lambda x: at(x)[0], lo, hi, xtol=1e-6))
    _, fit = at(lead)
    turns = abs(fit.turn_deg) * (len(fit.radial_mm) - 1) / 360.0
    envelope = 2 * float(fit.radial_mm.max()) + width  # as design routing reports it
    return {"helix.fits": True, "helix.pitch_deg": float(fit.pitch_deg),
            "helix.radius_mm": float(fit.radius_mm), "helix.envelope_mm": envelope,
            "helix.lead_mm": lead, "helix.turns": float(turns), "helix.note": None}


def _helix_once(robot: Robot, tube_mm: float, design: dict[Any, Any]) -> dict[str, Any]:
    """``_helix``, found once per design and tube."""
    slot = ("helix", tube_mm)
    if slot not in design:
        design[slot] = _helix(robot, tube_mm)
    return dict(design[slot])


def _locomotion(robot: Robot, settings: Mapping[str, Any], design: dict[Any, Any]
                ) -> dict[str, Any]:
    """``ujtool locomote``'s run (``dynamics.locomote.locomote``) at the helix's lead pull
    times ``amplitude_scale``."""
    from ..dynamics.locomote import GaitRequest, Options, check_request, locomote, max_slope
    from ..dynamics.robot import physical_robot
    from ..dynamics.tube import Tube

    names = tuple(COLUMNS["locomotion"])

    def row(note: str | None, **values: Any) -> dict[str, Any]:
        out = {f"locomotion.{n}": values.get(n, math.nan) for n in names}
        out["locomotion.servo_feasible"] = values.get("servo_feasible", False)
        out["locomotion.stable"] = values.get("stable", False)
        out["locomotion.outcome"] = values.get("outcome")
        out["locomotion.note"] = note
        return out

    tube_mm = float(settings["tube"])
    helix = _helix_once(robot, tube_mm, design)
    if not helix["helix.fits"]:
        return row(helix["helix.note"])
    amplitude = float(settings["amplitude_scale"]) * helix["helix.lead_mm"]
    try:
        tube = Tube(tube_mm, float(settings["slope"]), str(settings["tube_material"]),
                    settings["wall_friction"])
        gait = GaitRequest(float(settings["frequency"]), amplitude, float(settings["cycles"]))
        check_request(robot, tube, gait)
        phys = physical_robot(robot, "<design>")
        options = Options(tether=bool(settings["tether"]), snapshots=0)
        run = locomote(phys, tube, gait, options)
        steepest = max_slope(phys, tube, gait, options) if settings["max_slope"] else math.nan
    except UjtoolError as exc:
        return row(str(exc), amplitude_mm=amplitude)
    j = run.to_json()
    values = {n: (math.nan if j.get(n) is None else j[n]) for n in names if n in j}
    return row(None if run.stable else f"{run.outcome} ({run.instability})",
               **(values | {"amplitude_mm": amplitude, "max_slope_deg": float(steepest),
                            "servo_feasible": bool(run.servo_feasible),
                            "stable": run.stable, "outcome": run.outcome,
                            "advance_per_cycle_mm": run.advance_per_cycle_mm}))


def _tip_spread(robot: Robot, settings: Mapping[str, Any], nominal: Robot | None,
                cache: dict[Any, Any], key: Any) -> dict[str, Any]:
    commands = settings["commands"]
    tips = _tips(robot, commands)
    if nominal is None:
        reference = tips
    else:
        slot = ("tip_spread.nominal", key)
        if slot not in cache:
            cache[slot] = _tips(nominal, commands)
        reference = cache[slot]
    out: dict[str, Any] = {}
    for k, (tip, ref) in enumerate(zip(tips, reference, strict=True)):
        out[f"tip_spread.c{k}.x_mm"], out[f"tip_spread.c{k}.y_mm"], \
            out[f"tip_spread.c{k}.z_mm"] = (float(v) for v in tip)
        out[f"tip_spread.c{k}.deviation_mm"] = float(np.linalg.norm(tip - ref))
        for axis, v in zip("xyz", ref, strict=True):
            out[f"tip_spread.c{k}.nominal_{axis}_mm"] = float(v)
    return out


def _tips(robot: Robot, commands: list[Mapping[str, float]]) -> list[Any]:
    """The tip for each command, estimated in order (each warm from the last)."""
    from ..shapes.forward import Estimator

    est = Estimator(robot)
    tips = []
    for cmd in commands:
        shape = est.estimate({k: float(v) for k, v in cmd.items()})
        if not shape.feasible:
            raise UjtoolError(f"tip_spread: command {dict(cmd)} is beyond the joint limits")
        tips.append(shape.tip_mm)
    return tips


def summarize(frame: pd.DataFrame, columns: list[str], commands: int, quantile: float
              ) -> pd.DataFrame:
    """The tip spread per grid point (``columns``: the grid's, or none), per command: the
    ``quantile`` of the samples' distances from the nominal tip (``radius_mm``), the
    distance of their mean tip from the nominal one (``mean_offset_mm``) and that mean's
    standard error (``mean_error_mm``: the sampling error, the root sum of the three axes'
    std / sqrt(n)), and the samples counted."""
    done = frame[frame["error"].isna()]
    rows = []
    groups = done.groupby(columns, sort=False, dropna=False) if columns else [((), done)]
    for key, group in groups:
        key = key if isinstance(key, tuple) else (key,)
        for k in range(commands):
            dev = group[f"tip_spread.c{k}.deviation_mm"].to_numpy(float)
            tips = group[[f"tip_spread.c{k}.{a}_mm" for a in "xyz"]].to_numpy(float)
            ref = group[[f"tip_spread.c{k}.nominal_{a}_mm" for a in "xyz"]].to_numpy(float)[0]
            n = len(group)
            sem = float(np.sqrt(np.sum(tips.var(axis=0, ddof=1) / n))) if n > 1 else math.nan
            rows.append({**dict(zip(columns, key, strict=True)), "command": k, "samples": n,
                         "quantile": quantile, "radius_mm": float(np.quantile(dev, quantile)),
                         "mean_offset_mm": float(np.linalg.norm(tips.mean(axis=0) - ref)),
                         "mean_error_mm": sem})
    return pd.DataFrame(rows)


def pareto_front(x: np.ndarray, y: np.ndarray, *, maximize: tuple[bool, bool] = (True, True)
                 ) -> np.ndarray:
    """Indices of the designs no other design beats in both ``x`` and ``y`` (each maximized
    or minimized as ``maximize`` says), in order of ``x``; NaN rows never count."""
    sx = np.asarray(x, dtype=float) * (1 if maximize[0] else -1)
    sy = np.asarray(y, dtype=float) * (1 if maximize[1] else -1)
    ok = np.flatnonzero(np.isfinite(sx) & np.isfinite(sy))
    # sweep from the best x down; a design is on the front when its y beats every y so far
    order = ok[np.lexsort((-sy[ok], -sx[ok]))]
    front, best = [], -np.inf
    for k in order:
        if sy[k] > best:
            front.append(k)
            best = sy[k]
    return np.array(sorted(front, key=lambda k: x[k]), dtype=int)
