"""The discrepancy workflow: find where model and measurements disagree, name the missing
physical effect, add it to the model, recalibrate, and show the held-out error shrink.

1. Calibrate the base model (friction, stretch, sensor pose) on the training blocks.
2. Summarize where the residuals are: along the arc, pulling vs releasing, along gravity,
   per tendon, against tension (``ujtool.fit.residuals``).
3. Screen every candidate effect of the registry cheaply: a score test on its residual
   sensitivity (for effects that are not linear near zero, the change their typical size
   makes), projected off what the calibrated parameters already explain.
4. Refit the promising ones, and accept one only when all tests agree: the held-out tip
   error drops by a clear share, the gain over the whole held-out measurement (every
   compared point of every sample, paired per sample) stands beyond its noise, BIC
   agrees, its parameters are plausible, and its signature matches the held-out residuals.
5. Repeat until nothing passes. Candidates that explain the data as well as the accepted
   one are reported as indistinguishable instead of being picked at random; parameters
   that trade off against the registration are named with what would separate them.
6. When the held-out error stays well above the measurement's noise floor and above the
   repeatability floor of a model without history (pairs of equal commands) and nothing
   passes, the report says "unexplained structured residual" and where it sits (segment,
   tendon, direction of motion, bend) rather than "nothing missing"; at the repeatability
   floor it is explained as far as the data allow.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass, replace
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from ..errors import ArgumentError, UjtoolError
from ..io.description import Robot
from ..model.effects import REGISTRY, EffectSpec, fit_spec, library
from ..work import NO_LIMIT_MINUTES, duration, one_blas_thread
from .calibrate import (
    CALIBRATION_EVALUATIONS,
    REFIT_ALL_EVALUATIONS,
    Calibrator,
    Split,
    block_split,
    project_fit,
    refit_all,
    settling_summary,
)
from .patterns import Patterns, motion_patterns
from .problem import BASE_GROUPS, CalibrationProblem, Scores
from .repeatability import Repeatability, repeatability
from .residuals import noise_floor, per_sample_ss, residual_summary, where_it_sits

if TYPE_CHECKING:
    from ..io.dataset import Dataset

Array = NDArray[Any]  # float arrays; index arrays share the alias (dtypes are not the point)

# Acceptance thresholds (documented in docs/diagnose.md).
MIN_TEST_GAIN = 0.10       # held-out mean tip error must drop by at least 10 %
MIN_PAIRED_T = 3.0         # ... and the per-sample improvement must be 3 standard errors
MAX_DELTA_BIC = -10.0      # BIC must fall by at least 10
MIN_SIGNATURE = 0.30       # correlation of the effect's change with the held-out residual
MIN_SNR = 3.0              # fitted parameters at least 3 sigma from zero
SCREEN_KEEP = 5            # candidates refitted per round (at most) ...
SCREEN_FLOOR = 0.01        # ... and only those scoring at least 1 % of the best
COLLINEAR = 1e-6           # share of a candidate's column left after projection: new evidence
ALIKE = 0.10               # refits within 10 % of the best held-out error look alike
TRADE_OFF = 0.9            # |correlation| at which two fitted parameters trade off
UNEXPLAINED = 2.0          # held-out tip error this many noise floors up is structured
AT_FLOOR = 1.2             # a held-out tip RMSE within this of the repeatability floor
REFIT_EVALUATIONS = 30     # least-squares evaluations of a candidate's refit, at most ...
REFIT_TOLERANCE = 1e-6     # ... to this relative change (a verdict needs no tighter fit)
# Held out by motion pattern (``fit.patterns``): a candidate that passes the blocks' tests
# is fitted again without each of the largest patterns (at most MAX_FOLDS), and must help
# on the pattern left out: in at least MIN_FOLD_SHARE of the folds, with the per-sample
# gains over every fold together at least MIN_PATTERN_T standard errors.
MAX_FOLDS = 4
MIN_FOLD_SHARE = 2 / 3
MIN_PATTERN_T = 2.0
PATTERN_EVALUATIONS = 12   # least-squares evaluations of a fold's fit, from the train fit
#: What can be left out of the base calibration to become a candidate.
LEFT_OUT = (*BASE_GROUPS, "tip_marker")


@dataclass(frozen=True)
class PatternCheck:
    """A candidate fitted without each motion pattern and judged on it: per fold the
    pattern, its samples and their mean tip error without and with the candidate."""

    folds: tuple[tuple[str, int, float, float], ...]
    paired_t: float

    @property
    def improved(self) -> int:
        return sum(1 for _, _, before, after in self.folds if after < before)

    @property
    def passed(self) -> bool:
        return (self.improved >= MIN_FOLD_SHARE * len(self.folds)
                and self.paired_t >= MIN_PATTERN_T)

    def text(self) -> str:
        each = ", ".join(f"{k} {b:.2f} -> {a:.2f}" for k, _, b, a in self.folds)
        return (f"held-out patterns: {self.improved} of {len(self.folds)} improve ({each} mm), "
                f"paired t {self.paired_t:.1f}")

    def to_json(self) -> dict[str, object]:
        return {"folds": [{"pattern": k, "samples": n, "before_mm": b, "after_mm": a}
                          for k, n, b, a in self.folds],
                "improved": self.improved, "paired_t": self.paired_t, "passed": self.passed}


@dataclass(frozen=True)
class Candidate:
    """One refitted candidate and the evidence for or against it."""

    name: str
    score: float
    params: dict[str, float]
    test_before: float = math.nan
    test_after: float = math.nan
    paired_t: float = math.nan
    delta_bic: float = math.nan
    signature: float = math.nan
    snr: float = math.nan
    tip_t: float = math.nan
    trades_off: tuple[dict[str, object], ...] = ()
    plausible: bool = False
    accepted: bool = False
    reason: str = ""
    patterns: PatternCheck | None = None  # held out by motion pattern (None: not made)

    def evidence(self) -> dict[str, object]:
        return {"score": round(self.score, 3), "params": self.params,
                "held_out_patterns": None if self.patterns is None
                else self.patterns.to_json(),
                "test_tip_error_mm": {"before": self.test_before, "after": self.test_after},
                "paired_t": self.paired_t, "tip_paired_t": self.tip_t,
                "delta_bic": self.delta_bic, "trades_off": list(self.trades_off),
                "signature_correlation": self.signature, "param_snr": self.snr,
                "plausible": self.plausible, "accepted": self.accepted, "reason": self.reason}


@dataclass(frozen=True)
class Step:
    """One round of the workflow: what was screened, refitted, and the verdict; the
    held-out scores before the round and after the accepted candidate."""

    screened: dict[str, float]
    candidates: tuple[Candidate, ...]
    accepted: Candidate | None
    alike: tuple[str, ...]
    residuals: dict[str, object]
    before: Scores
    after: Scores | None


@dataclass(frozen=True)
class DiagnoseResult:
    """Everything ``ujtool diagnose`` prints and writes, computed once: the rounds, what
    was named, the noise floor, the verdict on what is left (``unexplained``), and the
    augmented description's keys (``updates``, with ``model_effects`` among them)."""

    robot_name: str
    samples: NDArray[np.int64]
    split: Split
    named: tuple[str, ...]
    steps: tuple[Step, ...]
    noise_floor_mm: float
    unexplained: dict[str, object] | None
    settling: dict[str, object] | None
    model_effects: dict[str, dict[str, float]]
    updates: dict[str, object]
    repeatability: Repeatability | None = None  # the floor of a model without history
    final_scores_length: float = 0.0  # the robot's length (mm), for the % figures
    #: The chosen model refitted on every sample (what ``updates`` holds): its in-sample
    #: scores and evaluations; None when the description keeps the training blocks' fit.
    refit: dict[str, object] | None = None
    #: The training samples by motion pattern (``fit.patterns``); held out when enough.
    patterns: Patterns | None = None

    @property
    def patterns_line(self) -> str | None:
        p = self.patterns
        if p is None:
            return None
        if p.enough:
            return ("held out by motion pattern too (the largest "
                    f"{min(MAX_FOLDS, len(p.groups))} of: {p.describe()})")
        return (f"too few motion patterns to hold out ({p.describe()}): the held-out blocks "
                "decided")

    @property
    def test_before(self) -> float:
        return float(self.steps[0].before.tip_mm.mean())

    @property
    def test_after(self) -> float:
        return float(self.final_scores.tip_mm.mean())

    @property
    def final_scores(self) -> Scores:
        """The held-out scores of the augmented description."""
        last = [s.after for s in self.steps if s.after is not None]
        return last[-1] if last else self.steps[0].before

    @property
    def floor_verdict(self) -> dict[str, object] | None:
        """The augmented description's held-out tip RMSE against the repeatability floor of
        a model without history: ``below the floor`` (the model's own history, friction by
        each tendon's direction of motion, explains what the pairs' scatter holds),
        ``at the floor`` (within ``AT_FLOOR`` of it: explained as far as this data allows
        for a model without history) or ``above the floor``; None without pairs."""
        floor = _floor_rmse(self.repeatability)
        if floor is None:
            return None
        rmse = self.final_scores.tip_rmse_mm
        verdict = ("below the floor" if rmse < floor / AT_FLOOR else
                   "at the floor" if rmse <= AT_FLOOR * floor else "above the floor")
        return {"test_tip_rmse_mm": rmse, "floor_rmse_mm": floor, "verdict": verdict}

    def to_json(self) -> dict[str, object]:
        """SPEC section 6: ``steps`` holds one entry per named effect, in order; the last
        round, where nothing passed, is under ``final_round`` (project extension)."""

        def evidence(s: Step) -> dict[str, object]:
            return {"screening_score": s.screened,
                    "candidates": {c.name: c.evidence() for c in s.candidates},
                    "indistinguishable_from": list(s.alike), "residuals": s.residuals}

        last = self.steps[-1] if self.steps and self.steps[-1].accepted is None else None
        return {
            "named": list(self.named),
            "test_tip_error_mm": {"before": self.test_before, "after": self.test_after},
            "noise_floor_tip_mm": self.noise_floor_mm,
            "repeatability": (None if self.repeatability is None
                              else self.repeatability.to_json()),
            "unexplained": self.unexplained,
            "floor_verdict": self.floor_verdict,
            "history": {"before": self.steps[0].before.history.to_json(),
                        "after": self.final_scores.history.to_json()},
            "test_tip_rmse": {k: v for k, v in self.final_scores.summary(
                self.final_scores_length).items() if k.startswith("tip_rmse") or k ==
                "mean_offset_mm"} if self.final_scores_length else None,
            "settling": self.settling,
            "steps": [{"effect": s.accepted.name, "evidence": evidence(s)}
                      for s in self.steps if s.accepted is not None],
            "final_round": None if last is None else evidence(last),
            "parameters": self.updates,
            "refit": self.refit,
            "split": {"blocks": len(self.split.blocks),
                      "test_blocks": [i + 1 for i in self.split.test_blocks]},
            "held_out_patterns": None if self.patterns is None else {
                "patterns": {k: int(len(v)) for k, v in self.patterns.groups.items()},
                "used": self.patterns.enough,
                "folds": min(MAX_FOLDS, len(self.patterns.groups))
                if self.patterns.enough else 0},
        }


