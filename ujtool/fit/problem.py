"""The calibration problem: the model of a dataset's measurements as a function of the
model's parameters.

Residuals compare the model backbone with the measured FBG points by arc length along the
whole fibre (or the tracked tip, for tip-only data), in the robot base frame. The Jacobian
is analytic: the model's implicit sensitivities d(q)/d(friction, stretch, effects that
enter in closed form), the backbone's forward-kinematics Jacobian, and closed forms for
the registration; other effects' columns are forward differences. Shapes follow the
recorded sequence, each warm-started from the one before it at the same parameters.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from ..errors import InputError
from ..io.description import Robot
from ..model import Chain, Equilibrium, solve_fast
from ..model.commands import motion_direction
from ..model.effects import (
    ANALYTIC,
    BASE_EFFECTS,
    REGISTRY,
    Context,
    EffectSpec,
    apply,
    fit_spec,
    from_description,
)
from ..model.estimate import rescue
from ..model.kinematics import (
    arc_lengths,
    cross,
    euler_xyz,
    joint_axes,
    link_frames,
    rot_x,
    rot_y,
    rot_z,
    vertex_jacobian,
)
from ..model.loads import load_torques
from ..model.solve import sensitivities
from .repeatability import History, history

if TYPE_CHECKING:
    from ..io.dataset import Dataset

Array = NDArray[Any]  # float arrays; index arrays share the alias (dtypes are not the point)
#: The base parameters' description keys, in the order of a parameter vector (effect
#: parameters follow, from N_BASE).
NAMES = tuple(key for name in BASE_EFFECTS for key in REGISTRY[name].keys)
N_BASE = len(NAMES)


def _base_groups() -> dict[str, tuple[int, ...]]:
    out, i = {}, 0
    for name in BASE_EFFECTS:
        k = len(REGISTRY[name].keys)
        out[name] = tuple(range(i, i + k))
        i += k
    return out


#: Each base effect's indices into a parameter vector.
BASE_GROUPS = _base_groups()
FRICTION, STRETCH = BASE_GROUPS["friction"][0], BASE_GROUPS["stretch"][0]
_POSE = BASE_GROUPS["sensor_pose"]  # position x y z, rotation x y z, arc offset
POSITION, ROTATION, ARC_OFFSET = slice(_POSE[0], _POSE[3]), slice(_POSE[3], _POSE[6]), _POSE[6]
#: Share of a pull to which the closest reachable shape of an unreachable one is searched.
REACH_PRECISION = 1e-4
END_MARGIN_MM = 2.0   # FBG points this close to the backbone's base are not compared
BEYOND_TIP_MM = 15.0  # fibre compared this far past the described tip


@dataclass(frozen=True)
class Parameters:
    """Named view of a parameter vector: the base parameters (NAMES order, mm and deg),
    then each effect's parameters in the order of ``effects``."""

    vector: Array
    effects: tuple[EffectSpec, ...] = ()

    @property
    def friction(self) -> float:
        return float(self.vector[FRICTION])

    @property
    def stretch(self) -> float:
        return float(self.vector[STRETCH])

    @property
    def sensor_position(self) -> Array:
        return self.vector[POSITION]

    @property
    def sensor_rotation_deg(self) -> Array:
        return self.vector[ROTATION]

    @property
    def arc_offset(self) -> float:
        return float(self.vector[ARC_OFFSET])

    @property
    def effect_values(self) -> dict[str, Array]:
        out, i = {}, N_BASE
        for e in self.effects:
            out[e.name] = self.vector[i:i + e.size]
            i += e.size
        return out

    def updates(self) -> dict[str, object]:
        """The description keys these parameters set (rounded as written back)."""
        return {"model.friction": round(self.friction, 6),
                "model.stretch": round(self.stretch, 4),
                "sensor.position": [round(float(v), 4) for v in self.sensor_position],
                "sensor.rotation": [round(float(v), 4) for v in self.sensor_rotation_deg],
                "sensor.arc_offset": round(self.arc_offset, 4)}


