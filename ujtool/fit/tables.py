"""Reports of calibrate and diagnose: each table defined once, rendered for the terminal
(rich) and for report.md (Markdown)."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any, cast

if TYPE_CHECKING:
    from rich.table import Table as RichTable

    from .calibrate import CalibrationResult
    from .diagnose import DiagnoseResult


@dataclass
class Table:
    """A titled table of text cells."""

    title: str
    columns: list[str]
    rows: list[list[str]] = field(default_factory=list)

    def rich(self) -> RichTable:
        from rich.table import Table as RichTable

        table = RichTable(title=self.title, title_justify="left")
        for col in self.columns:
            table.add_column(col, justify="right", overflow="fold")
        for row in self.rows:
            table.add_row(*row)
        return table

    def markdown(self) -> list[str]:
        def cells(values: list[str]) -> str:
            return "| " + " | ".join(v.replace("|", "\\|") for v in values) + " |"

        return [cells(self.columns), "|" + "---|" * len(self.columns),
                *[cells(r) for r in self.rows]]


# -- calibrate ----------------------------------------------------------------------------

def _why_fixed(result: CalibrationResult, name: str) -> str:
    """Why a parameter was not fitted."""
    return "fibre end" if result.arc_offset_tied and name == "sensor.arc_offset" else "fixed"


def calibration_tables(result: CalibrationResult) -> list[Table]:
    """The parameters (before, after, 1 sigma) and the errors on the same samples."""
    params = Table("parameters", ["parameter", "before", "after", "± 1 sigma"])
    for name, a, b, s, free in zip(result.names, result.initial, result.params, result.std,
                                   result.free, strict=True):
        params.rows.append([name, f"{a:.4g}", f"{b:.4g}",
                            f"{s:.2g}" if free else _why_fixed(result, name)])
    length = result.length_mm
    errors = Table("tip error (mm, % of length) and RMS shape error along the fibre (mm), on "
                   "the same held-out samples",
                   ["model", "train tip", "test tip", "test tip %", "test RMS shape"])
    rows: list[tuple[str, dict[str, Any]]] = [("before", result.before),
                                               ("calibrated", result.after)]
    if result.baseline:
        rows.append(("frictionless baseline", result.baseline))
    for name, sc in rows:
        tr, te = sc["train"], sc["test"]
        errors.rows.append([name, f"{tr.tip_mm.mean():.2f} ± {tr.tip_mm.std():.2f}",
                            f"{te.tip_mm.mean():.2f} ± {te.tip_mm.std():.2f}",
                            f"{100 * te.tip_mm.mean() / length:.2f} ± "
                            f"{100 * te.tip_mm.std() / length:.2f}",
                            f"{te.shape_rms_mm:.2f}" if math.isfinite(te.shape_rms_mm)
                            else "- (tip only)"])
    return [params, errors, rmse_table(rows, length)]


def rmse_table(rows: list[tuple[str, dict[str, Any]]], length: float) -> Table:
    """Tip RMSE raw and with the mean offset removed, mm and % of length, per split: the
    two figures published comparisons use."""
    table = Table("tip RMSE, raw and with the mean offset removed (mm, % of length)",
                  ["model", "samples", "RMSE", "RMSE %", "offset removed", "offset removed %"])
    for name, sc in rows:
        for part, scores in sc.items():
            r, c = scores.tip_rmse_mm, scores.tip_rmse_centred_mm
            table.rows.append([f"{name} ({part})", str(len(scores.samples)), f"{r:.2f}",
                               f"{100 * r / length:.2f}", f"{c:.2f}", f"{100 * c / length:.2f}"])
    return table


def calibration_markdown(result: CalibrationResult, robot: Path | str, dataset: Path | str,
                         pictures: list[Path]) -> str:
    """report.md of `calibrate`."""
    split = result.split.describe(result.samples)
    lines = [f"# Calibration of {result.robot_name}", "",
             f"Robot `{robot}`, dataset `{dataset}`; {split}.", ""]
    for table in calibration_tables(result):
        lines += [f"## {table.title[0].upper()}{table.title[1:]}", "", *table.markdown(), ""]
    lines += ["## History", "", "Pairs of samples with equal commands (within 0.3 mm on every "
              "tendon): how far apart their tips are, measured and in the model (each split "
              "estimated in its recorded order), and what the model leaves unexplained.", "",
              *[f"- {part}: {result.after[part].history.line().removeprefix('history: ')}"
                for part in ("train", "test")], ""]
    if result.notes:
        lines += ["## Warnings", "", *[f"- {w}" for w in result.notes], ""]
    lines += ["## Pictures", "", *[f"![{p.stem}]({p.name})" for p in pictures]]
    return "\n".join(lines) + "\n"


# -- diagnose -----------------------------------------------------------------------------

def _fmt(value: object) -> str:
    """A residual-summary value: numbers to 3 digits, mappings as k v."""
    if isinstance(value, dict):
        return ", ".join(f"{k} {_fmt(v)}" for k, v in value.items())
    if isinstance(value, list):
        return " ".join(_fmt(v) for v in value)
    if isinstance(value, float):
        return f"{value:.3g}"
    return "-" if value is None else str(value)


def diagnose_tables(result: DiagnoseResult, *, reasons: bool = False) -> list[Table]:
    """One table per round: every candidate's screening score, held-out tip error, tests and
    verdict (with ``reasons``, the verdict's full reason)."""
    tables = []
    for j, step in enumerate(result.steps):
        table = Table(f"round {j + 1}: " + (f"{step.accepted.name} added" if step.accepted
                                             else "nothing passes"),
                      ["candidate", "screening score", "held-out tip (mm)", "paired t",
                       "delta BIC", "signature", "verdict"])
        for c in step.candidates:
            verdict = c.reason if reasons else ("accepted" if c is step.accepted else
                                                ("passes" if c.accepted else "rejected"))
            table.rows.append([c.name, f"{c.score:.3g}",
                               f"{c.test_before:.2f} -> {c.test_after:.2f}",
                               f"{c.paired_t:.1f}", f"{c.delta_bic:.0f}",
                               f"{c.signature:.2f}", verdict])
        tables.append(table)
    return tables


def look_alike(step: Any) -> str | None:
    """The sentence for effects this data does not tell apart, if any."""
    if not step.alike:
        return None
    chosen = step.accepted.name if step.accepted else ""
    return (f"{chosen} is not told apart from {', '.join(step.alike)} by this data: both "
            "explain it about as well; more varied shapes (another base orientation, "
            "full-fibre data) would separate them")


def unexplained_lines(result: DiagnoseResult) -> list[str]:
    """The verdict when the error stays well above the noise and no candidate explains it."""
    u = result.unexplained
    if u is None:
        return []
    floor = u.get("repeatability_floor_rmse_mm")
    beyond = ("" if floor is None else f" (RMSE {u['test_tip_rmse_mm']:.2f} mm against a "
              f"repeatability floor of {floor:.2f} mm)")
    lines = [f"unexplained structured residual: held-out tip error "
             f"{u['test_tip_error_mm']:.2f} mm against a noise floor of "
             f"{u['noise_floor_tip_mm']:.2f} mm{beyond}, and no effect of the library "
             "explains it"]
    where = cast("list[str]", u["where"])
    lines += [f"  where: {w}" for w in where] or ["  spread evenly over segments, tendons and "
                                                  "directions of motion"]
    return lines


def trade_off_lines(candidate: Any) -> list[str]:
    """A sentence per parameter pair of a candidate that the fit cannot separate."""
    return [f"{candidate.name}: {p['parameter']} trades off with {p['with']} "
            f"(r = {p['correlation']}); {p['separate_by']} would separate them"
            for p in candidate.trades_off]


def repeatability_line(rep: Any) -> str:
    """One sentence on the dataset's repeatability floor (``fit.repeatability``)."""
    if rep.all.pairs == 0:
        return (f"repeatability: no two samples have commands within {rep.tolerance_mm:g} mm; "
                "the floor of a model without history is unknown")
    ways = (f"; reached the same way {rep.same_way.rms_mm:.2f} mm RMS apart "
            f"({rep.same_way.pairs} pairs), the other way {rep.different_way.rms_mm:.2f} "
            f"({rep.different_way.pairs})" if rep.same_way.pairs and rep.different_way.pairs
            else "")
    return (f"repeatability: {rep.all.pairs} pairs of samples with commands within "
            f"{rep.tolerance_mm:g} mm have tips {rep.all.median_mm:.2f} mm apart at the median"
            f"{ways}; a model that maps a command to one shape cannot go below about "
            f"{rep.floor_mm:.2f} mm RMS at the tip (ujtool's friction follows each tendon's "
            "direction of motion, so it can)")


def refit_line(refit: dict[str, object] | None, written: str, scored: str) -> str | None:
    """What the description was written from, when it was refitted on every sample (None:
    the training blocks' fit, as scored): ``written`` names the refit, ``scored`` what the
    held-out figures are."""
    if refit is None:
        return None
    raw, centred = float(refit["tip_rmse_mm"]), float(refit["tip_rmse_centred_mm"])  # type: ignore[arg-type]
    return (f"written: {written} on all {refit['samples']} samples (in-sample tip RMSE "
            f"{raw:.2f} mm, {centred:.2f} with the mean offset removed; {scored})")


def _diagnose_refit_line(result: DiagnoseResult) -> str | None:
    return refit_line(result.refit, "the chosen model refitted",
                      "the held-out figures are the training blocks' fit")


def diagnose_summary(result: DiagnoseResult) -> list[str]:
    named = ", ".join(result.named) or ("nothing" if result.unexplained else
                                        "nothing missing")
    lines = [f"named: {named}; held-out tip error {result.test_before:.2f} -> "
             f"{result.test_after:.2f} mm (noise floor about {result.noise_floor_mm:.2f} mm)"]
    lines += unexplained_lines(result)
    for step in result.steps:  # the named effects' trade-offs (every candidate's: report.md)
        if step.accepted is not None:
            lines += [f"  {line}" for line in trade_off_lines(step.accepted)]
    s = result.settling
    if s is not None and s["unsettled"]:
        lines.append(f"  {s['unsettled']} samples were not settled (servo lag up to "
                     f"{s['max_lag_mm']:.2f} mm)")
    lines += [f"  model.effects.{name}: {params}"
              for name, params in result.model_effects.items()]
    if result.final_scores_length:
        sc, length = result.final_scores, result.final_scores_length
        raw, centred = sc.tip_rmse_mm, sc.tip_rmse_centred_mm
        lines.append(f"held-out tip RMSE {raw:.2f} mm ({100 * raw / length:.2f} % of length); "
                     f"with the mean offset removed {centred:.2f} mm "
                     f"({100 * centred / length:.2f} %)")
    lines.append("held-out " + result.final_scores.history.line())
    if result.patterns_line:
        lines.append(result.patterns_line)
    line = _diagnose_refit_line(result)
    if line:
        lines.append(line)
    if result.repeatability is not None:
        lines.append(repeatability_line(result.repeatability))
    v = result.floor_verdict
    if v is not None:
        lines.append({"below the floor": "  below that floor: the model's own history "
                                         "(friction by each tendon's direction) explains "
                                         "part of the pairs' scatter",
                      "at the floor": "  at that floor: explained as far as this data allows "
                                      "without history",
                      "above the floor": "  above that floor: a model without history could "
                                         "still do better"}[str(v["verdict"])])
    return lines


def diagnose_markdown(result: DiagnoseResult, robot: Path | str, dataset: Path | str,
                      pictures: list[Path]) -> str:
    """report.md of `diagnose`."""
    lines = [f"# Diagnosis of {result.robot_name}", "",
             f"Robot `{robot}`, dataset `{dataset}`; "
             f"{result.split.describe(result.samples)}.", "",
             f"**Named:** {', '.join(result.named) or 'nothing'}. Held-out tip error "
             f"{result.test_before:.2f} mm -> {result.test_after:.2f} mm (noise floor about "
             f"{result.noise_floor_mm:.2f} mm).", "",
             *[line.strip() if not line.startswith("  ") else f"- {line.strip()}"
               for line in unexplained_lines(result)], ""]
    line = _diagnose_refit_line(result)
    if line:
        lines += [line[0].upper() + line[1:] + ".", ""]
    for step, table in zip(result.steps, diagnose_tables(result, reasons=True), strict=True):
        lines += [f"## {table.title[0].upper()}{table.title[1:]}", "",
                  "Where the residuals were (held-out samples, mean point error in mm "
                  "unless a correlation):", "",
                  *[f"- {k}: {_fmt(v)}" for k, v in step.residuals.items()], "",
                  *table.markdown()]
        sentence = look_alike(step)
        if sentence:
            lines += ["", sentence[0].upper() + sentence[1:] + "."]
        trades = [line for c in step.candidates for line in trade_off_lines(c)]
        if trades:
            lines += ["", "Parameters the fit could not separate:", "",
                      *[f"- {line}" for line in trades]]
        lines.append("")
    lines += ["## Pictures", "", *[f"![{p.stem}]({p.name})" for p in pictures]]
    return "\n".join(lines) + "\n"
