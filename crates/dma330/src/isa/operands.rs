// SPDX-License-Identifier: MIT OR Apache-2.0
//! Typed operands of the instructions: range-checked numbers and register/condition selectors.

use crate::error::{DecodeError, IsaError};

/// A DMA channel number (0..=7; the Cyclone V DMAC has eight).
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub struct Channel(pub(crate) u8);

/// A peripheral request interface number (0..=31; FPGA request lines are 0..=7 on Cyclone V).
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub struct Periph(pub(crate) u8);

/// An event / interrupt number (0..=31).
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub struct Event(pub(crate) u8);

/// A loop iteration count for `DMALP` (1..=256; the instruction stores count − 1 in one byte).
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub struct LoopCount(pub(crate) u16);

macro_rules! small_number {
    ($ty:ident, $min:expr, $max:expr, $what:literal) => {
        impl $ty {
            /// The largest valid value.
            pub const MAX: u16 = $max;
            #[doc = concat!("A ", $what, ", checked against its range.")]
            pub fn new(value: u16) -> Result<Self, IsaError> {
                match u8::try_from(value) {
                    Ok(v) if ($min..=$max).contains(&value) => Ok(Self(v)),
                    _ => Err(IsaError::OutOfRange {
                        what: $what,
                        value: u32::from(value),
                        max: $max,
                    }),
                }
            }
            /// The number.
            pub fn get(self) -> u16 {
                u16::from(self.0)
            }
            /// The number as the byte the encodings carry.
            pub(crate) fn byte(self) -> u8 {
                self.0
            }
        }
    };
}
small_number!(Channel, 0, 7, "channel");
small_number!(Periph, 0, 31, "peripheral");
small_number!(Event, 0, 31, "event");

impl LoopCount {
    /// The largest valid value.
    pub const MAX: u16 = 256;
    /// A loop count, checked against 1..=256.
    pub fn new(value: u16) -> Result<Self, IsaError> {
        if (1..=Self::MAX).contains(&value) {
            Ok(Self(value))
        } else {
            Err(IsaError::OutOfRange {
                what: "loop count",
                value: u32::from(value),
                max: Self::MAX,
            })
        }
    }
    /// The number of iterations.
    pub fn get(self) -> u16 {
        self.0
    }
}

impl Channel {
    pub(crate) fn index(self) -> usize {
        usize::from(self.0)
    }
}
impl Periph {
    pub(crate) fn field(self) -> u8 {
        self.0 << 3
    }
}
impl Event {
    pub(crate) fn field(self) -> u8 {
        self.0 << 3
    }
    /// The event's bit in INTEN / INT_EVENT_RIS / INTMIS / INTCLR.
    pub fn mask(self) -> u32 {
        1 << self.0
    }
}

/// Destination register of `DMAMOV`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum MovReg {
    /// Source address register.
    Sar,
    /// Channel control register.
    Ccr,
    /// Destination address register.
    Dar,
}

/// Address register of `DMAADDH` / `DMAADNH`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum AddrReg {
    /// Source address register.
    Sar,
    /// Destination address register.
    Dar,
}

/// Loop counter register.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum LoopReg {
    /// Loop counter 0.
    Lc0,
    /// Loop counter 1.
    Lc1,
}

impl LoopReg {
    pub(crate) fn index(self) -> usize {
        usize::from(self.bit())
    }
    /// 0 or 1, the bit the encodings carry.
    pub(crate) fn bit(self) -> u8 {
        match self {
            LoopReg::Lc0 => 0,
            LoopReg::Lc1 => 1,
        }
    }
}

/// Condition suffix of `DMALD`, `DMAST` and `DMALPEND` (none, `S` or `B`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Cond {
    /// Unconditional.
    Always,
    /// Executes only when the request flag is "single" (`S` suffix).
    Single,
    /// Executes only when the request flag is "burst" (`B` suffix).
    Burst,
}

impl Cond {
    pub(crate) fn bits(self) -> u8 {
        match self {
            Cond::Always => 0b00,
            Cond::Single => 0b01,
            Cond::Burst => 0b11,
        }
    }
    pub(crate) fn from_bits(opcode: u8, mnemonic: &'static str) -> Result<Self, DecodeError> {
        match opcode & 3 {
            0b00 => Ok(Cond::Always),
            0b01 => Ok(Cond::Single),
            0b11 => Ok(Cond::Burst),
            _ => Err(DecodeError::InvalidOperand {
                mnemonic,
                byte: opcode,
            }),
        }
    }
    /// The text suffix ("", "S" or "B").
    pub fn suffix(self) -> &'static str {
        match self {
            Cond::Always => "",
            Cond::Single => "S",
            Cond::Burst => "B",
        }
    }
}

/// Condition of the peripheral transfers `DMALDP<S|B>` / `DMASTP<S|B>` (always conditional).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum PeriphCond {
    /// `S`: executes when the request flag is "single".
    Single,
    /// `B`: executes when the request flag is "burst".
    Burst,
}

impl PeriphCond {
    /// As the general condition it stands for.
    pub fn cond(self) -> Cond {
        match self {
            PeriphCond::Single => Cond::Single,
            PeriphCond::Burst => Cond::Burst,
        }
    }
}

/// What `DMAWFP` waits for.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum WfpMode {
    /// A single request (sets the request flag to single).
    Single,
    /// A burst request (sets the request flag to burst).
    Burst,
    /// Whatever the peripheral signals (the flag follows the peripheral).
    Periph,
}
