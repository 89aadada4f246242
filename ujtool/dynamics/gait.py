"""The gait a locomotion run drives: the request (``GaitRequest``), the series `actuate
--gait helical-roll` sends for it (``gait_series``), the refusal of a pull beyond the servos
(``check_amplitude``), and the steady window the run is measured over (``Steady``)."""

from __future__ import annotations

from dataclasses import dataclass

from ..actuate.plan import Plan, actuators_of, gait_plan
from ..errors import ArgumentError
from ..io.description import Robot

#: Control rate of the simulated servos (Hz): `actuate`'s default.
RATE_HZ = 50.0
#: Fewest full-amplitude cycles a run has (the steady window is at least one).
MIN_CYCLES = 1.0


@dataclass(frozen=True)
class GaitRequest:
    """The helical-roll gait to simulate: Hz, mm, full-amplitude cycles (plus half a cycle
    of ramp in and out), reversed (the phase runs backwards)."""

    frequency_hz: float
    amplitude_mm: float
    cycles: float = 3.0
    reverse: bool = False

    @property
    def sense(self) -> int:
        """+1 up the tube (the unreversed gait's forward sense), -1 down."""
        return -1 if self.reverse else 1


def gait_series(robot: Robot, gait: GaitRequest) -> Plan:
    """The displacements `actuate --gait helical-roll` sends (its refusals included)."""
    plan = gait_plan(robot, "helical-roll", frequency_hz=gait.frequency_hz,
                     amplitude_mm=gait.amplitude_mm, cycles=gait.cycles, rate_hz=RATE_HZ)
    if gait.reverse:  # the phase runs backwards: the 2nd and 3rd tendons swap
        plan = Plan(plan.time, plan.displacement[:, [0, 2, 1]], plan.tendons,
                    plan.source + ", reversed", plan.rate_hz)
    return plan


def check_amplitude(robot: Robot, amplitude_mm: float) -> None:
    """Refuse a pull the servos cannot send: beyond a servo's ``max_displacement``."""
    for j, s in enumerate(actuators_of(robot).servos[:3]):
        if amplitude_mm > s.max_displacement:
            raise ArgumentError("amplitude_mm", f"must be at most {s.max_displacement:g} mm: "
                                f"the gait pulls tendon {s.tendon} by its amplitude, and "
                                f"actuators.servos[{j}].max_displacement allows "
                                f"{s.max_displacement:g} mm (the servos could not send it); "
                                f"got {amplitude_mm:g}")


@dataclass(frozen=True)
class Steady:
    """The steady window (s): from half a cycle after the ramp in (when the run has at least
    two full cycles) to the ramp out."""

    start: float
    end: float

    @classmethod
    def of(cls, gait: GaitRequest) -> Steady:
        period = 1.0 / gait.frequency_hz
        ramp = 0.5 * period
        return cls(ramp + (0.5 * period if gait.cycles >= 2 else 0.0),
                   ramp + gait.cycles * period)
