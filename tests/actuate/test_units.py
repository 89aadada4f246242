"""Tendon mm <-> servo ticks and the signed registers, against hand-computed values."""

from __future__ import annotations

import math

import numpy as np
import pytest

from tests.support.emulator import crc16, packet, stuff, unstuff
from ujtool.actuate.units import mm_to_ticks, signed, ticks_to_mm, unsigned


def test_one_spool_turn_of_tendon_is_4096_ticks() -> None:
    turn_mm = 2 * math.pi * 5.0
    assert mm_to_ticks(turn_mm, 5.0, 1, 0) == 4096
    assert mm_to_ticks(turn_mm, 5.0, -1, 100) == 100 - 4096


@pytest.mark.parametrize("direction", [1, -1])
@pytest.mark.parametrize("zero", [0, -70_000, 123_456])
def test_mm_ticks_round_trip_within_half_a_tick(direction: int, zero: int) -> None:
    d = np.linspace(-20, 20, 41)
    back = ticks_to_mm(mm_to_ticks(d, 4.0, direction, zero), 4.0, direction, zero)
    assert np.max(np.abs(back - d)) <= 0.5 * 2 * math.pi * 4.0 / 4096 + 1e-12


def test_pulling_turns_the_servo_the_configured_way() -> None:
    assert mm_to_ticks(1.0, 5.0, 1, 0) > 0
    assert mm_to_ticks(1.0, 5.0, -1, 0) < 0


@pytest.mark.parametrize(("raw", "bits", "value"), [
    (0xFFFFFFFF, 32, -1), (0x80000000, 32, -2**31), (0x7FFFFFFF, 32, 2**31 - 1),
    (0xFFFF, 16, -1), (0x8000, 16, -32768), (600, 16, 600)])
def test_signed_registers(raw: int, bits: int, value: int) -> None:
    assert signed(raw, bits) == value
    assert unsigned(value, bits) == raw


def test_emulator_crc_matches_the_protocol_manual_ping_example() -> None:
    # Protocol 2.0 e-Manual: ping to ID 1 is FF FF FD 00 01 03 00 01 19 4E.
    assert packet(1, 0x01, b"") == bytes.fromhex("FFFFFD0001030001194E")
    assert crc16(bytes.fromhex("FFFFFD00010300 01".replace(" ", ""))) == 0x4E19


def test_emulator_byte_stuffing_round_trips() -> None:
    body = bytes.fromhex("55 00 FF FF FD 01 FF FF FD".replace(" ", ""))
    assert stuff(body) == bytes.fromhex("55 00 FF FF FD FD 01 FF FF FD FD".replace(" ", ""))
    assert unstuff(stuff(body)) == body
