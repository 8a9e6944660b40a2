//! DJI DT7 transmitter / DR16 receiver "DBUS" frame (UART, 100 kbit/s, 8E1,
//! inverted signal; the development board C inverts it in hardware). One
//! 18-byte frame every 14 ms, delimited by line idle (the firmware's DMA +
//! idle-line interrupt hands over exactly the received bytes).
//!
//! Layout (DJI DR16 manual; `RoboMaster/Development-Board-C-Examples`,
//! `17.chassis_task/application/remote_control.{c,h}`, `sbus_to_rc`): bytes
//! 0..=5 are one little-endian 48-bit word,
//!
//! | bits   | field                                          |
//! |--------|------------------------------------------------|
//! | 0..11  | ch0: right stick horizontal, 364..=1684, centre 1024 |
//! | 11..22 | ch1: right stick vertical                      |
//! | 22..33 | ch2: left stick horizontal                     |
//! | 33..44 | ch3: left stick vertical                       |
//! | 44..46 | right switch S2: 1 up, 3 middle, 2 down        |
//! | 46..48 | left switch S1                                 |
//!
//! then bytes 6–7, 8–9, 10–11 mouse x, y, z (i16 LE), 12 left button, 13
//! right button (0/1), 14–15 keyboard bit-field (u16 LE, bit 0 W … see
//! [`keys`]), 16–17 the left dial on newer transmitter firmware (same
//! encoding as a stick) or 0 on receivers that do not send it. (DJI's C-board
//! example comments `s[0]` as the left switch although it reads bits 44..46;
//! DJI's 2017 RoboMaster code and the DR16 manual put the left switch S1 in
//! bits 46..48, as here.)
//!
//! A frame with a stick outside 364..=1684, a switch value 0, a mouse button
//! other than 0/1, or a dial that is neither 0 nor 364..=1684 is rejected:
//! [`RemoteReceiver`] counts it and keeps the last good state.

use super::{check_field, check_range, FrameError};

/// Bytes in a DBUS frame.
pub const FRAME_LEN: usize = 18;
/// Smallest raw stick value.
pub const STICK_MIN_RAW: u16 = 364;
/// Raw stick value at rest.
pub const STICK_CENTRE_RAW: u16 = 1024;
/// Largest raw stick value.
pub const STICK_MAX_RAW: u16 = 1684;
/// Raw counts from centre to full deflection (660).
pub const STICK_SPAN_RAW: f32 = (STICK_MAX_RAW - STICK_CENTRE_RAW) as f32;

/// Keyboard bit masks of [`RemoteState::keys`] (DJI `KEY_PRESSED_OFFSET_*`).
pub mod keys {
    /// W.
    pub const W: u16 = 1 << 0;
    /// S.
    pub const S: u16 = 1 << 1;
    /// A.
    pub const A: u16 = 1 << 2;
    /// D.
    pub const D: u16 = 1 << 3;
    /// Shift.
    pub const SHIFT: u16 = 1 << 4;
    /// Ctrl.
    pub const CTRL: u16 = 1 << 5;
    /// Q.
    pub const Q: u16 = 1 << 6;
    /// E.
    pub const E: u16 = 1 << 7;
    /// R.
    pub const R: u16 = 1 << 8;
    /// F.
    pub const F: u16 = 1 << 9;
    /// G.
    pub const G: u16 = 1 << 10;
    /// Z.
    pub const Z: u16 = 1 << 11;
    /// X.
    pub const X: u16 = 1 << 12;
    /// C.
    pub const C: u16 = 1 << 13;
    /// V.
    pub const V: u16 = 1 << 14;
    /// B.
    pub const B: u16 = 1 << 15;
}

/// A three-position switch.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
#[repr(u8)]
pub enum Switch {
    /// Raw 1.
    Up = 1,
    /// Raw 3.
    Middle = 3,
    /// Raw 2.
    Down = 2,
}

impl Switch {
    /// The switch for a raw 2-bit value (0 is not a position).
    pub fn from_raw(raw: u8) -> Option<Self> {
        match raw {
            1 => Some(Switch::Up),
            3 => Some(Switch::Middle),
            2 => Some(Switch::Down),
            _ => None,
        }
    }

    /// Short name for logs.
    pub fn name(&self) -> &'static str {
        match self {
            Switch::Up => "up",
            Switch::Middle => "middle",
            Switch::Down => "down",
        }
    }
}

