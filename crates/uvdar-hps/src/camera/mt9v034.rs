// SPDX-License-Identifier: MIT OR Apache-2.0
//! The MT9V034 image sensor's registers used by the daemon, over any [`I2cBus`].
//!
//! Register facts, from the onsemi MT9V034 data sheet (Rev. G, register table) and in
//! agreement with Linux's `drivers/media/i2c/mt9v032.c` (which drives the MT9V034 too):
//! - 0x00 chip version, 0x1324 for the MT9V034 (read-only);
//! - 0x0B coarse shutter width total, context A: the exposure in rows (reset 480);
//! - 0x0D read mode, context A: bit 4 row flip, bit 5 column flip, bits 8–9 reserved
//!   (kept as read);
//! - 0xAF AEC/AGC enable: bit 0 AEC, bit 1 AGC for context A (bits 8/9 are context B).
//!
//! Registers are 16 bits wide and big-endian on the wire: a write is `[reg, hi, lo]`, a read is
//! the write `[reg]` followed by a 2-byte read in one combined transfer.

use super::{I2cBus, I2cError, I2cMsg};

/// 7-bit bus address with S_CTRL_ADR[1:0] = 0 (0x90 as an 8-bit write address).
pub const DEFAULT_ADDRESS: u8 = 0x48;
/// Chip version register.
pub const REG_CHIP_VERSION: u8 = 0x00;
/// The MT9V034's chip version.
pub const CHIP_VERSION: u16 = 0x1324;
/// Coarse shutter width total, context A (rows).
pub const REG_SHUTTER_WIDTH: u8 = 0x0B;
/// Read mode, context A.
pub const REG_READ_MODE: u8 = 0x0D;
/// AEC/AGC enable.
pub const REG_AEC_AGC: u8 = 0xAF;
/// Read mode: row flip (the image upside down, `v`).
pub const READ_MODE_ROW_FLIP: u16 = 1 << 4;
/// Read mode: column flip (the image mirrored, `h`).
pub const READ_MODE_COLUMN_FLIP: u16 = 1 << 5;
/// AEC enable, context A.
pub const AEC_ENABLE_A: u16 = 1 << 0;
/// Exposure range accepted by `camera exposure` (rows); the CLI's contract.
pub const EXPOSURE_RANGE: std::ops::RangeInclusive<u16> = 1..=32765;

/// Errors of the camera driver.
#[derive(Debug, thiserror::Error)]
pub enum CameraError {
    /// The bus failed.
    #[error(transparent)]
    Bus(#[from] I2cError),
    /// The chip at the address is not an MT9V034.
    #[error("camera chip version {found:#06x} is not the mt9v034's {expected:#06x}")]
    WrongChip {
        /// What register 0x00 holds.
        found: u16,
        /// 0x1324.
        expected: u16,
    },
    /// An exposure outside 1–32765 rows.
    #[error("exposure {rows} rows is outside 1-32765")]
    ExposureRange {
        /// The refused value.
        rows: i64,
    },
    /// An unknown flip mode.
    #[error("flip mode {mode:?} is not one of none, h, v, hv")]
    BadFlip {
        /// The refused value.
        mode: String,
    },
}

/// Image flip (read mode bits 4 and 5).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Flip {
    /// As the sensor reads out.
    None,
    /// Mirrored left to right (column flip).
    H,
    /// Upside down (row flip).
    V,
    /// Both (a 180° rotation).
    Hv,
}

impl Flip {
    /// The CLI's name.
    pub fn name(self) -> &'static str {
        match self {
            Flip::None => "none",
            Flip::H => "h",
            Flip::V => "v",
            Flip::Hv => "hv",
        }
    }

    /// Parse a CLI name.
    pub fn parse(s: &str) -> Result<Self, CameraError> {
        match s {
            "none" => Ok(Flip::None),
            "h" => Ok(Flip::H),
            "v" => Ok(Flip::V),
            "hv" => Ok(Flip::Hv),
            _ => Err(CameraError::BadFlip { mode: s.to_owned() }),
        }
    }

    /// Decode from a read-mode register value.
    pub fn from_read_mode(v: u16) -> Self {
        match (v & READ_MODE_COLUMN_FLIP != 0, v & READ_MODE_ROW_FLIP != 0) {
            (false, false) => Flip::None,
            (true, false) => Flip::H,
            (false, true) => Flip::V,
            (true, true) => Flip::Hv,
        }
    }

    /// `read_mode` with this flip's two bits set and every other bit kept.
    pub fn apply(self, read_mode: u16) -> u16 {
        let bits = match self {
            Flip::None => 0,
            Flip::H => READ_MODE_COLUMN_FLIP,
            Flip::V => READ_MODE_ROW_FLIP,
            Flip::Hv => READ_MODE_ROW_FLIP | READ_MODE_COLUMN_FLIP,
        };
        (read_mode & !(READ_MODE_ROW_FLIP | READ_MODE_COLUMN_FLIP)) | bits
    }
}

