// SPDX-License-Identifier: MIT OR Apache-2.0
//! The one narrow seam between register-level code and hardware: 32-bit reads and writes at
//! byte offsets inside one register window.
//!
//! Production code implements it with a memory mapping (`/dev/uvdar-irq` windows, `/dev/mem`, or
//! the twin's physical-memory file, all through the same mmap code); unit tests implement it with
//! fakes that model side effects (write-1-to-clear, read-to-clear).

/// Errors of a register access.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum BusError {
    /// The access lies outside the window.
    ///
    /// A programming error in a register block, or a window mapped smaller than the device tree
    /// describes.
    #[error("register access at offset {offset:#x} outside a window of {len:#x} bytes")]
    OutOfBounds {
        /// Byte offset of the access.
        offset: usize,
        /// Size of the window in bytes.
        len: usize,
    },
    /// The offset is not 4-byte aligned (the buses here only do aligned 32-bit accesses).
    #[error("misaligned 32-bit register access at offset {offset:#x}")]
    Misaligned {
        /// Byte offset of the access.
        offset: usize,
    },
}

/// A window of 32-bit registers addressed by byte offset.
///
/// Methods take `&self`: a register window is shared device state, and implementations provide
/// their own interior mutability (volatile access to a mapping, or a `Cell`/`Mutex` in fakes).
pub trait RegisterBus {
    /// Size of the window in bytes.
    fn len(&self) -> usize;

    /// Whether the window is empty (never true for a real window).
    fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Read the 32-bit register at `offset` (bytes from the window base).
    fn read32(&self, offset: usize) -> Result<u32, BusError>;

    /// Write the 32-bit register at `offset` (bytes from the window base).
    fn write32(&self, offset: usize, value: u32) -> Result<(), BusError>;
}

impl<B: RegisterBus + ?Sized> RegisterBus for &B {
    fn len(&self) -> usize {
        (**self).len()
    }
    fn read32(&self, offset: usize) -> Result<u32, BusError> {
        (**self).read32(offset)
    }
    fn write32(&self, offset: usize, value: u32) -> Result<(), BusError> {
        (**self).write32(offset, value)
    }
}

/// Check that a 32-bit access at `offset` fits a window of `len` bytes and is aligned.
pub fn check_access(offset: usize, len: usize) -> Result<(), BusError> {
    if offset % 4 != 0 {
        return Err(BusError::Misaligned { offset });
    }
    if offset.checked_add(4).is_none_or(|end| end > len) {
        return Err(BusError::OutOfBounds { offset, len });
    }
    Ok(())
}
