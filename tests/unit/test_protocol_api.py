"""Bus codecs (DBUS, CyberGear, C620) and the remote mapper through the bindings."""

from __future__ import annotations

import math

import pytest

import wheelleg

DT = 0.002
W, S, A, D, SHIFT, F = 1 << 0, 1 << 1, 1 << 2, 1 << 3, 1 << 4, 1 << 9


# ------------------------------------------------------------------ DBUS


def test_dbus_known_vector() -> None:
    # Sticks centred (1024), left switch up (1), right switch down (2): DJI's packing.
    frame = wheelleg.encode_dbus(switch_left="up", switch_right="down")
    assert frame == bytes([0x00, 0x04, 0x20, 0x00, 0x01, 0x68]) + bytes(12)
    s = wheelleg.parse_dbus(frame)
    assert (s["right_x"], s["right_y"], s["left_x"], s["left_y"]) == (0.0, 0.0, 0.0, 0.0)
    assert (s["switch_left"], s["switch_right"], s["dial"]) == ("up", "down", None)


def test_dbus_round_trip_every_field() -> None:
    state = {
        "right_x": 1.0,
        "right_y": -1.0,
        "left_x": 0.5,
        "left_y": -0.25,
        "switch_left": "middle",
        "switch_right": "up",
        "mouse_x": -5,
        "mouse_y": 300,
        "mouse_z": -1,
        "mouse_left": True,
        "mouse_right": False,
        "keys": W | SHIFT,
        "dial": 1.0,
    }
    frame = wheelleg.encode_dbus(state)
    assert len(frame) == 18
    back = wheelleg.parse_dbus(frame)
    for k, v in state.items():
        if isinstance(v, float):
            assert back[k] == pytest.approx(v, abs=0.5 / 660), k
        else:
            assert back[k] == v, k
    # left_y -0.25 is -165 counts: exact. Keywords override the dict.
    assert back["left_y"] == -0.25
    assert wheelleg.parse_dbus(wheelleg.encode_dbus(state, keys=F))["keys"] == F
    assert wheelleg.encode_dbus(back) == frame


def test_dbus_stick_rounds_to_the_nearest_count() -> None:
    s = wheelleg.parse_dbus(wheelleg.encode_dbus(right_y=0.1234))
    assert s["right_y"] == pytest.approx(round(0.1234 * 660) / 660, abs=1e-7)


@pytest.mark.parametrize(
    ("frame", "message"),
    [
        (bytes(17), "dbus frame must have 18 bytes, got 17"),
        (bytes(19), "got 19"),
        (b"", "got 0"),
        (bytes(18), "dbus ch0 = 0 is outside \\[364, 1684\\]"),
    ],
)
def test_dbus_malformed_frames_raise(frame: bytes, message: str) -> None:
    with pytest.raises(ValueError, match=message):
        wheelleg.parse_dbus(frame)


def test_dbus_malformed_fields_are_named() -> None:
    good = bytearray(wheelleg.encode_dbus(switch_left="middle", switch_right="middle"))
    bad = bytearray(good)
    bad[5] &= 0x0F  # both switches 0
    with pytest.raises(ValueError, match="dbus switch_right = 0 is outside"):
        wheelleg.parse_dbus(bytes(bad))
    bad = bytearray(good)
    bad[13] = 2
    with pytest.raises(ValueError, match="dbus mouse_right = 2"):
        wheelleg.parse_dbus(bytes(bad))
    bad = bytearray(good)
    bad[16] = 1
    with pytest.raises(ValueError, match="dbus dial = 1 is outside"):
        wheelleg.parse_dbus(bytes(bad))


def test_dbus_encoder_rejects_bad_values_by_name() -> None:
    with pytest.raises(ValueError, match="left_y = 1.01 is outside the encodable range"):
        wheelleg.encode_dbus(left_y=1.01)
    with pytest.raises(ValueError, match="right_x must be finite"):
        wheelleg.encode_dbus(right_x=math.nan)
    with pytest.raises(ValueError, match="switch_left = 'sideways'"):
        wheelleg.encode_dbus(switch_left="sideways")
    with pytest.raises(ValueError, match="mouse_x = 40000 is outside"):
        wheelleg.encode_dbus(mouse_x=40000)
    with pytest.raises(ValueError, match="keys = -1 is outside"):
        wheelleg.encode_dbus(keys=-1)
    with pytest.raises(ValueError, match="unknown DBUS field 'throttle'"):
        wheelleg.encode_dbus(throttle=1.0)


