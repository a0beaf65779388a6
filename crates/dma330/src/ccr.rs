// SPDX-License-Identifier: MIT OR Apache-2.0
//! The channel control register (CCR), written with `DMAMOV CCR`, as a typed builder.
//!
//! Field layout (`platform.md` §B.2): source increment/size/length/prot/cache in bits 0..=13,
//! the same for the destination in bits 14..=27, endian swap in bits 28..=30.

use crate::error::IsaError;

/// Beat size of an AXI burst: 2^n bytes. The Cyclone V DMAC has a 64-bit master, so 8 bytes is
/// the widest beat that moves data every cycle; 16 is encodable but only for 128-bit DMACs.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum BeatSize {
    /// 1 byte.
    B1 = 0,
    /// 2 bytes.
    B2 = 1,
    /// 4 bytes.
    B4 = 2,
    /// 8 bytes.
    B8 = 3,
    /// 16 bytes.
    B16 = 4,
}

impl BeatSize {
    /// Size in bytes.
    pub fn bytes(self) -> u32 {
        1 << (self as u32)
    }
    /// The beat size of `bytes` bytes (1, 2, 4, 8 or 16).
    pub fn from_bytes(bytes: u32) -> Result<Self, IsaError> {
        Ok(match bytes {
            1 => BeatSize::B1,
            2 => BeatSize::B2,
            4 => BeatSize::B4,
            8 => BeatSize::B8,
            16 => BeatSize::B16,
            value => {
                return Err(IsaError::OutOfRange {
                    what: "beat size",
                    value,
                    max: 16,
                })
            }
        })
    }
    fn from_field(f: u32) -> Result<Self, IsaError> {
        if f > 4 {
            return Err(IsaError::OutOfRange {
                what: "beat size field",
                value: f,
                max: 4,
            });
        }
        Self::from_bytes(1 << f)
    }
}

/// Endian swap size (CCR bits 28..=30).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum EndianSwap {
    /// No swapping.
    None = 0,
    /// Swap bytes within 16-bit units.
    Swap16 = 1,
    /// Swap bytes within 32-bit units.
    Swap32 = 2,
    /// Swap bytes within 64-bit units.
    Swap64 = 3,
    /// Swap bytes within 128-bit units.
    Swap128 = 4,
}

/// One side (source or destination) of a transfer.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct Side {
    /// The address increments after each beat.
    pub increment: bool,
    /// Beat size.
    pub beat: BeatSize,
    /// Beats per burst (1..=16).
    pub burst_len: u8,
    /// AXI protection: bit 0 privileged, bit 1 non-secure, bit 2 instruction.
    pub prot: u8,
    /// AXI cache bits (`AxCACHE[2:0]` as the TRM maps them).
    pub cache: u8,
}

impl Side {
    /// Incrementing, `beat` × `burst_len`, privileged secure data access, bufferable.
    pub fn incrementing(beat: BeatSize, burst_len: u8) -> Self {
        Side {
            increment: true,
            beat,
            burst_len,
            prot: PROT_PRIVILEGED,
            cache: CACHE_BUFFERABLE,
        }
    }
    /// Bytes moved by one burst (`beat × burst_len`).
    pub fn burst_bytes(&self) -> u32 {
        self.beat.bytes() * u32::from(self.burst_len)
    }
    fn bits(&self, what: &'static str) -> Result<u32, IsaError> {
        if !(1..=16).contains(&self.burst_len) {
            let value = u32::from(self.burst_len);
            return Err(IsaError::OutOfRange {
                what,
                value,
                max: 16,
            });
        }
        if self.prot > 7 || self.cache > 7 {
            let value = u32::from(self.prot.max(self.cache));
            return Err(IsaError::OutOfRange {
                what: "prot/cache field",
                value,
                max: 7,
            });
        }
        Ok(u32::from(self.increment)
            | (self.beat as u32) << 1
            | u32::from(self.burst_len - 1) << 4
            | u32::from(self.prot) << 8
            | u32::from(self.cache) << 11)
    }
    fn from_bits(v: u32) -> Result<Self, IsaError> {
        Ok(Side {
            increment: v & 1 != 0,
            beat: BeatSize::from_field((v >> 1) & 7)?,
            burst_len: ((v >> 4) & 0xf) as u8 + 1,
            prot: ((v >> 8) & 7) as u8,
            cache: ((v >> 11) & 7) as u8,
        })
    }
}

