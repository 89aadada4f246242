"""`ujtool design for-tube`: the search for the robot that climbs a tube (docs/for-tube.md).
Its parts: ``climb_space`` (the variables and the user's bounds), ``climb_trial`` (one
design made, routed, checked and simulated), ``climb_search`` (Optuna's TPE over the
trials, on Dask, resumable), ``climb_output`` (the files); here, ``run_search`` and its
outcome: the chosen design (the rule: the fastest
feasible trial with at least ``TORQUE_MARGIN`` of its servos' torque in reserve), the base
design's best for comparison, the Pareto front, the counts by reason; written, summarized,
drawn."""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from ..io.description import Robot
from .climb_search import TORQUE_MARGIN, Done, Search, chosen, counts, front
from .climb_space import SPOOL, Space, spool_radius
from .climb_trial import ClimbTrial

#: The share of a search's trials that hold the base design's links and spools.
BASE_SHARE = 0.2
RULE = (f"the fastest feasible design with at least {round(TORQUE_MARGIN * 100)} % of its "
        "servos' torque in reserve")


def base_values(base: Robot, space: Space) -> dict[str, Any]:
    """The base design's own values of the searched description keys."""
    own: dict[str, Any] = {"links.count": len(base.link_lengths),
                           "links.length": float(base.link_lengths.mean()),
                           SPOOL: spool_radius(base)}
    return {k: v for k, v in own.items() if k in space.keys and v is not None}


def run_search(base: Robot, tube: Any, space: Space, folder: Path, *, trials: int, seed: int,
               request: Mapping[str, Any], client: Any = None,
               progress: Callable[[int, int, int, float], None] | None = None,
               evaluate: Callable[[Mapping[str, Any]], Any] | None = None) -> ClimbResult:
    """Search (or resume) in ``folder``; ``evaluate``: the trial function (default: the
    climb, ``ClimbTrial``)."""
    trial = ClimbTrial(base, tube, space.length_mm)
    own = base_values(base, space)
    search = Search(space, evaluate or trial, folder, trials=trials, seed=seed,
                    request=request, base_values=own,
                    base_trials=min(trials, max(2, round(trials * BASE_SHARE))))
    done = search.run(client, progress)
    return ClimbResult(trial, space, done, search.resumed, trials)


