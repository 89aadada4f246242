"""``ujtool dataset``: a calibration dataset from an actuate log and the instruments' files."""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path
from typing import Annotated

import typer

from ..errors import InputError
from ._app import check_picture, command, err, out, print_json


@command("dataset")
def dataset_cmd(
    robot: Annotated[Path, typer.Argument(metavar="ROBOT", help="Robot description (YAML).")],
    run: Annotated[Path, typer.Option(
        help="The actuate log folder of the run (actuation.csv with wallclock, meta.yaml).")],
    out_dir: Annotated[Path, typer.Option("--out", help="Dataset folder to write.")],
    fbgs: Annotated[Path | None, typer.Option(
        help="FBGS Illumisense shape log (one tab-separated line per sample).")] = None,
    mocap: Annotated[Path | None, typer.Option(
        help="Motion capture of the tip: OptiTrack Motive CSV (1.2x), Vicon Nexus CSV, or a "
             "plain CSV time,x,y,z (s, mm).")] = None,
    settle: Annotated[float, typer.Option(
        help="Seconds of every hold left out before its median (the robot settling).")] = 0.5,
    clock_offset: Annotated[float | None, typer.Option(
        help="The FBGS clock minus the host's, s (skips the estimate; see docs/dataset.md).")
    ] = None,
    mocap_clock_offset: Annotated[float | None, typer.Option(
        help="The same for --mocap.")] = None,
    sensor: Annotated[int, typer.Option(help="Which sensor of the FBGS log, from 1.")] = 1,
    fbgs_rate: Annotated[float | None, typer.Option(
        help="The interrogator's rate, Hz (default: counted in the log).")] = None,
    fbgs_utc_offset: Annotated[float, typer.Option(
        help="Hours the FBGS computer's clock is ahead of UTC (its time zone).")] = 0.0,
    mocap_body: Annotated[str | None, typer.Option(
        help="The rigid body or marker to read from --mocap.")] = None,
    mocap_utc_offset: Annotated[float, typer.Option(
        help="Hours the motion-capture computer's clock is ahead of UTC.")] = 0.0,
    fibre_ends_at_tip: Annotated[bool, typer.Option(
        "--fibre-ends-at-tip", help="The fibre's last point is the robot's tip (meta.yaml "
        "fibre_ends_at_tip: fixes where the sensor sits along the robot).")] = False,
    plot: Annotated[Path | None, typer.Option(
        help="Draw the measured motion against the command, aligned, holds shaded.")] = None,
    force: Annotated[bool, typer.Option(
        "--force", help="Write into a non-empty --out folder.")] = False,
    json_out: Annotated[bool, typer.Option(
        "--json", help="Print a summary as one JSON object on stdout.")] = False,
) -> None:
    """Make a calibration dataset: one sample per hold of an actuate run, the shape (FBGS)
    and/or tip (motion capture) as the median over the hold's settled part."""
    import math

    from ..instruments.build import build_dataset, read_run, write_built
    from ..io.description import load
    from ..io.files import check_output_dir
    from ._app import Status

    inputs = [p for p in (robot, run, fbgs, mocap) if p is not None]
    check_output_dir(out_dir, "--out", inputs, force=force, force_flag="--force")
    check_picture(plot, "--plot", inputs)
    if fbgs is None and mocap is None:
        raise InputError("give --fbgs SHAPES.txt and/or --mocap TAKE.csv: the measurements to "
                         "make the dataset of")
    for flag, value in (("--fbgs-utc-offset", fbgs_utc_offset),
                        ("--mocap-utc-offset", mocap_utc_offset)):
        if not (math.isfinite(value) and abs(value) <= 14):
            raise InputError(f"{flag}: expected hours from -14 to 14 (a time zone), got "
                             f"{value:g}")
    for flag, given in (("--clock-offset", clock_offset),
                        ("--mocap-clock-offset", mocap_clock_offset)):
        if given is not None and not (math.isfinite(given) and abs(given) <= 86400):
            raise InputError(f"{flag}: expected seconds within +-86400, got {given:g}")
    if fbgs is None and (clock_offset is not None or fbgs_rate is not None or sensor != 1):
        raise InputError("--clock-offset, --fbgs-rate and --sensor go with --fbgs")
    if fbgs is None and fibre_ends_at_tip:
        raise InputError("--fibre-ends-at-tip goes with --fbgs")
    if mocap is None and (mocap_clock_offset is not None or mocap_body is not None):
        raise InputError("--mocap-clock-offset and --mocap-body go with --mocap")
    desc = load(robot)
    # the run first: a log without holds costs nothing to refuse
    log = read_run(run, tuple(desc.tendon_names))
    with Status("reading", after=3.0) as status:
        shapes = tips = None
        if fbgs is not None:
            from ..instruments.fbgs import read_fbgs

            status.update(f"reading {fbgs}")
            shapes = read_fbgs(fbgs, sensor=sensor, utc_offset_h=fbgs_utc_offset,
                               rate_hz=fbgs_rate)
        if mocap is not None:
            from ..instruments.mocap import read_mocap

            status.update(f"reading {mocap}")
            tips = read_mocap(mocap, body=mocap_body, utc_offset_h=mocap_utc_offset)
        status.update("aligning clocks and taking each hold's median")
        built = build_dataset(desc, log, fbgs=shapes, mocap=tips, settle=settle,
                              clock_offset=clock_offset, mocap_clock_offset=mocap_clock_offset,
                              robot_path=robot)
        if fibre_ends_at_tip:
            built = replace(built, meta={"fibre_ends_at_tip": True, **built.meta})
    write_built(built, out_dir)
    if plot is not None:
        from ..plots import plot_alignment

        plot_alignment(plot, built)
        err.print(f"wrote {plot}")
    summary = built.summary()
    if json_out:
        print_json({"dataset": str(out_dir), **summary})
        return
    for a in built.alignments:
        out.print(f"clock: {a.describe()}")
    measured = " and ".join(
        what for what, have in (("FBG shapes", built.fbg is not None),
                                ("tracked tips", built.tip is not None)) if have)
    dropped = f", {len(built.dropped)} dropped" if built.dropped else ""
    moving = f", {len(built.unsettled)} not settled" if built.unsettled else ""
    out.print(f"wrote {out_dir}: {summary['samples']} samples from {len(built.holds)} holds"
              f"{dropped}{moving} ({measured}, median after {settle:g} s)")