# -- the statistics ---------------------------------------------------------------------------

def _screen(problem: CalibrationProblem, theta: Array, train: Array,
            candidates: dict[str, EffectSpec], fixed: set[str]) -> dict[str, float]:
    """Score test per candidate: its residual sensitivity projected off the fitted
    parameters' columns, normalized by the residual variance (chi-square-like)."""
    masks = problem.measured_points(train, problem.view(theta).arc_offset)
    free = problem.free_mask()
    J = problem.jacobian(theta, train, masks)
    r = problem.residuals(theta, train, masks)[0]
    Jf = J[:, free]
    dof = max(len(r) - free.sum(), 1)
    sigma2 = float(r @ r) / dof
    scores: dict[str, float] = {}
    for name, spec in candidates.items():
        if name in BASE_GROUPS:  # a base group left out: its analytic columns
            cols = J[:, list(BASE_GROUPS[name])]
            one_sided = [i == 0 or i == 1 for i in BASE_GROUPS[name]]
        else:
            trial = CalibrationProblem(problem.robot, problem.dataset,
                                       effects=[*problem.effects, spec], fixed=fixed)
            t = np.concatenate([theta, np.zeros(spec.size)])
            if REGISTRY[name].secant:  # the change its typical size makes
                cols = np.stack([(trial.residuals(_nudged(t, len(theta) + j, size), train,
                                                  masks)[0] - r) / size
                                 for j, size in enumerate(spec.typical)], axis=1)
            else:
                cols = trial.effect_columns(t, train, masks, r, [spec], len(theta))
            one_sided = [lo == 0.0 for lo in spec.lower]
        coef = np.linalg.lstsq(Jf, cols, rcond=None)[0]
        perp = cols - Jf @ coef
        g = perp.T @ r
        # A parameter that can only grow from zero helps only if the cost falls that way.
        g = np.where(np.array(one_sided) & (g > 0), 0.0, g)
        scores[name] = _score_statistic(perp, g, cols) / sigma2
    return scores


