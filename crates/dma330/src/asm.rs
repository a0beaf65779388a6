// SPDX-License-Identifier: MIT OR Apache-2.0
//! Program builder: instructions, labels, counted loops and their jump patching.
//!
//! `DMALPEND` jumps backwards by one byte of distance, so a loop body is at most 255 bytes, and
//! a loop counter holds at most 256 iterations. Both limits, unbalanced loops and unbound labels
//! are reported as [`AsmError`]s by [`ProgramBuilder::finish`] or the call that breaks them.
//! [`ProgramBuilder::repeat`] turns any repetition count into nested LC1/LC0 loops plus a
//! remainder loop, which is how large transfers are split.

use crate::error::IsaError;
use crate::isa::{Cond, Insn, LoopCount, LoopReg};

/// Errors of building a program.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum AsmError {
    /// An instruction could not be encoded.
    #[error(transparent)]
    Isa(#[from] IsaError),
    /// A loop count outside 1..=256.
    #[error("loop count {count} out of range 1..=256")]
    LoopCount {
        /// The requested count.
        count: u32,
    },
    /// A `DMALPEND` whose target lies more than 255 bytes back.
    #[error("loop jump of {distance} bytes at offset {at:#x} exceeds 255")]
    JumpTooFar {
        /// Offset of the `DMALPEND`.
        at: usize,
        /// Required distance in bytes.
        distance: usize,
    },
    /// A `DMALPEND` whose target lies after it.
    #[error("loop end at offset {at:#x} targets {target:#x}, which is not behind it")]
    ForwardJump {
        /// Offset of the `DMALPEND`.
        at: usize,
        /// Offset of the label.
        target: usize,
    },
    /// A label used but never bound.
    #[error("label {label} used but never bound")]
    UnboundLabel {
        /// Label index.
        label: usize,
    },
    /// A label bound twice.
    #[error("label {label} bound twice")]
    LabelRebound {
        /// Label index.
        label: usize,
    },
    /// A loop opened on a counter that an enclosing loop already uses.
    #[error("loop counter {lc:?} already in use by an enclosing loop")]
    CounterBusy {
        /// The counter.
        lc: LoopReg,
    },
    /// A loop closed out of order, or closed twice.
    #[error("loop on {lc:?} closed out of order")]
    LoopMismatch {
        /// The counter of the handle being closed.
        lc: LoopReg,
    },
    /// A program finished with loops still open.
    #[error("{open} loop(s) still open at the end of the program")]
    UnclosedLoop {
        /// How many.
        open: usize,
    },
    /// The program does not fit its buffer.
    #[error("program of {len} bytes exceeds the {max}-byte buffer")]
    TooLong {
        /// Program size.
        len: usize,
        /// Buffer size.
        max: usize,
    },
    /// A transfer whose address range runs past the end of the 32-bit address space.
    #[error("{len} bytes at {addr:#010x} run past the end of the address space")]
    AddressWrap {
        /// Start address.
        addr: u32,
        /// Length in bytes.
        len: u32,
    },
    /// An address that is not a multiple of the beat size the transfer needs.
    #[error("address {addr:#010x} is not aligned to the {beat}-byte beat")]
    Misaligned {
        /// The address.
        addr: u32,
        /// Beat size in bytes.
        beat: u32,
    },
    /// A transfer length the generator cannot express with the requested burst shape.
    #[error("length {len} is not a multiple of the {burst}-byte burst")]
    Length {
        /// Requested length in bytes.
        len: u32,
        /// Burst size in bytes.
        burst: u32,
    },
}

/// A position in the program, bound once, referenced by loop ends.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Label(usize);

/// An open counted loop, closed by [`ProgramBuilder::loop_end`].
#[derive(Debug)]
#[must_use = "an open loop must be closed with loop_end"]
pub struct LoopHandle {
    lc: LoopReg,
    body: Label,
    depth: usize,
}

#[derive(Debug)]
struct Fixup {
    at: usize,
    label: Label,
}

/// Builds a DMA-330 program.
#[derive(Debug, Default)]
pub struct ProgramBuilder {
    code: Vec<u8>,
    labels: Vec<Option<usize>>,
    fixups: Vec<Fixup>,
    open: Vec<LoopReg>,
    max_len: Option<usize>,
}

impl ProgramBuilder {
    /// An empty program.
    pub fn new() -> Self {
        Self::default()
    }

    /// An empty program that must fit `max` bytes (the microcode buffer size).
    pub fn with_max_len(max: usize) -> Self {
        ProgramBuilder {
            max_len: Some(max),
            ..Self::default()
        }
    }

    /// Current offset (bytes emitted so far).
    pub fn offset(&self) -> usize {
        self.code.len()
    }

    /// Append one instruction.
    pub fn push(&mut self, insn: Insn) -> Result<&mut Self, AsmError> {
        insn.encode(&mut self.code)?;
        Ok(self)
    }