# ------------------------------------------------------------------ RemoteMapper


def frame(**fields: object) -> bytes:
    fields.setdefault("switch_right", "middle")
    return wheelleg.encode_dbus(fields)


def armed(**fields: object) -> tuple[wheelleg.RemoteMapper, wheelleg.Command]:
    m = wheelleg.RemoteMapper()
    m.update(wheelleg.encode_dbus(switch_right="down"), DT)
    return m, m.update(frame(**fields), DT)


def test_mapper_enables_after_arming_and_drives() -> None:
    m = wheelleg.RemoteMapper()
    assert (m.link, m.armed) == ("released", False)
    assert not m.update(frame(), DT).enable  # S2 left in middle at power-up
    assert not m.update(wheelleg.encode_dbus(switch_right="down"), DT).enable
    c = m.update(frame(right_y=1.0, right_x=1.0), DT)
    assert c.enable and c.turn_compensation and not c.jump
    assert c.speed_m_s == pytest.approx(1.5)
    assert c.yaw_rate_rad_s == pytest.approx(-3.0)  # stick right = turn right
    assert (m.link, m.armed) == ("online", True)
    _, c = armed(keys=A)
    assert c.yaw_rate_rad_s == pytest.approx(3.0)
    _, c = armed(right_y=0.04)
    assert c.speed_m_s == 0.0  # deadband


def test_mapper_leg_length_pitch_roll_and_jump() -> None:
    m, c = armed(left_y=1.0)
    assert c.leg_length_m == pytest.approx(0.18 + 0.2 * DT)
    for _ in range(2000):
        c = m.update(frame(left_y=1.0), DT)
    assert c.leg_length_m == pytest.approx(wheelleg.L0_MAX_M)
    for _ in range(500):
        c = m.update(frame(switch_left="middle", left_y=1.0, left_x=-1.0), DT)
    assert c.leg_length_m == pytest.approx(wheelleg.L0_MAX_M)  # held in posture mode
    assert c.pitch_rad == pytest.approx(0.25)
    assert c.roll_rad == pytest.approx(-0.15)
    assert m.update(frame(switch_left="up"), DT).jump
    assert not m.update(frame(switch_left="up"), DT).jump


def test_mapper_offline_policy() -> None:
    m, c = armed(right_y=1.0)
    assert c.speed_m_s == pytest.approx(1.5)
    for _ in range(250):
        c = m.update(None, DT)
    assert m.link == "holding"
    assert c.enable and c.speed_m_s == pytest.approx(0.75, abs=1e-4)
    for _ in range(750):
        c = m.update(None, DT)
    assert not c.enable and c.speed_m_s == 0.0
    assert (m.link, m.armed) == ("released", False)
    m.reset()
    assert m.link == "released"


def test_mapper_rejects_a_malformed_frame_and_keeps_its_state() -> None:
    m, c = armed(left_y=1.0)
    with pytest.raises(ValueError, match="dbus frame must have 18 bytes, got 3"):
        m.update(b"abc", DT)
    assert m.update(frame(), DT).leg_length_m == pytest.approx(c.leg_length_m)


# ------------------------------------------------------------------ CyberGear


def test_cybergear_zero_torque_known_vector() -> None:
    can_id, data = wheelleg.encode_motion(0x7F, 0.0)
    # type 1, torque 0 -> 0x8000, motor 0x7F; angle/speed 0 -> 0x8000, kp = kd = 0.
    assert can_id == 0x0180_007F
    assert data == bytes([0x80, 0x00, 0x80, 0x00, 0, 0, 0, 0])
    can_id, _ = wheelleg.encode_motion(1, 12.0)
    assert can_id == 0x01FF_FF01


