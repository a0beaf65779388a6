// SPDX-License-Identifier: MIT OR Apache-2.0
//! Errors of the instruction layer: operand ranges, encoding and decoding.

/// An instruction or operand that cannot be built or encoded.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum IsaError {
    /// A numeric operand outside its range.
    #[error("{what} {value} out of range (maximum {max})")]
    OutOfRange {
        /// Which operand.
        what: &'static str,
        /// The rejected value.
        value: u32,
        /// Largest valid value.
        max: u16,
    },
    /// A combination of operands without an encoding.
    #[error("unencodable instruction: {reason}")]
    Unencodable {
        /// Why.
        reason: &'static str,
    },
}

/// Bytes that are not a valid instruction.
///
/// The kinds mirror the channel faults a DMA-330 raises: `Undefined` is `undef_instr`,
/// `InvalidOperand` is `operand_invalid`, `Truncated` is a fetch past the end of memory.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum DecodeError {
    /// The opcode byte is not an instruction.
    #[error("undefined opcode {opcode:#04x}")]
    Undefined {
        /// The opcode byte.
        opcode: u8,
    },
    /// Reserved operand bits set, or an operand without meaning (e.g. `DMAMOV` register 3).
    #[error("invalid operand byte {byte:#04x} for {mnemonic}")]
    InvalidOperand {
        /// The instruction.
        mnemonic: &'static str,
        /// The offending byte.
        byte: u8,
    },
    /// The input ends inside the instruction.
    #[error("truncated instruction (opcode {opcode:02x?}, {needed} bytes needed)")]
    Truncated {
        /// The opcode byte, if there was one.
        opcode: Option<u8>,
        /// Bytes the instruction needs.
        needed: usize,
    },
}