def _nudged(theta: Array, i: int, size: float) -> Array:
    """theta with parameter i moved by ``size``."""
    out = theta.copy()
    out[i] += size
    return out


def _score_statistic(perp: Array, g: Array, cols: Array) -> float:
    """``g' (perp' perp)^+ g`` over the directions the fitted parameters leave open: a
    direction whose projected column keeps less than COLLINEAR of its own size (the
    candidate nearly repeats a fitted parameter, e.g. a dead band beside a pretension) is
    no new evidence, however large its gradient looks once divided by almost nothing."""
    info = perp.T @ perp
    own = float(np.trace(cols.T @ cols))
    try:
        values, vectors = np.linalg.eigh(info)
    except np.linalg.LinAlgError:
        return 0.0
    keep = values > COLLINEAR * max(own, 1e-300)
    proj = vectors[:, keep].T @ g
    return float(np.sum(proj ** 2 / values[keep]))


def paired_t(gain: Array) -> float:
    """t statistic of the mean of per-sample gains (mean over its standard error)."""
    n = len(gain)
    if n < 3:
        return math.nan
    return float(gain.mean() / max(gain.std(ddof=1) / math.sqrt(n), 1e-12))


def trade_offs(corr: Array, names: tuple[str, ...], spec: EffectSpec, first: int
               ) -> list[dict[str, object]]:
    """Pairs of the candidate's parameters (``spec``'s, from index ``first`` of a fit's
    parameter ``names``) and others that the fit cannot separate (|correlation ``corr``| >=
    TRADE_OFF), with what measurement would (the effect record's ``separate_by``)."""
    out: list[dict[str, object]] = []
    for i in range(first, first + spec.size):
        for j in range(len(names)):
            if first <= j <= i:
                continue  # itself, or a pair within the candidate already reported
            if not (np.isfinite(corr[i, j]) and abs(corr[i, j]) >= TRADE_OFF):
                continue
            other = names[j]
            advice = next((v for prefix, v in REGISTRY[spec.name].separate_by
                           if other.startswith(prefix)),
                          "shapes that move one without the other")
            out.append({"parameter": names[i], "with": other,
                        "correlation": round(float(corr[i, j]), 3), "separate_by": advice})
    return out


