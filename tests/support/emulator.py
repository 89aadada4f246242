"""A Dynamixel Protocol 2.0 bus emulator on a pseudo-terminal, for testing `actuate`.

The real ``dynamixel_sdk`` opens ``Emulator.port`` (the pty's slave path) like a U2D2 and
talks to emulated XC330-T288-T servos: instruction packets are parsed with their CRC and
byte stuffing and answered with status packets (ping, read, write, sync read, sync write,
reboot). Each servo has the XC330-T288-T control table (addresses from the ROBOTIS
e-Manual, written out here independently of ``ujtool``), indirect addressing, a slew-rate
position response and a current that grows with the tendon load once the tendon is taut.

Faults for tests: ``Servo.hardware_fault(bits)``, ``Servo.forced_current``, ``Servo.silent``
and ``Emulator.at_sync_read(n, fn)`` to trigger any of them after n cycles;
``Emulator(models={id: number})`` puts a servo of another model on the bus (its Model
Number register and ping answer), and ``Emulator.at_torque_write(fn)`` calls ``fn(id,
value)`` on every Torque Enable write.

Run ``python -m tests.support.emulator`` to get a bus to point ``ujtool actuate --port`` at.
"""

from __future__ import annotations

import argparse
import contextlib
import os
import select
import threading
import time
import tty
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from pathlib import Path

HEADER = b"\xff\xff\xfd\x00"
BROADCAST = 0xFE
PING, READ, WRITE, REBOOT, STATUS = 0x01, 0x02, 0x03, 0x08, 0x55
SYNC_READ, SYNC_WRITE = 0x82, 0x83
ERR_INSTRUCTION, ERR_CRC, ERR_RANGE, ERR_LENGTH, ERR_ACCESS = 0x02, 0x03, 0x04, 0x05, 0x07
ALERT = 0x80

# XC330-T288-T control table: name -> (address, size); initial values below.
TABLE = {
    "model_number": (0, 2), "firmware_version": (6, 1), "id": (7, 1), "baud_rate": (8, 1),
    "return_delay_time": (9, 1), "drive_mode": (10, 1), "operating_mode": (11, 1),
    "homing_offset": (20, 4), "current_limit": (38, 2), "velocity_limit": (44, 4),
    "max_position_limit": (48, 4), "min_position_limit": (52, 4), "shutdown": (63, 1),
    "torque_enable": (64, 1), "led": (65, 1), "status_return_level": (68, 1),
    "hardware_error_status": (70, 1), "goal_current": (102, 2), "goal_velocity": (104, 4),
    "profile_acceleration": (108, 4), "profile_velocity": (112, 4), "goal_position": (116, 4),
    "realtime_tick": (120, 2), "moving": (122, 1), "present_current": (126, 2),
    "present_velocity": (128, 4), "present_position": (132, 4), "present_input_voltage": (144, 2),
    "present_temperature": (146, 1),
}
INITIAL = {"model_number": 1220, "firmware_version": 52, "baud_rate": 1,
           "return_delay_time": 250, "operating_mode": 3, "current_limit": 910,
           "velocity_limit": 320, "max_position_limit": 4095, "shutdown": 52,
           "status_return_level": 2, "present_input_voltage": 120, "present_temperature": 31}
EEPROM_END = 64
READ_ONLY = {0, 1, 2, 3, 4, 5, 6, 69, 70, *range(120, 148)}
INDIRECT_ADDRESS, INDIRECT_DATA, INDIRECT_COUNT = 168, 208, 20
MULTI_TURN = 1_048_575


def crc16(data: bytes) -> int:
    """CRC-16 of Protocol 2.0 (polynomial 0x8005, initial 0, no reflection)."""
    crc = 0
    for byte in data:
        crc ^= byte << 8
        for _ in range(8):
            crc = ((crc << 1) ^ 0x8005) if crc & 0x8000 else crc << 1
            crc &= 0xFFFF
    return crc


def stuff(body: bytes) -> bytes:
    """Byte stuffing: FF FF FD inside a packet body becomes FF FF FD FD."""
    out = bytearray()
    for b in body:
        out.append(b)
        if out[-3:] == b"\xff\xff\xfd" and b == 0xFD:
            out.append(0xFD)
    return bytes(out)


def unstuff(body: bytes) -> bytes:
    out = bytearray()
    i = 0
    while i < len(body):
        out.append(body[i])
        if out[-3:] == b"\xff\xff\xfd" and i + 1 < len(body) and body[i + 1] == 0xFD:
            i += 1
        i += 1
    return bytes(out)


def packet(dxl_id: int, instruction: int, params: bytes) -> bytes:
    """A whole packet with header, stuffed body and CRC."""
    body = stuff(bytes([instruction]) + params)
    head = HEADER + bytes([dxl_id]) + (len(body) + 2).to_bytes(2, "little")
    raw = head + body
    return raw + crc16(raw).to_bytes(2, "little")


