"""The discrepancy workflow: find where model and measurements disagree, name the missing
physical effect, add it to the model, recalibrate, and show the held-out error shrink.

1. Calibrate the base model (friction, stretch, sensor pose) on the training blocks.
2. Summarize where the residuals are: along the arc, pulling vs releasing, along gravity,
   per tendon, against tension.
3. Screen every candidate effect of the library cheaply: a score test on its residual
   sensitivity, projected off what the calibrated parameters already explain.
4. Refit the promising ones, and accept one only when all tests agree: the held-out tip
   error drops by a clear share, the gain over the whole held-out measurement (every
   compared point of every sample, paired per sample) stands beyond its noise, BIC
   agrees, its parameters are plausible,
   and its signature matches the held-out residuals.
5. Repeat until nothing passes. Candidates that explain the data as well as the accepted
   one are reported as indistinguishable instead of being picked at random; parameters
   that trade off against the registration are named with what would separate them.
6. When the held-out error stays well above the measurement's noise floor and nothing
   passes, the report says "unexplained structured residual" and where it sits (segment,
   tendon, direction of motion, bend) rather than "nothing missing".
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from ..errors import ArgumentError, UjtoolError
from ..io.description import Robot
from ..model.effects import REGISTRY, EffectSpec, fit_spec, library, segment_index
from ..model.kinematics import arc_lengths
from .calibrate import BASE_GROUPS, Calibrator, Scores, Split, block_split, settling_summary

if TYPE_CHECKING:
    from ..io.dataset import Dataset

Array = NDArray[Any]  # float arrays; index arrays share the alias (dtypes are not the point)

# Acceptance thresholds (documented in docs/diagnose.md).
MIN_TEST_GAIN = 0.10       # held-out mean tip error must drop by at least 10 %
MIN_PAIRED_T = 3.0         # ... and the per-sample improvement must be 3 standard errors
MAX_DELTA_BIC = -10.0      # BIC must fall by at least 10
MIN_SIGNATURE = 0.30       # correlation of the effect's change with the held-out residual
MIN_SNR = 3.0              # fitted parameters at least 3 sigma from zero
SCREEN_KEEP = 4            # candidates refitted per round (at most) ...
SCREEN_FLOOR = 0.01        # ... and only those scoring at least 1 % of the best
COLLINEAR = 1e-6           # share of a candidate's column left after projection: new evidence
ALIKE = 0.10               # refits within 10 % of the best held-out error look alike
TRADE_OFF = 0.9            # |correlation| at which two fitted parameters trade off
UNEXPLAINED = 2.0          # held-out tip error this many noise floors up is structured
CONCENTRATED = 1.5         # a category's error this many times another's is where it sits
#: What can be left out of the base calibration to become a candidate.
LEFT_OUT = (*BASE_GROUPS, "tip_marker")



@dataclass
class Candidate:
    """One refitted candidate and the evidence for or against it."""

    name: str
    score: float
    params: dict[str, float] = field(default_factory=dict)
    test_before: float = math.nan
    test_after: float = math.nan
    paired_t: float = math.nan
    delta_bic: float = math.nan
    signature: float = math.nan
    snr: float = math.nan
    tip_t: float = math.nan
    trades_off: list[dict[str, object]] = field(default_factory=list)
    plausible: bool = False
    accepted: bool = False
    reason: str = ""

    def evidence(self) -> dict[str, object]:
        return {"score": round(self.score, 3), "params": self.params,
                "test_tip_error_mm": {"before": self.test_before, "after": self.test_after},
                "paired_t": self.paired_t, "tip_paired_t": self.tip_t,
                "delta_bic": self.delta_bic, "trades_off": self.trades_off,
                "signature_correlation": self.signature, "param_snr": self.snr,
                "plausible": self.plausible, "accepted": self.accepted, "reason": self.reason}


@dataclass
class Step:
    """One round of the workflow: what was screened, refitted, and the verdict."""

    screened: dict[str, float]
    candidates: list[Candidate]
    accepted: Candidate | None
    alike: list[str]
    residuals: dict[str, object]
    before: Scores
    after: Scores | None


@dataclass
class DiagnoseReport:
    robot: Robot
    split: Split
    named: list[str]
    steps: list[Step]
    base: Calibrator
    final: Calibrator
    effects: list[EffectSpec]
    noise_floor_mm: float = math.nan
    unexplained: dict[str, object] | None = None
    settling: dict[str, object] | None = None

    @property
    def test_before(self) -> float:
        return float(self.steps[0].before.tip_mm.mean())

    @property
    def test_after(self) -> float:
        last = [s.after for s in self.steps if s.after is not None]
        return float((last[-1] if last else self.steps[0].before).tip_mm.mean())

    def model_effects(self) -> dict[str, dict[str, float]]:
        """The ``model.effects`` entries of the augmented description."""
        values = self.final.effect_values(self.final.params_)
        out: dict[str, dict[str, float]] = {}
        for e in self.final.effects:  # (with a tip-only fit's marker)
            v = values[e.name]
            if e.name in ("gravity", "payload"):  # stored as a base-frame vector
                prefix = "w" if e.name == "gravity" else "p"
                vec = v[0] * self.final.gravity_direction() if len(v) == 1 else v
                out[e.name] = {f"{prefix}{a}": float(f"{x:.6g}") for a, x in zip("xyz", vec,
                                                                                 strict=True)}
            else:
                out[e.name] = {p: float(f"{x:.6g}") for p, x in zip(e.params, v, strict=True)}
        return out

    def updates(self) -> dict[str, object]:
        updates = self.final.view(self.final.params_).updates()
        effects = {k: v for k, v in self.model_effects().items()
                   if k not in BASE_GROUPS}
        updates["model.effects"] = effects
        return updates

    def to_json(self) -> dict[str, object]:
        """SPEC section 6: ``steps`` holds one entry per named effect, in order; the last
        round, where nothing passed, is under ``final_round`` (project extension)."""

        def evidence(s: Step) -> dict[str, object]:
            return {"screening_score": s.screened,
                    "candidates": {c.name: c.evidence() for c in s.candidates},
                    "indistinguishable_from": s.alike, "residuals": s.residuals}

        last = self.steps[-1] if self.steps and self.steps[-1].accepted is None else None
        return {
            "named": self.named,
            "test_tip_error_mm": {"before": self.test_before, "after": self.test_after},
            "noise_floor_tip_mm": self.noise_floor_mm,
            "unexplained": self.unexplained,
            "settling": self.settling,
            "steps": [{"effect": s.accepted.name, "evidence": evidence(s)}
                      for s in self.steps if s.accepted is not None],
            "final_round": None if last is None else evidence(last),
            "parameters": self.updates(),
            "split": {"blocks": len(self.split.blocks),
                      "test_blocks": [i + 1 for i in self.split.test_blocks]},
        }


def _residual_summary(cal: Calibrator, theta: Array, idx: Array) -> dict[str, object]:
    """Where the residuals are: along the arc, per link, pulling vs releasing, along
    gravity, per most-pulled tendon, against tension and against how far the robot bends."""
    theta = cal.tied(theta)
    arc_offset = cal.view(theta).arc_offset
    masks = cal.measured_points(idx, arc_offset)
    chain = cal.model_at(theta).chain
    knots = arc_lengths(chain.link_lengths)
    n = chain.n_joints
    link_sum, link_n = np.zeros(n), np.zeros(n)
    tendon_seg, link_seg = segment_index(chain.end_links, n)
    rows: list[dict[str, float]] = []
    for k, eq in zip(idx, cal.shapes(theta, idx), strict=True):
        r = cal.residuals(theta, np.array([k]), masks)[0].reshape(-1, 3)
        arc = masks[int(k)][0] + arc_offset if not cal.tip_only else np.array([knots[-1]])
        link = np.clip(np.searchsorted(knots, arc, side="right") - 1, 0, n - 1)
        np.add.at(link_sum, link, np.linalg.norm(r, axis=1))
        np.add.at(link_n, link, 1)
        releasing = bool(np.any((cal.gamma[k] < 0) & np.isfinite(cal.commanded[k])
                                & (cal.commanded[k] > 0.05)))
        pulled = np.where(np.isfinite(cal.commanded[k]), cal.commanded[k], -np.inf)
        rows.append({"err": float(np.linalg.norm(r, axis=1).mean()),
                     "tip": float(np.linalg.norm(r[-1])),
                     "releasing": releasing, "tendon": int(np.argmax(pulled)),
                     "segment": int(tendon_seg[int(np.argmax(pulled))]),
                     "tension": float(eq.tension_scale.max()),
                     "bend": eq.total_bend_deg,
                     "down": float((r[arc > 0.5 * cal.length] @ cal.gravity).mean())
                     if cal.gravity is not None else math.nan})
    err = np.array([r["err"] for r in rows])
    rel = np.array([r["releasing"] for r in rows])
    ten = np.array([r["tension"] for r in rows])
    bend = np.array([r["bend"] for r in rows])
    names = cal.robot.tendon_names
    out: dict[str, object] = {
        "mean_error_mm": float(err.mean()),
        "pulling_mm": float(err[~rel].mean()) if (~rel).any() else None,
        "releasing_mm": float(err[rel].mean()) if rel.any() else None,
        "per_tendon_mm": {names[i]: float(err[[r["tendon"] == i for r in rows]].mean())
                          for i in range(len(names)) if any(r["tendon"] == i for r in rows)},
        "per_segment_mm": _per_segment(rows, err, link_sum, link_n, link_seg, cal.tip_only),
        "error_vs_tension_corr": _corr(ten, err),
        "error_vs_bend_corr": _corr(bend, err),
        "per_link_mm": [None if c == 0 else round(float(t / c), 4)
                        for t, c in zip(link_sum, link_n, strict=True)],
    }
    if cal.gravity is not None:
        out["along_gravity_mm"] = float(np.nanmean([r["down"] for r in rows]))
    sc = cal.score(theta, idx)
    out["along_arc_mm"] = {f"{a:.0f}": (None if not np.isfinite(e) else round(float(e), 4))
                           for a, e in zip(sc.arc_mm, sc.arc_error_mm, strict=True)}
    return out


def _per_segment(rows: list[dict[str, float]], err: Array, link_sum: Array, link_n: Array,
                 link_seg: Array, tip_only: bool) -> dict[str, float]:
    """Mean error per segment: along the fibre by the segment it runs through; from the tip
    alone by the segment whose tendon was pulled most."""
    count = int(link_seg.max()) + 1
    out: dict[str, float] = {}
    for g in range(count):
        if tip_only:
            mask = np.array([r["segment"] == g for r in rows])
            if mask.any():
                out[f"seg{g + 1}"] = float(err[mask].mean())
        else:
            on = link_seg == g
            if link_n[on].sum() > 0:
                out[f"seg{g + 1}"] = float(link_sum[on].sum() / link_n[on].sum())
    return out


def _corr(a: Array, b: Array) -> float:
    """Correlation coefficient, 0 when either does not vary."""
    return float(np.corrcoef(a, b)[0, 1]) if a.std() > 0 and b.std() > 0 else 0.0


def _screen(cal: Calibrator, theta: Array, train: Array, candidates: dict[str, EffectSpec],
            fixed: set[str]) -> dict[str, float]:
    """Score test per candidate: its residual sensitivity projected off the fitted
    parameters' columns, normalized by the residual variance (chi-square-like)."""
    masks = cal.measured_points(train, cal.view(theta).arc_offset)
    free = cal.free_mask()
    J = cal.jacobian(theta, train, masks)
    r = cal.residuals(theta, train, masks)[0]
    Jf = J[:, free]
    dof = max(len(r) - free.sum(), 1)
    sigma2 = float(r @ r) / dof
    scores: dict[str, float] = {}
    for name, spec in candidates.items():
        if name in BASE_GROUPS:  # a base group left out: its analytic columns
            cols = J[:, list(BASE_GROUPS[name])]
            one_sided = [i == 0 or i == 1 for i in BASE_GROUPS[name]]
        else:
            trial = Calibrator(cal.robot, cal.dataset, effects=cal.effects + [spec],
                               fixed=fixed).warm_start_from(cal)
            t = np.concatenate([theta, np.zeros(spec.size)])
            cols = trial.effect_columns(t, train, masks, r, [spec], len(theta))
            one_sided = [lo == 0.0 for lo in spec.lower]
        coef = np.linalg.lstsq(Jf, cols, rcond=None)[0]
        perp = cols - Jf @ coef
        g = perp.T @ r
        # A parameter that can only grow from zero helps only if the cost falls that way.
        g = np.where(np.array(one_sided) & (g > 0), 0.0, g)
        scores[name] = _score_statistic(perp, g, cols) / sigma2
    return scores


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


