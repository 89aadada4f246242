"""Calibration of friction, tendon stretch and sensor registration on logged shapes.

Residuals compare the model backbone with the measured FBG points by arc length along the
whole fibre (or the tracked tip, for tip-only data), in the robot base frame. The fit is
scipy's ``least_squares`` with an analytic Jacobian: the model's implicit sensitivities
d(q)/d(friction, stretch), the backbone's forward-kinematics Jacobian, and closed forms for
the registration. Shapes are warm-started from the previous evaluation of each sample.
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from ..errors import ArgumentError, InputError
from ..io.description import Robot
from ..model import Chain, Equilibrium, solve, solve_fast
from ..model.commands import motion_direction
from ..model.effects import (
    ANALYTIC,
    BASE_EFFECTS,
    REGISTRY,
    Context,
    EffectSpec,
    apply,
    fit_spec,
)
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
LOSSES = ("linear", "soft_l1", "huber", "cauchy", "arctan")
#: Stretch values (mm^2) the fit is started from besides the description's own.
STRETCH_STARTS = (1.0, 10.0, 100.0)
#: Samples (at most, evenly spread) on which the starts are compared.
START_SAMPLES = 60
#: Share of a pull to which the closest reachable shape of an unreachable one is searched.
REACH_PRECISION = 1e-4
LARGE_BEND_DEG = 90.0  # a fit on shapes bent further starts from the gentler ones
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


class CalibrationWarning(UserWarning):
    """The data cannot support part of the fit (for example friction vs stretch)."""


@dataclass
class Split:
    """Contiguous blocks of samples; ``test_blocks`` are held out for the verdict."""

    blocks: list[NDArray[np.int64]]
    test_blocks: list[int]

    @property
    def train(self) -> NDArray[np.int64]:
        return np.concatenate([b for i, b in enumerate(self.blocks) if i not in self.test_blocks])

    @property
    def test(self) -> NDArray[np.int64]:
        return np.concatenate([self.blocks[i] for i in self.test_blocks])

    def describe(self, samples: NDArray[np.int64]) -> str:
        parts = [f"{samples[self.blocks[i][0]]}-{samples[self.blocks[i][-1]]}"
                 for i in self.test_blocks]
        return (f"{len(self.blocks)} contiguous blocks; test blocks "
                f"{', '.join(str(i + 1) for i in self.test_blocks)} (samples {', '.join(parts)})")


def block_split(count: int, test_fraction: float, seed: int = 0, blocks: int = 0) -> Split:
    """Split sample indices 0..count-1 into contiguous blocks, some held out (reproducible)."""
    if not 0.0 < test_fraction < 1.0:
        raise ArgumentError("test_fraction", f"must be between 0 and 1, got {test_fraction:g}")
    nb = blocks or int(np.clip(count // 8, 4, 10))
    if count < 2 * nb:
        nb = max(2, count // 2)
    edges = np.linspace(0, count, nb + 1).round().astype(int)
    chunks = [np.arange(edges[i], edges[i + 1]) for i in range(nb)]
    k = int(np.clip(round(test_fraction * nb), 1, nb - 1))
    rng = np.random.default_rng(seed)
    return Split(chunks, sorted(rng.choice(nb, size=k, replace=False).tolist()))


@dataclass
class Scores:
    """Errors on a set of samples: tip (mm) per sample, RMS along the fibre, error by arc."""

    samples: NDArray[np.int64]
    tip_mm: Array
    shape_rms_mm: float
    arc_mm: Array = field(default_factory=lambda: np.zeros(0))
    arc_error_mm: Array = field(default_factory=lambda: np.zeros(0))

    def summary(self, length: float) -> dict[str, object]:
        return {"tip_error_mm": {"mean": float(self.tip_mm.mean()), "std": float(self.tip_mm.std()),
                                 "max": float(self.tip_mm.max())},
                "tip_error_pct": {"mean": float(100 * self.tip_mm.mean() / length),
                                  "std": float(100 * self.tip_mm.std() / length)},
                "shape_rms_mm": self.shape_rms_mm, "samples": int(len(self.samples))}


class Calibrator:
    """Fits model.friction, model.stretch and the sensor registration on a dataset.

    Settings are keyword-only and stored as given; ``fit`` returns self and sets
    ``params_`` (9 values, NAMES order), ``std_`` (1-sigma from the Jacobian), ``free_``
    (which were fitted), ``result_`` (scipy's answer).
    """

    def __init__(self, robot: Robot, dataset: Dataset, *, fit_friction: bool = True,
                 loss: str = "soft_l1", f_scale: float = 1.0,
                 progress: Callable[[int, float], None] | None = None,
                 effects: Sequence[EffectSpec] = (), fixed: Iterable[str] = (),
                 effect_start: dict[str, Array] | None = None) -> None:
        if loss not in LOSSES:
            raise ArgumentError("loss", f"must be one of {', '.join(LOSSES)}, got {loss!r}")
        self.robot, self.dataset = robot, dataset
        self.fit_friction, self.loss, self.f_scale, self.progress = (
            fit_friction, loss, f_scale, progress)
        self.fixed = set(fixed) | (set() if fit_friction else {"friction"})
        self.effects = list(effects)
        self.chain: Chain = robot.to_model()
        self.length = float(self.chain.link_lengths.sum())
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
        marker = robot.model.effects.get("tip_marker")
        if marker and "tip_marker" not in start:  # the description's own marker, fitted on
            start["tip_marker"] = np.array([float(marker.get(a, 0.0)) for a in "xyz"])
        self.initial = np.concatenate([
            [robot.model.friction, robot.model.stretch, *s.position, *s.rotation, s.arc_offset],
            *[np.asarray(start.get(e.name, np.zeros(e.size)), dtype=float)
              for e in self.effects]]).astype(float)
        self.names = NAMES + tuple(f"effects.{e.name}.{p}" for e in self.effects
                                   for p in e.params)
        self.initial = self.tied(self.initial)

    def view(self, theta: Array) -> Parameters:
        """Named view of a parameter vector of this calibrator."""
        return Parameters(np.asarray(theta, dtype=float), tuple(self.effects))

    def model_length(self, theta: Array) -> float:
        """The backbone's length at parameters theta (a link-length effect scales it)."""
        e = self.effect_values(theta).get("link_length")
        return self.length * (1.0 + (0.0 if e is None else float(e[0])))

    def tied(self, theta: Array) -> Array:
        """theta with the arc offset the fibre's end implies (meta fibre_ends_at_tip)."""
        if self.fibre_end is None:
            return theta
        out = np.array(theta, dtype=float)
        out[ARC_OFFSET] = self.model_length(out) - self.fibre_end
        return out

    def effect_values(self, theta: Array) -> dict[str, Array]:
        return self.view(theta).effect_values

    # -- the model of one sample ----------------------------------------------------------
    def model_at(self, theta: Array) -> Model:
        """The model chain at parameters theta with effects applied, and the commands that
        reach the robot. Depends on theta alone."""
        chain, commands = apply(self.chain, self.effect_values(theta), gravity=self.gravity,
                                rescale=self._rescaled)
        chain = chain.replace(friction=float(max(theta[FRICTION], 0.0)),
                              stretch=float(max(theta[STRETCH], 0.0)))
        return Model(chain, commands.sequence(self.commanded),
                     np.asarray(theta, dtype=float).tobytes())

    def _rescaled(self, factor: float) -> Chain:
        """The base chain with links ``factor`` times as long (memoized: a fit asks for the
        same few lengths many times)."""
        key = round(factor, 12)
        if key not in self._scaled:  # the description's own effects kept, its length one set
            effects = {**self.robot.model.effects, "link_length": {"e": key - 1.0}}
            self._scaled[key] = self.robot.with_updates({"model.effects": effects}).to_model()
        return self._scaled[key]

    def gravity_direction(self) -> Array:
        """Unit gravity vector in the base frame (meta.yaml), for one-number load effects."""
        if self.gravity is None:
            raise InputError(f"{self.dataset.path}: meta.yaml has no gravity direction")
        return self.gravity

    def _estimate(self, model: Model, k: int, previous: Equilibrium | None) -> Equilibrium:
        """Sample k's equilibrium at these parameters, continued from the shape before it
        (``previous``, or sample k-1's at the same parameters) like the robot's own path."""
        if self._memo[0] != model.key:
            self._memo = (model.key, {})
        memo = self._memo[1]
        if k in memo:
            return memo[k]
        prior = previous if previous is not None else memo.get(k - 1)
        eq = solve_fast(model.chain, model.commands[k], self.gamma[k], previous=prior)
        if not eq.converged and prior is not None:
            eq = solve_fast(model.chain, model.commands[k], self.gamma[k],
                            q0=prior.joint_angles, t0=prior.tension_scale)
        if not eq.converged and prior is not None:
            eq = solve_fast(model.chain, model.commands[k], self.gamma[k])
        if not eq.converged:
            # A command beyond the model's reach (joint stops, antagonists held against each
            # other) or far from every start: the continuation of ``solve`` finds the shape
            # (or the closest feasible one) from the straight robot.
            eq = solve(model.chain, model.commands[k], self.gamma[k], precision=REACH_PRECISION)
        memo[k] = eq
        return eq

    def shapes(self, theta: Array, idx: Array) -> list[Equilibrium]:
        """The model's equilibria of samples idx (indices into the dataset) at theta."""
        model = self.model_at(self.tied(theta))
        out: list[Equilibrium] = []
        for k in idx:
            out.append(self._estimate(model, int(k), out[-1] if out else None))
        return out

    def forget(self) -> Calibrator:
        """Drop the equilibria kept from the last evaluation (the next one solves its
        sequence afresh)."""
        self._memo = (b"", {})
        return self

    def warm_start_from(self, other: Calibrator) -> Calibrator:
        """Share another calibrator's equilibria at its last parameters (same dataset): a
        refit that starts there does not solve them again."""
        self._memo = other._memo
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
        for k in idx:
            eq = self._estimate(model, int(k), previous)
            previous = eq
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
            dq_mu, dq_c, dq_more = sensitivities(eq, offsets=how["offsets"],
                                                 extra_stretch=how["extra_stretch"],
                                                 stiffness=how["stiffness"], loads=loads)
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
            "offsets": [], "extra_stretch": [], "stiffness": [], "loads": []}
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
            if name != "loads":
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

    def fit(self, idx: Array, start: Array | None = None, max_nfev: int = 200) -> Calibrator:
        theta0 = self.tied((self.initial if start is None else start).copy())
        if "friction" in self.fixed:
            theta0[FRICTION] = 0.0
        free = self.free_mask()
        masks = self.measured_points(idx, theta0[ARC_OFFSET])
        n_res = sum(3 * len(p[0]) for p in masks.values()) if not self.tip_only else 3 * len(idx)
        # Each shape is one observation of the actuation-to-shape map: friction and stretch
        # need several, so ask for at least as many training shapes as parameters.
        if len(idx) < free.sum() or n_res < 3 * free.sum():
            raise InputError(f"{self.dataset.path}: {len(idx)} training samples are too few to "
                             f"fit {free.sum()} parameters (need at least {free.sum()}); "
                             "record more shapes")
        stages, chosen = [int(len(idx))], None
        if start is None:
            theta0 = self._multi_start(theta0, idx, masks)
            chosen = {"model.friction": float(theta0[FRICTION]),
                      "model.stretch": float(theta0[STRETCH])}
            small = self._small_bends(theta0, idx)
            if small is not None:
                # Large bends far from the start: fit the gentle shapes first (the registration
                # and the base parameters settle where the model is nearly linear), then go on
                # from there with every shape (continuation).
                stages = [int(len(small)), int(len(idx))]
                self.fit(small, start=theta0, max_nfev=max(20, max_nfev // 4))
                theta0 = np.asarray(self.params_)  # type: ignore[has-type]
        calls = [0]

        def fun(x: Array) -> Array:
            theta = theta0.copy()
            theta[free] = x
            r = self.residuals(theta, idx, masks)[0]
            calls[0] += 1
            if self.progress is not None:
                self.progress(calls[0], 0.5 * float(r @ r))
            return r

        def jac(x: Array) -> Array:
            theta = theta0.copy()
            theta[free] = x
            return self.jacobian(theta, idx, masks)[:, free]

        lower, upper = (b[free] for b in self.bounds())
        x0 = np.clip(theta0[free], lower + 1e-12, upper - 1e-12)
        from scipy.optimize import least_squares  # imported by the fit, not by every command

        result = least_squares(fun, x0, jac=jac, bounds=(lower, upper), loss=self.loss,
                               f_scale=self.f_scale, x_scale="jac", xtol=1e-10, ftol=1e-10,
                               gtol=1e-10, max_nfev=max_nfev)
        theta = theta0.copy()
        theta[free] = result.x
        self.params_, self.free_, self.result_ = self.tied(theta), free, result
        self.std_, self.corr_ = self._uncertainty(result, free)
        shapes = self.shapes(self.params_, idx)
        self.convergence_ = {
            "fit": str(result.message), "evaluations": int(result.nfev),
            "converged": bool(result.status > 0),
            "stages": stages,
            "start": chosen,
            "shapes_not_converged": int(sum(not e.converged for e in shapes)),
            "shapes_beyond_reach": int(sum(not e.feasible for e in shapes)),
        }
        return self

    def _multi_start(self, theta: Array, idx: Array, masks: dict) -> Array:
        """The best of a few starts: the description's friction and stretch, and a grid over
        the decades a tendon's stretch may lie in (its scale depends on the joint stiffness,
        which nobody measures) with and without friction, each registered to the data
        (rigid alignment); the one with the smallest residual wins. A far start otherwise
        lets the fit settle in a basin where friction and stretch stand in for each other."""
        free = self.free_mask()
        starts = [theta]
        if free[STRETCH] or free[FRICTION]:
            for c in (STRETCH_STARTS if free[STRETCH] else (theta[STRETCH],)):
                for mu in ((0.0, 0.1) if free[FRICTION] else (theta[FRICTION],)):
                    t = theta.copy()
                    t[STRETCH], t[FRICTION] = c, mu
                    starts.append(t)
        if len(starts) == 1:
            return self._register(theta, idx, masks)
        few = idx[np.unique(np.linspace(0, len(idx) - 1, START_SAMPLES).round().astype(int))]
        best, best_cost = theta, math.inf
        for t in starts:
            t = self._register(t, few, masks)
            r = self.residuals(t, few, masks)[0]
            cost = float(r @ r)
            if cost < best_cost:
                best, best_cost = t, cost
        return self._register(best, idx, masks)

    def _small_bends(self, theta: Array, idx: Array) -> Array | None:
        """The gentler half of the training shapes when the data bends the model far (some
        shape past LARGE_BEND_DEG at the start), else None."""
        if len(idx) < 4 * self.free_mask().sum():
            return None
        bend = np.array([e.total_bend_deg for e in self.shapes(theta, idx)])
        if bend.max(initial=0.0) < LARGE_BEND_DEG:
            return None
        return np.sort(idx[np.argsort(bend, kind="stable")[: len(idx) // 2]])

    def _register(self, theta: Array, idx: Array, masks: dict) -> Array:
        """Initial sensor pose: rigid alignment of measured to modelled points."""
        res_pts, model_pts = [], []
        zero = theta.copy()
        zero[POSITION], zero[ROTATION] = 0.0, 0.0
        for k in idx:
            r = self.residuals(zero, np.array([k]), masks)[0].reshape(-1, 3)
            if self.tip_only:
                assert self.dataset.tip is not None
                meas = self.dataset.tip[int(self.dataset.samples[k])][None, :]
            else:
                meas = masks[int(k)][1]
            res_pts.append(meas)
            model_pts.append(meas - r)
        a, b = np.vstack(res_pts), np.vstack(model_pts)
        if len(a) < 3 or np.linalg.matrix_rank(a - a.mean(axis=0)) < 2:
            return theta
        ca, cb = a.mean(axis=0), b.mean(axis=0)
        from scipy.spatial.transform import Rotation

        turn, _ = Rotation.align_vectors(b - cb, a - ca)  # Kabsch: turn (a - ca) onto b - cb
        rot = turn.as_matrix()
        out = theta.copy()
        out[ROTATION] = turn.as_euler("xyz", degrees=True)
        out[POSITION] = cb - rot @ ca
        self.forget()
        return out

    def _uncertainty(self, result: object, free: NDArray[np.bool_]) -> tuple[Array, Array]:
        J = result.jac  # type: ignore[attr-defined]
        dof = max(len(result.fun) - J.shape[1], 1)  # type: ignore[attr-defined]
        s2 = float(result.fun @ result.fun) / dof  # type: ignore[attr-defined]
        P = len(free)
        std = np.full(P, np.nan)
        corr = np.full((P, P), np.nan)
        try:
            cov = np.linalg.inv(J.T @ J) * s2
        except np.linalg.LinAlgError:
            return std, corr
        sd = np.sqrt(np.maximum(np.diag(cov), 0.0))
        std[free] = sd
        c = cov / np.outer(sd, sd).clip(1e-300)
        corr[np.ix_(free, free)] = c
        return std, corr

    def score(self, theta: Array, idx: Array) -> Scores:
        """Tip error per sample (SPEC 4: the FBG point at the backbone's length) and the RMS
        error along the fibre, with the given parameters."""
        theta = self.tied(theta)
        model = self.model_at(theta)
        chain = model.chain
        rot = euler_xyz(np.radians(theta[ROTATION]))
        pos, arc_off = theta[POSITION], theta[ARC_OFFSET]
        tips, sq, count = [], 0.0, 0
        bins = np.linspace(0, self.length, 11)
        bin_sum, bin_n = np.zeros(10), np.zeros(10)
        previous = None
        masks = self.measured_points(idx, arc_off)
        for k in idx:
            eq = self._estimate(model, int(k), previous)
            previous = eq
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
        centres = 0.5 * (bins[1:] + bins[:-1])
        with np.errstate(invalid="ignore", divide="ignore"):
            along = bin_sum / bin_n
        return Scores(self.dataset.samples[idx], np.array(tips),
                      math.sqrt(sq / count) if count else float("nan"), centres, along)


def _euler_derivatives(angles: Array) -> list[Array]:
    """d/d(angle) of R = Rz(c) Ry(b) Rx(a), for angles (a, b, c) in rad."""
    a, b, c = angles
    ex = np.array([[0, 0, 0], [0, 0, -1], [0, 1, 0.0]])
    ey = np.array([[0, 0, 1], [0, 0, 0], [-1, 0, 0.0]])
    ez = np.array([[0, -1, 0], [1, 0, 0], [0, 0, 0.0]])
    Rx, Ry, Rz = rot_x(a), rot_y(b), rot_z(c)
    return [Rz @ Ry @ Rx @ ex, Rz @ Ry @ ey @ Rx, Rz @ ez @ Ry @ Rx]


@dataclass
class CalibrationReport:
    """Everything ``ujtool calibrate`` prints and writes."""

    robot: Robot
    split: Split
    params: Array
    std: Array
    free: NDArray[np.bool_]
    corr: Array
    before: dict[str, Scores]
    after: dict[str, Scores]
    baseline: dict[str, Scores]
    baseline_params: Array
    notes: list[str]
    calibrator: Calibrator
    settling: dict[str, object] | None = None

    def updates(self) -> dict[str, object]:
        out = self.calibrator.view(self.params).updates()
        fitted = self.calibrator.effect_values(self.params)
        if "tip_marker" in fitted:  # tip-only data: the marker offset is registration too
            out["model.effects"] = {**self.robot.model.effects, "tip_marker": {
                a: round(float(v), 4) for a, v in zip("xyz", fitted["tip_marker"], strict=True)}}
        return out

    def to_json(self) -> dict[str, object]:
        length = self.calibrator.length
        params = self.updates()
        names = self.calibrator.names
        unc = {n: (None if not f else float(s)) for n, s, f in zip(names, self.std, self.free,
                                                                   strict=True)}
        return {
            "parameters": params,
            "uncertainty": unc,
            "train": self.after["train"].summary(length),
            "test": self.after["test"].summary(length),
            "before": {k: v.summary(length) for k, v in self.before.items()},
            "frictionless_baseline": {
                "parameters": {"model.friction": 0.0,
                               "model.stretch": round(float(self.baseline_params[STRETCH]),
                                                      4)},
                **{k: v.summary(length) for k, v in self.baseline.items()}},
            "split": {"blocks": len(self.split.blocks),
                      "test_blocks": [i + 1 for i in self.split.test_blocks],
                      "test_samples": [int(s) for s in self.after["test"].samples]},
            "convergence": self.calibrator.convergence_,
            "settling": self.settling,
            "warnings": self.notes,
        }


def has_reversals(gamma: Array, commanded: Array, idx: Array) -> bool:
    """Whether some tendon is released (gamma -1) while pulled (> 0) in these samples."""
    g, d = gamma[idx], commanded[idx]
    return bool(np.any((g < 0) & np.isfinite(d) & (d > 0.05)))


def calibrate(robot: Robot, dataset: Dataset, *, test_fraction: float = 0.3, seed: int = 0,
              loss: str = "soft_l1", baseline: bool = True,
              progress: Callable[[str, int, float], None] | None = None) -> CalibrationReport:
    """Fit on training blocks, report on held-out blocks, beside the frictionless baseline."""
    split = block_split(len(dataset.samples), test_fraction, seed)

    def stage(name: str) -> Callable[[int, float], None] | None:
        return None if progress is None else (lambda k, c: progress(name, k, c))

    cal = Calibrator(robot, dataset, loss=loss, progress=stage("full model"))
    cal.fit(split.train)
    notes: list[str] = []
    if not has_reversals(cal.gamma, cal.commanded, split.train):
        notes.append("the training data has no reversals (no tendon released while pulled): "
                     "friction and tendon stretch cannot be told apart; record pulls and "
                     "releases")
    elif abs(cal.corr_[FRICTION, STRETCH]) > 0.95:
        notes.append(f"friction and stretch are strongly correlated in this data "
                     f"(r = {cal.corr_[FRICTION, STRETCH]:.2f}); treat them as poorly "
                     "separated")
    if dataset.fbg is not None and dataset.tip is not None:
        notes.append("tip.csv is not used: the fit is on fbg.csv, and the tracker's frame "
                     "would need a registration of its own; calibrate on tip.csv alone by "
                     "moving fbg.csv out of the folder")
    settling = settling_summary(dataset)
    if settling is not None and settling["unsettled"]:
        notes.append(
            f"{settling['unsettled']} of {len(dataset.samples)} samples were not settled: the "
            f"servo position lags its command by up to {settling['max_lag_mm']:.2f} mm (e.g. "
            f"sample {settling['first']}); a quasi-static model cannot follow shapes taken "
            "while the robot still moves: pause after each move, or leave those samples out")
    if cal.convergence_["shapes_beyond_reach"]:
        notes.append(f"{cal.convergence_['shapes_beyond_reach']} training shapes lie beyond the "
                     "model's reach (joint stops or antagonists held against each other); the "
                     "closest reachable shapes were compared")
    if not cal.convergence_["converged"]:
        notes.append(f"the fit stopped before converging ({cal.convergence_['fit']})")
    for note in notes:
        warnings.warn(note, CalibrationWarning, stacklevel=2)
    before = {k: cal.score(cal.initial, getattr(split, k)) for k in ("train", "test")}
    after = {k: cal.score(cal.params_, getattr(split, k)) for k in ("train", "test")}
    base_params = np.full(9, np.nan)
    base_scores: dict[str, Scores] = {}
    if baseline:
        flat = Calibrator(robot, dataset, fit_friction=False, loss=loss,
                          progress=stage("frictionless baseline"))
        start = cal.params_.copy()
        start[0] = 0.0
        flat.fit(split.train, start=start)
        base_params = flat.params_
        base_scores = {k: flat.score(flat.params_, getattr(split, k)) for k in ("train", "test")}
    return CalibrationReport(robot, split, cal.params_, cal.std_, cal.free_, cal.corr_, before,
                             after, base_scores, base_params, notes, cal, settling)


def settling_summary(dataset: Dataset) -> dict[str, object] | None:
    """How many samples were logged before the actuators settled (``data.unsettled``)."""
    from ..io.dataset import SETTLED_MM, unsettled

    found = unsettled(dataset.actuation)
    if found is None:
        return None
    mask, lag = found
    first = int(dataset.actuation.samples[mask][0]) if mask.any() else None
    return {"tolerance_mm": SETTLED_MM, "unsettled": int(mask.sum()),
            "max_lag_mm": float(lag.max(initial=0.0)), "first": first}
