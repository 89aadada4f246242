"""Tendon zeros: the servo position (ticks) at zero displacement, recorded and stored.

Where they live is the description's choice: ``actuators.zero_file`` (a YAML file of
``{tendon: ticks}``, relative to the description) when set, else each servo's
``zero:`` key, which ``store_zeros`` writes back into the description file in place,
keeping its comments and layout.
"""

from __future__ import annotations

import math
import time
from pathlib import Path

import numpy as np

from ..errors import ArgumentError, DescriptionError, HardwareError
from ..io.description import Robot, parse_description
from ..io.description_text import update_description_text
from ..io.files import atomic_write_text
from ..io.yamlio import dump_yaml, load_yaml_text, read_text, read_yaml
from .bus import MAX_CURRENT_LIMIT_MA, ServoBus
from .plan import actuators_of
from .run import check_state, safe_bus
from .units import mm_to_ticks

SETTLE_TICKS = 3  # a servo moving less than this over SETTLE_S has stopped
SETTLE_S = 0.25


def zero_file(robot: Robot, description_path: str | Path) -> Path | None:
    name = actuators_of(robot).zero_file
    return None if name is None else Path(description_path).parent / name


def load_zeros(robot: Robot, description_path: str | Path) -> dict[str, int]:
    """Zero ticks per servo tendon (from ``zero_file`` when set, else ``servos[].zero``)."""
    servos = actuators_of(robot, str(description_path)).servos
    path = zero_file(robot, description_path)
    if path is None:
        return {s.tendon: s.zero for s in servos}
    if not path.is_file():
        raise DescriptionError(str(description_path), "actuators.zero_file",
                               f"{path} not found; record zeros with `ujtool actuate "
                               f"{description_path} --zero`")
    data = read_yaml(path)  # strict: UTF-8, no duplicate keys, YAML 1.2
    if not isinstance(data, dict):
        raise DescriptionError(str(path), "", "expected {tendon: zero ticks, ...}")
    names = [s.tendon for s in servos]
    for key, value in data.items():
        if key not in names:
            raise DescriptionError(str(path), str(key), f"no servo pulls this tendon; servo "
                                   f"tendons: {', '.join(names)}")
        if isinstance(value, bool) or not isinstance(value, int):
            raise DescriptionError(str(path), str(key), f"expected whole ticks, got {value!r}")
    missing = [n for n in names if n not in data]
    if missing:
        raise DescriptionError(str(path), missing[0], "missing zero; record zeros with "
                               f"`ujtool actuate {description_path} --zero`")
    return {n: int(data[n]) for n in names}


def store_zeros(robot: Robot, description_path: str | Path, zeros: dict[str, int]) -> Path:
    """Write zeros where the description says (atomically); returns the file written."""
    path = zero_file(robot, description_path)
    if path is not None:
        body = dump_yaml({n: int(v) for n, v in zeros.items()})
        atomic_write_text(path, "# tendon zeros (servo ticks) recorded by `ujtool actuate "
                          f"--zero`\n{body}")
        return path
    path = Path(description_path)
    servos = actuators_of(robot).servos
    text = update_description_text(
        read_text(path), {f"actuators.servos.{i}.zero": zeros[s.tendon]
                           for i, s in enumerate(servos)}, source=str(path))
    check = load_description_text(text, str(path))
    if [s.zero for s in actuators_of(check).servos] != [zeros[s.tendon] for s in
                                                        actuators_of(robot).servos]:
        raise DescriptionError(str(path), "actuators.servos", "could not write zero: into the "
                               "file; set actuators.zero_file to keep zeros in a file of their own")
    atomic_write_text(path, text)
    return path


def load_description_text(text: str, source: str) -> Robot:
    return parse_description(load_yaml_text(text, source), source=source)


def record_zero(robot: Robot, *, port: str | None = None, take_up_ma: float | None = None,
                timeout_s: float = 10.0) -> dict[str, int]:
    """Present position of every servo, as its tendon's zero.

    With ``take_up_ma``, each servo first reels its tendon in with that current limit
    (current-based position mode) until it stalls on the taut tendon, so the zero is where
    slack ends; a servo that runs its whole ``max_displacement`` without stalling is a
    fault (tendon not attached?). Torque is off again at the end.
    """
    act = actuators_of(robot)
    servos = act.servos
    if take_up_ma is not None and not (0 < take_up_ma <= MAX_CURRENT_LIMIT_MA
                                       and math.isfinite(take_up_ma)):
        raise ArgumentError("take_up_ma", f"must be in (0, {MAX_CURRENT_LIMIT_MA}] mA (the "
                            f"XC330-T288-T's Current Limit range), got {take_up_ma:g}")
    with safe_bus(robot, port, lambda: "while recording zeros") as bus:
        bus.configure("current_based_position", [take_up_ma or s.current_limit for s in servos])
        state = bus.read_state()
        check_state(bus, state, np.full(len(servos), np.inf))
        if take_up_ma is None:
            return dict(zip([s.tendon for s in servos], map(int, state.position), strict=True))
        reach = [int(mm_to_ticks(s.max_displacement, s.spool_radius, s.direction, int(p)))
                 for s, p in zip(servos, state.position, strict=True)]
        bus.enable("current_based_position", [take_up_ma] * len(servos), 0, state.position)
        bus.write_goals(reach)
        final = _settle(bus, timeout_s, reach)
        return dict(zip([s.tendon for s in servos], map(int, final), strict=True))


def _settle(bus: ServoBus, timeout_s: float, reach: list[int]) -> np.ndarray:
    start = time.monotonic()
    history: list[tuple[float, np.ndarray]] = []
    while True:
        state = bus.read_state()
        now = time.monotonic() - start
        check_state(bus, state, np.full(len(bus.ids), np.inf))
        history.append((now, state.position.copy()))
        done = [abs(int(p) - r) <= SETTLE_TICKS for p, r in zip(state.position, reach, strict=True)]
        if any(done):
            i = done.index(True)
            raise HardwareError(f"{bus.who(bus.ids[i])}: reeled in its whole max_displacement "
                                "without meeting tension; is the tendon attached?")
        old = [p for t, p in history if t <= now - SETTLE_S]
        if old and np.all(np.abs(state.position - old[-1]) < SETTLE_TICKS):
            return state.position
        if now > timeout_s:
            raise HardwareError(f"servos still moving after {timeout_s:g} s of taking up slack")
        time.sleep(0.01)