def _plausible(name: str, vals: Array, lo: Array, hi: Array) -> bool:
    """Inside the bounds (not pinned on one), and large enough to be that physical effect
    rather than something else the fit borrowed it for (the effect record's rule)."""
    return REGISTRY[name].plausible(vals, lo, hi)


def per_sample_ss(cal: Calibrator, r: Array, idx: Array, masks: dict) -> Array:
    """Sum of squared residuals (mm^2) over every compared point of each sample of idx (the
    per-sample RMS error is sqrt(ss / points))."""
    counts = 3 * cal.point_counts(idx, masks)
    return np.add.reduceat(r * r, np.concatenate([[0], np.cumsum(counts)[:-1]])) if len(
        counts) else np.zeros(0)


def paired_t(gain: Array) -> float:
    """t statistic of the mean of per-sample gains (mean over its standard error)."""
    n = len(gain)
    if n < 3:
        return math.nan
    return float(gain.mean() / max(gain.std(ddof=1) / math.sqrt(n), 1e-12))


def noise_floor(cal: Calibrator, theta: Array, idx: Array) -> float:
    """Expected mean tip error (mm) of a perfect model on this measurement: the noise of one
    measured coordinate near the tip, estimated from the residuals' second differences
    (along the fibre's last third, or from sample to sample for a tracked tip), which remove
    a smooth model error and keep independent noise (a second difference of white noise
    has variance 6 sigma^2). Robustly, from their median absolute value (the jumps of a
    structured residual at reversals are outliers there); the mean length of 3-D Gaussian
    noise is sigma sqrt(8 / pi)."""
    theta = cal.tied(theta)
    arc_offset = cal.view(theta).arc_offset
    masks = cal.measured_points(idx, arc_offset)
    r = cal.residuals(theta, idx, masks)[0].reshape(-1, 3)
    if cal.tip_only:
        d2 = np.diff(r, n=2, axis=0)
    else:
        parts, start = [], 0
        for k, c in zip(idx, cal.point_counts(idx, masks), strict=True):
            pts = r[start:start + c]
            start += c
            arc = masks[int(k)][0] + arc_offset
            near = pts[arc >= (2.0 / 3.0) * cal.length]
            if len(near) >= 3:
                parts.append(np.diff(near, n=2, axis=0))
        d2 = np.vstack(parts) if parts else np.zeros((0, 3))
    if len(d2) < 3:
        return math.nan
    sigma = 1.4826 * float(np.median(np.abs(d2))) / math.sqrt(6.0)
    return sigma * math.sqrt(8.0 / math.pi)