def _signed(value: int, bits: int) -> int:
    return value - (1 << bits) if value >= 1 << (bits - 1) else value


@dataclass
class Servo:
    """One emulated XC330-T288-T pulling a tendon.

    The tendon is taut beyond ``taut_at`` ticks (in the ``pull`` direction of turning) and
    then loads the servo with ``stiffness`` mA per tick on top of ``idle_current``.
    """

    dxl_id: int
    position: float = 0.0
    taut_at: float = 0.0
    pull: int = 1
    stiffness: float = 0.5
    idle_current: float = 12.0
    silent: bool = False
    forced_current: float | None = None
    model_number: int = INITIAL["model_number"]
    ram: bytearray = field(default_factory=lambda: bytearray(256))

    def __post_init__(self) -> None:
        for name, value in INITIAL.items():
            self.set(name, value)
        self.set("id", self.dxl_id)
        self.set("model_number", self.model_number)  # EEPROM: a reboot keeps it
        self._reset_ram()

    # -- registers -------------------------------------------------------------------------
    def get(self, name: str) -> int:
        addr, size = TABLE[name]
        return int.from_bytes(self.ram[addr:addr + size], "little")

    def set(self, name: str, value: int) -> None:
        addr, size = TABLE[name]
        self.ram[addr:addr + size] = (int(value) & ((1 << (8 * size)) - 1)).to_bytes(size, "little")

    def _reset_ram(self) -> None:
        self.ram[EEPROM_END:] = bytes(256 - EEPROM_END)
        for k in range(INDIRECT_COUNT):
            self.ram[INDIRECT_ADDRESS + 2 * k:INDIRECT_ADDRESS + 2 * k + 2] = \
                (INDIRECT_DATA + k).to_bytes(2, "little")
        self.set("status_return_level", 2)
        self.set("present_input_voltage", 120)
        self.set("present_temperature", 31)
        self.set("goal_current", self.get("current_limit"))
        self.set("goal_position", int(round(self.position)))
        self._publish()

    def hardware_fault(self, bits: int) -> None:
        """Set Hardware Error Status bits; like the real servo, torque goes off."""
        self.ram[TABLE["hardware_error_status"][0]] |= bits
        self.set("torque_enable", 0)

    @property
    def torque(self) -> bool:
        return bool(self.get("torque_enable"))

    # -- physics ---------------------------------------------------------------------------
    def step(self, dt: float) -> None:
        mode = self.get("operating_mode")
        velocity = 0.0
        if self.torque and mode in (3, 4, 5):
            goal = _signed(self.get("goal_position"), 32)
            units = self.get("profile_velocity") or self.get("velocity_limit")
            vmax = units * 0.229 / 60.0 * 4096  # ticks/s
            move = max(-vmax * dt, min(vmax * dt, goal - self.position))
            new = self.position + move
            if mode == 5:  # the current limit stops the pull where the tendon load reaches it
                reserve = _signed(self.get("goal_current"), 16) - self.idle_current
                cap = self.taut_at + self.pull * max(0.0, reserve / self.stiffness)
                if self.pull * (new - cap) > 0 and self.pull * move > 0:
                    new = max(self.position, cap) if self.pull > 0 else min(self.position, cap)
            velocity = (new - self.position) / dt if dt > 0 else 0.0
            self.position = new
        self.set("present_velocity", int(velocity * 60 / 4096 / 0.229))
        self.set("moving", int(abs(velocity) > 1.0))
        self._publish()

    def current_ma(self) -> float:
        if self.forced_current is not None:
            return self.forced_current
        if not self.torque:
            return 0.0
        stretch = max(0.0, self.pull * (self.position - self.taut_at))
        return self.idle_current + self.stiffness * stretch

    def _publish(self) -> None:
        self.set("present_position", int(round(self.position)))
        self.set("present_current", int(round(self.current_ma())))
        self.set("realtime_tick", int(time.monotonic() * 1000) % 32768)

    # -- instructions ----------------------------------------------------------------------
    def _resolve(self, addr: int) -> int:
        if INDIRECT_DATA <= addr < INDIRECT_DATA + INDIRECT_COUNT:
            k = addr - INDIRECT_DATA
            return int.from_bytes(self.ram[INDIRECT_ADDRESS + 2 * k:INDIRECT_ADDRESS + 2 * k + 2],
                                  "little")
        return addr

    def read(self, addr: int, length: int) -> tuple[int, bytes]:
        if addr + length > len(self.ram):
            return ERR_ACCESS, b""
        return 0, bytes(self.ram[self._resolve(a)] for a in range(addr, addr + length))

    def write(self, addr: int, data: bytes) -> int:
        targets = [self._resolve(a) for a in range(addr, addr + len(data))]
        if any(t in READ_ONLY or t >= len(self.ram) for t in targets):
            return ERR_ACCESS
        if self.torque and any(t < EEPROM_END for t in targets):
            return ERR_ACCESS  # EEPROM is locked while torque is on
        if (self.get("hardware_error_status") and TABLE["torque_enable"][0] in targets
                and data[targets.index(TABLE["torque_enable"][0])]):
            return ERR_ACCESS  # only a reboot clears a shutdown
        backup = bytes(self.ram)
        for t, b in zip(targets, data, strict=True):
            self.ram[t] = b
        goal = _signed(self.get("goal_position"), 32)
        mode = self.get("operating_mode")
        lo, hi = ((self.get("min_position_limit"), self.get("max_position_limit")) if mode == 3
                  else (-MULTI_TURN, MULTI_TURN))
        limit = self.get("current_limit")
        if ((TABLE["goal_position"][0] in targets and not lo <= goal <= hi)
                or (TABLE["goal_current"][0] in targets
                    and abs(_signed(self.get("goal_current"), 16)) > limit)
                or (TABLE["current_limit"][0] in targets and limit > INITIAL["current_limit"])):
            self.ram[:] = backup
            return ERR_RANGE
        if TABLE["operating_mode"][0] in targets or TABLE["current_limit"][0] in targets:
            self.set("goal_current", limit)  # as the servo resets it with the mode
        return 0

    def reboot(self) -> None:
        self._reset_ram()

    def error_byte(self, error: int = 0) -> int:
        return error | (ALERT if self.get("hardware_error_status") else 0)