def _bic(rss: float, count: int, params: int) -> float:
    return count * math.log(max(rss, 1e-300) / count) + params * math.log(count)


# -- one round ------------------------------------------------------------------------------------

@dataclass(frozen=True)
class _Baseline:
    """The model a round starts from, measured once for every candidate's comparison."""

    cal: Calibrator
    before: Scores           # held-out scores
    rss: float               # training residual sum of squares
    count: int               # training residuals
    params: int              # free parameters
    test_masks: dict[int, tuple[Array, Array]]
    r_test: Array            # held-out residuals
    ss_test: Array           # per held-out sample, sum of squares
    points: Array            # per held-out sample, compared points


def _baseline(cal: Calibrator, split: Split) -> _Baseline:
    problem, theta = cal.problem_, cal.params_
    arc_offset = problem.view(theta).arc_offset
    r0 = problem.residuals(theta, split.train, problem.measured_points(split.train,
                                                                       arc_offset))[0]
    test_masks = problem.measured_points(split.test, arc_offset)
    r_test = problem.residuals(theta, split.test, test_masks)[0]
    return _Baseline(cal, problem.score(theta, split.test), float(r0 @ r0), len(r0),
                     int(problem.free_mask().sum()), test_masks, r_test,
                     per_sample_ss(problem, r_test, split.test, test_masks),
                     np.maximum(problem.point_counts(split.test, test_masks), 1))