def trade_offs(trial: Calibrator, spec_name: str, first: int) -> list[dict[str, object]]:
    """Pairs of the candidate's parameters (from index ``first``) and others that the fit
    cannot separate (|correlation| >= TRADE_OFF), with what measurement would."""
    corr = trial.corr_
    out: list[dict[str, object]] = []
    for i in range(first, first + sum(e.size for e in trial.effects if e.name == spec_name)):
        for j in range(len(trial.names)):
            if first <= j <= i:
                continue  # itself, or a pair within the candidate already reported
            if not (np.isfinite(corr[i, j]) and abs(corr[i, j]) >= TRADE_OFF):
                continue
            other = trial.names[j]
            advice = next((v for prefix, v in REGISTRY[spec_name].separate_by
                           if other.startswith(prefix)),
                          "shapes that move one without the other")
            out.append({"parameter": trial.names[i], "with": other,
                        "correlation": round(float(corr[i, j]), 3), "separate_by": advice})
    return out


def where_it_sits(residuals: dict[str, object]) -> list[str]:
    """Where a residual concentrates: direction of motion, tendon, segment, bend."""
    found: list[str] = []
    pull, rel = residuals.get("pulling_mm"), residuals.get("releasing_mm")
    if isinstance(pull, float) and isinstance(rel, float) and min(pull, rel) > 0:
        if max(pull, rel) >= CONCENTRATED * min(pull, rel):
            worse = "releasing" if rel > pull else "pulling"
            found.append(f"direction of motion: {worse} {max(pull, rel):.2f} mm against "
                         f"{min(pull, rel):.2f} mm (servo lag, unsettled samples or a "
                         "direction-dependent friction the model lacks)")
    for key, what in (("per_tendon_mm", "tendon pulled most"), ("per_segment_mm", "segment")):
        per = residuals.get(key)
        if isinstance(per, dict) and len(per) > 1:
            hi = max(per, key=lambda k: per[k])
            lo = min(per, key=lambda k: per[k])
            if per[lo] > 0 and per[hi] >= CONCENTRATED * per[lo]:
                found.append(f"{what}: {hi} {per[hi]:.2f} mm against {lo} {per[lo]:.2f} mm")
    bend = residuals.get("error_vs_bend_corr")
    if isinstance(bend, float) and bend >= 0.5:
        found.append(f"grows with the bend (correlation {bend:.2f})")
    return found