/// AxPROT bit: privileged access.
pub const PROT_PRIVILEGED: u8 = 1;
/// AxPROT bit: non-secure access (must be clear for a secure channel's secure buffers).
pub const PROT_NON_SECURE: u8 = 2;
/// AxCACHE bit 0: bufferable (lets the L3 interconnect post writes to the SDRAM port).
pub const CACHE_BUFFERABLE: u8 = 1;

/// A channel control register value.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct Ccr {
    /// Source side.
    pub src: Side,
    /// Destination side.
    pub dst: Side,
    /// Endian swap.
    pub swap: EndianSwap,
}

impl Ccr {
    /// Memory to memory: both sides incrementing with the same burst shape.
    pub fn mem_to_mem(beat: BeatSize, burst_len: u8) -> Self {
        let side = Side::incrementing(beat, burst_len);
        Ccr {
            src: side,
            dst: side,
            swap: EndianSwap::None,
        }
    }

    /// The register value.
    pub fn bits(&self) -> Result<u32, IsaError> {
        // Each side occupies 14 bits; the layout of both halves is identical.
        let src = self.src.bits("source burst length")?;
        let dst = self.dst.bits("destination burst length")?;
        Ok(src | dst << 14 | (self.swap as u32) << 28)
    }

    /// Decode a register value (bit 31 and out-of-range fields are rejected).
    pub fn from_bits(v: u32) -> Result<Self, IsaError> {
        let swap = match (v >> 28) & 7 {
            0 => EndianSwap::None,
            1 => EndianSwap::Swap16,
            2 => EndianSwap::Swap32,
            3 => EndianSwap::Swap64,
            4 => EndianSwap::Swap128,
            value => {
                return Err(IsaError::OutOfRange {
                    what: "endian swap field",
                    value,
                    max: 4,
                })
            }
        };
        if v >> 31 != 0 {
            return Err(IsaError::Unencodable {
                reason: "ccr bit 31 is reserved",
            });
        }
        Ok(Ccr {
            src: Side::from_bits(v & 0x3fff)?,
            dst: Side::from_bits((v >> 14) & 0x3fff)?,
            swap,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn qemu_lab_ccr_decodes_as_documented() {
        // platform/qemu-lab: 0x007d41f5 = inc, 4 B x 16 beats, privileged, both sides.
        let c = Ccr::from_bits(0x007d_41f5).unwrap();
        assert_eq!(c.src.beat, BeatSize::B4);
        assert_eq!(c.src.burst_len, 16);
        assert!(c.src.increment && c.dst.increment);
        assert_eq!(c.src.prot, PROT_PRIVILEGED);
        assert_eq!(c.dst.prot, PROT_PRIVILEGED);
        assert_eq!(c.src.cache, 0);
        assert_eq!(c.bits().unwrap(), 0x007d_41f5);
    }

    #[test]
    fn field_positions() {
        let mut c = Ccr::mem_to_mem(BeatSize::B1, 1);
        c.src = Side {
            increment: false,
            beat: BeatSize::B1,
            burst_len: 1,
            prot: 0,
            cache: 0,
        };
        c.dst = c.src;
        assert_eq!(c.bits().unwrap(), 0);
        c.src.cache = 7;
        assert_eq!(c.bits().unwrap(), 7 << 11);
        c.src.cache = 0;
        c.dst.burst_len = 16;
        assert_eq!(c.bits().unwrap(), 0xf << 18);
        c.dst.burst_len = 1;
        c.swap = EndianSwap::Swap64;
        assert_eq!(c.bits().unwrap(), 3 << 28);
        c.swap = EndianSwap::None;
        c.dst.prot = 4;
        assert_eq!(c.bits().unwrap(), 1 << 24);
    }

    #[test]
    fn bad_fields_are_errors() {
        let mut c = Ccr::mem_to_mem(BeatSize::B8, 16);
        c.src.burst_len = 17;
        assert!(c.bits().is_err());
        assert!(Ccr::from_bits(5 << 28).is_err());
        assert!(Ccr::from_bits(5 << 1).is_err());
        assert!(BeatSize::from_bytes(3).is_err());
    }
}