/// Everything one DBUS frame says. Sticks are normalised to [−1, 1]
/// (`(raw − 1024) / 660`): x positive to the right, y positive away from
/// the operator (stick pushed up).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RemoteState {
    /// Right stick horizontal (ch0), [−1, 1].
    pub right_x: f32,
    /// Right stick vertical (ch1), [−1, 1].
    pub right_y: f32,
    /// Left stick horizontal (ch2), [−1, 1].
    pub left_x: f32,
    /// Left stick vertical (ch3), [−1, 1].
    pub left_y: f32,
    /// Left switch S1.
    pub switch_left: Switch,
    /// Right switch S2.
    pub switch_right: Switch,
    /// Mouse speed x (counts per frame, negative left).
    pub mouse_x: i16,
    /// Mouse speed y.
    pub mouse_y: i16,
    /// Mouse wheel.
    pub mouse_z: i16,
    /// Left mouse button pressed.
    pub mouse_left: bool,
    /// Right mouse button pressed.
    pub mouse_right: bool,
    /// Keyboard bit-field, see [`keys`].
    pub keys: u16,
    /// Left dial, [−1, 1], if the transmitter sends it.
    pub dial: Option<f32>,
}

impl RemoteState {
    /// Sticks centred, both switches down (the safe position: DJI's firmware
    /// treats "down" as "off"), no mouse, no keys, no dial.
    pub const NEUTRAL: RemoteState = RemoteState {
        right_x: 0.0,
        right_y: 0.0,
        left_x: 0.0,
        left_y: 0.0,
        switch_left: Switch::Down,
        switch_right: Switch::Down,
        mouse_x: 0,
        mouse_y: 0,
        mouse_z: 0,
        mouse_left: false,
        mouse_right: false,
        keys: 0,
        dial: None,
    };

    /// `true` if every bit of `mask` (see [`keys`]) is pressed.
    pub fn key_pressed(&self, mask: u16) -> bool {
        self.keys & mask == mask
    }
}

fn stick(field: &'static str, raw: u16) -> Result<f32, FrameError> {
    check_field(field, i32::from(raw), i32::from(STICK_MIN_RAW), i32::from(STICK_MAX_RAW))?;
    Ok((f32::from(raw) - f32::from(STICK_CENTRE_RAW)) / STICK_SPAN_RAW)
}

fn switch(field: &'static str, raw: u8) -> Result<Switch, FrameError> {
    Switch::from_raw(raw).ok_or(FrameError::FieldOutOfRange { field, value: i32::from(raw), min: 1, max: 3 })
}

fn button(field: &'static str, raw: u8) -> Result<bool, FrameError> {
    check_field(field, i32::from(raw), 0, 1)?;
    Ok(raw == 1)
}

fn stick_raw(name: &'static str, v: f32) -> Result<u64, FrameError> {
    let v = check_range(name, v, -1.0, 1.0)?;
    // |v| <= 1 -> raw in 364..=1684.
    Ok((libm::roundf(v * STICK_SPAN_RAW) + f32::from(STICK_CENTRE_RAW)) as u64)
}

/// Parses one frame; `bytes` must be exactly [`FRAME_LEN`] long.
pub fn parse_dbus(bytes: &[u8]) -> Result<RemoteState, FrameError> {
    let frame: &[u8; FRAME_LEN] = bytes.try_into().map_err(|_| FrameError::Length {
        frame: "dbus",
        expected: FRAME_LEN as u8,
        got: bytes.len(),
    })?;
    let [b0, b1, b2, b3, b4, b5, mx0, mx1, my0, my1, mz0, mz1, press_l, press_r, k0, k1, d0, d1] = *frame;
    let word = u64::from_le_bytes([b0, b1, b2, b3, b4, b5, 0, 0]);
    let ch = |i: u32| ((word >> (11 * i)) & 0x7FF) as u16;
    let dial_raw = u16::from_le_bytes([d0, d1]);
    let dial = if dial_raw == 0 { None } else { Some(stick("dbus dial", dial_raw)?) };
    Ok(RemoteState {
        right_x: stick("dbus ch0", ch(0))?,
        right_y: stick("dbus ch1", ch(1))?,
        left_x: stick("dbus ch2", ch(2))?,
        left_y: stick("dbus ch3", ch(3))?,
        switch_right: switch("dbus switch_right", ((word >> 44) & 0b11) as u8)?,
        switch_left: switch("dbus switch_left", ((word >> 46) & 0b11) as u8)?,
        mouse_x: i16::from_le_bytes([mx0, mx1]),
        mouse_y: i16::from_le_bytes([my0, my1]),
        mouse_z: i16::from_le_bytes([mz0, mz1]),
        mouse_left: button("dbus mouse_left", press_l)?,
        mouse_right: button("dbus mouse_right", press_r)?,
        keys: u16::from_le_bytes([k0, k1]),
        dial,
    })
}

