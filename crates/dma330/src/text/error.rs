// SPDX-License-Identifier: MIT OR Apache-2.0
//! Errors of the text assembler; each names its 1-based source line.

use crate::error::IsaError;

/// An error in assembler source; `line` is 1-based.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum TextError {
    /// Not an instruction this assembler knows.
    #[error("line {line}: unknown mnemonic {mnemonic:?}")]
    UnknownMnemonic {
        /// Line number.
        line: usize,
        /// The word found.
        mnemonic: String,
    },
    /// Wrong number of operands.
    #[error("line {line}: {mnemonic} takes {expected}, found {found} operand(s)")]
    OperandCount {
        /// Line number.
        line: usize,
        /// The instruction.
        mnemonic: String,
        /// What it takes.
        expected: &'static str,
        /// How many were given.
        found: usize,
    },
    /// An operand that does not parse or is out of range.
    #[error("line {line}: bad operand {operand:?}, expected {expected}")]
    BadOperand {
        /// Line number.
        line: usize,
        /// The operand text.
        operand: String,
        /// What was expected.
        expected: &'static str,
    },
    /// A malformed label definition.
    #[error("line {line}: bad label {label:?}")]
    BadLabel {
        /// Line number.
        line: usize,
        /// The label text.
        label: String,
    },
    /// A label defined twice.
    #[error("line {line}: label {label:?} already defined on line {first}")]
    DuplicateLabel {
        /// Line number.
        line: usize,
        /// The label.
        label: String,
        /// Line of the first definition.
        first: usize,
    },
    /// A loop end naming an undefined label.
    #[error("line {line}: undefined label {label:?}")]
    UndefinedLabel {
        /// Line number.
        line: usize,
        /// The label.
        label: String,
    },
    /// A loop end whose label is ahead of it or more than 255 bytes back.
    #[error("line {line}: label {label:?} is {distance} bytes back; a loop jump must be 0..=255")]
    JumpRange {
        /// Line number.
        line: usize,
        /// The label.
        label: String,
        /// Bytes back to the label (negative: ahead).
        distance: i64,
    },
    /// An instruction without an encoding.
    #[error("line {line}")]
    Isa {
        /// Line number.
        line: usize,
        /// Why.
        source: IsaError,
    },
}
