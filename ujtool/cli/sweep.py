"""``ujtool sweep``: a design-space or tolerance study on Dask. A thin command over
``ujtool.sweep``."""
# ruff: noqa: B008  (typer declares options as call defaults)

from __future__ import annotations

import time
from pathlib import Path
from typing import Any

import typer

from ..errors import InputError
from ..io.files import check_output_file
from ..study.spec import DEFAULT_MAX_DESIGNS
from ._app import check_picture, command, err, out, print_json, print_warning
from .cluster import check_workers, dask_client


@command()
def sweep(
    spec_file: Path = typer.Argument(..., metavar="SWEEP", help="The sweep (YAML): base, "
                                     "vary, measure."),
    out_file: Path = typer.Option(..., "--out", help="Results (Parquet), one row per "
                                  "design; a rerun with the same file resumes."),
    scheduler: str | None = typer.Option(None, "--scheduler", metavar="ADDRESS",
                                         help="An existing Dask scheduler, e.g. "
                                              "tcp://host:8786 (default: a local cluster)."),
    workers: int | None = typer.Option(None, "--workers", metavar="N",
                                       help="Processes of the local cluster (default: the "
                                            "cores; 0: run in this process)."),
    batch: int | None = typer.Option(None, "--batch", metavar="N",
                                     help="Designs per task (default: a few tasks per "
                                          "worker, at most 64 designs each)."),
    plot: Path | None = typer.Option(None, help="Draw the Pareto front of two measures "
                                     "(PNG/SVG/PDF)."),
    pareto: str | None = typer.Option(None, "--pareto", metavar="X,Y",
                                      help="The plot's two measures, e.g. "
                                           "helix.turns,-helix.lead_mm (a "
                                           "leading - minimizes)."),
    max_designs: int = typer.Option(DEFAULT_MAX_DESIGNS, "--max-designs", metavar="N",
                                    help="Refuse a sweep of more designs than this, before "
                                         "anything runs."),
    json_out: bool = typer.Option(False, "--json", help="Print one JSON object on stdout."),
) -> None:
    """Measure many variants of one robot description (a grid, random or Monte Carlo
    study), in parallel on Dask, from a laptop to a cluster."""
    from ..study import SweepSpec
    from ..study import sweep as run_sweep
    from ..study.results import pareto_measures
    from ..study.run import schema

    check_output_file(out_file, "--out", [spec_file], suffixes=(".parquet",))
    check_picture(plot, "--plot", [spec_file, out_file])
    check_workers(scheduler, workers)
    spec = SweepSpec.from_file(spec_file, max_designs=max_designs)
    numeric = [n for n in schema(spec).names if n.split(".")[0] in spec.measures]
    chosen = pareto_measures(pareto, numeric) if plot is not None or pareto else None
    if plot is not None and chosen is None:
        raise InputError("--plot: name two measures with --pareto X,Y")
    with dask_client(scheduler, workers) as (client, where):
        start = time.perf_counter()
        result = _run(run_sweep, spec, client, out_file, batch)
        seconds = time.perf_counter() - start
    frame = result.frame
    report = _report(result, out_file, where, seconds)
    if chosen is not None:
        front = result.pareto(*chosen)
        report["pareto"] = front.to_json(frame)
        if plot is not None:
            from ..plots import plot_pareto

            plot_pareto(plot, frame, front.x, front.y, front.rows, maximize=front.maximize,
                        title=f"{Path(spec_file).name}: {len(frame)} designs",
                        label_columns=spec.columns)
            err.print(f"wrote {plot}")
    if json_out:
        print_json(report)
    else:
        _print(report)
    if report["failed"]:
        print_warning(f"{report['failed']} of {len(frame)} designs failed; the first: design "
                      f"{report['failures'][0]['design']}: {report['failures'][0]['error']}")


def _run(run_sweep: Any, spec: Any, client: Any, out_file: Path, batch: int | None) -> Any:
    from rich.progress import BarColumn, MofNCompleteColumn, Progress, TimeRemainingColumn

    with Progress("designs", BarColumn(), MofNCompleteColumn(), TimeRemainingColumn(),
                  console=err, transient=True, disable=not err.is_terminal) as bar:
        task = bar.add_task("sweep", total=spec.size)
        first = [True]

        def progress(done: int, total: int) -> None:
            if first[0] and done:
                err.print(f"resuming: {done} of {total} designs already in {out_file}")
            first[0] = False
            bar.update(task, completed=done)

        return run_sweep(spec, client, out=out_file, batch=batch, progress=progress)


def _report(result: Any, out_file: Path, where: str, seconds: float) -> dict[str, Any]:
    """The command's report: the results' summary, where it ran and how fast."""
    frame = result.frame
    summary = result.to_json()
    computed = summary["computed"]
    return {
        **{k: summary[k] for k in ("designs", "computed", "resumed", "failed")},
        "out": str(out_file), "ran_on": where, "seconds": round(seconds, 3),
        "designs_per_second": round(computed / seconds, 3) if seconds > 0 else None,
        "seconds_per_design": round(float(frame["seconds"].mean()), 4) if len(frame) else None,
        **{k: v for k, v in summary.items() if k not in ("designs", "computed", "resumed",
                                                         "failed")},
    }


def _print(report: dict[str, Any]) -> None:
    from rich.table import Table

    out.print(f"{report['designs']} designs in {report['out']} ({report['computed']} computed "
              f"now on {report['ran_on']}, {report['resumed']} from before, "
              f"{report['failed']} failed): {report['seconds']:.1f} s, "
              f"{report['designs_per_second'] or 0:.2f} designs/s")
    if report["measures"]:
        table = Table(title="measures over the designs")
        for name in ("measure", "min", "median", "max"):
            table.add_column(name, justify="left" if name == "measure" else "right")
        for col, s in report["measures"].items():
            if "true" in s:
                table.add_row(col, f"{s['true']} of {s['of']} true", "", "")
            else:
                table.add_row(col, f"{s['min']:.4g}", f"{s['median']:.4g}", f"{s['max']:.4g}")
        out.print(table)
    if report.get("tip_spread"):
        rows = report["tip_spread"]
        keys = [k for k in rows[0] if k not in ("command", "samples", "quantile", "radius_mm",
                                                 "mean_offset_mm", "mean_error_mm")]
        table = Table(title=f"tip spread ({round(rows[0]['quantile'] * 100)}% radius "
                            f"around the nominal tip)")
        for name in (*keys, "command", "samples", "radius (mm)", "mean offset (mm)",
                     "its error (mm)"):
            table.add_column(name, justify="right")
        for r in rows:
            table.add_row(*(f"{r[k]:g}" if isinstance(r[k], float) else str(r[k])
                            for k in keys), str(r["command"]), str(r["samples"]),
                          f"{r['radius_mm']:.4f}", f"{r['mean_offset_mm']:.4f}",
                          "" if r["mean_error_mm"] is None else f"{r['mean_error_mm']:.4f}")
        out.print(table)
