#!/usr/bin/env python3
"""Writes the checked-in seed corpus (corpus/<target>/seed_*) of the fuzz targets.

Deterministic; re-run after changing a frame layout. CAN targets take the
byte layout of wheelleg_core::protocol::fuzz_checks::can_frame_from_bytes:
[flags, id (u32 LE), len, data[8]], flags bit 0 = extended, bit 1 = mask the
id to its width, bit 2 = len mod 9.
"""
import pathlib
import struct

HERE = pathlib.Path(__file__).resolve().parent


def dbus(ch, s_left, s_right, mouse=(0, 0, 0), buttons=(0, 0), keys=0, dial=0):
    word = ch[0] | ch[1] << 11 | ch[2] << 22 | ch[3] << 33 | s_right << 44 | s_left << 46
    return word.to_bytes(6, "little") + struct.pack("<hhhBBHH", *mouse, *buttons, keys, dial)


def can(extended, can_id, data, length=None):
    flags = (1 if extended else 0) | 0b110
    data = bytes(data)
    return bytes([flags]) + struct.pack("<I", can_id) + bytes([len(data) if length is None else length]) + data.ljust(8, b"\0")


SEEDS = {
    "dbus_parse": {
        "centred": dbus([1024] * 4, 3, 3),
        "safe_down": dbus([1024] * 4, 2, 2),
        "full_deflection": dbus([1684, 364, 1354, 694], 3, 1, (-5, 300, -1), (1, 0), 0x0011, 1684),
        "all_min": dbus([364] * 4, 1, 1, (-32768, -32768, -32768), (1, 1), 0xFFFF, 364),
        "stick_out_of_range": dbus([1024, 1685, 1024, 1024], 3, 3),
        "switch_zero": dbus([1024] * 4, 0, 3),
        "short": dbus([1024] * 4, 3, 3)[:17],
        "long": dbus([1024] * 4, 3, 3) + b"\0",
    },
    "cybergear_decode": {
        "feedback_public_driver": can(True, 0x0240037D, [0x00, 0x00, 0x5E, 0x91, 0xFF, 0x9F, 0x00, 0x00]),
        "feedback_run_fault": can(True, 0x028401FD, [0x80, 0x00, 0x80, 0x00, 0xC0, 0x00, 0x01, 0x6D]),
        "motion_zero_torque": can(True, 0x0180007F, [0x80, 0x00, 0x80, 0x00, 0, 0, 0, 0]),
        "motion_full_scale": can(True, 0x01FFFF01, [0x00, 0x00, 0xFF, 0xFF, 0xFF, 0xFF, 0x00, 0x00]),
        "enable": can(True, 0x0300FD7F, [0] * 8),
        "stop_clear_fault": can(True, 0x04000002, [1, 0, 0, 0, 0, 0, 0, 0]),
        "set_zero": can(True, 0x0600FD03, [1, 0, 0, 0, 0, 0, 0, 0]),
        "feedback_mode3": can(True, 0x02C401FD, [0x80, 0, 0x80, 0, 0x80, 0, 0x01, 0x00]),
        "standard_id": can(False, 0x201, [0] * 8),
        "short": can(True, 0x028401FD, [0x80, 0, 0x80, 0, 0x80, 0, 0x01], 7),
    },
    "c620_decode": {
        "command_1_4": can(False, 0x200, [0x40, 0x00, 0xC0, 0x00, 0x03, 0x33, 0x00, 0x00]),
        "command_5_8": can(False, 0x1FF, [0, 0, 0, 0, 0, 0, 0xFC, 0xCD]),
        "feedback_esc2": can(False, 0x202, [0x10, 0x00, 0x03, 0xE8, 0xF9, 0x9A, 35, 0]),
        "feedback_min_rpm": can(False, 0x201, [0x1F, 0xFF, 0x80, 0x00, 0x40, 0x00, 255, 7]),
        "feedback_bad_angle": can(False, 0x201, [0x20, 0x00, 0, 0, 0, 0, 0, 0]),
        "command_over_current": can(False, 0x200, [0x40, 0x01, 0, 0, 0, 0, 0, 0]),
        "extended_id": can(True, 0x200, [0] * 8),
        "short": can(False, 0x201, [0] * 7, 7),
    },
}

if __name__ == "__main__":
    for target, seeds in SEEDS.items():
        folder = HERE / "corpus" / target
        folder.mkdir(parents=True, exist_ok=True)
        for name, data in seeds.items():
            (folder / f"seed_{name}").write_bytes(data)
        print(f"{target}: {len(seeds)} seeds")
