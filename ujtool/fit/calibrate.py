"""Calibration of friction, tendon stretch and sensor registration on logged shapes.

``Calibrator`` is an estimator in scikit-learn's pattern: keyword-only settings in
``__init__``, ``fit(robot, dataset, samples)`` returns itself with the results in
trailing-underscore attributes (``params_``, ``std_``, ``corr_``, ``problem_``, ...). The
fit is scipy's ``least_squares`` on a ``CalibrationProblem`` (``ujtool.fit.problem``: the
residuals and their analytic Jacobian), from the best of a few starts. ``calibrate`` is the
workflow of ``ujtool calibrate``: fit on training blocks, score on held-out blocks beside the
frictionless baseline, and return a frozen ``CalibrationResult`` that carries everything its
tables and pictures show.
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from ..errors import ArgumentError, InputError, UjtoolWarning, argument, check_seed
from ..io.description import Robot
from ..model.effects import EffectSpec
from ..model.kinematics import euler_xyz
from ..work import NO_LIMIT_MINUTES, check_minutes, duration, one_blas_thread, refuse_beyond
from .problem import (
    ARC_OFFSET,
    FRICTION,
    N_BASE,
    POSITION,
    ROTATION,
    STRETCH,
    CalibrationProblem,
    Scores,
)
from .repeatability import Repeatability, repeatability
from .stiffness import StiffnessFit, stiffness_from_currents

if TYPE_CHECKING:
    from ..io.dataset import Dataset

Array = NDArray[Any]  # float arrays; index arrays share the alias (dtypes are not the point)
LOSSES = ("linear", "soft_l1", "huber", "cauchy", "arctan")
#: Stretch values (mm^2) the fit is started from besides the description's own.
STRETCH_STARTS = (1.0, 10.0, 100.0)
#: Samples (at most, evenly spread) on which the starts are compared.
START_SAMPLES = 60
LARGE_BEND_DEG = 90.0  # a fit on shapes bent further starts from the gentler ones
#: Least-squares evaluations of a fit at the most.
FIT_EVALUATIONS = 200
#: ... and of a calibration's fit with its first stage on the gentler half of the shapes
#: (a quarter of the evaluations, on half the samples) and its starts, in whole-fit units.
CALIBRATION_EVALUATIONS = FIT_EVALUATIONS + FIT_EVALUATIONS // 8 + 10
#: Held-out shapes a calibration result keeps for its picture.
SHAPES_SHOWN = 4
#: Evaluations of the refit on every sample, at most (it starts at the training fit).
REFIT_ALL_EVALUATIONS = 30


class CalibrationWarning(UjtoolWarning):
    """The data cannot support part of the fit (for example friction vs stretch)."""


@dataclass(frozen=True)
class Split:
    """Contiguous blocks of samples; ``test_blocks`` are held out for the verdict."""

    blocks: tuple[NDArray[np.int64], ...]
    test_blocks: tuple[int, ...]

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
    check_seed(seed)
    nb = blocks or int(np.clip(count // 8, 4, 10))
    if count < 2 * nb:
        nb = max(2, count // 2)
    edges = np.linspace(0, count, nb + 1).round().astype(int)
    chunks = tuple(np.arange(edges[i], edges[i + 1]) for i in range(nb))
    k = int(np.clip(round(test_fraction * nb), 1, nb - 1))
    rng = np.random.default_rng(seed)
    return Split(chunks, tuple(sorted(rng.choice(nb, size=k, replace=False).tolist())))


class Calibrator:
    """Fits the model's base parameters (friction, stretch, sensor registration) and any
    ``effects`` to a dataset.

    Settings (keyword-only, stored as given): ``loss`` and ``f_scale`` of the robust fit,
    ``effects`` to fit besides the base parameters, ``fixed`` base groups held at their
    start, ``effect_start`` their starting values, ``max_nfev`` evaluations at most,
    ``progress(evaluation, cost)``.

    ``fit`` sets ``problem_`` (the ``CalibrationProblem`` it solved), ``params_`` (the
    parameter vector, ``names_`` order), ``initial_`` (where it started from the
    description), ``std_`` (1-sigma from the Jacobian), ``corr_``, ``free_`` (which were
    fitted), ``result_`` (scipy's answer) and ``convergence_``.
    """

    def __init__(self, *, loss: str = "soft_l1", f_scale: float = 1.0,
                 effects: Sequence[EffectSpec] = (), fixed: Iterable[str] = (),
                 effect_start: dict[str, Array] | None = None,
                 max_nfev: int = FIT_EVALUATIONS,
                 tolerance: float = 1e-10,
                 progress: Callable[[int, float], None] | None = None) -> None:
        self.loss = loss
        self.f_scale = f_scale
        self.effects = effects
        self.fixed = fixed
        self.effect_start = effect_start
        self.max_nfev = max_nfev
        self.tolerance = tolerance
        self.progress = progress

    @one_blas_thread()  # (ujtool.work: the faster way at these sizes)
    def fit(self, robot: Robot, dataset: Dataset, samples: Array | None = None, *,
            start: Array | None = None) -> Calibrator:
        """Fit on ``samples`` (indices into the dataset; default all) from ``start`` (a
        parameter vector; default the description's values, from the best of a few
        starts)."""
        if self.loss not in LOSSES:
            raise ArgumentError("loss", f"must be one of {', '.join(LOSSES)}, got {self.loss!r}")
        problem = CalibrationProblem(robot, dataset, effects=self.effects, fixed=self.fixed,
                                     effect_start=self.effect_start)
        idx = np.arange(len(dataset.samples)) if samples is None else np.asarray(samples)
        theta0 = problem.tied((problem.initial if start is None else start).copy())
        if "friction" in problem.fixed:
            theta0[FRICTION] = 0.0
        free = problem.free_mask()
        masks = problem.measured_points(idx, theta0[ARC_OFFSET])
        _check_enough(problem, idx, masks, free)
        stages, chosen = [int(len(idx))], None
        if start is None:
            theta0 = self._multi_start(problem, theta0, idx, masks)
            chosen = {"model.friction": float(theta0[FRICTION]),
                      "model.stretch": float(theta0[STRETCH])}
            small = self._small_bends(problem, theta0, idx)
            if small is not None:
                # Large bends far from the start: fit the gentle shapes first (the registration
                # and the base parameters settle where the model is nearly linear), then go on
                # from there with every shape (continuation).
                stages = [int(len(small)), int(len(idx))]
                small_masks = problem.measured_points(small, theta0[ARC_OFFSET])
                theta0 = self._least_squares(problem, small, small_masks, theta0,
                                             max(20, self.max_nfev // 4))[0]
        theta, result = self._least_squares(problem, idx, masks, theta0, self.max_nfev)
        self.problem_, self.names_, self.initial_ = problem, problem.names, problem.initial
        self.params_, self.free_, self.result_ = theta, free, result
        self.std_, self.corr_ = _uncertainty(result, free)
        shapes = problem.shapes(theta, idx)
        self.convergence_ = {
            "fit": str(result.message), "evaluations": int(result.nfev),
            "converged": bool(result.status > 0),
            "stages": stages,
            "start": chosen,
            "shapes_not_converged": int(sum(not e.converged for e in shapes)),
            "shapes_beyond_reach": int(sum(not e.feasible for e in shapes)),
        }
        return self

    def score(self, samples: Array) -> Scores:
        """Errors of the fitted model on ``samples`` (indices into the dataset)."""
        return self.problem_.score(self.params_, np.asarray(samples))

    def _least_squares(self, problem: CalibrationProblem, idx: Array, masks: dict,
                       theta0: Array, max_nfev: int) -> tuple[Array, Any]:
        """scipy's least_squares over the free parameters from theta0: (theta, result)."""
        free = problem.free_mask()
        calls = [0]

        def fun(x: Array) -> Array:
            theta = theta0.copy()
            theta[free] = x
            r = problem.residuals(theta, idx, masks)[0]
            calls[0] += 1
            if self.progress is not None:
                self.progress(calls[0], 0.5 * float(r @ r))
            return r

        def jac(x: Array) -> Array:
            theta = theta0.copy()
            theta[free] = x
            return problem.jacobian(theta, idx, masks)[:, free]

        lower, upper = (b[free] for b in problem.bounds())
        x0 = np.clip(theta0[free], lower + 1e-12, upper - 1e-12)
        from scipy.optimize import least_squares  # imported by the fit, not by every command

        result = least_squares(fun, x0, jac=jac, bounds=(lower, upper), loss=self.loss,
                               f_scale=self.f_scale, x_scale="jac", xtol=self.tolerance,
                               ftol=self.tolerance, gtol=self.tolerance, max_nfev=max_nfev)
        theta = theta0.copy()
        theta[free] = result.x
        return problem.tied(theta), result

    @staticmethod
    def _multi_start(problem: CalibrationProblem, theta: Array, idx: Array, masks: dict
                     ) -> Array:
        """The best of a few starts: the description's friction and stretch, and a grid over
        the decades a tendon's stretch may lie in (its scale depends on the joint stiffness,
        which nobody measures) with and without friction, each registered to the data
        (rigid alignment); the one with the smallest residual wins. A far start otherwise
        lets the fit settle in a basin where friction and stretch stand in for each other."""
        free = problem.free_mask()
        starts = [theta]
        if free[STRETCH] or free[FRICTION]:
            for c in (STRETCH_STARTS if free[STRETCH] else (theta[STRETCH],)):
                for mu in ((0.0, 0.1) if free[FRICTION] else (theta[FRICTION],)):
                    t = theta.copy()
                    t[STRETCH], t[FRICTION] = c, mu
                    starts.append(t)
        if len(starts) == 1:
            return _register(problem, theta, idx, masks)
        few = idx[np.unique(np.linspace(0, len(idx) - 1, START_SAMPLES).round().astype(int))]
        best, best_cost = theta, math.inf
        for t in starts:
            t = _register(problem, t, few, masks)
            r = problem.residuals(t, few, masks)[0]
            cost = float(r @ r)
            if cost < best_cost:
                best, best_cost = t, cost
        return _register(problem, best, idx, masks)

    @staticmethod
    def _small_bends(problem: CalibrationProblem, theta: Array, idx: Array) -> Array | None:
        """The gentler half of the training shapes when the data bends the model far (some
        shape past LARGE_BEND_DEG at the start), else None."""
        if len(idx) < 4 * problem.free_mask().sum():
            return None
        bend = np.array([e.total_bend_deg for e in problem.shapes(theta, idx)])
        if bend.max(initial=0.0) < LARGE_BEND_DEG:
            return None
        return np.sort(idx[np.argsort(bend, kind="stable")[: len(idx) // 2]])


#: A direction of the free parameters whose residual change is below this share of the
#: strongest one is one the data cannot see (columns scaled to unit length first).
UNSEEN = 1e-6


def unidentified(cal: Calibrator) -> tuple[int, list[str]]:
    """The rank of a fit (of its Jacobian at the answer, each parameter's column scaled to
    unit length) and the free parameters the data cannot identify: those with no effect on
    the residuals, and those that take part in a direction no residual changes along (they
    can only be told apart together). Empty when every parameter is identified."""
    J = np.asarray(cal.result_.jac, dtype=float)
    names = [n for n, f in zip(cal.names_, cal.free_, strict=True) if f]
    norms = np.linalg.norm(J, axis=0)
    dead = norms <= 1e-12 * max(float(norms.max(initial=0.0)), 1e-300)
    found = {names[j] for j in np.flatnonzero(dead)}
    live = np.flatnonzero(~dead)
    rank = 0
    if len(live):
        _, sv, vt = np.linalg.svd(J[:, live] / norms[live], full_matrices=False)
        weak = sv <= UNSEEN * sv[0]
        rank = int((~weak).sum())
        for v in vt[weak]:
            found |= {names[live[j]] for j in np.flatnonzero(np.abs(v) > 0.3)}
    return rank, [n for n in names if n in found]


def _check_enough(problem: CalibrationProblem, idx: Array, masks: dict,
                  free: NDArray[np.bool_]) -> None:
    """A repeated command shows the same shape again (noise apart), so only distinct commands
    count: their measured coordinates must outnumber the free parameters (one left over at
    least, for the noise), and friction or stretch, which say how the shape follows the
    command, need more than one command to follow. Whether the data identify the parameters
    is the rank check's question (``unidentified``)."""
    commands = np.where(np.isfinite(problem.commanded[idx]), problem.commanded[idx], -1e9)
    _, first = np.unique(np.round(commands, 6), axis=0, return_index=True)
    distinct = len(first)
    count = int(free.sum())
    n_res = 3 * int(np.sum(problem.point_counts(idx, masks)[first]))
    what = (f"{len(idx)} training samples" if distinct == len(idx) else
            f"{len(idx)} training samples of {distinct} distinct command"
            f"{'s' if distinct != 1 else ''}")
    if n_res <= count:
        raise InputError(f"{problem.dataset.path}: {what} measure {n_res} coordinates, too "
                         f"few to fit {count} parameters (need more than {count}); record "
                         "more shapes, under other commands")
    response = [n for n, k in (("model.friction", FRICTION), ("model.stretch", STRETCH))
                if free[k]]
    if distinct == 1 and response:
        raise InputError(f"{problem.dataset.path}: {what}: one command shows one shape, "
                         f"which cannot tell how the shape follows the command "
                         f"({', '.join(response)}); record shapes under other commands")


def _register(problem: CalibrationProblem, theta: Array, idx: Array, masks: dict) -> Array:
    """Initial sensor pose: rigid alignment of measured to modelled points."""
    res_pts, model_pts = [], []
    zero = theta.copy()
    zero[POSITION], zero[ROTATION] = 0.0, 0.0
    for k in idx:
        r = problem.residuals(zero, np.array([k]), masks)[0].reshape(-1, 3)
        meas = problem.measured(int(k), masks)
        res_pts.append(meas)
        model_pts.append(meas - r)
    a, b = np.vstack(res_pts), np.vstack(model_pts)
    if len(a) < 3 or np.linalg.matrix_rank(a - a.mean(axis=0)) < 2:
        return theta
    ca, cb = a.mean(axis=0), b.mean(axis=0)
    from scipy.spatial.transform import Rotation

    with warnings.catch_warnings():  # a nearly straight fibre: any turn about it is as
        warnings.simplefilter("ignore", UserWarning)  # good a start; the fit settles it
        turn, _ = Rotation.align_vectors(b - cb, a - ca)  # Kabsch: (a - ca) onto b - cb
    rot = turn.as_matrix()
    out = theta.copy()
    out[ROTATION] = turn.as_euler("xyz", degrees=True)
    out[POSITION] = cb - rot @ ca
    problem.forget()
    return out


def _uncertainty(result: Any, free: NDArray[np.bool_]) -> tuple[Array, Array]:
    """1-sigma of every parameter (NaN where fixed) and their correlations, from the
    Jacobian at the answer and the residual variance. A parameter the data cannot identify
    (in a direction of the columns no residual changes along, as ``unidentified`` finds) has
    an infinite sigma and no correlations."""
    J = np.asarray(result.jac, dtype=float)
    dof = max(len(result.fun) - J.shape[1], 1)
    s2 = float(result.fun @ result.fun) / dof
    P = len(free)
    std = np.full(P, np.nan)
    corr = np.full((P, P), np.nan)
    norms = np.linalg.norm(J, axis=0)
    scale = np.where(norms > 0, norms, 1.0)
    _, sv, vt = np.linalg.svd(J / scale, full_matrices=False)
    weak = sv <= UNSEEN * max(float(sv[0]) if len(sv) else 0.0, 1e-300)
    blind = (norms <= 0) | np.any(np.abs(vt[weak]) > 1e-6, axis=0)
    strong = vt[~weak]
    cov = (strong.T / sv[~weak] ** 2) @ strong * s2 / np.outer(scale, scale)
    sd = np.sqrt(np.maximum(np.diag(cov), 0.0))
    sd[blind] = np.inf
    std[free] = sd
    with np.errstate(invalid="ignore", divide="ignore"):
        c = cov / np.outer(sd, sd)
    c[blind, :] = np.nan
    c[:, blind] = np.nan
    corr[np.ix_(free, free)] = c
    return std, corr


# -- the workflow of `ujtool calibrate` ---------------------------------------------------

@dataclass(frozen=True)
class ShapeComparison:
    """One held-out sample as the calibration's picture shows it: the model's backbone
    (n+1, 3) and the measured points (k, 3; the tracked tip alone for tip-only data), both
    in the base frame (mm) at the calibrated registration."""

    sample: int
    model_mm: Array
    measured_mm: Array


@dataclass(frozen=True)
class CalibrationResult:
    """Everything ``ujtool calibrate`` prints and writes, computed once.

    ``names``/``initial``/``params``/``std``/``free``/``corr``: the parameter vector (base
    parameters first, NAMES order); ``before``/``after``/``baseline``: scores by split part
    ("train", "test") of the description as given, the calibrated model and the
    frictionless baseline (empty when not fitted); ``updates``: the description keys the
    calibration sets; ``shapes``: a few held-out samples for the picture.
    """

    robot_name: str
    samples: NDArray[np.int64]
    split: Split
    names: tuple[str, ...]
    initial: Array
    params: Array
    std: Array
    free: NDArray[np.bool_]
    corr: Array
    arc_offset_tied: bool
    tip_only: bool
    length_mm: float
    before: dict[str, Scores]
    after: dict[str, Scores]
    baseline: dict[str, Scores]
    baseline_params: Array
    updates: dict[str, object]
    convergence: dict[str, object]
    notes: tuple[str, ...]
    settling: dict[str, object] | None
    shapes: tuple[ShapeComparison, ...]
    stiffness: StiffnessFit | None = None  # from the servos' currents, when logged
    repeatability: Repeatability | None = None  # the floor of a model without history
    #: With ``--refit``: the values written (``parameters``), fitted on every sample, and
    #: their in-sample figures; ``updates`` then holds them too.
    refit: dict[str, object] | None = None

    def to_json(self) -> dict[str, object]:
        length = self.length_mm
        unc = {n: (None if not f else float(s)) for n, s, f in zip(self.names, self.std,
                                                                   self.free, strict=True)}
        return {
            "parameters": self.updates,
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
            "convergence": self.convergence,
            "settling": self.settling,
            "joint_stiffness": None if self.stiffness is None else self.stiffness.to_json(),
            "repeatability": (None if self.repeatability is None
                              else self.repeatability.to_json()),
            "refit": self.refit,
            "warnings": list(self.notes),
        }


def refit_all(cal: Calibrator) -> tuple[Calibrator, dict[str, object]]:
    """The model ``cal`` fitted on the training blocks (its loss, effects and fixed groups)
    fitted again on every sample, from there, and what the refit says about itself
    (in-sample figures: it has no held-out samples of its own). This is what a
    cross-validated choice writes: the held-out blocks judged it, and what only they show
    (one segment bent alone, say) still reaches the description."""
    problem = cal.problem_
    every = np.arange(len(problem.dataset.samples))
    final = Calibrator(loss=cal.loss, f_scale=cal.f_scale, effects=cal.effects,
                       fixed=cal.fixed, effect_start=cal.effect_start,
                       max_nfev=REFIT_ALL_EVALUATIONS).fit(problem.robot, problem.dataset,
                                                           every, start=cal.params_)
    scores = final.score(every)
    return final, {"samples": len(every), "evaluations": final.convergence_["evaluations"],
                   "converged": final.convergence_["converged"],
                   "tip_rmse_mm": scores.tip_rmse_mm,
                   "tip_rmse_centred_mm": scores.tip_rmse_centred_mm}


def has_reversals(gamma: Array, commanded: Array, idx: Array) -> bool:
    """Whether some tendon is released (gamma -1) while pulled (> 0) in these samples."""
    g, d = gamma[idx], commanded[idx]
    return bool(np.any((g < 0) & np.isfinite(d) & (d > 0.05)))


#: Samples a fit's time is measured on: runs of consecutive samples, as the fit solves
#: them (each shape continues from the one before it, which is what makes a step fast; a
#: probe of scattered samples, each solved from far away, overstated a real robot's fit
#: tenfold).
PROBE_SAMPLES = 100
PROBE_RUNS = 4


def _probe(samples: Array) -> Array:
    """Up to ``PROBE_SAMPLES`` of ``samples`` in ``PROBE_RUNS`` runs of consecutive ones,
    spread over them."""
    if len(samples) <= PROBE_SAMPLES:
        return samples
    run = PROBE_SAMPLES // PROBE_RUNS
    starts = np.linspace(0, len(samples) - run, PROBE_RUNS).astype(int)
    return samples[np.concatenate([np.arange(a, a + run) for a in starts])]


def project_fit(robot: Robot, dataset: Dataset, samples: Array, evaluations: int,
                max_minutes: float, what: str) -> float:
    """The most a fit of ``samples`` could take (s): one least-squares step (its residuals,
    then their Jacobian) timed on up to ``PROBE_SAMPLES`` of them and scaled to all, times
    the ``evaluations`` it may need; refused when beyond ``max_minutes``
    (``ujtool.work.refuse_beyond``)."""
    import time

    check_minutes(max_minutes)
    samples = np.asarray(samples)
    probe = _probe(samples)
    problem = CalibrationProblem(robot, dataset)
    masks = problem.measured_points(probe, problem.initial[ARC_OFFSET])
    took = math.inf
    for _ in range(2):   # the first step also loads the compiled kernels
        problem.forget()
        began = time.perf_counter()
        problem.residuals(problem.initial, probe, masks)
        problem.residuals(problem.initial, probe, masks, jacobian=True)
        took = min(took, (time.perf_counter() - began) * len(samples) / max(len(probe), 1))
    refuse_beyond(took * evaluations, max_minutes, f"{what} {len(samples)} training samples "
                  f"({evaluations} steps at most, {took:.2g} s each)", bound=True)
    return took * evaluations


def calibrate(robot: Robot, dataset: Dataset, *, test_fraction: float = 0.3, seed: int = 0,
              loss: str = "soft_l1", baseline: bool = True, force: bool = False,
              max_minutes: float = NO_LIMIT_MINUTES, refit: bool = False,
              progress: Callable[[str, int, float], None] | None = None,
              say: Callable[[str], None] | None = None) -> CalibrationResult:
    """Fit on training blocks, report on held-out blocks, beside the frictionless baseline;
    with ``refit`` the values written (``updates``) are that model fitted again on every
    sample (``refit_all``), the held-out figures staying the training fit's.
    Data that cannot identify the parameters is an ``InputError`` naming them, unless
    ``force`` (then a warning); a fit that could take longer than ``max_minutes`` is
    refused before it starts. ``progress(stage, evaluation, cost)`` while it fits;
    ``say(message)`` once before, with the most it could take."""
    split = block_split(len(dataset.samples), test_fraction, seed)
    most = project_fit(robot, dataset, split.train, CALIBRATION_EVALUATIONS
                       * (2 if baseline else 1) + REFIT_ALL_EVALUATIONS * refit, max_minutes,
                       "calibrating")
    if say is not None:
        say(f"calibrating on {len(split.train)} training samples (at most about "
            f"{duration(most)} on this machine)")

    def stage(name: str) -> Callable[[int, float], None] | None:
        return None if progress is None else (lambda k, c: progress(name, k, c))

    cal = Calibrator(loss=loss, progress=stage("full model")).fit(robot, dataset, split.train)
    check_identified(cal, dataset, force)
    problem = cal.problem_
    settling = settling_summary(dataset)
    notes = _notes(cal, dataset, split, settling)
    for note in notes:
        warnings.warn(note, CalibrationWarning, stacklevel=2)
    before = {k: problem.score(problem.initial, getattr(split, k)) for k in ("train", "test")}
    after = {k: cal.score(getattr(split, k)) for k in ("train", "test")}
    base_params = np.full(N_BASE, np.nan)
    base_scores: dict[str, Scores] = {}
    if baseline:
        start = cal.params_.copy()
        start[FRICTION] = 0.0
        flat = Calibrator(loss=loss, fixed={"friction"}, progress=stage(
            "frictionless baseline")).fit(robot, dataset, split.train, start=start)
        base_params = flat.params_
        base_scores = {k: flat.score(getattr(split, k)) for k in ("train", "test")}
    written, refitted, fitted_on = cal.params_, None, split.train
    if refit:
        if say is not None:
            say(f"refitting on all {len(dataset.samples)} samples")
        final, refitted = refit_all(cal)
        written, fitted_on = final.params_, np.arange(len(dataset.samples))
    updates = _updates(problem, written)
    if refitted is not None:
        refitted["parameters"] = updates
    # with the servos' currents logged: the joint stiffness in N mm/rad (fit.stiffness)
    stiffness = stiffness_from_currents(robot.with_updates(updates), _training(dataset,
                                                                              fitted_on))
    if stiffness is not None:
        updates["physics.joint_stiffness"] = round(stiffness.joint_stiffness_nmm, 3)
    return CalibrationResult(
        robot.name, dataset.samples, split, problem.names, problem.initial, cal.params_,
        cal.std_, cal.free_, cal.corr_, problem.fibre_end is not None, problem.tip_only,
        problem.length, before, after, base_scores, base_params,
        updates, dict(cal.convergence_), tuple(notes), settling,
        _comparisons(problem, cal.params_, split.test), stiffness, repeatability(dataset),
        refitted)


def _training(dataset: Dataset, train: Array) -> Dataset:
    """The dataset's actuation table (commands and currents) in sample order: the model's
    friction direction follows the sequence, so the whole table is estimated and only the
    training samples' currents are kept (the others NaN)."""
    import dataclasses

    extras = dataset.actuation.extras.copy()
    held = np.ones(len(extras), dtype=bool)
    held[np.asarray(train, dtype=int)] = False
    for col in extras.columns:
        if col.endswith(".current"):
            extras.loc[held, col] = np.nan
    return dataclasses.replace(dataset, actuation=dataclasses.replace(dataset.actuation,
                                                                       extras=extras))


def check_identified(cal: Calibrator, dataset: Dataset, force: bool) -> None:
    """Refuse (or with ``force`` warn about) a fit whose data cannot identify some of its
    parameters: its values there would be whatever the start was, not the robot's."""
    rank, names = unidentified(cal)
    if not names:
        return
    free = int(cal.free_.sum())
    text = (f"{dataset.path}: the data cannot identify {', '.join(names)}: the fit's Jacobian "
            f"has rank {rank} for {free} free parameters (they change no residual, or only "
            "together); record shapes that differ (pulls and releases of every tendon, "
            "bends in several directions)")
    if not force:
        raise InputError(f"{text}, or pass {argument('force')} to write the values anyway")
    warnings.warn(text, CalibrationWarning, stacklevel=3)


def _notes(cal: Calibrator, dataset: Dataset, split: Split,
           settling: dict[str, object] | None) -> list[str]:
    """What the data cannot support, as warnings for the report."""
    problem = cal.problem_
    notes: list[str] = []
    if not has_reversals(problem.gamma, problem.commanded, split.train):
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
    if settling is not None and settling["unsettled"]:
        notes.append(
            f"{settling['unsettled']} of {len(dataset.samples)} samples were not settled: the "
            f"servo position lags its command by up to {settling['max_lag_mm']:.2f} mm (e.g. "
            f"sample {settling['first']}); a quasi-static model cannot follow shapes taken "
            "while the robot still moves: pause after each move, or leave those samples out")
    beyond = cal.convergence_["shapes_beyond_reach"]
    if beyond:
        notes.append(f"{beyond} training shapes lie beyond the model's reach (joint stops or "
                     "antagonists held against each other); the closest reachable shapes "
                     "were compared")
    if not cal.convergence_["converged"]:
        notes.append(f"the fit stopped before converging ({cal.convergence_['fit']})")
    return notes


def _updates(problem: CalibrationProblem, params: Array) -> dict[str, object]:
    """The description keys a calibration sets (on tip-only data the marker offset too: it
    is part of the registration)."""
    out = problem.view(params).updates()
    fitted = problem.effect_values(params)
    if "tip_marker" in fitted:
        out["model.effects"] = {**problem.robot.model.effects, "tip_marker": {
            a: round(float(v), 4) for a, v in zip("xyz", fitted["tip_marker"], strict=True)}}
    return out


def _comparisons(problem: CalibrationProblem, params: Array, test: Array
                 ) -> tuple[ShapeComparison, ...]:
    """A few held-out samples, evenly spread: model backbone and measured points in the
    base frame at the calibrated registration."""
    pick = test[np.linspace(0, len(test) - 1, min(SHAPES_SHOWN, len(test))).astype(int)]
    view = problem.view(params)
    rot = euler_xyz(np.radians(view.sensor_rotation_deg))
    out = []
    for k, eq in zip(pick, problem.shapes(params, pick), strict=True):
        sample = int(problem.dataset.samples[k])
        if problem.dataset.fbg is not None:
            pts = problem.dataset.fbg[sample][1]
        else:
            assert problem.dataset.tip is not None
            pts = problem.dataset.tip[sample][None, :]
        out.append(ShapeComparison(sample, eq.backbone.copy(),
                                   pts @ rot.T + view.sensor_position))
    return tuple(out)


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