def _with(name: str, spec: EffectSpec, effects: list[EffectSpec], fixed: set[str], loss: str,
          evaluations: int) -> Calibrator:
    """The round's model with the candidate: a base group left out freed again, or the
    effect added; fitted to at most ``evaluations`` least-squares steps."""
    if name in BASE_GROUPS:
        return Calibrator(loss=loss, effects=effects, fixed=fixed - {name},
                          max_nfev=evaluations, tolerance=REFIT_TOLERANCE)
    return Calibrator(loss=loss, effects=[*effects, spec], fixed=fixed, max_nfev=evaluations,
                      tolerance=REFIT_TOLERANCE)


def _refit(name: str, spec: EffectSpec, score: float, base: _Baseline, split: Split,
           effects: list[EffectSpec], fixed: set[str], loss: str
           ) -> tuple[Candidate, Calibrator | None]:
    """Refit the model with one candidate added (a base group left out: freed) and weigh
    the evidence; the candidate and its fitted calibrator (None when it cannot be fitted)."""
    problem, theta = base.cal.problem_, base.cal.params_
    robot, dataset = problem.robot, problem.dataset
    trial = _with(name, spec, effects, fixed, loss, REFIT_EVALUATIONS)
    start = (theta.copy() if name in BASE_GROUPS else
             np.concatenate([theta, np.clip(spec.typical, spec.lower, spec.upper)]))
    try:
        trial.fit(robot, dataset, split.train, start=start)
    except (UjtoolError, ValueError, np.linalg.LinAlgError) as exc:  # cannot be fitted
        return Candidate(name, score, {}, reason=f"refit failed: {exc}"), None
    fitted = trial.problem_
    after = trial.score(split.test)
    r1 = fitted.residuals(trial.params_, split.train, fitted.measured_points(
        split.train, fitted.view(trial.params_).arc_offset))[0]
    delta_bic = _bic(float(r1 @ r1), base.count, int(trial.free_.sum())) - _bic(
        base.rss, base.count, base.params)
    r_test1 = fitted.residuals(trial.params_, split.test, base.test_masks)[0]
    # The whole held-out measurement, paired per sample: each sample's RMS error over every
    # compared point, so power grows with the points, not only with the tip.
    ss_test1 = per_sample_ss(fitted, r_test1, split.test, base.test_masks)
    whole_t = paired_t(np.sqrt(base.ss_test / base.points) - np.sqrt(ss_test1 / base.points))
    change = base.r_test - r_test1
    signature = float(change @ base.r_test / max(
        np.linalg.norm(change) * np.linalg.norm(base.r_test), 1e-300))
    if name in BASE_GROUPS:
        idx = list(BASE_GROUPS[name])
        lo, hi = (b[idx] for b in fitted.bounds())
        params = {trial.names_[i]: float(trial.params_[i]) for i in idx}
        trades: tuple[dict[str, object], ...] = ()
    else:
        idx = list(range(len(theta), len(trial.params_)))
        lo, hi = np.array(spec.lower), np.array(spec.upper)
        params = {p: float(v) for p, v in zip(spec.params, trial.params_[idx], strict=True)}
        trades = tuple(trade_offs(trial.corr_, trial.names_, spec, len(theta)))
    vals, sds = trial.params_[idx], trial.std_[idx]
    with np.errstate(over="ignore", invalid="ignore", divide="ignore"):
        snr = float(np.nanmax(np.abs(vals) / np.maximum(sds, 1e-300)))
    plausible = REGISTRY[name].plausible(vals, lo, hi)
    test_before, test_after = float(base.before.tip_mm.mean()), float(after.tip_mm.mean())
    tip_t = paired_t(base.before.tip_mm - after.tip_mm)
    checks = [
        (test_after <= (1 - MIN_TEST_GAIN) * test_before,
         f"held-out tip error {test_before:.2f} -> {test_after:.2f} mm"),
        (whole_t >= MIN_PAIRED_T, f"paired t {whole_t:.1f} over the whole held-out "
         f"measurement (tip alone {tip_t:.1f})"),
        (delta_bic <= MAX_DELTA_BIC, f"delta BIC {delta_bic:.0f}"),
        (plausible and snr >= MIN_SNR, f"parameters {params} (SNR {snr:.1f})"),
        (signature >= MIN_SIGNATURE, f"signature correlation {signature:.2f}"),
    ]
    accepted = all(ok for ok, _ in checks)
    reason = "; ".join(("" if ok else "FAILS ") + text for ok, text in checks)
    return Candidate(name, score, params, test_before, test_after, whole_t, delta_bic,
                     signature, snr, tip_t, trades, plausible, accepted, reason), trial