    /// A new, unbound label.
    pub fn new_label(&mut self) -> Label {
        self.labels.push(None);
        Label(self.labels.len() - 1)
    }

    /// Bind `label` to the current offset.
    pub fn bind(&mut self, label: Label) -> Result<(), AsmError> {
        let slot = &mut self.labels[label.0];
        if slot.is_some() {
            return Err(AsmError::LabelRebound { label: label.0 });
        }
        *slot = Some(self.code.len());
        Ok(())
    }

    /// Emit a `DMALPEND` jumping back to `label` (patched in [`finish`](Self::finish)).
    pub fn lpend_to(
        &mut self,
        lc: LoopReg,
        cond: Cond,
        forever: bool,
        label: Label,
    ) -> Result<(), AsmError> {
        let at = self.code.len();
        self.push(Insn::LpEnd {
            lc,
            cond,
            forever,
            jump: 0,
        })?;
        self.fixups.push(Fixup { at, label });
        Ok(())
    }

    /// Open a counted loop of `count` iterations (1..=256) on `lc`.
    pub fn loop_begin(&mut self, lc: LoopReg, count: u32) -> Result<LoopHandle, AsmError> {
        if self.open.contains(&lc) {
            return Err(AsmError::CounterBusy { lc });
        }
        let n = u16::try_from(count).map_err(|_| AsmError::LoopCount { count })?;
        let count = LoopCount::new(n).map_err(|_| AsmError::LoopCount { count })?;
        self.push(Insn::Lp { lc, count })?;
        let body = self.new_label();
        self.bind(body)?;
        self.open.push(lc);
        Ok(LoopHandle {
            lc,
            body,
            depth: self.open.len(),
        })
    }

    /// Close the innermost open loop with an unconditional `DMALPEND`.
    pub fn loop_end(&mut self, handle: LoopHandle) -> Result<(), AsmError> {
        if self.open.len() != handle.depth || self.open.last() != Some(&handle.lc) {
            return Err(AsmError::LoopMismatch { lc: handle.lc });
        }
        self.open.pop();
        self.lpend_to(handle.lc, Cond::Always, false, handle.body)
    }

    /// Emit `body` `times` times, using whichever loop counters are free: nested LC1 × LC0
    /// blocks of up to 65 536 repetitions, then a remainder loop. With one free counter the
    /// repetitions become consecutive loops of at most 256; with none the body is unrolled.
    pub fn repeat<F>(&mut self, times: u32, mut body: F) -> Result<(), AsmError>
    where
        F: FnMut(&mut ProgramBuilder) -> Result<(), AsmError>,
    {
        let free: Vec<LoopReg> = [LoopReg::Lc1, LoopReg::Lc0]
            .into_iter()
            .filter(|lc| !self.open.contains(lc))
            .collect();
        let mut left = times;
        match free.as_slice() {
            [outer, inner] if times >= 512 => {
                while left >= 256 {
                    let outer_n = (left / 256).min(256);
                    if outer_n == 1 {
                        self.counted(*inner, 256, &mut body)?;
                    } else {
                        let o = self.loop_begin(*outer, outer_n)?;
                        self.counted(*inner, 256, &mut body)?;
                        self.loop_end(o)?;
                    }
                    left -= outer_n * 256;
                }
                self.counted(*inner, left, &mut body)
            }
            [.., lc] => {
                while left > 0 {
                    let n = left.min(256);
                    self.counted(*lc, n, &mut body)?;
                    left -= n;
                }
                Ok(())
            }
            [] => (0..times).try_for_each(|_| body(self)),
        }
    }

    fn counted<F>(&mut self, lc: LoopReg, n: u32, body: &mut F) -> Result<(), AsmError>
    where
        F: FnMut(&mut ProgramBuilder) -> Result<(), AsmError>,
    {
        match n {
            0 => Ok(()),
            1 => body(self),
            _ => {
                let h = self.loop_begin(lc, n)?;
                body(self)?;
                self.loop_end(h)
            }
        }
    }

