"""The servo bus: Dynamixel XC330-T288-T servos over Protocol 2.0 with ``dynamixel_sdk``.

One ``ServoBus`` owns the port. Every exchange checks the SDK's communication result and the
status packet's error byte; a failure becomes a ``HardwareError`` naming the servo (id and
tendon) and what went wrong. Each cycle is one sync write of Goal Position and one sync read
of an indirect-address block (Hardware Error Status, Present Current, Present Position), so
hardware errors are seen every cycle at no extra cost.

Before each exchange the bus checks for a recorded stop signal (``stopping.check``), so a
Ctrl-C, SIGTERM or SIGHUP stops the run between two packets; ``torque_off_all`` never checks.
At start every servo must answer a ping with the XC330-T288-T's model number.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ..errors import HardwareError
from ..io.description import BAUDRATES  # the rates an X-series servo can be set to
from . import stopping
from .units import signed, unsigned

# XC330-T288-T control table (Protocol 2.0), from the ROBOTIS e-Manual: (address, bytes).
OPERATING_MODE = (11, 1)
CURRENT_LIMIT = (38, 2)
TORQUE_ENABLE = (64, 1)
HARDWARE_ERROR_STATUS = (70, 1)
GOAL_CURRENT = (102, 2)
PROFILE_VELOCITY = (112, 4)
GOAL_POSITION = (116, 4)
PRESENT_CURRENT = (126, 2)
PRESENT_POSITION = (132, 4)
INDIRECT_ADDRESS_1 = 168  # 20 x 2 bytes; Indirect Data 1 is at 208
INDIRECT_DATA_1 = 208

XC330_T288_MODEL = 1220
MAX_CURRENT_LIMIT_MA = 910  # Current Limit range of the XC330-T288-T (1 mA units)
DEFAULT_VELOCITY_LIMIT = 320  # Velocity Limit initial value, 0.229 rpm units
MODES = {"extended_position": 4, "current_based_position": 5}
HARDWARE_ERRORS = {0: "input voltage error", 2: "overheating", 3: "motor encoder error",
                   4: "electrical shock error", 5: "overload error"}
ERRBIT_ALERT = 0x80

# Indirect block read every cycle: error status (1 byte), current (2), position (4).
_BLOCK = [HARDWARE_ERROR_STATUS[0], PRESENT_CURRENT[0], PRESENT_CURRENT[0] + 1,
          *range(PRESENT_POSITION[0], PRESENT_POSITION[0] + 4)]


def hardware_error_text(bits: int) -> str:
    """Names of the set Hardware Error Status bits."""
    names = [name for bit, name in HARDWARE_ERRORS.items() if bits & (1 << bit)]
    return ", ".join(names) or f"hardware error status 0x{bits:02x}"


class WrongModel(HardwareError):
    """A servo that answers with another model number: nothing is written to the bus."""


@dataclass(frozen=True)
class BusState:
    """One sync read: per servo (bus order) position (ticks), current (mA), error bits."""

    position: NDArray[np.int64]
    current: NDArray[np.float64]
    error: NDArray[np.int64]


class ServoBus:
    """The servos of one robot on one port.

    Parameters
    ----------
    port, baudrate : serial device and its speed (one the SDK supports).
    ids, names : servo ids and the tendon each pulls (same order), for messages.
    retries : extra tries of an exchange before a communication timeout is a fault.
    """

    def __init__(self, port: str, baudrate: int, ids: Sequence[int], names: Sequence[str], *,
                 retries: int = 2) -> None:
        import dynamixel_sdk as sdk  # the SDK is only needed once a port is really opened

        self._sdk = sdk
        self.port_name, self.baudrate = port, baudrate
        self.ids, self.names = list(ids), list(names)
        self.retries = retries
        self.port = sdk.PortHandler(port)
        self.packets = sdk.PacketHandler(2.0)
        self._goals = sdk.GroupSyncWrite(self.port, self.packets, GOAL_POSITION[0],
                                         GOAL_POSITION[1])
        self._reader = sdk.GroupSyncRead(self.port, self.packets, INDIRECT_DATA_1, len(_BLOCK))
        for dxl_id in self.ids:
            self._reader.addParam(dxl_id)
            self._goals.addParam(dxl_id, [0, 0, 0, 0])
        self.is_open = False

    # -- naming ----------------------------------------------------------------------------
    def who(self, dxl_id: int) -> str:
        return f"servo {dxl_id} ({self.names[self.ids.index(dxl_id)]})"

    def _comm(self, result: int) -> str:
        return self.packets.getTxRxResult(result).removeprefix("[TxRxResult] ").rstrip("!")

    # -- port ------------------------------------------------------------------------------
    def open(self) -> None:
        if self.baudrate not in BAUDRATES:
            raise HardwareError(f"actuators.baudrate {self.baudrate} is not a Dynamixel baud "
                                f"rate; valid: {', '.join(map(str, BAUDRATES))}")
        try:
            ok = self.port.openPort() and self.port.setBaudRate(self.baudrate)
        except Exception as exc:  # serial.SerialException, OSError, ...
            raise HardwareError(f"cannot open servo port {self.port_name}: "
                                f"{str(exc).splitlines()[0] if str(exc) else type(exc).__name__}"
                                ) from None
        if not ok:
            raise HardwareError(f"cannot open servo port {self.port_name} at {self.baudrate} baud")
        self.is_open = True

    def close(self) -> None:
        if self.is_open:
            self.port.closePort()
            self.is_open = False

    def __enter__(self) -> ServoBus:
        self.open()
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    # -- single-servo exchanges --------------------------------------------------------------
    def ping(self, dxl_id: int) -> int:
        """Model number of a servo that answers; HardwareError otherwise."""
        (model, result, _), ok = self._retried(lambda: self.packets.ping(self.port, dxl_id))
        if ok:
            return int(model)
        raise HardwareError(f"{self.who(dxl_id)} does not answer on {self.port_name} at "
                            f"{self.baudrate} baud ({self._comm(result)}); check power, cabling, "
                            "id and baud rate")

    def ping_all(self) -> dict[int, int]:
        return {dxl_id: self.ping(dxl_id) for dxl_id in self.ids}

    def check_models(self) -> None:
        """Every servo answers a ping with the XC330-T288-T's model number (its Model Number
        register); ``WrongModel`` names the first that does not. Writes nothing."""
        for dxl_id, model in self.ping_all().items():
            if model != XC330_T288_MODEL:
                raise WrongModel(f"{self.who(dxl_id)} is model number {model}, expected "
                                 f"{XC330_T288_MODEL} (XC330-T288-T, the only servo `actuate` "
                                 "drives); check the servo ids in actuators.servos")

    def write(self, dxl_id: int, register: tuple[int, int], value: int, what: str) -> None:
        """Write one register and check the answer (bounded retry on no answer)."""
        addr, size = register
        fn: Any = {1: self.packets.write1ByteTxRx, 2: self.packets.write2ByteTxRx,
                   4: self.packets.write4ByteTxRx}[size]
        (result, error), ok = self._retried(
            lambda: fn(self.port, dxl_id, addr, unsigned(value, 8 * size)))
        if not ok:
            raise HardwareError(f"{self.who(dxl_id)}: no answer writing {what} "
                                f"({self._comm(result)})")
        self._check_error(dxl_id, error, f"writing {what} = {value}")

    def read(self, dxl_id: int, register: tuple[int, int], what: str) -> int:
        addr, size = register
        fn: Any = {1: self.packets.read1ByteTxRx, 2: self.packets.read2ByteTxRx,
                   4: self.packets.read4ByteTxRx}[size]
        (value, result, error), ok = self._retried(lambda: fn(self.port, dxl_id, addr))
        if not ok:
            raise HardwareError(f"{self.who(dxl_id)}: no answer reading {what} "
                                f"({self._comm(result)})")
        self._check_error(dxl_id, error, f"reading {what}")
        return int(value)

    def _retried(self, call: Callable[[], tuple[Any, ...]]) -> tuple[tuple[Any, ...], bool]:
        """An SDK exchange, repeated up to ``retries`` more times while no answer comes: its
        last answer (``(..., comm result, error byte)``) and whether it was answered."""
        for _ in range(self.retries + 1):
            stopping.check()
            answer = call()
            if answer[-2] == self._sdk.COMM_SUCCESS:
                return answer, True
        return answer, False

    def _check_error(self, dxl_id: int, error: int, doing: str) -> None:
        if error & ERRBIT_ALERT:
            bits = self._hardware_status(dxl_id)
            raise HardwareError(f"{self.who(dxl_id)}: {hardware_error_text(bits)} (Hardware "
                                "Error Status); the servo has shut down, power-cycle or reboot it")
        if error:
            text = self.packets.getRxPacketError(error).removeprefix("[RxPacketError] ")
            raise HardwareError(f"{self.who(dxl_id)}: refused {doing}: {text.rstrip('!')}")

    def _hardware_status(self, dxl_id: int) -> int:
        value, result, _ = self.packets.read1ByteTxRx(self.port, dxl_id, HARDWARE_ERROR_STATUS[0])
        return int(value) if result == self._sdk.COMM_SUCCESS else 0

    # -- set-up ----------------------------------------------------------------------------
    def configure(self, mode: str, current_limits: Sequence[float] | NDArray[Any]) -> None:
        """Torque off, operating mode, current limit and the indirect block, every servo.

        These live in EEPROM (written only while torque is off); the Goal Current and Profile
        Velocity that the mode change resets are written by ``enable``.
        """
        for dxl_id, limit in zip(self.ids, current_limits, strict=True):
            self.write(dxl_id, TORQUE_ENABLE, 0, "Torque Enable")
            if self.read(dxl_id, HARDWARE_ERROR_STATUS, "Hardware Error Status"):
                self._check_error(dxl_id, ERRBIT_ALERT, "")
            self.write(dxl_id, OPERATING_MODE, MODES[mode], f"Operating Mode ({mode})")
            self.write(dxl_id, CURRENT_LIMIT, int(round(limit)), "Current Limit")
            for k, addr in enumerate(_BLOCK):
                self.write(dxl_id, (INDIRECT_ADDRESS_1 + 2 * k, 2), addr,
                           f"Indirect Address {k + 1}")

    def enable(self, mode: str, current_limits: Sequence[float] | NDArray[Any],
               profile_velocity: int, hold: Sequence[int] | NDArray[Any]) -> None:
        """Hold each servo where it is (Goal Position = ``hold`` ticks), then torque on."""
        for dxl_id, limit, ticks in zip(self.ids, current_limits, hold, strict=True):
            if mode == "current_based_position":
                self.write(dxl_id, GOAL_CURRENT, int(round(limit)), "Goal Current")
            self.write(dxl_id, PROFILE_VELOCITY, profile_velocity, "Profile Velocity")
            self.write(dxl_id, GOAL_POSITION, int(ticks), "Goal Position")
        for dxl_id in self.ids:
            self.write(dxl_id, TORQUE_ENABLE, 1, "Torque Enable")

    def torque_off_all(self) -> list[str]:
        """Torque off on every servo, best effort: a broadcast first (reaches every servo at
        once, no answer), then a checked write each (tried ``retries`` more times while it
        is not answered). Returns the servos it could not confirm."""
        if not self.is_open:
            return []
        self.port.is_using = False  # an interrupted exchange may have left the flag set
        try:
            self.packets.write1ByteTxOnly(self.port, self._sdk.BROADCAST_ID, TORQUE_ENABLE[0], 0)
        except Exception:  # noqa: BLE001, S110 - shutting down: the checked writes follow
            pass
        failed = []
        for dxl_id in self.ids:
            for _ in range(self.retries + 1):
                self.port.is_using = False
                try:
                    result, _ = self.packets.write1ByteTxRx(self.port, dxl_id,
                                                            TORQUE_ENABLE[0], 0)
                except Exception:  # noqa: BLE001 - shutting down: try every servo regardless
                    result = -1
                if result == self._sdk.COMM_SUCCESS:
                    break
            else:
                failed.append(self.who(dxl_id))
        return failed

    # -- the cycle ---------------------------------------------------------------------------
    def write_goals(self, ticks: Sequence[int]) -> None:
        """Sync write Goal Position (ticks, signed) to every servo."""
        for dxl_id, value in zip(self.ids, ticks, strict=True):
            self._goals.changeParam(dxl_id, list(unsigned(int(value), 32).to_bytes(4, "little")))
        for _ in range(self.retries + 1):
            stopping.check()
            result = self._goals.txPacket()
            if result == self._sdk.COMM_SUCCESS:
                return
            self.port.is_using = False
        raise HardwareError(f"cannot send goal positions on {self.port_name} "
                            f"({self._comm(result)})")

    def read_state(self) -> BusState:
        """Sync read position, current and hardware error status of every servo."""
        for _ in range(self.retries + 1):
            stopping.check()
            result = self._reader.txRxPacket()
            if result == self._sdk.COMM_SUCCESS:
                break
        else:
            raise HardwareError(f"{self._silent_servo()}: no answer to the sync read "
                                f"({self._comm(result)}) after {self.retries + 1} tries")
        get = self._reader.getData
        base = INDIRECT_DATA_1
        return BusState(
            position=np.array([signed(get(i, base + 3, 4), 32) for i in self.ids], dtype=np.int64),
            current=np.array([signed(get(i, base + 1, 2), 16) for i in self.ids], dtype=float),
            error=np.array([get(i, base, 1) for i in self.ids], dtype=np.int64))

    def _silent_servo(self) -> str:
        """The first servo that does not answer a ping (bounded: one try each)."""
        for dxl_id in self.ids:
            _, result, _ = self.packets.ping(self.port, dxl_id)
            if result != self._sdk.COMM_SUCCESS:
                return self.who(dxl_id)
        return f"a servo on {self.port_name}"
