"""Gaits: tendon displacement over time, as plain functions other code can call.

The helical rolling gait of the paper's locomotion demo drives three tendons 120 deg apart
with the same sinusoid, each a third of a period later than the one before, so the
direction of the bend (and of the helix it makes) turns once per period and the robot rolls
along the tube. Amplitude ramps in and out over half a period so nothing starts with a jump.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from .trajectories import MAX_SAMPLES

GAITS = ("helical-roll",)


def helical_roll(time_s: NDArray[np.float64] | None = None, *, frequency_hz: float,
                 amplitude_mm: float, cycles: float = 1.0, tendons: int = 3,
                 offset_mm: float = 0.0, ramp_cycles: float = 0.5,
                 rate_hz: float = 50.0) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """The helical rolling gait: ``d_i(t) = offset + w(t) A cos(2 pi f t - 2 pi i / k)``.

    Tendon i (0-based, k = ``tendons``) lags tendon 0 by i/k of a period; one tendon is
    pulled while the others are paid out (the sum stays ``k * offset``, as bending alone
    needs). ``w`` rises from 0 to 1 over ``ramp_cycles`` periods (raised cosine), holds for
    ``cycles`` periods and falls again.

    Returns
    -------
    time_s : (N,) seconds, sampled at ``rate_hz`` unless given.
    displacement_mm : (N, k) per tendon.
    """
    if frequency_hz <= 0 or not np.isfinite(frequency_hz):
        raise ValueError(f"frequency must be > 0 Hz, got {frequency_hz}")
    if cycles <= 0 or ramp_cycles < 0:
        raise ValueError("cycles must be > 0 and ramp_cycles >= 0")
    period = 1.0 / frequency_hz
    ramp, total = ramp_cycles * period, (cycles + 2 * ramp_cycles) * period
    if time_s is None:
        if not rate_hz > 0 or not total * rate_hz + 1 <= MAX_SAMPLES:
            raise ValueError(f"{total:g} s at {rate_hz:g} Hz is more than {MAX_SAMPLES:,} "
                             "samples; pass time_s, or fewer cycles or a lower rate")
        time_s = np.arange(int(np.floor(total * rate_hz + 1e-9)) + 1) / rate_hz
    t = np.asarray(time_s, dtype=float)
    envelope = np.ones_like(t)
    if ramp > 0:
        rise, fall = np.clip(t / ramp, 0, 1), np.clip((total - t) / ramp, 0, 1)
        envelope = 0.5 * (1 - np.cos(np.pi * np.minimum(rise, fall)))
    phase = 2 * np.pi * frequency_hz * t[:, None] - 2 * np.pi * np.arange(tendons) / tendons
    return t, offset_mm + amplitude_mm * envelope[:, None] * np.cos(phase)


@dataclass(frozen=True)
class GaitFile:
    """A gait written beside a description (``gait.json``, as `design for-tube` writes it):
    `actuate --gait-from` and `locomote --gait-from` read its amplitude (mm) and frequency
    (Hz); ``cycles``: the full-amplitude cycles it was judged over (`locomote` runs as many
    unless told ``--cycles``)."""

    name: str
    amplitude_mm: float
    frequency_hz: float
    cycles: float | None = None

    def to_json(self) -> dict[str, Any]:
        return {"name": self.name, "amplitude_mm": self.amplitude_mm,
                "frequency_hz": self.frequency_hz, "cycles": self.cycles,
                # the key `--amplitude-from` reads in a `design routing` result
                "gait_amplitude_mm": self.amplitude_mm}


def read_gait_file(path: str | Path) -> GaitFile:
    """``gait.json``, checked: one-line InputError naming the file and the key."""
    from ..errors import InputError

    try:
        data = json.loads(Path(path).read_text())
    except OSError:
        raise InputError(f"{path}: cannot read file") from None
    except ValueError:
        raise InputError(f"{path}: not JSON; expected a gait file (name, amplitude_mm, "
                         "frequency_hz), as `ujtool design for-tube` writes") from None
    if not isinstance(data, dict):
        raise InputError(f"{path}: expected a JSON object (name, amplitude_mm, frequency_hz)")
    if data.get("name") not in GAITS:
        raise InputError(f"{path}: name: expected one of {', '.join(GAITS)}, got "
                         f"{data.get('name')!r}")
    values: dict[str, float] = {}
    for key, what in (("amplitude_mm", "mm >= 0"), ("frequency_hz", "Hz > 0"),
                      ("cycles", "cycles > 0")):
        value = data.get(key)
        if key == "cycles" and value is None:
            continue
        ok = (isinstance(value, (int, float)) and not isinstance(value, bool)
              and math.isfinite(value) and (value >= 0 if key == "amplitude_mm" else value > 0))
        if not ok:
            raise InputError(f"{path}: {key}: expected a number of {what}, got {value!r}")
        assert isinstance(value, (int, float))
        values[key] = float(value)
    return GaitFile(str(data["name"]), values["amplitude_mm"], values["frequency_hz"],
                    values.get("cycles"))