def test_cybergear_motion_round_trip() -> None:
    can_id, data = wheelleg.encode_motion(3, -2.5, angle_rad=1.0, speed_rad_s=-4.0, kp_nm_per_rad=50.0, kd_nm_s_per_rad=1.5)
    d = wheelleg.decode_cybergear_command(can_id, data)
    assert (d["type"], d["motor_id"]) == ("motion", 3)
    assert d["torque_nm"] == pytest.approx(-2.5, abs=24 / 65535)
    assert d["angle_rad"] == pytest.approx(1.0, abs=8 * math.pi / 65535)
    assert d["speed_rad_s"] == pytest.approx(-4.0, abs=60 / 65535)
    assert d["kp_nm_per_rad"] == pytest.approx(50.0, abs=500 / 65535)
    assert d["kd_nm_s_per_rad"] == pytest.approx(1.5, abs=5 / 65535)


def test_cybergear_feedback_round_trip() -> None:
    can_id, data = wheelleg.encode_cybergear_feedback(2, 0xFD, -3.0, 12.0, 1.25, temperature_c=41.3, faults=0b100)
    assert can_id >> 24 == 2 and can_id & 0xFF == 0xFD and (can_id >> 8) & 0xFF == 2
    fb = wheelleg.decode_cybergear_feedback(can_id, data)
    assert (fb["motor_id"], fb["host_id"], fb["mode"], fb["faults"]) == (2, 0xFD, "run", 4)
    assert fb["angle_rad"] == pytest.approx(-3.0, abs=8 * math.pi / 65535)
    assert fb["speed_rad_s"] == pytest.approx(12.0, abs=60 / 65535)
    assert fb["torque_nm"] == pytest.approx(1.25, abs=24 / 65535)
    assert fb["temperature_c"] == pytest.approx(41.3, abs=1e-4)


def test_cybergear_errors_name_the_value() -> None:
    with pytest.raises(ValueError, match="torque_nm = 13 is outside the encodable range"):
        wheelleg.encode_motion(1, 13.0)
    with pytest.raises(ValueError, match="motor_id = 200 is outside"):
        wheelleg.encode_motion(200, 0.0)
    can_id, data = wheelleg.encode_cybergear_feedback(1, 0xFD, 0.0, 0.0, 0.0)
    with pytest.raises(ValueError, match="cybergear feedback frame must have 8 bytes, got 7"):
        wheelleg.decode_cybergear_feedback(can_id, data[:7])
    with pytest.raises(ValueError, match="cybergear feedback comm_type = 1"):
        wheelleg.decode_cybergear_feedback(*wheelleg.encode_motion(1, 0.0))
    with pytest.raises(ValueError, match="can_id = 536870912 is outside"):
        wheelleg.decode_cybergear_feedback(1 << 29, data)
    with pytest.raises(ValueError, match="cybergear mode = 3"):
        wheelleg.decode_cybergear_feedback(can_id | (3 << 22), data)
    with pytest.raises(ValueError, match="mode = 'off'"):
        wheelleg.encode_cybergear_feedback(1, 0xFD, 0.0, 0.0, 0.0, mode="off")


# ------------------------------------------------------------------ C620


def test_c620_currents_known_vector_and_round_trip() -> None:
    can_id, data = wheelleg.encode_c620_currents(1, [20.0, -20.0, 1.0, 0.0])
    assert can_id == 0x200
    assert data == bytes([0x40, 0x00, 0xC0, 0x00, 0x03, 0x33, 0x00, 0x00])
    can_id, data = wheelleg.encode_c620_currents(2, [0.0, 0.0, 0.0, -1.0])
    assert (can_id, data) == (0x1FF, bytes([0, 0, 0, 0, 0, 0, 0xFC, 0xCD]))
    d = wheelleg.decode_c620_currents(can_id, data)
    assert d["group"] == 2
    assert d["currents_a"] == pytest.approx([0.0, 0.0, 0.0, -819 / 819.2])