/// Encode a register write: `[reg, hi, lo]`.
pub fn encode_write(reg: u8, value: u16) -> [u8; 3] {
    let [hi, lo] = value.to_be_bytes();
    [reg, hi, lo]
}

/// Decode a register read's two bytes.
pub fn decode_value(bytes: [u8; 2]) -> u16 {
    u16::from_be_bytes(bytes)
}

/// Check an exposure value (wide, so that any JSON integer gets this message).
pub fn check_exposure(rows: i64) -> Result<u16, CameraError> {
    u16::try_from(rows)
        .ok()
        .filter(|r| EXPOSURE_RANGE.contains(r))
        .ok_or(CameraError::ExposureRange { rows })
}

/// The sensor at an address on a bus.
#[derive(Debug)]
pub struct Mt9v034 {
    bus: Box<dyn I2cBus>,
    addr: u8,
}

impl Mt9v034 {
    /// The sensor at `addr`; nothing is sent yet (see [`Mt9v034::check_chip`]).
    pub fn new(bus: Box<dyn I2cBus>, addr: u8) -> Self {
        Self { bus, addr }
    }

    /// Read a register.
    pub fn read(&mut self, reg: u8) -> Result<u16, CameraError> {
        let mut b = [0u8; 2];
        self.bus.transfer(
            self.addr,
            &mut [I2cMsg::Write(&[reg]), I2cMsg::Read(&mut b)],
        )?;
        Ok(decode_value(b))
    }

    /// Write a register.
    pub fn write(&mut self, reg: u8, value: u16) -> Result<(), CameraError> {
        let w = encode_write(reg, value);
        self.bus.transfer(self.addr, &mut [I2cMsg::Write(&w)])?;
        Ok(())
    }

    /// Read the chip version and refuse anything but the MT9V034.
    pub fn check_chip(&mut self) -> Result<u16, CameraError> {
        match self.read(REG_CHIP_VERSION)? {
            CHIP_VERSION => Ok(CHIP_VERSION),
            found => Err(CameraError::WrongChip {
                found,
                expected: CHIP_VERSION,
            }),
        }
    }

    /// Exposure (rows, context A).
    pub fn exposure(&mut self) -> Result<u16, CameraError> {
        self.read(REG_SHUTTER_WIDTH)
    }

    /// Set the exposure; takes effect when AEC is off (AEC drives the shutter itself).
    pub fn set_exposure(&mut self, rows: i64) -> Result<u16, CameraError> {
        let rows = check_exposure(rows)?;
        self.write(REG_SHUTTER_WIDTH, rows)?;
        Ok(rows)
    }

    /// Whether AEC (context A) is on.
    pub fn aec(&mut self) -> Result<bool, CameraError> {
        Ok(self.read(REG_AEC_AGC)? & AEC_ENABLE_A != 0)
    }

    /// Switch AEC (context A), keeping AGC and context B as they are.
    pub fn set_aec(&mut self, on: bool) -> Result<bool, CameraError> {
        let v = self.read(REG_AEC_AGC)?;
        let v = if on {
            v | AEC_ENABLE_A
        } else {
            v & !AEC_ENABLE_A
        };
        self.write(REG_AEC_AGC, v)?;
        Ok(on)
    }

    /// The flip (context A).
    pub fn flip(&mut self) -> Result<Flip, CameraError> {
        Ok(Flip::from_read_mode(self.read(REG_READ_MODE)?))
    }