@dataclass(frozen=True)
class Model:
    """The model at one parameter vector: the chain (effects applied) and the commands
    (N, m) that reach the robot after the command-side effects; ``key`` names the vector."""

    chain: Chain
    commands: Array
    key: bytes = b""


@dataclass(frozen=True)
class Scores:
    """Errors on a set of samples: tip (mm) per sample, RMS along the fibre, error by arc."""

    samples: NDArray[np.int64]
    tip_mm: Array
    shape_rms_mm: float
    arc_mm: Array = field(default_factory=lambda: np.zeros(0))
    arc_error_mm: Array = field(default_factory=lambda: np.zeros(0))
    tip_vec_mm: Array = field(default_factory=lambda: np.zeros((0, 3)))  # measured - model
    model_tip_mm: Array = field(default_factory=lambda: np.zeros((0, 3)))  # base frame
    commanded_mm: Array = field(default_factory=lambda: np.zeros((0, 0)))  # (N, m)

    @functools.cached_property
    def history(self) -> History:
        """How much of the robot's history the model reproduces on these samples
        (``fit.repeatability.history``: their pairs of equal commands)."""
        return history(self.commanded_mm, self.model_tip_mm + self.tip_vec_mm,
                       self.model_tip_mm)

    @property
    def tip_rmse_mm(self) -> float:
        """Root mean square tip error (mm)."""
        return float(np.sqrt(np.mean(self.tip_mm ** 2))) if len(self.tip_mm) else math.nan

    @property
    def mean_offset_mm(self) -> Array:
        """The mean tip error vector (3,), base frame (mm)."""
        return (self.tip_vec_mm.mean(axis=0) if len(self.tip_vec_mm)
                else np.full(3, math.nan))

    @property
    def tip_rmse_centred_mm(self) -> float:
        """Tip RMSE with the mean offset removed (mm): as labs report a model against
        motion capture whose origin is not registered to the robot's base."""
        if not len(self.tip_vec_mm):
            return math.nan
        centred = self.tip_vec_mm - self.mean_offset_mm
        return float(np.sqrt(np.mean((centred ** 2).sum(axis=1))))

    def summary(self, length: float) -> dict[str, object]:
        return {"tip_error_mm": {"mean": float(self.tip_mm.mean()), "std": float(self.tip_mm.std()),
                                 "max": float(self.tip_mm.max())},
                "tip_error_pct": {"mean": float(100 * self.tip_mm.mean() / length),
                                  "std": float(100 * self.tip_mm.std() / length)},
                "tip_rmse_mm": self.tip_rmse_mm,
                "tip_rmse_pct": 100 * self.tip_rmse_mm / length,
                "tip_rmse_offset_removed_mm": self.tip_rmse_centred_mm,
                "tip_rmse_offset_removed_pct": 100 * self.tip_rmse_centred_mm / length,
                "mean_offset_mm": [float(v) for v in self.mean_offset_mm],
                "shape_rms_mm": self.shape_rms_mm, "samples": int(len(self.samples)),
                "history": self.history.to_json()}


