// SPDX-License-Identifier: MIT OR Apache-2.0
//! The physical address space the DMAC masters, and a byte-vector implementation.

/// An access outside the memory.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum MemoryError {
    /// No memory at this address range.
    #[error("no memory at {addr:#010x} (+{len} bytes)")]
    Unmapped {
        /// Start of the access.
        addr: u32,
        /// Length of the access.
        len: usize,
    },
}

/// The physical address space the DMAC masters.
pub trait Memory {
    /// Read `buf.len()` bytes at `addr`.
    fn read(&mut self, addr: u32, buf: &mut [u8]) -> Result<(), MemoryError>;
    /// Write `data` at `addr`.
    fn write(&mut self, addr: u32, data: &[u8]) -> Result<(), MemoryError>;
}

impl<M: Memory + ?Sized> Memory for &mut M {
    fn read(&mut self, addr: u32, buf: &mut [u8]) -> Result<(), MemoryError> {
        (**self).read(addr, buf)
    }
    fn write(&mut self, addr: u32, data: &[u8]) -> Result<(), MemoryError> {
        (**self).write(addr, data)
    }
}

/// A byte vector standing for physical memory from `base` on.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct VecMemory {
    /// Physical address of `bytes[0]`.
    pub base: u32,
    /// The memory contents.
    pub bytes: Vec<u8>,
}

impl VecMemory {
    /// `len` zero bytes at `base`.
    pub fn new(base: u32, len: usize) -> Self {
        VecMemory {
            base,
            bytes: vec![0; len],
        }
    }
    fn range(&self, addr: u32, len: usize) -> Result<std::ops::Range<usize>, MemoryError> {
        let start = addr.checked_sub(self.base).map(|o| o as usize);
        match start.and_then(|s| Some(s..s.checked_add(len)?)) {
            Some(r) if r.end <= self.bytes.len() => Ok(r),
            _ => Err(MemoryError::Unmapped { addr, len }),
        }
    }
    /// The bytes at `addr..addr + len` (empty if that is not all inside the memory).
    pub fn slice(&self, addr: u32, len: usize) -> &[u8] {
        &self.bytes[self.range(addr, len).unwrap_or(0..0)]
    }
}

impl Memory for VecMemory {
    fn read(&mut self, addr: u32, buf: &mut [u8]) -> Result<(), MemoryError> {
        let r = self.range(addr, buf.len())?;
        buf.copy_from_slice(&self.bytes[r]);
        Ok(())
    }
    fn write(&mut self, addr: u32, data: &[u8]) -> Result<(), MemoryError> {
        let r = self.range(addr, data.len())?;
        self.bytes[r].copy_from_slice(data);
        Ok(())
    }
}
