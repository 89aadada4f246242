"""Where a calibrated model and the measurements disagree: the residuals summarized along
the arc, per link, tendon and segment, by direction of motion, tension and bend
(``residual_summary``), where they concentrate (``where_it_sits``), and the noise floor of
the measurement (``noise_floor``)."""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ..model.effects import segment_index
from ..model.kinematics import arc_lengths
from .problem import CalibrationProblem

Array = NDArray[Any]
CONCENTRATED = 1.5  # a category's error this many times another's is where it sits


def residual_summary(cal: CalibrationProblem, theta: Array, idx: Array) -> dict[str, object]:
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


def per_sample_ss(cal: CalibrationProblem, r: Array, idx: Array, masks: dict) -> Array:
    """Sum of squared residuals (mm^2) over every compared point of each sample of idx (the
    per-sample RMS error is sqrt(ss / points))."""
    counts = 3 * cal.point_counts(idx, masks)
    return np.add.reduceat(r * r, np.concatenate([[0], np.cumsum(counts)[:-1]])) if len(
        counts) else np.zeros(0)


def noise_floor(cal: CalibrationProblem, theta: Array, idx: Array) -> float:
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
