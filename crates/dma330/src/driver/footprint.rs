// SPDX-License-Identifier: MIT OR Apache-2.0
//! What a program makes the DMAC read and write, found by running it in the interpreter
//! ([`crate::interp`]) over a memory that records every data access instead of storing data.
//!
//! The DMAC is a bus master: a program can read and write any physical address. A caller
//! that owns only some buffers checks a program with [`verify_program`] before handing it to
//! the controller: every data read must lie in `reads`, every write in `writes`, and the
//! program must end (`DMAEND`) without faulting or waiting.

use crate::interp::{self, Config, Memory, MemoryError, Stop};

/// A physical address range `[base, base + len)`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct PhysRange {
    /// First byte.
    pub base: u64,
    /// Length in bytes.
    pub len: u64,
}

impl PhysRange {
    /// Whether `[addr, addr + len)` lies inside.
    pub fn contains(&self, addr: u64, len: u64) -> bool {
        addr >= self.base && len <= self.len && addr - self.base <= self.len - len
    }

    fn extend(r: &mut Option<PhysRange>, addr: u64, len: u64) {
        let end = addr + len;
        *r = Some(match *r {
            None => PhysRange { base: addr, len },
            Some(p) => {
                let base = p.base.min(addr);
                PhysRange {
                    base,
                    len: (p.base + p.len).max(end) - base,
                }
            }
        });
    }
}

/// The data ranges a program touched (bounding boxes), for reports.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Footprint {
    /// Bytes read as data (instruction fetches excluded).
    pub reads: Option<PhysRange>,
    /// Bytes written.
    pub writes: Option<PhysRange>,
}

/// Why a program was refused.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum ProgramError {
    /// A data access outside the allowed range.
    #[error("program at {pc:#010x} {kind} {len} bytes at {addr:#010x}, outside {allowed_base:#010x}+{allowed_len:#x}")]
    OutOfRange {
        /// Program address.
        pc: u32,
        /// `reads` or `writes`.
        kind: &'static str,
        /// Start of the access.
        addr: u64,
        /// Its length.
        len: u64,
        /// Start of the allowed range.
        allowed_base: u64,
        /// Its length.
        allowed_len: u64,
    },
    /// The program faulted, waits for an event or peripheral, or does not end.
    #[error("program at {pc:#010x} does not run to DMAEND: {why}")]
    DoesNotEnd {
        /// Program address.
        pc: u32,
        /// How it stopped.
        why: String,
    },
}

struct Tracer<'a> {
    pc: u32,
    code: &'a [u8],
    reads: PhysRange,
    writes: PhysRange,
    footprint: Footprint,
    violation: Option<ProgramError>,
}

impl Tracer<'_> {
    fn refuse(&mut self, kind: &'static str, addr: u32, len: usize, allowed: PhysRange) {
        if self.violation.is_none() {
            self.violation = Some(ProgramError::OutOfRange {
                pc: self.pc,
                kind,
                addr: u64::from(addr),
                len: len as u64,
                allowed_base: allowed.base,
                allowed_len: allowed.len,
            });
        }
    }
}

impl Memory for Tracer<'_> {
    fn read(&mut self, addr: u32, buf: &mut [u8]) -> Result<(), MemoryError> {
        let off = addr.wrapping_sub(self.pc) as usize;
        if addr >= self.pc && off + buf.len() <= self.code.len() {
            // Instruction fetch.
            buf.copy_from_slice(&self.code[off..off + buf.len()]);
            return Ok(());
        }
        let len = buf.len() as u64;
        if !self.reads.contains(u64::from(addr), len) {
            self.refuse("reads", addr, buf.len(), self.reads);
            return Err(MemoryError::Unmapped {
                addr,
                len: buf.len(),
            });
        }
        PhysRange::extend(&mut self.footprint.reads, u64::from(addr), len);
        buf.fill(0);
        Ok(())
    }

    fn write(&mut self, addr: u32, data: &[u8]) -> Result<(), MemoryError> {
        let len = data.len() as u64;
        if !self.writes.contains(u64::from(addr), len) {
            self.refuse("writes", addr, data.len(), self.writes);
            return Err(MemoryError::Unmapped {
                addr,
                len: data.len(),
            });
        }
        PhysRange::extend(&mut self.footprint.writes, u64::from(addr), len);
        Ok(())
    }
}

/// Run `code` (to be placed at physical `pc`) in the interpreter and check that every data
/// read lies in `reads` and every write in `writes`, and that it ends. Returns what it touched.
pub fn verify_program(
    code: &[u8],
    pc: u32,
    cfg: &Config,
    reads: PhysRange,
    writes: PhysRange,
) -> Result<Footprint, ProgramError> {
    let mut t = Tracer {
        pc,
        code,
        reads,
        writes,
        footprint: Footprint::default(),
        violation: None,
    };
    let (_, stop, _) = interp::run_program(pc, cfg, &mut t);
    if let Some(v) = t.violation {
        return Err(v);
    }
    match stop {
        Stop::Stopped => Ok(t.footprint),
        other => Err(ProgramError::DoesNotEnd {
            pc,
            why: format!("{other:?}"),
        }),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::gen::{frame_copy, CopyOptions};

    const FRAME: u64 = fpga_regs::map::FRAME_BYTES as u64;
    const BRAM: PhysRange = PhysRange {
        base: fpga_regs::map::FRAME_BRAM.base,
        len: FRAME,
    };

    #[test]
    fn a_frame_copy_touches_exactly_the_bram_and_its_slot() {
        let dst = 0x3000_0000u32;
        let code = frame_copy(0xC000_0000, dst, &CopyOptions::default()).unwrap();
        let slot = PhysRange {
            base: u64::from(dst),
            len: FRAME,
        };
        let f = verify_program(&code, 0x3100_0000, &Config::cyclone_v(), BRAM, slot).unwrap();
        assert_eq!(f.reads, Some(BRAM));
        assert_eq!(f.writes, Some(slot));
    }

    #[test]
    fn a_copy_outside_the_allowed_ranges_is_refused() {
        let code = frame_copy(0xC000_0000, 0x3000_0100, &CopyOptions::default()).unwrap();
        let slot = PhysRange {
            base: 0x3000_0000,
            len: FRAME,
        };
        let e = verify_program(&code, 0x3100_0000, &Config::cyclone_v(), BRAM, slot).unwrap_err();
        assert!(
            matches!(e, ProgramError::OutOfRange { kind: "writes", .. }),
            "{e}",
            e = error_report::chain(&e)
        );
        let code = frame_copy(0xBFFF_0000, 0x3000_0000, &CopyOptions::default()).unwrap();
        let e = verify_program(&code, 0x3100_0000, &Config::cyclone_v(), BRAM, slot).unwrap_err();
        assert!(
            matches!(
                e,
                ProgramError::OutOfRange {
                    kind: "reads",
                    addr: 0xBFFF_0000,
                    ..
                }
            ),
            "{e}",
            e = error_report::chain(&e)
        );
    }
}