class Emulator:
    """A bus of emulated servos behind a pseudo-terminal; ``port`` is the path to open.

    Use as a context manager (starts and stops the serving thread). ``received`` lists the
    (id, instruction) of every valid instruction packet; ``bytes_received`` counts raw bytes.
    """

    def __init__(self, ids: list[int] | tuple[int, ...] = (1, 2, 3), *,
                 models: dict[int, int] | None = None, **servo_kw: float) -> None:
        models = models or {}
        self.servos = {i: Servo(i, model_number=models.get(i, INITIAL["model_number"]),
                                **servo_kw)  # type: ignore[arg-type]
                       for i in ids}
        self._master, self._slave = os.openpty()
        tty.setraw(self._slave)
        self.port = os.ttyname(self._slave)
        self.received: list[tuple[int, int]] = []
        self.bytes_received = 0
        self.sync_reads = 0
        self.torque_log: list[tuple[int, int]] = []  # (id, value) of every torque write
        self._hooks: list[tuple[int, Callable[[], None]]] = []
        self._torque_hooks: list[Callable[[int, int], None]] = []
        self._buffer = bytearray()
        self._lock = threading.Lock()
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._serve, name="dxl-emulator", daemon=True)
        self._last = time.monotonic()

    def __enter__(self) -> Emulator:
        self._thread.start()
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def close(self) -> None:
        self._stop.set()
        if self._thread.is_alive():
            self._thread.join(timeout=2)
        for fd in (self._master, self._slave):
            try:
                os.close(fd)
            except OSError:
                pass

    def at_sync_read(self, n: int, action: Callable[[], None]) -> None:
        """Run ``action`` (in the bus thread) just before answering the n-th sync read."""
        self._hooks.append((n, action))

    def at_torque_write(self, action: Callable[[int, int], None]) -> None:
        """Call ``action(id, value)`` (in the bus thread) on every accepted Torque Enable
        write, before it is answered."""
        self._torque_hooks.append(action)

    def instructions(self, instruction: int) -> int:
        return sum(1 for _, inst in self.received if inst == instruction)

    # -- serving ---------------------------------------------------------------------------
    def _serve(self) -> None:
        while not self._stop.is_set():
            try:
                ready, _, _ = select.select([self._master], [], [], 0.002)
                chunk = os.read(self._master, 4096) if ready else b""
            except OSError:
                return
            now = time.monotonic()
            with self._lock:
                for servo in self.servos.values():
                    servo.step(now - self._last)
                self._last = now
                if chunk:
                    self.bytes_received += len(chunk)
                    self._buffer += chunk
                    for reply in self._packets():
                        os.write(self._master, reply)

    def _packets(self) -> list[bytes]:
        replies: list[bytes] = []
        buf = self._buffer
        while True:
            start = buf.find(HEADER)
            if start < 0:
                del buf[:max(0, len(buf) - 3)]
                return replies
            del buf[:start]
            if len(buf) < 7:
                return replies
            total = 7 + int.from_bytes(buf[5:7], "little")
            if len(buf) < total:
                return replies
            raw, dxl_id = bytes(buf[:total]), buf[4]
            del buf[:total]
            if crc16(raw[:-2]) != int.from_bytes(raw[-2:], "little"):
                if dxl_id in self.servos and not self.servos[dxl_id].silent:
                    replies.append(packet(dxl_id, STATUS, bytes([ERR_CRC])))
                continue
            body = unstuff(raw[7:-2])
            self.received.append((dxl_id, body[0]))
            replies.extend(self._handle(dxl_id, body[0], body[1:]))

    def _status(self, servo: Servo, error: int = 0, params: bytes = b"") -> bytes:
        return packet(servo.dxl_id, STATUS, bytes([servo.error_byte(error)]) + params)

    def _handle(self, dxl_id: int, inst: int, p: bytes) -> list[bytes]:
        if inst == SYNC_READ:
            return self._sync_read(p)
        if inst == SYNC_WRITE:
            addr, length = int.from_bytes(p[0:2], "little"), int.from_bytes(p[2:4], "little")
            for k in range(4, len(p), length + 1):
                servo = self.servos.get(p[k])
                if servo is not None and not servo.silent:
                    self._write(servo, addr, p[k + 1:k + 1 + length])
            return []
        targets = (sorted(self.servos) if dxl_id == BROADCAST else
                   [dxl_id] if dxl_id in self.servos else [])
        replies = []
        for i in targets:
            servo = self.servos[i]
            if servo.silent:
                continue
            reply = self._unicast(servo, inst, p)
            if dxl_id != BROADCAST or inst == PING:
                replies.append(reply)
        return replies

    def _unicast(self, servo: Servo, inst: int, p: bytes) -> bytes:
        if inst == PING:
            return self._status(servo, 0, bytes(servo.ram[0:2]) + bytes([servo.ram[6]]))
        if inst == READ:
            if len(p) != 4:
                return self._status(servo, ERR_LENGTH)
            error, data = servo.read(int.from_bytes(p[0:2], "little"),
                                     int.from_bytes(p[2:4], "little"))
            return self._status(servo, error, data)
        if inst == WRITE:
            if len(p) < 3:
                return self._status(servo, ERR_LENGTH)
            return self._status(servo, self._write(servo, int.from_bytes(p[0:2], "little"), p[2:]))
        if inst == REBOOT:
            servo.reboot()
            return self._status(servo)
        return self._status(servo, ERR_INSTRUCTION)

    def _write(self, servo: Servo, addr: int, data: bytes) -> int:
        error = servo.write(addr, data)
        torque_addr = TABLE["torque_enable"][0]
        if not error and addr <= torque_addr < addr + len(data):
            self.torque_log.append((servo.dxl_id, data[torque_addr - addr]))
            for action in self._torque_hooks:
                action(servo.dxl_id, data[torque_addr - addr])
        servo.step(0.0)
        return error

    def _sync_read(self, p: bytes) -> list[bytes]:
        self.sync_reads += 1
        for n, action in self._hooks:
            if n == self.sync_reads:
                action()
        addr, length = int.from_bytes(p[0:2], "little"), int.from_bytes(p[2:4], "little")
        replies = []
        for i in p[4:]:
            servo = self.servos.get(i)
            if servo is None or servo.silent:
                break  # the servos after a missing one wait for its status and stay quiet too
            error, data = servo.read(addr, length)
            replies.append(self._status(servo, error, data))
        return replies