    /// Resolve loop jumps and return the program bytes.
    pub fn finish(mut self) -> Result<Vec<u8>, AsmError> {
        if !self.open.is_empty() {
            return Err(AsmError::UnclosedLoop {
                open: self.open.len(),
            });
        }
        for f in &self.fixups {
            let target =
                self.labels[f.label.0].ok_or(AsmError::UnboundLabel { label: f.label.0 })?;
            if target > f.at {
                return Err(AsmError::ForwardJump { at: f.at, target });
            }
            let distance = f.at - target;
            self.code[f.at + 1] =
                u8::try_from(distance).map_err(|_| AsmError::JumpTooFar { at: f.at, distance })?;
        }
        if let Some(max) = self.max_len.filter(|&m| self.code.len() > m) {
            return Err(AsmError::TooLong {
                len: self.code.len(),
                max,
            });
        }
        Ok(self.code)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn ldst(b: &mut ProgramBuilder) -> Result<(), AsmError> {
        b.push(Insn::Ld { cond: Cond::Always })?
            .push(Insn::St { cond: Cond::Always })?;
        Ok(())
    }

    #[test]
    fn simple_loop_matches_the_qemu_lab_bytes() {
        // qemu-lab §5: DMALP LC0 64; DMALD; DMAST; DMALPEND LC0 -> 20 3f 04 08 38 02
        let mut b = ProgramBuilder::new();
        let h = b.loop_begin(LoopReg::Lc0, 64).unwrap();
        ldst(&mut b).unwrap();
        b.loop_end(h).unwrap();
        assert_eq!(b.finish().unwrap(), [0x20, 0x3f, 0x04, 0x08, 0x38, 0x02]);
    }

    #[test]
    fn limits_are_typed_errors() {
        let mut b = ProgramBuilder::new();
        assert_eq!(
            b.loop_begin(LoopReg::Lc0, 257).unwrap_err(),
            AsmError::LoopCount { count: 257 }
        );
        assert_eq!(
            b.loop_begin(LoopReg::Lc0, 0).unwrap_err(),
            AsmError::LoopCount { count: 0 }
        );
        let h = b.loop_begin(LoopReg::Lc0, 2).unwrap();
        assert_eq!(
            b.loop_begin(LoopReg::Lc0, 2).unwrap_err(),
            AsmError::CounterBusy { lc: LoopReg::Lc0 }
        );
        for _ in 0..256 {
            b.push(Insn::Nop).unwrap();
        }
        b.loop_end(h).unwrap();
        assert_eq!(
            b.finish().unwrap_err(),
            AsmError::JumpTooFar {
                at: 258,
                distance: 256
            }
        );

        let mut b = ProgramBuilder::new();
        let _h = b.loop_begin(LoopReg::Lc1, 2).unwrap();
        assert_eq!(b.finish().unwrap_err(), AsmError::UnclosedLoop { open: 1 });

        let mut b = ProgramBuilder::with_max_len(4);
        b.push(Insn::Mov {
            reg: crate::isa::MovReg::Sar,
            imm: 0,
        })
        .unwrap();
        assert_eq!(
            b.finish().unwrap_err(),
            AsmError::TooLong { len: 6, max: 4 }
        );
    }

    #[test]
    fn out_of_order_close_and_labels() {
        let mut b = ProgramBuilder::new();
        let outer = b.loop_begin(LoopReg::Lc1, 2).unwrap();
        let inner = b.loop_begin(LoopReg::Lc0, 2).unwrap();
        assert_eq!(
            b.loop_end(outer).unwrap_err(),
            AsmError::LoopMismatch { lc: LoopReg::Lc1 }
        );
        b.loop_end(inner).unwrap();

        let mut b = ProgramBuilder::new();
        let l = b.new_label();
        b.lpend_to(LoopReg::Lc0, Cond::Always, true, l).unwrap();
        b.bind(l).unwrap();
        assert_eq!(b.bind(l).unwrap_err(), AsmError::LabelRebound { label: 0 });
        assert_eq!(
            b.finish().unwrap_err(),
            AsmError::ForwardJump { at: 0, target: 2 }
        );
        let mut b = ProgramBuilder::new();
        let l = b.new_label();
        b.lpend_to(LoopReg::Lc0, Cond::Always, true, l).unwrap();
        assert_eq!(b.finish().unwrap_err(), AsmError::UnboundLabel { label: 0 });
    }

    /// Execute only DMALP/DMALPEND/DMANOP and count the NOPs run (a loop-semantics oracle
    /// independent of the interpreter module).
    fn nops_executed(code: &[u8]) -> u64 {
        let (mut pc, mut lc, mut nops) = (0usize, [0u32; 2], 0u64);
        while pc < code.len() {
            match crate::isa::decode(&code[pc..]).unwrap() {
                Insn::Nop => nops += 1,
                Insn::Lp { lc: r, count } => lc[r.index()] = u32::from(count.get()) - 1,
                Insn::LpEnd { lc: r, jump, .. } if lc[r.index()] > 0 => {
                    lc[r.index()] -= 1;
                    pc -= usize::from(jump);
                    continue;
                }
                _ => {}
            }
            pc += crate::isa::decode(&code[pc..]).unwrap().len();
        }
        nops
    }

    #[test]
    fn repeat_emits_exactly_n_bodies() {
        for n in [
            0u32, 1, 2, 255, 256, 257, 511, 512, 513, 65_536, 65_537, 200_001,
        ] {
            let mut b = ProgramBuilder::new();
            b.repeat(n, |b| b.push(Insn::Nop).map(|_| ())).unwrap();
            let code = b.finish().unwrap();
            assert_eq!(nops_executed(&code), u64::from(n), "n = {n}");
        }
    }
}