def _pattern_check(name: str, spec: EffectSpec, fitted: Calibrator, base: _Baseline,
                   split: Split, effects: list[EffectSpec], fixed: set[str], loss: str,
                   patterns: Patterns, cache: dict[str, Array]) -> PatternCheck:
    """The candidate (``fitted`` on all of train) and the round's model without it, each
    fitted again without one motion pattern (from their train fits), scored on it; for
    each of the largest patterns. The model's fold fits are kept in ``cache`` for the
    round's other candidates."""
    robot, dataset = base.cal.problem_.robot, base.cal.problem_.dataset
    folds, gains = [], []
    for key, held in list(patterns.groups.items())[:MAX_FOLDS]:
        rest = np.setdiff1d(split.train, held)
        if key not in cache:
            model = Calibrator(loss=loss, effects=effects, fixed=fixed,
                               max_nfev=PATTERN_EVALUATIONS, tolerance=REFIT_TOLERANCE)
            cache[key] = model.fit(robot, dataset, rest, start=base.cal.params_
                                   ).score(held).tip_mm
        before = cache[key]
        trial = _with(name, spec, effects, fixed, loss, PATTERN_EVALUATIONS)
        try:
            after = trial.fit(robot, dataset, rest, start=fitted.params_).score(held).tip_mm
        except (UjtoolError, ValueError, np.linalg.LinAlgError):  # no fit: no help
            after = before
        folds.append((key, len(held), float(before.mean()), float(after.mean())))
        gains.append(before - after)
    return PatternCheck(tuple(folds), paired_t(np.concatenate(gains)))


def _ranked(scores: dict[str, float]) -> list[str]:
    """The candidates worth a refit: the best SCREEN_KEEP, each at least SCREEN_FLOOR of
    the best score."""
    top = max(scores.values(), default=0.0)
    return [k for k in sorted(scores, key=lambda k: -scores[k])[:SCREEN_KEEP]
            if scores[k] > SCREEN_FLOOR * top and scores[k] > 0]


def _alike(results: list[tuple[Candidate, Calibrator | None]], best: Candidate) -> tuple[str, ...]:
    """Other passing refits that explain the held-out data about as well as the best."""
    return tuple(c.name for c, _ in results if c is not best and math.isfinite(c.test_after)
                 and c.test_after <= best.test_after * (1 + ALIKE)
                 and c.delta_bic <= MAX_DELTA_BIC
                 and abs(c.delta_bic - best.delta_bic) < 0.1 * abs(best.delta_bic))


def _round(cal: Calibrator, split: Split, remaining: dict[str, EffectSpec],
           effects: list[EffectSpec], fixed: set[str], loss: str,
           say: Callable[[str], None], number: int = 1,
           patterns: Patterns | None = None) -> tuple[Step, Calibrator | None]:
    """Screen the remaining candidates, refit the promising ones and pick the best that
    passes every test: the round and the calibrator with it (None when nothing passes).
    With ``patterns`` (enough of them), a candidate that passes the held-out blocks' tests
    must also help on the motion patterns it is fitted without (``_pattern_check``); the
    best by BIC that does is named."""
    base = _baseline(cal, split)
    residuals = residual_summary(cal.problem_, cal.params_, split.test)
    say(f"round {number}: screening {len(remaining)} candidates")
    scores = _screen(cal.problem_, cal.params_, split.train, remaining, fixed)
    results = []
    ranked = _ranked(scores)
    started = time.monotonic()
    for i, name in enumerate(ranked):
        # Refits cost about the same: the ones done tell how long the others take.
        each = (time.monotonic() - started) / max(i, 1)
        left = f"; about {duration(each * (len(ranked) - i))} left in this round" if i else ""
        say(f"round {number}: refitting with {name} ({i + 1} of {len(ranked)}{left})")
        results.append(_refit(name, remaining[name], scores[name], base, split, effects, fixed,
                              loss))
    if patterns is not None and patterns.enough:
        results = _by_pattern(results, base, split, remaining, effects, fixed, loss,
                              patterns, say, number)
    candidates = tuple(c for c, _ in results)
    passing = [(c, t) for c, t in results if c.accepted and t is not None]
    if not passing:
        return Step(scores, candidates, None, (), residuals, base.before, None), None
    best, best_cal = min(passing, key=lambda ct: ct[0].delta_bic)
    assert best_cal is not None
    say(f"named {best.name}: held-out tip error {best.test_before:.2f} -> "
        f"{best.test_after:.2f} mm")
    return Step(scores, candidates, best, _alike(results, best), residuals, base.before,
                best_cal.score(split.test)), best_cal