    /// Set the flip, keeping binning and the reserved bits.
    pub fn set_flip(&mut self, flip: Flip) -> Result<Flip, CameraError> {
        let v = self.read(REG_READ_MODE)?;
        self.write(REG_READ_MODE, flip.apply(v))?;
        Ok(flip)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::sync::{Arc, Mutex};

    /// A bus recording every transfer and answering reads from a register array.
    #[derive(Debug, Default, Clone)]
    struct FakeBus {
        regs: Arc<Mutex<Vec<u16>>>,
        log: Arc<Mutex<Vec<Vec<u8>>>>,
    }

    impl I2cBus for FakeBus {
        fn transfer(&mut self, addr: u8, msgs: &mut [I2cMsg<'_>]) -> Result<(), I2cError> {
            assert_eq!(addr, DEFAULT_ADDRESS);
            let mut regs = self.regs.lock().unwrap();
            let mut ptr = 0usize;
            for m in msgs.iter_mut() {
                match m {
                    I2cMsg::Write(d) => {
                        self.log.lock().unwrap().push(d.to_vec());
                        ptr = usize::from(d[0]);
                        if d.len() == 3 {
                            regs[ptr] = u16::from_be_bytes([d[1], d[2]]);
                        }
                    }
                    I2cMsg::Read(b) => b.copy_from_slice(&regs[ptr].to_be_bytes()),
                }
            }
            Ok(())
        }
    }

    fn sensor(init: &[(u8, u16)]) -> (Mt9v034, FakeBus) {
        let bus = FakeBus::default();
        bus.regs.lock().unwrap().resize(256, 0);
        for &(r, v) in init {
            bus.regs.lock().unwrap()[usize::from(r)] = v;
        }
        (Mt9v034::new(Box::new(bus.clone()), DEFAULT_ADDRESS), bus)
    }

    #[test]
    fn encoding_is_big_endian() {
        assert_eq!(encode_write(0x0B, 0x01E0), [0x0B, 0x01, 0xE0]);
        assert_eq!(decode_value([0x13, 0x24]), 0x1324);
    }

    #[test]
    fn flip_bits_decode_and_keep_the_other_bits() {
        assert_eq!(Flip::from_read_mode(0x0300), Flip::None);
        assert_eq!(Flip::from_read_mode(0x0310), Flip::V);
        assert_eq!(Flip::from_read_mode(0x0320), Flip::H);
        assert_eq!(Flip::from_read_mode(0x0330), Flip::Hv);
        assert_eq!(Flip::Hv.apply(0x0305), 0x0335);
        assert_eq!(Flip::None.apply(0x0335), 0x0305);
        for f in [Flip::None, Flip::H, Flip::V, Flip::Hv] {
            assert_eq!(Flip::parse(f.name()).unwrap(), f);
            assert_eq!(Flip::from_read_mode(f.apply(0x0300)), f);
        }
        assert!(matches!(Flip::parse("x"), Err(CameraError::BadFlip { .. })));
    }

    #[test]
    fn exposure_range_is_checked() {
        assert_eq!(check_exposure(1).unwrap(), 1);
        assert_eq!(check_exposure(32765).unwrap(), 32765);
        for bad in [0, -1, 32766, 70000] {
            let e = check_exposure(bad).unwrap_err();
            assert_eq!(
                crate::error::chain(&e),
                format!("exposure {bad} rows is outside 1-32765")
            );
        }
    }

    #[test]
    fn driver_reads_and_writes_the_registers() {
        let (mut s, bus) = sensor(&[(0x00, 0x1324), (0x0D, 0x0300), (0xAF, 0x0303)]);
        assert_eq!(s.check_chip().unwrap(), 0x1324);
        assert_eq!(s.set_exposure(1000).unwrap(), 1000);
        assert_eq!(s.exposure().unwrap(), 1000);
        assert!(s.aec().unwrap());
        s.set_aec(false).unwrap();
        assert_eq!(
            bus.regs.lock().unwrap()[0xAF],
            0x0302,
            "agc and context b kept"
        );
        s.set_flip(Flip::H).unwrap();
        assert_eq!(bus.regs.lock().unwrap()[0x0D], 0x0320);
        assert_eq!(s.flip().unwrap(), Flip::H);
        assert!(bus.log.lock().unwrap().contains(&vec![0x0B, 0x03, 0xE8]));
    }

    #[test]
    fn refused_values_send_nothing_and_a_wrong_chip_is_refused() {
        let (mut s, bus) = sensor(&[(0x00, 0x1313)]);
        assert!(s.set_exposure(0).is_err());
        assert!(bus.log.lock().unwrap().is_empty());
        let e = s.check_chip().unwrap_err();
        assert_eq!(
            crate::error::chain(&e),
            "camera chip version 0x1313 is not the mt9v034's 0x1324"
        );
    }
}
