//! The CAN 2.0 frame shared by the motor codecs: an 11-bit standard or
//! 29-bit extended id, a length (DLC, 0..=8) and eight data bytes.
//!
//! Fields are public so firmware can fill a frame straight from its bxCAN
//! driver; a frame built that way may be invalid (`len` > 8, id too wide),
//! and every decoder checks [`CanFrame::validate`] first.

use super::FrameError;

/// Largest 11-bit standard id.
pub const MAX_STANDARD_ID: u16 = 0x7FF;
/// Largest 29-bit extended id.
pub const MAX_EXTENDED_ID: u32 = 0x1FFF_FFFF;

/// A CAN identifier.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum CanId {
    /// 11-bit standard id (valid: 0..=0x7FF).
    Standard(u16),
    /// 29-bit extended id (valid: 0..=0x1FFF_FFFF).
    Extended(u32),
}

impl CanId {
    /// The raw id value (without any "extended" flag bit).
    pub fn raw(&self) -> u32 {
        match *self {
            CanId::Standard(id) => u32::from(id),
            CanId::Extended(id) => id,
        }
    }

    /// `true` for a 29-bit extended id.
    pub fn is_extended(&self) -> bool {
        matches!(self, CanId::Extended(_))
    }

    /// `true` if the id fits its width (11 or 29 bits).
    pub fn is_valid(&self) -> bool {
        match *self {
            CanId::Standard(id) => id <= MAX_STANDARD_ID,
            CanId::Extended(id) => id <= MAX_EXTENDED_ID,
        }
    }
}

/// One CAN data frame (remote frames are not used by these protocols).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct CanFrame {
    /// The identifier.
    pub id: CanId,
    /// Data length code, 0..=8.
    pub len: u8,
    /// Data bytes; only the first `len` are meaningful, the rest are zero in
    /// frames built by this crate.
    pub data: [u8; 8],
}

impl CanFrame {
    /// A frame with `id` and a copy of `payload` (at most 8 bytes).
    pub fn new(id: CanId, payload: &[u8]) -> Result<Self, FrameError> {
        if !id.is_valid() {
            return Err(FrameError::Id { frame: "can", id: id.raw() });
        }
        let mut data = [0u8; 8];
        let dst = data.get_mut(..payload.len()).ok_or(FrameError::Length {
            frame: "can",
            expected: 8,
            got: payload.len(),
        })?;
        dst.copy_from_slice(payload);
        // payload.len() <= 8 here.
        Ok(CanFrame { id, len: payload.len() as u8, data })
    }

    /// A full 8-byte frame; `id` must be valid (checked).
    pub fn with_data(id: CanId, data: [u8; 8]) -> Result<Self, FrameError> {
        if !id.is_valid() {
            return Err(FrameError::Id { frame: "can", id: id.raw() });
        }
        Ok(CanFrame { id, len: 8, data })
    }

    /// The meaningful bytes, `data[..len]` (all 8 if `len` > 8).
    pub fn payload(&self) -> &[u8] {
        self.data.get(..usize::from(self.len)).unwrap_or(&self.data)
    }

    /// `Ok(())` if the id fits its width and `len` <= 8.
    pub fn validate(&self, frame: &'static str) -> Result<(), FrameError> {
        if !self.id.is_valid() {
            return Err(FrameError::Id { frame, id: self.id.raw() });
        }
        if self.len > 8 {
            return Err(FrameError::Length { frame, expected: 8, got: usize::from(self.len) });
        }
        Ok(())
    }

    /// The 8 data bytes, if the frame is valid and has exactly 8 of them.
    pub(crate) fn data8(&self, frame: &'static str) -> Result<[u8; 8], FrameError> {
        self.validate(frame)?;
        if self.len != 8 {
            return Err(FrameError::Length { frame, expected: 8, got: usize::from(self.len) });
        }
        Ok(self.data)
    }
}

#[cfg(test)]
#[allow(clippy::unwrap_used, clippy::expect_used, clippy::indexing_slicing, clippy::panic, clippy::float_cmp)]
mod tests {
    use super::*;

    #[test]
    fn new_copies_payload_and_checks_length() {
        let f = CanFrame::new(CanId::Standard(0x200), &[1, 2, 3]).unwrap();
        assert_eq!(f.len, 3);
        assert_eq!(f.payload(), &[1, 2, 3]);
        assert_eq!(f.data, [1, 2, 3, 0, 0, 0, 0, 0]);
        assert!(matches!(CanFrame::new(CanId::Standard(0x200), &[0; 9]), Err(FrameError::Length { got: 9, .. })));
    }

    #[test]
    fn ids_are_range_checked() {
        assert!(CanId::Standard(0x7FF).is_valid());
        assert!(!CanId::Standard(0x800).is_valid());
        assert!(CanId::Extended(0x1FFF_FFFF).is_valid());
        assert!(!CanId::Extended(0x2000_0000).is_valid());
        assert!(CanFrame::new(CanId::Extended(0x2000_0000), &[]).is_err());
        let bad = CanFrame { id: CanId::Standard(0x201), len: 9, data: [0; 8] };
        assert!(bad.validate("t").is_err());
        assert_eq!(bad.payload().len(), 8);
    }
}