class CalibrationProblem:
    """The model of one dataset's measurements as a function of a parameter vector: the
    base parameters (NAMES order) and the given effects' parameters after them; residuals
    against the measured points (base frame, mm), their analytic Jacobian and the errors
    (``score``). What a ``Calibrator`` fits, and what diagnose screens candidates on.

    ``fixed``: base groups (and ``tip_marker``) held at their start; ``effect_start``:
    starting values of effect parameters (default: the description's own value, else 0).

    The description's own ``model.effects`` are part of the model: those not fitted are
    held at the description's values (``held``), those fitted start from them.
    """

    def __init__(self, robot: Robot, dataset: Dataset, *, effects: Sequence[EffectSpec] = (),
                 fixed: Iterable[str] = (), effect_start: dict[str, Array] | None = None
                 ) -> None:
        self.robot, self.dataset = robot, dataset
        self.fixed = set(fixed)
        self.effects = list(effects)
        self.chain: Chain = robot.base_model()
        tendons = tuple(robot.tendon_names)
        self.held = from_description(robot.model.effects, tendons, len(robot.segments))
        self.base_length = float(self.chain.link_lengths.sum())
        # The described robot's length (its own link_length effect applied).
        e = self.held.get("link_length")
        self.length = self.base_length * (1.0 + (0.0 if e is None else float(e[0])))
        self.tip_only = dataset.fbg is None
        # A tracked marker sits on a stalk, not at the tip: on tip-only data its offset in
        # the last link's frame is part of the registration (unless left out on purpose).
        if (self.tip_only and "tip_marker" not in self.fixed
                and all(e.name != "tip_marker" for e in self.effects)):
            self.effects.insert(0, fit_spec("tip_marker", tuple(robot.tendon_names)))
        # meta.yaml fibre_ends_at_tip: the fibre's last point is the robot's tip, so the
        # arc offset is no free parameter but the backbone's length minus the fibre's.
        self.fibre_end: float | None = None
        if dataset.fbg is not None and dataset.meta.get("fibre_ends_at_tip"):
            self.fibre_end = float(np.median([s[-1] for s, _ in dataset.fbg.values()]))
        act = dataset.actuation
        self.commanded = act.displacement
        self.gamma = motion_direction(act.displacement)
        g = dataset.meta.get("gravity")
        self.gravity = None if g is None else np.asarray(g, float) / np.linalg.norm(g)
        self.context = Context.of(self.chain, self.gravity, self.tip_only)
        # The equilibria at the last parameters evaluated, by sample. Shapes follow the
        # recorded sequence (each solved from the one before it at the same parameters, as
        # the robot went through them), so that the model is a function of the parameters
        # alone: with friction a robot may rest in more than one shape for one command, and
        # starting each sample from wherever the last fit step left it would make the
        # residuals depend on the optimizer's path.
        self._memo: tuple[bytes, dict[int, Equilibrium]] = (b"", {})
        self._scaled: dict[float, Chain] = {}
        s = robot.sensor
        start = dict(effect_start or {})
        for spec in self.effects:  # the description's own value (its marker), fitted on
            own = self.held.get(spec.name)
            if spec.name not in start and own is not None and len(own) == spec.size:
                start[spec.name] = own
        self.initial = np.concatenate([
            [robot.model.friction, robot.model.stretch, *s.position, *s.rotation, s.arc_offset],
            *[np.asarray(start.get(e.name, np.zeros(e.size)), dtype=float)
              for e in self.effects]]).astype(float)
        self.names = NAMES + tuple(f"effects.{e.name}.{p}" for e in self.effects
                                   for p in e.params)
        self.initial = self.tied(self.initial)

    def view(self, theta: Array) -> Parameters:
        """Named view of a parameter vector of this problem."""
        return Parameters(np.asarray(theta, dtype=float), tuple(self.effects))

    def model_length(self, theta: Array) -> float:
        """The backbone's length at parameters theta (a link-length effect scales it)."""
        e = self.model_effects(theta).get("link_length")
        return self.base_length * (1.0 + (0.0 if e is None else float(e[0])))

    def tied(self, theta: Array) -> Array:
        """theta with the arc offset the fibre's end implies (meta fibre_ends_at_tip)."""
        if self.fibre_end is None:
            return theta
        out = np.array(theta, dtype=float)
        out[ARC_OFFSET] = self.model_length(out) - self.fibre_end
        return out

    def effect_values(self, theta: Array) -> dict[str, Array]:
        """The fitted effects' parameters in theta."""
        return self.view(theta).effect_values

    def model_effects(self, theta: Array) -> dict[str, Array]:
        """Every effect of the model at theta: the description's, held, and the fitted
        ones (which replace the description's own values)."""
        return {**self.held, **self.effect_values(theta)}

    # -- the model of one sample ----------------------------------------------------------
    def model_at(self, theta: Array) -> Model:
        """The model chain at parameters theta with effects applied, and the commands that
        reach the robot. Depends on theta alone."""
        chain, commands = apply(self.chain, self.model_effects(theta), gravity=self.gravity,
                                rescale=self._rescaled)
        chain = chain.replace(friction=float(max(theta[FRICTION], 0.0)),
                              stretch=float(max(theta[STRETCH], 0.0)))
        return Model(chain, commands.sequence(self.commanded),
                     np.asarray(theta, dtype=float).tobytes())

    def _rescaled(self, factor: float) -> Chain:
        """The base chain (no effects) with links ``factor`` times as long (memoized: a fit
        asks for the same few lengths many times)."""
        key = round(factor, 12)
        if key not in self._scaled:
            self._scaled[key] = self.robot.base_model(key)
        return self._scaled[key]

    def gravity_direction(self) -> Array:
        """Unit gravity vector in the base frame (meta.yaml), for one-number load effects."""
        if self.gravity is None:
            raise InputError(f"{self.dataset.path}: meta.yaml has no gravity direction")
        return self.gravity

    def _estimate(self, model: Model, k: int, previous: Equilibrium | None,
                  previous_k: int | None = None) -> Equilibrium:
        """Sample k's equilibrium at these parameters, continued from the shape before it
        (``previous``, sample ``previous_k``'s, or sample k-1's at the same parameters)
        like the robot's own path."""
        if self._memo[0] != model.key:
            self._memo = (model.key, {})
        memo = self._memo[1]
        if k in memo:
            return memo[k]
        prior = previous if previous is not None else memo.get(k - 1)
        # Joints with friction stick where the recorded shape before left them, sample
        # k-1's (``previous``); the first sample asked for and the first of a block after a
        # held-out one (whose shape before is not solved here) start with their joints
        # free, as the recording's first does.
        history = (previous.joint_angles if previous is not None and previous_k == k - 1
                   else None)
        eq = solve_fast(model.chain, model.commands[k], self.gamma[k], previous=prior,
                        history=history)
        if not eq.converged and prior is not None:
            eq = solve_fast(model.chain, model.commands[k], self.gamma[k],
                            q0=prior.joint_angles, t0=prior.tension_scale, history=history)
        if not eq.converged and prior is not None:
            eq = solve_fast(model.chain, model.commands[k], self.gamma[k], history=history)
        if not eq.converged:
            # A command beyond the model's reach (joint stops, antagonists held against each
            # other) or far from every start: the continuation of the pull from zero finds
            # the shape (or the closest feasible one); the tension-space search is left out
            # (after the starts above it found nothing in any calibration tried).
            eq = rescue(model.chain, model.commands[k], self.gamma[k], eq,
                        precision=REACH_PRECISION, by_tensions=False)
        memo[k] = eq
        return eq

    def shapes(self, theta: Array, idx: Array) -> list[Equilibrium]:
        """The model's equilibria of samples idx (indices into the dataset) at theta."""
        model = self.model_at(self.tied(theta))
        out: list[Equilibrium] = []
        for k in idx:
            out.append(self._estimate(model, int(k), out[-1] if out else None,
                                      int(idx[len(out) - 1]) if out else None))
        return out

    def forget(self) -> CalibrationProblem:
        """Drop the equilibria kept from the last evaluation (the next one solves its
        sequence afresh)."""
        self._memo = (b"", {})
        return self

    def _points(self, k: int, arc_offset: float) -> tuple[Array, Array]:
        """Measured points of sample k kept for residuals, and their fibre arc lengths."""
        assert self.dataset.fbg is not None
        s, pts = self.dataset.fbg[int(self.dataset.samples[k])]
        arc = s + arc_offset
        # Fibre beyond the model's tip is compared with the last link's straight
        # continuation: it is the evidence of a robot longer than described.
        keep = (arc >= END_MARGIN_MM) & (arc <= self.length + BEYOND_TIP_MM)
        return s[keep], pts[keep]

    def measured_points(self, idx: Array, arc_offset: float) -> dict[int, tuple[Array, Array]]:
        """Per sample of idx, the fibre's arc lengths and points (sensor frame) compared with
        the model at this arc offset (none for tip-only data)."""
        return {int(k): self._points(int(k), arc_offset) for k in idx} if not self.tip_only else {}

    def measured(self, k: int, masks: dict[int, tuple[Array, Array]]) -> Array:
        """Sample k's compared measurements (sensor frame), (p, 3): the tracked tip, or the
        fibre points ``masks`` keeps (``measured_points``)."""
        if self.tip_only:
            assert self.dataset.tip is not None
            return self.dataset.tip[int(self.dataset.samples[k])][None, :]
        return masks[int(k)][1]

    def point_counts(self, idx: Array, masks: dict[int, tuple[Array, Array]]) -> Array:
        """Compared points of each sample of idx (the residual has 3 rows per point)."""
        if self.tip_only:
            return np.ones(len(idx), dtype=int)
        return np.array([len(masks[int(k)][0]) for k in idx], dtype=int)

    def residuals(self, theta: Array, idx: Array, masks: dict[int, tuple[Array, Array]],
                  jacobian: bool = False) -> tuple[Array, Array | None]:
        """Stacked residuals (mm) of samples idx, base frame; and their Jacobian."""
        theta = self.tied(theta)
        model = self.model_at(theta)
        rot = euler_xyz(np.radians(theta[ROTATION]))
        pos, arc_off = theta[POSITION], theta[ARC_OFFSET]
        lengths = model.chain.link_lengths
        knots = arc_lengths(lengths)
        res, jac = [], []
        previous = None
        d_rot = _euler_derivatives(np.radians(theta[ROTATION])) if jacobian else None
        marker = model.chain.marker if self.tip_only else None
        how = self._analytic_directions(theta, model.chain) if jacobian else None
        width = len(theta)
        held, last = None, -2
        for k in idx:
            eq = self._estimate(model, int(k), previous, last)
            previous = eq
            adjacent, last = int(k) - 1 == last, int(k)
            frames, origins = link_frames(eq.joint_angles, lengths)
            if self.tip_only:
                assert self.dataset.tip is not None
                meas = self.dataset.tip[int(self.dataset.samples[k])][None, :]
                seg, w = np.array([len(lengths) - 1]), np.array([1.0])
            else:
                s, meas = masks[int(k)]
                arc = np.maximum(s + arc_off, 0.0)  # past the tip: w > 1 on the last link
                seg = np.clip(np.searchsorted(knots, arc, side="right") - 1, 0, len(lengths) - 1)
                w = (arc - knots[seg]) / lengths[seg]
            on_model = origins[seg] * (1 - w)[:, None] + origins[seg + 1] * w[:, None]
            if marker is not None:  # the marker on its stalk, carried by the last link
                on_model = on_model + frames[-1] @ marker
            r = meas @ rot.T + pos - on_model
            res.append(r.reshape(-1))
            if not jacobian:
                continue
            assert how is not None
            J = np.zeros((len(r), 3, width))
            dv = vertex_jacobian(eq.joint_angles, frames, origins)  # (n+1, 3, 2n)
            dpt = dv[seg] * (1 - w)[:, None, None] + dv[seg + 1] * w[:, None, None]
            if marker is not None:  # every joint turns the stalk too: axis x offset
                stalk = frames[-1] @ marker
                axis_a, axis_b = joint_axes(eq.joint_angles, frames)
                dpt[:, :, 0::2] += cross(axis_a, stalk).T[None]
                dpt[:, :, 1::2] += cross(axis_b, stalk).T[None]
            loads = (np.stack([load_torques(unit, eq.joint_angles[None])[0]
                               for unit in how["loads"]], axis=1) if how["loads"] else None)
            # A joint sticking where the shape before left it carries that shape's
            # derivatives (``held``) along the sequence.
            dq_mu, dq_c, dq_more = sensitivities(
                eq, offsets=how["offsets"], extra_stretch=how["extra_stretch"],
                stiffness=how["stiffness"], loads=loads, rest=how["rest"], lag=how["lag"],
                held=held if eq.history is not None and adjacent else None)
            # (the next sample's shape before is this one only if it is k + 1)
            held = np.column_stack([dq_mu, dq_c, dq_more])
            J[:, :, FRICTION] = -dpt @ dq_mu
            J[:, :, STRETCH] = -dpt @ dq_c
            for cols, start in how["columns"]:
                J[:, :, cols] = -dpt @ dq_more[:, start:start + len(cols)]
            if how["marker"] is not None:
                J[:, :, how["marker"]] = -frames[-1][None]
            J[:, :, POSITION] = np.eye(3)[None]
            assert d_rot is not None
            for j in range(3):
                J[:, :, ROTATION.start + j] = (meas @ d_rot[j].T) * (math.pi / 180.0)
            if not self.tip_only:
                tangent = (origins[seg + 1] - origins[seg]) / lengths[seg][:, None]
                J[:, :, ARC_OFFSET] = -tangent * (s + arc_off > 0)[:, None]
            jac.append(J.reshape(-1, width))
        out = np.concatenate(res)
        return out, (np.vstack(jac) if jacobian else None)

    def _analytic_directions(self, theta: Array, chain: Chain) -> dict[str, Any]:
        """How each ANALYTIC effect parameter enters the equilibrium (``sensitivities``'s
        offsets, extra_stretch and stiffness matrices, and the chains with a unit load whose
        torques make its loads: the effect records' ``enters``), and which parameter
        columns the results fill, in that order."""
        # per kind: (parameter column, how it enters) for every parameter of that kind
        enters: dict[str, list[tuple[int, Any]]] = {
            "offsets": [], "extra_stretch": [], "stiffness": [], "loads": [], "rest": [],
            "lag": []}
        marker = None
        bare = chain.replace(link_weight=None, tip_force=None)
        i = N_BASE
        for e in self.effects:
            idx = list(range(i, i + e.size))
            i += e.size
            how = REGISTRY[e.name].enters
            if how is None:
                continue
            entries = how(self.context, theta[idx])
            if entries and entries[0][0] == "marker":
                marker = idx
                continue
            for j, (kind, value) in zip(idx, entries, strict=True):
                if kind == "loads":
                    key, unit = value
                    value = bare.replace(**{key: unit})
                enters[kind].append((j, value))
        out: dict[str, Any] = {"columns": [], "marker": marker,
                               "loads": [c for _, c in enters["loads"]]}
        start = 0
        for name, pairs in enters.items():
            if name == "lag":
                out[name] = bool(pairs)
            elif name != "loads":
                out[name] = np.stack([v for _, v in pairs], axis=1) if pairs else None
            if pairs:
                out["columns"].append(([j for j, _ in pairs], start))
                start += len(pairs)
        return out

    # -- fit and score --------------------------------------------------------------------
    def free_mask(self) -> NDArray[np.bool_]:
        free = np.ones(len(self.initial), dtype=bool)
        for group in self.fixed & set(BASE_GROUPS):  # (tip_marker: an effect, left out)
            free[list(BASE_GROUPS[group])] = False
        if self.tip_only or self.fibre_end is not None:
            free[ARC_OFFSET] = False  # no effect on the tip, or tied to the fibre's end
        return free

    def bounds(self) -> tuple[Array, Array]:
        specs = [*(REGISTRY[name].fit_spec(self.context) for name in BASE_EFFECTS),
                 *self.effects]
        lower = np.concatenate([np.array(e.lower) for e in specs])
        upper = np.concatenate([np.array(e.upper) for e in specs])
        return lower, upper

    def effect_columns(self, theta: Array, idx: Array, masks: dict, r0: Array,
                       specs: Sequence[EffectSpec], start: int,
                       analytic: Array | None = None) -> Array:
        """Residual columns of effect parameters from index ``start``: forward differences,
        except those of ANALYTIC effects, taken from ``analytic`` (the full Jacobian of
        ``residuals(..., jacobian=True)``) or computed so."""
        if analytic is None and any(e.name in ANALYTIC for e in specs):
            analytic = self.residuals(theta, idx, masks, jacobian=True)[1]
        cols: list[Array] = []
        i = start
        for e in specs:
            if e.name in ANALYTIC:
                assert analytic is not None
                cols.extend(analytic[:, i + j] for j in range(e.size))
                i += e.size
                continue
            for j in range(e.size):
                h = max(abs(e.typical[j]) * 1e-3, 1e-10)
                step = theta.copy()
                step[i] = min(theta[i] + h, e.upper[j])
                if step[i] == theta[i]:
                    step[i] = theta[i] - h
                cols.append((self.residuals(step, idx, masks)[0] - r0) / (step[i] - theta[i]))
                i += 1
        return np.stack(cols, axis=1) if cols else np.zeros((len(r0), 0))

    def jacobian(self, theta: Array, idx: Array, masks: dict) -> Array:
        """Full Jacobian (R, P): analytic for the base parameters, forward differences
        (warm-started sweeps) for the effect parameters."""
        r0, full = self.residuals(theta, idx, masks, jacobian=True)
        assert full is not None
        return np.hstack([full[:, :N_BASE], self.effect_columns(
            theta, idx, masks, r0, self.effects, N_BASE, analytic=full)])

    def score(self, theta: Array, idx: Array) -> Scores:
        """Tip error per sample (SPEC 4: the FBG point at the backbone's length) and the RMS
        error along the fibre, with the given parameters."""
        theta = self.tied(theta)
        model = self.model_at(theta)
        chain = model.chain
        rot = euler_xyz(np.radians(theta[ROTATION]))
        pos, arc_off = theta[POSITION], theta[ARC_OFFSET]
        tips, vecs, sq, count = [], [], 0.0, 0
        model_tips: list[Array] = []
        bins = np.linspace(0, self.length, 11)
        bin_sum, bin_n = np.zeros(10), np.zeros(10)
        previous, last = None, -2
        masks = self.measured_points(idx, arc_off)
        for k in idx:
            eq = self._estimate(model, int(k), previous, last)
            previous, last = eq, int(k)
            tip = eq.tip
            if self.tip_only and chain.marker is not None:  # the model's marker, not its tip
                tip = tip + link_frames(eq.joint_angles, chain.link_lengths)[0][-1] @ chain.marker
            if self.tip_only:
                assert self.dataset.tip is not None
                meas_tip = rot @ self.dataset.tip[int(self.dataset.samples[k])] + pos
            else:
                assert self.dataset.fbg is not None
                s, pts = self.dataset.fbg[int(self.dataset.samples[k])]
                at = float(chain.link_lengths.sum()) - arc_off  # the model's own length
                meas_tip = rot @ np.array([np.interp(at, s, pts[:, c]) for c in range(3)]) + pos
                r = self.residuals(theta, np.array([k]), masks)[0].reshape(-1, 3)
                err = np.linalg.norm(r, axis=1)
                sq += float(err @ err)
                count += len(err)
                arc = masks[int(k)][0] + arc_off
                which = np.clip(np.digitize(arc, bins) - 1, 0, 9)
                np.add.at(bin_sum, which, err)
                np.add.at(bin_n, which, 1)
            tips.append(np.linalg.norm(meas_tip - tip))
            vecs.append(meas_tip - tip)
            model_tips.append(tip)
        centres = 0.5 * (bins[1:] + bins[:-1])
        with np.errstate(invalid="ignore", divide="ignore"):
            along = bin_sum / bin_n
        return Scores(self.dataset.samples[idx], np.array(tips),
                      math.sqrt(sq / count) if count else float("nan"), centres, along,
                      np.array(vecs).reshape(-1, 3), np.array(model_tips).reshape(-1, 3),
                      np.asarray(self.dataset.actuation.displacement, float)[idx])


def _euler_derivatives(angles: Array) -> list[Array]:
    """d/d(angle) of R = Rz(c) Ry(b) Rx(a), for angles (a, b, c) in rad."""
    a, b, c = angles
    ex = np.array([[0, 0, 0], [0, 0, -1], [0, 1, 0.0]])
    ey = np.array([[0, 0, 1], [0, 0, 0], [-1, 0, 0.0]])
    ez = np.array([[0, -1, 0], [1, 0, 0], [0, 0, 0.0]])
    Rx, Ry, Rz = rot_x(a), rot_y(b), rot_z(c)
    return [Rz @ Ry @ Rx @ ex, Rz @ Ry @ ey @ Rx, Rz @ ez @ Ry @ Rx]
