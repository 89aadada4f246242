"""A sweep's results: one row per design (``frame``) and what is read from them, the
measures' spread over the designs, the tip spread per grid point, the failures and the
Pareto front of two measures over the buildable designs."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from ..errors import ArgumentError
from .measures import pareto_front, summarize

if TYPE_CHECKING:
    import pandas as pd

    from .spec import SweepSpec

#: The Pareto plot's default measures, the first pair a sweep has: each a trade-off (a
#: larger workspace hull comes with joints on their stops more of the time; more helix turns
#: with a longer pull). Reach against lateral reach is none: the reach is the length.
DEFAULT_PARETO = (("helix.turns", "-helix.lead_mm"),
                  ("workspace.volume_mm3", "-workspace.on_stop_fraction"))


@dataclass(frozen=True)
class Pareto:
    """The front of two measures: ``x``, ``y``, whether each is maximized, and the rows of
    ``frame`` on the front (in order of x)."""

    x: str
    y: str
    maximize: tuple[bool, bool]
    rows: np.ndarray

    def to_json(self, frame: pd.DataFrame) -> dict[str, Any]:
        return {"x": self.x, "y": self.y, "maximize": list(self.maximize),
                "designs": [int(frame["design"].iloc[k]) for k in self.rows]}


@dataclass(frozen=True)
class SweepResult:
    """What ``ujtool.sweep`` returns: the results table (one row per design, Parquet's
    columns) and the sweep it answers; ``resumed``: designs read from an earlier run's
    results instead of computed."""

    frame: pd.DataFrame
    spec: SweepSpec
    resumed: int = 0

    @property
    def ok(self) -> pd.Series:
        """Rows whose design was measured (no error)."""
        return self.frame["error"].isna()

    @property
    def failed(self) -> int:
        return int((~self.ok).sum())

    def failures(self, most: int = 10) -> list[dict[str, Any]]:
        """The first ``most`` failed designs and their one-line errors."""
        rows = self.frame.loc[~self.ok, ["design", "error"]].head(most)
        return [{"design": int(d), "error": e} for d, e in rows.itertuples(index=False)]

    def measures(self) -> dict[str, dict[str, Any]]:
        """Each measure column over the measured designs: min, median and max of a number;
        how many of them are true for a yes/no."""
        out: dict[str, dict[str, Any]] = {}
        ok = self.ok
        for col in self.frame.columns:
            head = col.split(".")[0]
            if (head not in self.spec.measures or head == "tip_spread"
                    or col.endswith(".seconds")):
                continue
            values = self.frame.loc[ok, col]
            if values.dtype == bool or str(values.dtype) == "boolean":
                out[col] = {"true": int(values.fillna(False).astype(bool).sum()),
                            "of": int(len(values))}
            elif values.dtype.kind in "fi":
                v = values.dropna()
                if len(v):
                    out[col] = {"min": float(v.min()), "median": float(v.median()),
                                "max": float(v.max())}
        return out

    def tip_spread(self) -> pd.DataFrame | None:
        """The tip spread per grid point and command (``summarize``), or None when the sweep
        has no drawn designs to spread."""
        if "tip_spread" not in self.spec.measures or not self.spec.samples:
            return None
        settings = self.spec.settings["tip_spread"]
        return summarize(self.frame, [c for c, _, _ in self.spec.grid_axes],
                         len(settings["commands"]), settings["quantile"])

    def pareto_measures(self, text: str | None) -> tuple[str, str, tuple[bool, bool]] | None:
        """``"a,-b"`` -> (a, b, (maximize a, minimize b)), checked against the sweep's
        numeric measure columns; None: the first default pair it has (or None)."""
        names = [n for n in self.frame.columns if n.split(".")[0] in self.spec.measures]
        return pareto_measures(text, names)

    def pareto(self, x: str, y: str, maximize: tuple[bool, bool] = (True, True)) -> Pareto:
        """The Pareto front of measures ``x`` and ``y`` over the designs that were measured
        and, when the sweep says, can be built (any other is no choice)."""
        for name in (x, y):
            if name not in self.frame:
                raise ArgumentError("pareto", f"{name!r} is not a column of these results")
        usable = np.array(self.ok, dtype=bool)
        if "buildable.ok" in self.frame:
            usable &= np.array(self.frame["buildable.ok"].fillna(False), dtype=bool)
        front = pareto_front(np.where(usable, self.frame[x].to_numpy(float), np.nan),
                             self.frame[y].to_numpy(float), maximize=maximize)
        return Pareto(x, y, maximize, front)

    def to_json(self) -> dict[str, Any]:
        """The measures, tip spread and failures (the command adds where and how fast)."""
        out: dict[str, Any] = {"designs": int(len(self.frame)),
                               "computed": int(len(self.frame) - self.resumed),
                               "resumed": int(self.resumed), "failed": self.failed,
                               "failures": self.failures(), "measures": self.measures()}
        table = self.tip_spread()
        if table is not None:
            out["tip_spread"] = [{k: (None if isinstance(v, float) and math.isnan(v) else v)
                                  for k, v in row.items()} for row in table.to_dict("records")]
        return out


def pareto_measures(text: str | None, names: list[str]
                    ) -> tuple[str, str, tuple[bool, bool]] | None:
    """``"a,-b"`` -> (a, b, (maximize a, minimize b)) among the measure columns ``names``
    (a leading ``-`` minimizes); ``None`` picks the first of DEFAULT_PARETO present (None
    when none is)."""
    if text is None:
        for pair in DEFAULT_PARETO:
            if all(p.lstrip("-") in names for p in pair):
                text = ",".join(pair)
                break
        else:
            return None
    parts = [p.strip() for p in text.split(",")]
    if len(parts) != 2 or not all(parts):
        raise ArgumentError("pareto", f"expected two measures X,Y (a leading - to minimize), "
                            f"got {text!r}")
    for p in parts:
        if p.lstrip("-") not in names:
            raise ArgumentError("pareto", f"{p.lstrip('-')!r} is not a measure of this sweep; "
                                f"measures: {', '.join(names)}")
    a, b = (p.lstrip("-") for p in parts)
    return a, b, (not parts[0].startswith("-"), not parts[1].startswith("-"))