@contextlib.contextmanager
def emulator_process(ids: list[int] | tuple[int, ...] = (1, 2, 3)) -> Iterator[str]:
    """A bus of emulated servos (default settings) served by a process of its own: its
    port. For tests that run heavy work beside the bus: an emulator thread in the test
    process shares that process's interpreter lock and garbage collector with the rest of
    the session, and one long pause there is a servo that does not answer."""
    import subprocess
    import sys

    root = Path(__file__).resolve().parents[2]
    proc = subprocess.Popen([sys.executable, "-m", "tests.support.emulator", "--ids",
                             *map(str, ids)], cwd=root, stdout=subprocess.PIPE, text=True)
    try:
        assert proc.stdout is not None
        port = proc.stdout.readline().strip()
        if not port:
            raise RuntimeError(f"the emulator did not start (exit code {proc.wait()})")
        yield port
    finally:
        proc.terminate()
        proc.wait(timeout=10)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--ids", type=int, nargs="+", default=[1, 2, 3])
    parser.add_argument("--model", action="append", default=[], metavar="ID=NUMBER",
                        help="a servo of another model number (e.g. 2=1200)")
    args = parser.parse_args()
    models = {int(i): int(n) for i, n in (m.split("=", 1) for m in args.model)}
    with Emulator(args.ids, models=models) as emu:
        print(emu.port, flush=True)
        try:
            while True:
                time.sleep(1)
        except KeyboardInterrupt:
            pass


if __name__ == "__main__":
    main()