def _bic(rss: float, count: int, params: int) -> float:
    return count * math.log(max(rss, 1e-300) / count) + params * math.log(count)


def diagnose(robot: Robot, dataset: Dataset, *, test_fraction: float = 0.3, seed: int = 0,
             loss: str = "soft_l1", without: tuple[str, ...] = (), max_effects: int = 5,
             progress: Callable[[str], None] | None = None) -> DiagnoseReport:
    """Run the workflow; ``without``: base groups (friction, stretch, sensor_pose, and on
    tip-only data tip_marker) to leave out of the base calibration (they then become
    candidates); at most ``max_effects`` are named."""
    say = progress or (lambda msg: None)
    split = block_split(len(dataset.samples), test_fraction, seed)
    train, test = split.train, split.test
    lib: dict[str, EffectSpec] = dict(library(tuple(robot.tendon_names),
                                              dataset.meta.get("gravity") is not None,
                                              len(robot.segments)))
    for group in without:
        if group == "tip_marker":
            if dataset.fbg is not None:
                raise ArgumentError("without", "only a tracked tip (tip.csv alone) has a "
                                    f"marker; {dataset.path} is calibrated on fbg.csv",
                                    "tip_marker")
            lib[group] = fit_spec("tip_marker", tuple(robot.tendon_names))
            continue
        lib[group] = EffectSpec(group, (), (), (), (), "", "base parameter left out")
    fixed = set(without)
    say("calibrating the base model")
    cal = Calibrator(robot, dataset, loss=loss, fixed=fixed).fit(train)
    base = cal
    theta = cal.params_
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
        before = cal.score(theta, test)
        residuals = _residual_summary(cal, theta, test)
        say(f"screening {len(remaining)} candidates")
        scores = _screen(cal, theta, train, remaining, fixed)
        top = max(scores.values(), default=0.0)
        ranked = [k for k in sorted(scores, key=lambda k: -scores[k])[:SCREEN_KEEP]
                  if scores[k] > SCREEN_FLOOR * top and scores[k] > 0]
        arc_offset = cal.view(theta).arc_offset
        masks = cal.measured_points(train, arc_offset)
        r0 = cal.residuals(theta, train, masks)[0]
        rss0, count = float(r0 @ r0), len(r0)
        p0 = int(cal.free_mask().sum())
        test_masks = cal.measured_points(test, arc_offset)
        r_test0 = cal.residuals(theta, test, test_masks)[0]
        ss_test0 = per_sample_ss(cal, r_test0, test, test_masks)
        points = np.maximum(cal.point_counts(test, test_masks), 1)
        results: list[tuple[Candidate, Calibrator]] = []
        for name in ranked:
            say(f"refitting with {name}")
            cand = Candidate(name, scores[name])
            spec = lib[name]
            if name in BASE_GROUPS:
                trial = Calibrator(robot, dataset, loss=loss, effects=effects,
                                   fixed=fixed - {name})
                start = theta.copy()
            else:
                trial = Calibrator(robot, dataset, loss=loss, effects=effects + [spec],
                                   fixed=fixed)
                start = np.concatenate([theta, np.array(spec.typical)])
                start[len(theta):] = np.clip(start[len(theta):], spec.lower, spec.upper)
            trial.warm_start_from(cal)
            try:
                trial.fit(train, start=start, max_nfev=30)
            except (UjtoolError, ValueError, np.linalg.LinAlgError) as exc:  # cannot be fitted
                cand.reason = f"refit failed: {exc}"
                results.append((cand, trial))
                continue
            after = trial.score(trial.params_, test)
            r1 = trial.residuals(trial.params_, train, trial.measured_points(
                train, trial.view(trial.params_).arc_offset))[0]
            gain = before.tip_mm - after.tip_mm
            cand.test_before, cand.test_after = float(before.tip_mm.mean()), float(
                after.tip_mm.mean())
            cand.tip_t = paired_t(gain)
            cand.delta_bic = _bic(float(r1 @ r1), count, int(trial.free_mask().sum())) - _bic(
                rss0, count, p0)
            r_test1 = trial.residuals(trial.params_, test, test_masks)[0]
            # The whole held-out measurement, paired per sample: each sample's RMS error over
            # every compared point, so power grows with the points, not only with the tip.
            ss_test1 = per_sample_ss(trial, r_test1, test, test_masks)
            cand.paired_t = paired_t(np.sqrt(ss_test0 / points) - np.sqrt(ss_test1 / points))
            change = r_test0 - r_test1
            cand.signature = float(change @ r_test0 / max(
                np.linalg.norm(change) * np.linalg.norm(r_test0), 1e-300))
            if name in BASE_GROUPS:
                idx = list(BASE_GROUPS[name])
                vals, sds = trial.params_[idx], trial.std_[idx]
                cand.params = {trial.names[i]: float(trial.params_[i]) for i in idx}
                lo, hi = trial.bounds()
                lo, hi = lo[idx], hi[idx]
            else:
                vals = trial.params_[len(theta):]
                sds = trial.std_[len(theta):]
                cand.params = {p: float(v) for p, v in zip(spec.params, vals, strict=True)}
                lo, hi = np.array(spec.lower), np.array(spec.upper)
            with np.errstate(over="ignore", invalid="ignore", divide="ignore"):
                cand.snr = float(np.nanmax(np.abs(vals) / np.maximum(sds, 1e-300)))
            if name not in BASE_GROUPS:
                cand.trades_off = trade_offs(trial, name, len(theta))
            cand.plausible = _plausible(name, vals, lo, hi)
            checks = [
                (cand.test_after <= (1 - MIN_TEST_GAIN) * cand.test_before,
                 f"held-out tip error {cand.test_before:.2f} -> {cand.test_after:.2f} mm"),
                (cand.paired_t >= MIN_PAIRED_T,
             f"paired t {cand.paired_t:.1f} over the whole held-out measurement (tip alone "
             f"{cand.tip_t:.1f})"),
                (cand.delta_bic <= MAX_DELTA_BIC, f"delta BIC {cand.delta_bic:.0f}"),
                (cand.plausible and cand.snr >= MIN_SNR,
                 f"parameters {cand.params} (SNR {cand.snr:.1f})"),
                (cand.signature >= MIN_SIGNATURE, f"signature correlation {cand.signature:.2f}"),
            ]
            cand.accepted = all(ok for ok, _ in checks)
            cand.reason = "; ".join(("" if ok else "FAILS ") + text for ok, text in checks)
            results.append((cand, trial))
        passing = [(c, t) for c, t in results if c.accepted]
        if not passing:
            steps.append(Step(scores, [c for c, _ in results], None, [], residuals, before,
                              None))
            break
        best, best_cal = min(passing, key=lambda ct: ct[0].delta_bic)
        alike = [c.name for c, _ in results if c is not best and math.isfinite(c.test_after)
                 and c.test_after <= best.test_after * (1 + ALIKE)
                 and c.delta_bic <= MAX_DELTA_BIC
                 and abs(c.delta_bic - best.delta_bic) < 0.1 * abs(best.delta_bic)]
        named.append(best.name)
        say(f"named {best.name}: held-out tip error {best.test_before:.2f} -> "
            f"{best.test_after:.2f} mm")
        if best.name in BASE_GROUPS:
            fixed = fixed - {best.name}
        else:
            effects = effects + [lib[best.name]]
        cal, theta = best_cal, best_cal.params_
        steps.append(Step(scores, [c for c, _ in results], best, alike, residuals, before,
                          cal.score(theta, test)))
    floor = noise_floor(cal, theta, np.arange(len(dataset.samples)))
    report = DiagnoseReport(robot, split, named, steps, base, cal, effects, floor,
                            settling=settling_summary(dataset))
    last = steps[-1] if steps else None
    if last is not None and last.accepted is None:
        error = float(last.before.tip_mm.mean())
        if math.isfinite(floor) and error > UNEXPLAINED * floor:
            report.unexplained = {
                "test_tip_error_mm": error, "noise_floor_tip_mm": floor,
                "where": where_it_sits(last.residuals),
                "residuals": last.residuals,
                "closest_candidates": {c.name: c.reason for c in last.candidates},
            }
    return report