def test_c620_feedback_known_vector_and_round_trip() -> None:
    fb = wheelleg.decode_c620_feedback(0x202, bytes([0x10, 0x00, 0x03, 0xE8, 0xF9, 0x9A, 35, 0]))
    assert fb["esc_id"] == 2 and fb["temperature_c"] == 35
    assert fb["rotor_angle_rad"] == pytest.approx(math.pi, abs=1e-6)
    assert fb["rotor_speed_rad_s"] == pytest.approx(1000 * 2 * math.pi / 60, rel=1e-6)
    assert fb["current_a"] == pytest.approx(-1638 / 819.2, rel=1e-6)
    assert fb["output_speed_rad_s"] == pytest.approx(1000 * 2 * math.pi / 60 * 187 / 3591, rel=1e-6)
    assert fb["output_torque_nm"] == pytest.approx(0.3 * -1638 / 819.2, rel=1e-6)
    can_id, data = wheelleg.encode_c620_feedback(1, 1.0, -50.0, 3.0, temperature_c=40)
    assert can_id == 0x201
    back = wheelleg.decode_c620_feedback(can_id, data)
    assert back["rotor_angle_rad"] == pytest.approx(1.0, abs=math.pi / 8192)
    assert back["rotor_speed_rad_s"] == pytest.approx(-50.0, abs=math.pi / 60)
    assert back["current_a"] == pytest.approx(3.0, abs=1 / 819.2)
    assert back["temperature_c"] == 40


def test_c620_errors_name_the_value() -> None:
    with pytest.raises(ValueError, match="current_a\\[|current_a.* = 21 is outside|= 21 is outside"):
        wheelleg.encode_c620_currents(1, [21.0, 0.0, 0.0, 0.0])
    with pytest.raises(ValueError, match="currents_a must have 4 values, got 3"):
        wheelleg.encode_c620_currents(1, [0.0, 0.0, 0.0])
    with pytest.raises(ValueError, match="group = 3 is not 1"):
        wheelleg.encode_c620_currents(3, [0.0] * 4)
    with pytest.raises(ValueError, match="c620 feedback frame: CAN id 0x209"):
        wheelleg.decode_c620_feedback(0x209, bytes(8))
    with pytest.raises(ValueError, match="c620 angle_raw = 8192 is outside"):
        wheelleg.decode_c620_feedback(0x201, bytes([0x20, 0x00, 0, 0, 0, 0, 0, 0]))
    with pytest.raises(ValueError, match="esc_id = 0 is outside \\[1, 8\\]"):
        wheelleg.encode_c620_feedback(0, 0.0, 0.0, 0.0)
    with pytest.raises(ValueError, match="can_id = 2048 is outside"):
        wheelleg.decode_c620_feedback(0x800, bytes(8))


def test_wheel_odometer_counts_turns_through_lost_frames():
    """900 rad/s of rotor (47 rad/s at the wheel), every 3rd and 4th frame of 7 lost: the
    speed-aided count stays within a count of the truth; the plain ±π unwrap would not."""
    dt, speed = 0.002, 900.0
    odo = wheelleg.WheelOdometer()
    assert odo.update(None, dt) == 0.0
    rotor0 = 1.0
    odo.update(wheelleg.encode_c620_feedback(1, rotor0, speed, 0.0), dt)
    zero = odo.output_rad
    for k in range(1, 701):
        frame = wheelleg.encode_c620_feedback(1, math.fmod(rotor0 + speed * dt * k, 2 * math.pi), speed, 0.0)
        got = odo.update(None if k % 7 in (3, 4) else frame, dt)
    truth = speed * dt * 700 / (3591 / 187)
    assert got - zero == pytest.approx(truth, abs=2e-3)
    assert odo.rotor_turns == round((rotor0 + speed * dt * 700) / (2 * math.pi) - 0.5)


def test_wheel_odometer_rejects_a_bad_frame_and_keeps_its_count():
    odo = wheelleg.WheelOdometer()
    odo.update(wheelleg.encode_c620_feedback(1, 3.0, 0.0, 0.0), 0.002)
    before = odo.output_rad
    with pytest.raises(ValueError, match="angle"):
        odo.update((0x201, bytes([0xFF, 0xFF, 0, 0, 0, 0, 25, 0])), 0.002)  # angle 65535 > 8191
    assert odo.output_rad == before
    odo.reset()
    assert odo.output_rad == 0.0 and odo.rotor_turns == 0
