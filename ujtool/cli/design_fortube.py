"""``ujtool design for-tube``: from a tube and a slope to the robot that climbs it, and the
gait that drives it; a multi-objective search (Optuna) of designs simulated in MuJoCo, on
Dask. A thin command over ``ujtool.study.climb``."""

from __future__ import annotations

import math
import shlex
import sys
from pathlib import Path
from typing import Annotated, Any

import typer

from ..errors import InfeasibleError, InputError
from ._app import CONTEXT, Status, check_picture, err, handles_errors, out, print_json
from .design import design_app
from .locomote import MATERIAL_HELP

#: The most trials one search runs.
MAX_TRIALS = 100_000


def for_tube(
    robot: Annotated[Path, typer.Argument(metavar="BASE", help="The base robot description "
                                          "(YAML): what the search varies from.")],
    tube_inner_diameter: Annotated[float, typer.Option(
        "--tube-inner-diameter", metavar="MM", help="Bore of the tube to climb, mm.")],
    out_dir: Annotated[Path, typer.Option(
        "--out", metavar="DIR", help="Folder of the results and of the search's journal; "
                                     "a second run with the same folder resumes.")],
    slope: Annotated[float, typer.Option(metavar="DEG", help="Slope of the tube, deg (0 "
                                         "horizontal, 90 vertical).")] = 0.0,
    tube_material: Annotated[str, typer.Option(
        help=f"The wall: its stiffness and default friction: {MATERIAL_HELP}.")] = "rubber",
    wall_friction: Annotated[float | None, typer.Option(
        metavar="MU", help="Friction coefficient of the wall (default: the material's).")
    ] = None,
    vary: Annotated[list[str] | None, typer.Option(
        metavar="KEY=LOW..HIGH", help="Search KEY within LOW..HIGH (a dotted key of the "
        "description, or pitch_in_window, helix_pitch, amplitude_factor, frequency).")] = None,
    fix: Annotated[list[str] | None, typer.Option(
        metavar="KEY=VALUE", help="Hold KEY at VALUE (not searched).")] = None,
    trials: Annotated[int, typer.Option(metavar="N", help="Trials in all (a resumed search "
                                        "counts the ones it has).")] = 40,
    seed: Annotated[int, typer.Option(metavar="N", help="Seed of the search: the same seed "
                                      "asks the same trials.")] = 0,
    workers: Annotated[int | None, typer.Option(
        metavar="N", help="Processes of the local Dask cluster (default: the cores; 0: run "
                          "in this process).")] = None,
    scheduler: Annotated[str | None, typer.Option(
        metavar="ADDRESS", help="An existing Dask scheduler, e.g. tcp://host:8786.")] = None,
    plot: Annotated[Path | None, typer.Option(
        metavar="PNG", help="Draw the trials' speed against torque fraction, the front and "
                            "the chosen design.")] = None,
    json_out: Annotated[bool, typer.Option("--json", help="Print one JSON object.")] = False,
) -> None:
    """Search the links, the routing, the spools and the gait for the fastest robot that
    climbs the tube with its servos' torque in reserve; write it, routed, with its gait,
    parts and locomote report."""
    from ..dynamics.tube import Tube
    from ..errors import check_seed
    from ..io.description import load
    from ..io.files import check_output_dir
    from ..study.climb_space import default_space, narrowed
    from .cluster import check_workers

    check_output_dir(out_dir, "--out", [robot], force=True)
    check_picture(plot, "--plot", [robot])
    if not 1 <= trials <= MAX_TRIALS:
        raise InputError(f"--trials: expected 1..{MAX_TRIALS}, got {trials}")
    check_seed(seed, "seed")
    check_workers(scheduler, workers)
    tube = Tube(tube_inner_diameter, slope, tube_material, wall_friction)
    base = load(robot)
    space = narrowed(base, default_space(base), vary or [], fix or [])
    _check_fits(base, space, tube)
    report = _search(base, tube, space, out_dir, trials, seed, scheduler, workers)
    _finish(report, out_dir, plot, json_out)


design_app.command("for-tube", context_settings=CONTEXT)(handles_errors(for_tube))


def _check_fits(base: Any, space: Any, tube: Any) -> None:
    """A tube narrower than the narrowest design the bounds allow is refused."""
    widest = {v.key: v.low for v in space.variables if v.key.endswith("outer_diameter")}
    narrowest = base.with_updates(widest).outer_diameter if widest else base.outer_diameter
    fixed = {k: v for k, v in space.fixed.items() if k.endswith("outer_diameter")}
    if fixed:
        narrowest = base.with_updates(fixed).outer_diameter
    if narrowest >= tube.inner_diameter:
        raise InputError(f"--tube-inner-diameter {tube.inner_diameter:g}: narrower than any "
                         f"design the bounds allow (the narrowest is {narrowest:g} mm wide); "
                         "give a wider tube, or --vary manufacturing.link_outer_diameter")


def _search(base: Any, tube: Any, space: Any, out_dir: Path, trials: int, seed: int,
            scheduler: str | None, workers: int | None) -> Any:
    import time

    from ..study.climb import run_search
    from ..study.climb_search import finished_trials
    from .cluster import dask_client

    if scheduler is None and finished_trials(out_dir) >= trials:
        workers = 0  # every trial is in the journal: nothing to run on a cluster
    started = time.perf_counter()
    with Status("design for-tube", every=15.0) as status, \
            dask_client(scheduler, workers) as (client, where):

        def progress(done: int, total: int, feasible: int, best: float) -> None:
            best_text = "none yet" if not math.isfinite(best) else f"{best:.2f} mm/s"
            status.count(done, total, "trials", stage="searching",
                         note=f"{feasible} feasible, best {best_text}")

        # what decides the trials (the journal of another request is refused)
        request = {"base": base.model_dump(mode="json", exclude_none=True),
                   "tube": tube.to_json()}
        result = run_search(base, tube, space, out_dir, trials=trials, seed=seed,
                            request=request, client=client, progress=progress)
        status.update("writing the chosen design", "writing")
        command = "ujtool " + " ".join(shlex.quote(a) for a in sys.argv[1:])
        report = result.write(out_dir, command=command)
    report.where = where
    report.seconds = time.perf_counter() - started
    return report


def _finish(report: Any, out_dir: Path, plot: Path | None, json_out: bool) -> None:
    if plot is not None:
        report.plot(plot)
    if report.chosen is None:
        raise InfeasibleError(report.none_message(out_dir))
    if json_out:
        print_json(report.to_json())
        return
    for line in report.summary_lines():
        out.print(line)
    for path in report.written:
        err.print(f"wrote {path}")
    if plot is not None:
        err.print(f"wrote {plot}")