/// Encodes a state as the receiver would send it (for the SIL). Sticks and
/// the dial must be finite and in [−1, 1] (rounded to the nearest count).
pub fn encode_dbus(state: &RemoteState) -> Result<[u8; FRAME_LEN], FrameError> {
    let word = stick_raw("right_x", state.right_x)?
        | stick_raw("right_y", state.right_y)? << 11
        | stick_raw("left_x", state.left_x)? << 22
        | stick_raw("left_y", state.left_y)? << 33
        | u64::from(state.switch_right as u8) << 44
        | u64::from(state.switch_left as u8) << 46;
    let [b0, b1, b2, b3, b4, b5, _, _] = word.to_le_bytes();
    let [mx0, mx1] = state.mouse_x.to_le_bytes();
    let [my0, my1] = state.mouse_y.to_le_bytes();
    let [mz0, mz1] = state.mouse_z.to_le_bytes();
    let [k0, k1] = state.keys.to_le_bytes();
    let dial_raw = match state.dial {
        Some(v) => stick_raw("dial", v)? as u16,
        None => 0,
    };
    let [d0, d1] = dial_raw.to_le_bytes();
    Ok([
        b0,
        b1,
        b2,
        b3,
        b4,
        b5,
        mx0,
        mx1,
        my0,
        my1,
        mz0,
        mz1,
        u8::from(state.mouse_left),
        u8::from(state.mouse_right),
        k0,
        k1,
        d0,
        d1,
    ])
}

/// Feeds DBUS frames through the parser, counting good and bad ones and
/// keeping the last good state. A bad frame never replaces the last good
/// state. Counters saturate at `u32::MAX`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RemoteReceiver {
    last_good: Option<RemoteState>,
    good_frames: u32,
    bad_frames: u32,
    consecutive_bad: u32,
    last_error: Option<FrameError>,
}

impl Default for RemoteReceiver {
    fn default() -> Self {
        Self::new()
    }
}

impl RemoteReceiver {
    /// No frame seen yet.
    pub const fn new() -> Self {
        RemoteReceiver { last_good: None, good_frames: 0, bad_frames: 0, consecutive_bad: 0, last_error: None }
    }

    /// Parses one received frame. On success the state becomes the last
    /// good one (mark the remote seen in the device monitor only then).
    pub fn feed(&mut self, bytes: &[u8]) -> Result<RemoteState, FrameError> {
        match parse_dbus(bytes) {
            Ok(state) => {
                self.good_frames = self.good_frames.saturating_add(1);
                self.consecutive_bad = 0;
                self.last_good = Some(state);
                Ok(state)
            }
            Err(e) => {
                self.bad_frames = self.bad_frames.saturating_add(1);
                self.consecutive_bad = self.consecutive_bad.saturating_add(1);
                self.last_error = Some(e);
                Err(e)
            }
        }
    }

    /// The last frame that parsed, if any.
    pub fn last_good(&self) -> Option<RemoteState> {
        self.last_good
    }

    /// Frames accepted so far.
    pub fn good_frames(&self) -> u32 {
        self.good_frames
    }

    /// Frames rejected so far.
    pub fn bad_frames(&self) -> u32 {
        self.bad_frames
    }

    /// Frames rejected since the last good one (a receiver out of sync shows
    /// here; the firmware may restart its UART DMA when this grows).
    pub fn consecutive_bad_frames(&self) -> u32 {
        self.consecutive_bad
    }

    /// Why the most recent bad frame was rejected.
    pub fn last_error(&self) -> Option<FrameError> {
        self.last_error
    }

    /// Forgets the last good state (e.g. when the monitor reports the remote
    /// offline); counters are kept.
    pub fn clear_state(&mut self) {
        self.last_good = None;
    }
}