@dataclass
class ClimbResult:
    """A finished search: its trials (``done``), and after ``write`` what it wrote."""

    trial: ClimbTrial
    space: Space
    done: list[Done]
    resumed: int
    asked: int
    written: list[Path] = field(default_factory=list)
    locomotion: dict[str, Any] | None = None
    frame: Any = None
    where: str = "this process"
    seconds: float = math.nan

    @property
    def chosen(self) -> Done | None:
        return chosen(self.done)

    @property
    def base_best(self) -> Done | None:
        """The base design's best trial: by the same rule, else its fastest feasible."""
        own = [d for d in self.done if d.base]
        return chosen(own) or chosen(own, margin=0.0)

    @property
    def front(self) -> list[Done]:
        return front(self.done)

    def write(self, folder: Path, *, command: str) -> ClimbResult:
        """trials.parquet, and for the chosen design robot.yaml, gait.json, parts/ and
        locomotion.json, into ``folder`` together (beside the study's journal)."""
        from ..io.files import output_folder
        from .climb_output import description_head, trials_table, write_chosen

        self.frame = trials_table(self.done, self.space.keys)
        pick = self.chosen
        names = ["trials.parquet"]
        with output_folder(folder) as tmp:
            self.frame.to_parquet(tmp / "trials.parquet", index=False)
            if pick is not None:
                head = description_head(command, pick.number, len(self.done),
                                        pick.result.speed_mm_s, self.trial.tube.slope_deg)
                written = write_chosen(tmp, self.trial, pick, head=head)
                self.locomotion = written.locomotion
                names = ["robot.yaml", "gait.json", "parts/", "locomotion.json", *names]
        self.written = [folder / n for n in names]
        return self

    def plot(self, path: Path) -> Path:
        from ..plots.climb import plot_climb_search
        from .climb_output import trials_table

        frame = self.frame if self.frame is not None else trials_table(self.done,
                                                                       self.space.keys)
        tube = self.trial.tube
        pick, own = self.chosen, self.base_best
        return plot_climb_search(
            path, frame, chosen=None if pick is None else pick.number,
            base=None if own is None else own.number, front=[d.number for d in self.front],
            margin=TORQUE_MARGIN,
            title=f"{self.trial.base.name} for a {tube.inner_diameter:g} mm {tube.material} "
                  f"tube at {tube.slope_deg:g} deg: {len(self.done)} trials")

    # -- the report ---------------------------------------------------------------------------
    def _design(self, d: Done | None) -> dict[str, Any] | None:
        if d is None:
            return None
        m = d.result.measures

        def r(key: str, n: int = 4) -> Any:
            v = m.get(key)
            return round(float(v), n) if isinstance(v, (int, float)) and math.isfinite(v) \
                else v if not isinstance(v, float) else None

        return {"trial": d.number, "base_design": d.base,
                "values": {k: (round(v, 6) if isinstance(v, float) else v)
                           for k, v in d.values.items()},
                "robot_length_mm": r("robot_length_mm", 3),
                "helix_pitch_deg": r("helix_pitch_deg", 3),
                "routing": {"twist_deg": r("tendon_twist_deg"), "radius_mm": r("tendon_radius_mm"),
                            "tendon_passage": m.get("tendon_passage")},
                "gait": {"name": "helical-roll", "amplitude_mm": r("amplitude_mm"),
                         "frequency_hz": r("frequency_hz", 6)},
                "speed_mm_s": r("speed_mm_s"), "advance_per_cycle_mm": r("advance_per_cycle_mm"),
                "torque_fraction": r("torque_fraction"), "grip_margin": r("grip_margin", 3),
                "slip_ratio": r("slip_ratio", 3), "outcome": m.get("outcome"),
                "numerics_change_pct": r("numerics_change_pct", 2),
                "feasible": d.result.feasible, "reason": d.result.reason}

    def to_json(self) -> dict[str, Any]:
        from .climb_output import reproduction_pct

        pick = self.chosen
        data: dict[str, Any] = {
            "chosen": self._design(pick), "base_design": self._design(self.base_best),
            "rule": RULE, "torque_margin": TORQUE_MARGIN,
            "front": [self._design(d) for d in self.front],
            "counts": counts(self.done), "trials": len(self.done), "asked": self.asked,
            "resumed": self.resumed, "computed": len(self.done) - self.resumed,
            "feasible": sum(1 for d in self.done if d.result.feasible),
            "tube": self.trial.tube.to_json(), "space": self.space.to_json(),
            "ran_on": self.where, "seconds": round(self.seconds, 2),
            "trials_per_minute": (round(60 * (len(self.done) - self.resumed) / self.seconds, 2)
                                  if self.seconds > 0 else None),
            "written": [str(p) for p in self.written]}
        if pick is not None and self.locomotion is not None:
            again = self.locomotion.get("speed_mm_s")
            data["locomote"] = {"speed_mm_s": again, "outcome": self.locomotion["outcome"],
                                "change_pct": _round(reproduction_pct(pick.result.speed_mm_s,
                                                                      again), 3)}
        return data

    def summary_lines(self) -> list[str]:
        data = self.to_json()
        c, b = data["chosen"], data["base_design"]
        tube = self.trial.tube
        v = c["values"]
        spool = f", spools {v[SPOOL]:.2f} mm" if SPOOL in v else ""
        lines = [
            f"chosen: trial {c['trial']} of {data['trials']}: {v.get('links.count', '?')} links "
            f"of {float(v.get('links.length', math.nan)):.2f} mm ({c['robot_length_mm']:.0f} "
            f"mm), routed for a {c['helix_pitch_deg']:.1f} deg helix (twist "
            f"{c['routing']['twist_deg']:.2f} deg per link, tendons at "
            f"{c['routing']['radius_mm']:.2f} mm){spool}; gait {c['gait']['amplitude_mm']:.1f} "
            f"mm at {c['gait']['frequency_hz']:.3g} Hz",
            f"climbs {tube.slope_deg:g} deg at {c['speed_mm_s']:.2f} mm/s against "
            + (f"{b['speed_mm_s']:.2f} mm/s for the base design (its best of "
               f"{sum(1 for d in self.done if d.base)} trials: trial {b['trial']})"
               if b is not None else "none for the base design (none of its "
               f"{sum(1 for d in self.done if d.base)} trials climbs)")
            + f"; servo torque {100 * c['torque_fraction']:.0f} % of the limit, grip margin "
              f"{c['grip_margin']:.2f}"
            + ("" if c["numerics_change_pct"] is None else
               f", numerics {c['numerics_change_pct']:+.1f} % at half the step"),
        ]
        if "locomote" in data:
            lo = data["locomote"]
            lines.append(f"the written robot.yaml in locomote: {lo['speed_mm_s']:.2f} mm/s, "
                         f"{lo['outcome']} ({lo['change_pct']:+.2f} % from the trial)")
        lines.append(self._counts_line(data))
        lines.append(f"rule: {RULE}")
        return [line for line in lines if line]

    def _counts_line(self, data: dict[str, Any]) -> str:
        failed = {k: n for k, n in data["counts"].items() if k != "feasible"}
        per = data["trials_per_minute"]
        return (f"{data['trials']} trials ({data['computed']} computed now, on "
                f"{data['ran_on']}; {data['resumed']} from before) in {data['seconds']:.0f} s"
                + (f" ({per:.1f} per minute)" if per else "")
                + f": {data['feasible']} feasible, {len(data['front'])} on the Pareto front"
                + ("; failed: " + ", ".join(f"{k} {n}" for k, n in failed.items())
                   if failed else ""))

    def none_message(self, folder: Path) -> str:
        data = self.to_json()
        failed = ", ".join(f"{k} {n}" for k, n in data["counts"].items() if k != "feasible")
        return (f"no design of the {data['trials']} trials ({data['computed']} computed now, "
                f"{data['resumed']} from before) meets the rule ({RULE}); "
                f"{data['feasible']} feasible; failed: {failed or 'none'}; every trial is in "
                f"{folder}/trials.parquet: run more --trials with the same --out to go on, or "
                "--vary other bounds")


def _round(v: float, n: int) -> float | None:
    return round(v, n) if math.isfinite(v) else None