def _by_pattern(results: list[tuple[Candidate, Calibrator | None]], base: _Baseline,
                split: Split, remaining: dict[str, EffectSpec], effects: list[EffectSpec],
                fixed: set[str], loss: str, patterns: Patterns, say: Callable[[str], None],
                number: int) -> list[tuple[Candidate, Calibrator | None]]:
    """``results`` with the candidates that passed the blocks' tests judged by motion
    pattern too, the best by BIC first, until one passes (the rest are not needed)."""
    cache: dict[str, Array] = {}
    out = list(results)
    order = sorted((i for i, (c, t) in enumerate(results) if c.accepted and t is not None),
                   key=lambda i: results[i][0].delta_bic)
    for i in order:
        c, t = out[i]
        assert t is not None
        say(f"round {number}: {c.name} on the motion patterns it is fitted without")
        check = _pattern_check(c.name, remaining[c.name], t, base, split, effects, fixed,
                               loss, patterns, cache)
        verdict = ("" if check.passed else "FAILS ") + check.text()
        out[i] = (replace(c, accepted=check.passed, patterns=check,
                          reason=f"{c.reason}; {verdict}"), t)
        if check.passed:
            break
    return out


# -- the workflow -------------------------------------------------------------------------------

def _candidates(robot: Robot, dataset: Dataset, without: tuple[str, ...]
                ) -> dict[str, EffectSpec]:
    """The registry's candidates for this robot and data, and the base groups left out;
    an effect the description already holds is part of the model, no candidate."""
    lib = {name: spec for name, spec in library(
        tuple(robot.tendon_names), dataset.meta.get("gravity") is not None,
        len(robot.segments)).items() if name not in robot.model.effects}
    for group in without:
        if group == "tip_marker":
            if dataset.fbg is not None:
                raise ArgumentError("without", "only a tracked tip (tip.csv alone) has a "
                                    f"marker; {dataset.path} is calibrated on fbg.csv",
                                    "tip_marker")
            lib[group] = fit_spec("tip_marker", tuple(robot.tendon_names))
            continue
        lib[group] = EffectSpec(group, (), (), (), (), "", "base parameter left out")
    return lib


def model_effects(cal: Calibrator) -> dict[str, dict[str, float]]:
    """The ``model.effects`` entries of a fitted calibrator's effects (a load fitted along
    the gravity direction stored as its base-frame vector)."""
    problem = cal.problem_
    values = problem.effect_values(cal.params_)
    out: dict[str, dict[str, float]] = {}
    for e in problem.effects:  # (with a tip-only fit's marker)
        v = values[e.name]
        keys = REGISTRY[e.name].stored_keys(problem.robot.tendon_names,
                                            len(problem.robot.segments))
        if REGISTRY[e.name].along_gravity and len(v) == 1:
            v = v[0] * problem.gravity_direction()
        out[e.name] = {p: float(f"{x:.6g}") for p, x in zip(keys, v, strict=True)}
    return out


