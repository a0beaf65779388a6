// SPDX-License-Identifier: MIT OR Apache-2.0
//! The vocabulary of the register map: access types, bit fields and registers.
//!
//! The map itself is declared in [`crate::regmap`]; these types are re-exported there.

/// How software may access a register and what the access does besides reading or writing.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Access {
    /// Read-only; writes are ignored by the FPGA.
    ReadOnly,
    /// Read-write; a read returns the last value written (reserved bits read as 0).
    ReadWrite,
    /// Reading returns the value and clears it to zero (a read has a side effect).
    ReadToClear,
    /// Write-one-to-clear: writing 1 to a bit clears it, writing 0 leaves it (Altera PIO
    /// edge-capture convention).
    WriteOneToClear,
}

impl Access {
    /// Short name used in the generated documentation and header.
    pub const fn short(self) -> &'static str {
        match self {
            Access::ReadOnly => "RO",
            Access::ReadWrite => "RW",
            Access::ReadToClear => "RC",
            Access::WriteOneToClear => "W1C",
        }
    }
}

/// A bit field inside a register.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Field {
    /// Upper-case name, unique within its register.
    pub name: &'static str,
    /// Least significant bit.
    pub lsb: u32,
    /// Width in bits (1..=32).
    pub width: u32,
    /// One-line description.
    pub doc: &'static str,
}

impl Field {
    /// Mask of the field's bits in register position.
    pub const fn mask(&self) -> u32 {
        if self.width >= 32 {
            u32::MAX
        } else {
            ((1u32 << self.width) - 1) << self.lsb
        }
    }

    /// Largest value the field can hold.
    pub const fn max(&self) -> u32 {
        self.mask() >> self.lsb
    }

    /// Extract the field from a register value.
    pub const fn get(&self, reg: u32) -> u32 {
        (reg & self.mask()) >> self.lsb
    }

    /// Extract a field of at most 8 bits as `u8`.
    ///
    /// # Panics
    /// At compile time (in a `const`) or in debug builds, if the field is wider than 8 bits.
    #[allow(clippy::cast_possible_truncation)] // the field holds at most 8 bits (asserted)
    pub const fn get_u8(&self, reg: u32) -> u8 {
        assert!(self.width <= 8, "field wider than u8");
        self.get(reg) as u8
    }

    /// Extract a field of at most 16 bits as `u16`.
    ///
    /// # Panics
    /// At compile time (in a `const`) or in debug builds, if the field is wider than 16 bits.
    #[allow(clippy::cast_possible_truncation)] // the field holds at most 16 bits (asserted)
    pub const fn get_u16(&self, reg: u32) -> u16 {
        assert!(self.width <= 16, "field wider than u16");
        self.get(reg) as u16
    }

    /// Whether a one-bit field is set in a register value.
    pub const fn is_set(&self, reg: u32) -> bool {
        self.get(reg) != 0
    }

    /// Replace the field in `reg` with `value` (bits of `value` beyond the width are dropped).
    pub const fn put(&self, reg: u32, value: u32) -> u32 {
        (reg & !self.mask()) | ((value << self.lsb) & self.mask())
    }
}

/// One 32-bit register of the block.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Register {
    /// Upper-case name, unique in the map.
    pub name: &'static str,
    /// Byte offset from the block base ([`crate::regmap::REGS_OFFSET`] in the LW bridge window).
    pub offset: usize,
    /// Access type.
    pub access: Access,
    /// Value after FPGA configuration / reset.
    pub reset: u32,
    /// Description (one paragraph).
    pub doc: &'static str,
    /// Bit fields; empty means the whole register is one 32-bit value.
    pub fields: &'static [Field],
}

impl Register {
    /// The field called `name`, if the register has one.
    pub fn field(&self, name: &str) -> Option<&'static Field> {
        self.fields.iter().find(|f| f.name == name)
    }
}

pub(crate) const fn bit(name: &'static str, lsb: u32, doc: &'static str) -> Field {
    Field {
        name,
        lsb,
        width: 1,
        doc,
    }
}

pub(crate) const fn bits(name: &'static str, lsb: u32, width: u32, doc: &'static str) -> Field {
    Field {
        name,
        lsb,
        width,
        doc,
    }
}