#[cfg(test)]
#[allow(clippy::unwrap_used, clippy::expect_used, clippy::indexing_slicing, clippy::panic, clippy::float_cmp)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    /// Reference packer written independently of `encode_dbus`, straight
    /// from DJI's `sbus_to_rc` shifts.
    fn pack(ch: [u16; 4], s_left: u8, s_right: u8) -> [u8; 6] {
        let mut b = [0u8; 6];
        b[0] = (ch[0] & 0xFF) as u8;
        b[1] = ((ch[0] >> 8) | (ch[1] << 3)) as u8;
        b[2] = ((ch[1] >> 5) | (ch[2] << 6)) as u8;
        b[3] = (ch[2] >> 2) as u8;
        b[4] = ((ch[2] >> 10) | (ch[3] << 1)) as u8;
        b[5] = ((ch[3] >> 7) as u8) | (s_right << 4) | (s_left << 6);
        b
    }

    fn frame(ch: [u16; 4], s_left: u8, s_right: u8) -> [u8; 18] {
        let mut f = [0u8; 18];
        f[..6].copy_from_slice(&pack(ch, s_left, s_right));
        f
    }

    #[test]
    fn centred_frame_vector() {
        // All sticks at 1024, left switch up (1), right switch down (2).
        let f = frame([1024; 4], 1, 2);
        assert_eq!(&f[..6], &[0x00, 0x04, 0x20, 0x00, 0x01, 0x68]);
        let s = parse_dbus(&f).unwrap();
        assert_eq!((s.right_x, s.right_y, s.left_x, s.left_y), (0.0, 0.0, 0.0, 0.0));
        assert_eq!((s.switch_left, s.switch_right), (Switch::Up, Switch::Down));
        assert_eq!(s.dial, None);
        assert_eq!(encode_dbus(&s).unwrap(), f);
    }

    #[test]
    fn each_field_lands_where_dji_reads_it() {
        let mut f = frame([1684, 364, 1354, 694], 3, 1);
        f[6..8].copy_from_slice(&(-5i16).to_le_bytes());
        f[8..10].copy_from_slice(&300i16.to_le_bytes());
        f[10..12].copy_from_slice(&(-1i16).to_le_bytes());
        f[12] = 1;
        f[13] = 0;
        f[14..16].copy_from_slice(&(keys::W | keys::SHIFT).to_le_bytes());
        f[16..18].copy_from_slice(&1684u16.to_le_bytes());
        let s = parse_dbus(&f).unwrap();
        assert_eq!(s.right_x, 1.0);
        assert_eq!(s.right_y, -1.0);
        assert_eq!(s.left_x, 0.5);
        assert_eq!(s.left_y, -0.5);
        assert_eq!((s.switch_left, s.switch_right), (Switch::Middle, Switch::Up));
        assert_eq!((s.mouse_x, s.mouse_y, s.mouse_z), (-5, 300, -1));
        assert!(s.mouse_left && !s.mouse_right);
        assert!(s.key_pressed(keys::W) && s.key_pressed(keys::SHIFT) && !s.key_pressed(keys::S));
        assert_eq!(s.dial, Some(1.0));
        assert_eq!(encode_dbus(&s).unwrap(), f);
    }

    #[test]
    fn malformed_frames_are_rejected_by_field() {
        let good = frame([1024; 4], 3, 3);
        assert!(parse_dbus(&good).is_ok());
        assert_eq!(parse_dbus(&good[..17]), Err(FrameError::Length { frame: "dbus", expected: 18, got: 17 }));
        assert!(matches!(parse_dbus(&[0u8; 19]), Err(FrameError::Length { got: 19, .. })));
        assert!(matches!(parse_dbus(&[]), Err(FrameError::Length { got: 0, .. })));
        let bad = frame([1024, 1685, 1024, 1024], 3, 3);
        assert_eq!(
            parse_dbus(&bad),
            Err(FrameError::FieldOutOfRange { field: "dbus ch1", value: 1685, min: 364, max: 1684 })
        );
        assert!(parse_dbus(&frame([1024, 1024, 363, 1024], 3, 3)).is_err());
        assert!(matches!(
            parse_dbus(&frame([1024; 4], 0, 3)),
            Err(FrameError::FieldOutOfRange { field: "dbus switch_left", value: 0, .. })
        ));
        assert!(parse_dbus(&frame([1024; 4], 3, 0)).is_err());
        let mut f = good;
        f[13] = 2;
        assert!(matches!(parse_dbus(&f), Err(FrameError::FieldOutOfRange { field: "dbus mouse_right", .. })));
        let mut f = good;
        f[16] = 1; // dial raw 1: neither absent nor a stick value
        assert!(matches!(parse_dbus(&f), Err(FrameError::FieldOutOfRange { field: "dbus dial", .. })));
        assert!(parse_dbus(&[0u8; 18]).is_err());
        assert!(parse_dbus(&[0xFF; 18]).is_err());
    }

    #[test]
    fn encoder_rejects_bad_sticks() {
        let s = RemoteState { left_y: 1.01, ..RemoteState::NEUTRAL };
        assert!(matches!(encode_dbus(&s), Err(FrameError::OutOfRange { name: "left_y", .. })));
        let s = RemoteState { right_x: f32::NAN, ..RemoteState::NEUTRAL };
        assert!(matches!(encode_dbus(&s), Err(FrameError::NonFinite { name: "right_x", .. })));
        let s = RemoteState { dial: Some(-2.0), ..RemoteState::NEUTRAL };
        assert!(matches!(encode_dbus(&s), Err(FrameError::OutOfRange { name: "dial", .. })));
    }

    #[test]
    fn receiver_counts_and_keeps_last_good() {
        let mut rx = RemoteReceiver::new();
        assert_eq!(rx.last_good(), None);
        let s = RemoteState { right_y: 0.5, switch_left: Switch::Middle, ..RemoteState::NEUTRAL };
        let f = encode_dbus(&s).unwrap();
        assert_eq!(rx.feed(&f).unwrap(), s);
        let mut bad = f;
        bad[5] &= 0x0F; // both switches 0
        assert!(rx.feed(&bad).is_err());
        assert!(rx.feed(&f[..10]).is_err());
        assert_eq!(rx.last_good(), Some(s));
        assert_eq!((rx.good_frames(), rx.bad_frames(), rx.consecutive_bad_frames()), (1, 2, 2));
        assert!(matches!(rx.last_error(), Some(FrameError::Length { got: 10, .. })));
        rx.feed(&f).unwrap();
        assert_eq!(rx.consecutive_bad_frames(), 0);
        rx.clear_state();
        assert_eq!(rx.last_good(), None);
        assert_eq!(rx.good_frames(), 2);
    }

    fn switch_strategy() -> impl Strategy<Value = Switch> {
        prop_oneof![Just(Switch::Up), Just(Switch::Middle), Just(Switch::Down)]
    }

    fn state_strategy() -> impl Strategy<Value = RemoteState> {
        (
            proptest::array::uniform4(-1.0f32..=1.0),
            switch_strategy(),
            switch_strategy(),
            any::<(i16, i16, i16)>(),
            any::<(bool, bool)>(),
            any::<u16>(),
            proptest::option::of(-1.0f32..=1.0),
        )
            .prop_map(|(st, sl, sr, (mx, my, mz), (ml, mr), keys, dial)| RemoteState {
                right_x: st[0],
                right_y: st[1],
                left_x: st[2],
                left_y: st[3],
                switch_left: sl,
                switch_right: sr,
                mouse_x: mx,
                mouse_y: my,
                mouse_z: mz,
                mouse_left: ml,
                mouse_right: mr,
                keys,
                dial,
            })
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(4096))]

        #[test]
        fn state_round_trips_within_half_a_count(s in state_strategy()) {
            let f = encode_dbus(&s).unwrap();
            let d = parse_dbus(&f).unwrap();
            let tol = 0.5 / STICK_SPAN_RAW + 1e-6;
            prop_assert!((d.right_x - s.right_x).abs() <= tol);
            prop_assert!((d.right_y - s.right_y).abs() <= tol);
            prop_assert!((d.left_x - s.left_x).abs() <= tol);
            prop_assert!((d.left_y - s.left_y).abs() <= tol);
            prop_assert_eq!((d.switch_left, d.switch_right), (s.switch_left, s.switch_right));
            prop_assert_eq!((d.mouse_x, d.mouse_y, d.mouse_z, d.mouse_left, d.mouse_right, d.keys),
                            (s.mouse_x, s.mouse_y, s.mouse_z, s.mouse_left, s.mouse_right, s.keys));
            prop_assert_eq!(d.dial.is_some(), s.dial.is_some());
            prop_assert_eq!(encode_dbus(&d).unwrap(), f);
        }

        #[test]
        fn valid_raw_frames_parse_and_reencode_bit_exact(
            ch in proptest::array::uniform4(364u16..=1684),
            sl in prop_oneof![Just(1u8), Just(2), Just(3)],
            sr in prop_oneof![Just(1u8), Just(2), Just(3)],
            mouse in any::<[u8; 6]>(), l in 0u8..=1, r in 0u8..=1, k in any::<[u8; 2]>(),
            dial in prop_oneof![Just(0u16), 364u16..=1684],
        ) {
            let mut f = frame(ch, sl, sr);
            f[6..12].copy_from_slice(&mouse);
            f[12] = l;
            f[13] = r;
            f[14..16].copy_from_slice(&k);
            f[16..18].copy_from_slice(&dial.to_le_bytes());
            let s = parse_dbus(&f).unwrap();
            prop_assert_eq!(encode_dbus(&s).unwrap(), f);
        }
    }
}