@one_blas_thread()
def diagnose(robot: Robot, dataset: Dataset, *, test_fraction: float = 0.3, seed: int = 0,
             loss: str = "soft_l1", without: tuple[str, ...] = (), max_effects: int = 5,
             max_minutes: float = NO_LIMIT_MINUTES, refit: bool = True,
             progress: Callable[[str], None] | None = None) -> DiagnoseResult:
    """Run the workflow; ``without``: base groups (friction, stretch, sensor_pose, and on
    tip-only data tip_marker) to leave out of the base calibration (they then become
    candidates); at most ``max_effects`` are named. A diagnosis that could take longer than
    ``max_minutes`` at the most is refused before it starts.

    The held-out blocks judge every choice; once the effects are chosen, the model (base
    parameters and named effects) is fitted again on every sample (``refit``, from the
    training blocks' fit) and that is the description written, as a cross-validated model
    selection refits its choice on all the data: held-out blocks are contiguous stretches
    of the recording, and what only they show (one segment bent alone, say) would
    otherwise never reach the description. Without ``refit`` the description keeps the
    training blocks' fit, the one the held-out figures score."""
    say = progress or (lambda msg: None)
    split = block_split(len(dataset.samples), test_fraction, seed)
    patterns = motion_patterns(robot, np.asarray(dataset.actuation.displacement, float),
                               split.train)
    # the base fit, then per round each refit and the pattern folds of the candidates that
    # pass the blocks (least-squares steps, at most)
    folds = 2 * MAX_FOLDS * PATTERN_EVALUATIONS * SCREEN_KEEP if patterns.enough else 0
    most = project_fit(robot, dataset, split.train, CALIBRATION_EVALUATIONS + (max_effects + 1)
                       * (SCREEN_KEEP * REFIT_EVALUATIONS + folds)
                       + REFIT_ALL_EVALUATIONS * refit, max_minutes, "diagnosing")
    lib = _candidates(robot, dataset, without)
    fixed = set(without)
    say(f"calibrating the base model (the whole diagnosis: at most about {duration(most)} "
        "on this machine)")
    cal = Calibrator(loss=loss, fixed=fixed).fit(robot, dataset, split.train)
    say("held out by motion pattern too: " + patterns.describe() if patterns.enough else
        f"too few motion patterns to hold out ({patterns.describe()}): the held-out blocks "
        "decide")
    steps: list[Step] = []
    named: list[str] = []
    effects: list[EffectSpec] = []
    while len(named) < max_effects:
        # An effect that would only repeat one in the model (a dead band and a pretension
        # are the two sides of one offset per tendon) is no candidate once that one is in.
        remaining = {k: v for k, v in lib.items() if k not in named
                     and not set(REGISTRY[k].excludes) & set(named)}
        if not remaining:
            break
        step, best = _round(cal, split, remaining, effects, fixed, loss, say, len(steps) + 1,
                            patterns)
        steps.append(step)
        if best is None or step.accepted is None:
            break
        named.append(step.accepted.name)
        if step.accepted.name in BASE_GROUPS:
            fixed = fixed - {step.accepted.name}
        else:
            effects = [*effects, lib[step.accepted.name]]
        cal = best
    every = np.arange(len(dataset.samples))
    refitted = None
    if refit:
        say(f"refitting the chosen model on all {len(every)} samples")
        cal, refitted = refit_all(cal)
    floor = noise_floor(cal.problem_, cal.params_, every)
    found = model_effects(cal)
    updates = cal.problem_.view(cal.params_).updates()
    updates["model.effects"] = {**robot.model.effects, **{
        k: v for k, v in found.items() if k not in BASE_GROUPS}}
    rep = repeatability(dataset)
    return DiagnoseResult(robot.name, dataset.samples, split, tuple(named), tuple(steps), floor,
                          _unexplained(steps, floor, rep), settling_summary(dataset), found,
                          updates, rep, cal.problem_.length, refitted, patterns)


def _unexplained(steps: list[Step], floor: float, rep: Repeatability | None = None
                 ) -> dict[str, object] | None:
    """The verdict on a last round where nothing passed while the held-out error stands
    well above the noise floor and, where the data have pairs of equal commands, above the
    repeatability floor of a model without history (an error at that floor is explained
    as far as the data allow): the error, the floors, where the residual sits and why each
    closest candidate failed."""
    last = steps[-1] if steps else None
    if last is None or last.accepted is not None:
        return None
    error = float(last.before.tip_mm.mean())
    if not (math.isfinite(floor) and error > UNEXPLAINED * floor):
        return None
    floor_rmse = _floor_rmse(rep)
    if floor_rmse is not None and last.before.tip_rmse_mm <= AT_FLOOR * floor_rmse:
        return None
    return {"test_tip_error_mm": error, "noise_floor_tip_mm": floor,
            "test_tip_rmse_mm": last.before.tip_rmse_mm,
            "repeatability_floor_rmse_mm": floor_rmse,
            "where": where_it_sits(last.residuals), "residuals": last.residuals,
            "closest_candidates": {c.name: c.reason for c in last.candidates}}


def _floor_rmse(rep: Repeatability | None) -> float | None:
    """The repeatability floor of a model without history (RMS tip, mm), None when the data
    have no pairs of equal commands to tell it."""
    if rep is None or rep.all.pairs == 0 or not math.isfinite(rep.floor_mm):
        return None
    return rep.floor_mm
