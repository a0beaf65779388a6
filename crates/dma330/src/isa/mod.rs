// SPDX-License-Identifier: MIT OR Apache-2.0
//! The DMA-330 instruction set as a typed enum, with byte-exact encode and decode.
//!
//! Encodings follow the PL330 TRM instruction table (restated in `platform.md` §B.3). Operand
//! checks on decode are the ones QEMU's model faults on (reserved bits set, `DMAMOV` to a
//! register other than SAR/CCR/DAR, burst/single selector `0b10`), so [`decode`] errors map
//! one-to-one onto the channel faults the interpreter raises.

mod decode;
mod operands;

pub use decode::{decode, decode_all, insn_len};
pub use operands::{
    AddrReg, Channel, Cond, Event, LoopCount, LoopReg, MovReg, Periph, PeriphCond, WfpMode,
};

use crate::error::IsaError;

/// One DMA-330 instruction with typed operands.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Insn {
    /// `DMAADDH SAR|DAR, imm16`: add an unsigned 16-bit value to an address register.
    AddH {
        /// Register to add to.
        reg: AddrReg,
        /// Value added.
        imm: u16,
    },
    /// `DMAADNH SAR|DAR, imm16` (r1p0+): add the negative value `0xffff_0000 | imm16`.
    AdNH {
        /// Register to add to.
        reg: AddrReg,
        /// Low half of the negative value added.
        imm: u16,
    },
    /// `DMAEND`: finish the thread once its transfers drained.
    End,
    /// `DMAFLUSHP p`: flush the peripheral's request state.
    FlushP {
        /// Peripheral request interface.
        periph: Periph,
    },
    /// `DMAGO Cn, addr[, ns]`: start a channel (manager thread only).
    Go {
        /// Channel to start.
        channel: Channel,
        /// Physical address of the channel's program.
        pc: u32,
        /// Start the channel in the non-secure state.
        non_secure: bool,
    },
    /// `DMAKILL`: terminate the executing thread.
    Kill,
    /// `DMALD[S|B]`: load one burst (or single) into the MFIFO.
    Ld {
        /// Condition suffix.
        cond: Cond,
    },
    /// `DMALDPS|DMALDPB p`: load and tell the peripheral.
    LdP {
        /// Condition suffix.
        cond: PeriphCond,
        /// Peripheral request interface.
        periph: Periph,
    },
    /// `DMALP LC0|LC1, count`: start a counted loop.
    Lp {
        /// Loop counter used.
        lc: LoopReg,
        /// Iterations.
        count: LoopCount,
    },
    /// `DMALPEND[S|B] LC0|LC1, label[, forever]`: end of a loop, jump back `jump` bytes.
    LpEnd {
        /// Loop counter tested (and decremented).
        lc: LoopReg,
        /// Condition suffix.
        cond: Cond,
        /// A forever loop (`nf = 0`, the TRM's `DMALPFE` form): no counter is tested.
        forever: bool,
        /// Distance in bytes from the loop body's first instruction to this instruction.
        jump: u8,
    },
    /// `DMAMOV SAR|CCR|DAR, imm32`.
    Mov {
        /// Register written.
        reg: MovReg,
        /// Value written.
        imm: u32,
    },
    /// `DMANOP`.
    Nop,
    /// `DMARMB`: read memory barrier.
    Rmb,
    /// `DMASEV e`: signal an event (or raise its interrupt if enabled in INTEN).
    Sev {
        /// Event number.
        event: Event,
    },
    /// `DMAST[S|B]`: store one burst (or single) from the MFIFO.
    St {
        /// Condition suffix.
        cond: Cond,
    },
    /// `DMASTPS|DMASTPB p`: store and tell the peripheral.
    StP {
        /// Condition suffix.
        cond: PeriphCond,
        /// Peripheral request interface.
        periph: Periph,
    },
    /// `DMASTZ`: store zeros (no MFIFO data used).
    StZ,
    /// `DMAWFE e[, invalid]`: wait for an event, optionally invalidating the icache.
    Wfe {
        /// Event number.
        event: Event,
        /// Invalidate the instruction cache.
        invalidate: bool,
    },
    /// `DMAWFP p, single|burst|periph`: wait for a peripheral request.
    Wfp {
        /// Peripheral request interface.
        periph: Periph,
        /// Request kind waited for.
        mode: WfpMode,
    },
    /// `DMAWMB`: write memory barrier.
    Wmb,
}

impl Insn {
    /// Encoded size in bytes (1, 2, 3 or 6).
    pub fn len(&self) -> usize {
        match self {
            Insn::End | Insn::Kill | Insn::Ld { .. } | Insn::Nop | Insn::Rmb => 1,
            Insn::St { .. } | Insn::StZ | Insn::Wmb => 1,
            Insn::AddH { .. } | Insn::AdNH { .. } => 3,
            Insn::Go { .. } | Insn::Mov { .. } => 6,
            _ => 2,
        }
    }

    /// Always false: every instruction has at least one byte (here for API completeness).
    pub fn is_empty(&self) -> bool {
        false
    }

    /// Append the instruction's bytes to `out`.
    ///
    /// The only unencodable value is a forever loop end on LC0 with an `S`/`B` condition: its
    /// bytes (0x29/0x2B) are `DMASTPS`/`DMASTPB`.
    pub fn encode(&self, out: &mut Vec<u8>) -> Result<(), IsaError> {
        match *self {
            Insn::AddH { reg, imm } | Insn::AdNH { reg, imm } => {
                let base = if matches!(self, Insn::AddH { .. }) {
                    0x54
                } else {
                    0x5c
                };
                let ra = u8::from(reg == AddrReg::Dar);
                out.push(base | (ra << 1));
                out.extend_from_slice(&imm.to_le_bytes());
            }
            Insn::End => out.push(0x00),
            Insn::FlushP { periph } => out.extend_from_slice(&[0x35, periph.field()]),
            Insn::Go {
                channel,
                pc,
                non_secure,
            } => {
                out.extend_from_slice(&[0xa0 | (u8::from(non_secure) << 1), channel.0]);
                out.extend_from_slice(&pc.to_le_bytes());
            }
            Insn::Kill => out.push(0x01),
            Insn::Ld { cond } => out.push(0x04 | cond.bits()),
            Insn::LdP { cond, periph } => {
                out.extend_from_slice(&[0x24 | cond.cond().bits(), periph.field()]);
            }
            Insn::Lp { lc, count } => {
                // count is 1..=256 by construction, so count - 1 fits a byte.
                #[allow(clippy::cast_possible_truncation)]
                let stored = (count.get() - 1) as u8;
                out.extend_from_slice(&[0x20 | (lc.bit() << 1), stored]);
            }
            Insn::LpEnd {
                lc,
                cond,
                forever,
                jump,
            } => {
                if forever && lc == LoopReg::Lc0 && cond != Cond::Always {
                    return Err(IsaError::Unencodable {
                        reason: "a forever loop end on LC0 with a condition encodes as DMASTP",
                    });
                }
                let nf = u8::from(!forever) << 4;
                let lc = lc.bit() << 2;
                out.extend_from_slice(&[0x28 | nf | lc | cond.bits(), jump]);
            }
            Insn::Mov { reg, imm } => {
                let rd = match reg {
                    MovReg::Sar => 0,
                    MovReg::Ccr => 1,
                    MovReg::Dar => 2,
                };
                out.extend_from_slice(&[0xbc, rd]);
                out.extend_from_slice(&imm.to_le_bytes());
            }
            Insn::Nop => out.push(0x18),
            Insn::Rmb => out.push(0x12),
            Insn::Sev { event } => out.extend_from_slice(&[0x34, event.field()]),
            Insn::St { cond } => out.push(0x08 | cond.bits()),
            Insn::StP { cond, periph } => {
                out.extend_from_slice(&[0x28 | cond.cond().bits(), periph.field()]);
            }
            Insn::StZ => out.push(0x0c),
            Insn::Wfe { event, invalidate } => {
                out.extend_from_slice(&[0x36, event.field() | (u8::from(invalidate) << 1)]);
            }
            Insn::Wfp { periph, mode } => {
                let bs = match mode {
                    WfpMode::Single => 0,
                    WfpMode::Periph => 1,
                    WfpMode::Burst => 2,
                };
                out.extend_from_slice(&[0x30 | bs, periph.field()]);
            }
            Insn::Wmb => out.push(0x13),
        }
        Ok(())
    }

    /// The instruction's bytes.
    pub fn to_bytes(&self) -> Result<Vec<u8>, IsaError> {
        let mut v = Vec::with_capacity(self.len());
        self.encode(&mut v)?;
        Ok(v)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::DecodeError;

    #[test]
    fn every_defined_opcode_decodes_or_reports_its_kind() {
        for op in 0..=255u8 {
            let bytes = [op, 0, 0, 0, 0, 0];
            match (insn_len(op), decode(&bytes)) {
                (None, Err(DecodeError::Undefined { opcode })) => assert_eq!(opcode, op),
                (Some(n), Ok(insn)) => {
                    assert_eq!(insn.len(), n, "opcode {op:#04x}");
                    assert_eq!(insn.to_bytes().unwrap(), &bytes[..n], "opcode {op:#04x}");
                }
                (Some(_), Err(DecodeError::InvalidOperand { .. })) => {
                    assert!(matches!(op & 3, 2 | 3) || op == 0x33, "opcode {op:#04x}")
                }
                other => panic!("opcode {op:#04x}: {other:?}"),
            }
        }
    }

    #[test]
    fn ranges_are_checked() {
        assert!(Channel::new(8).is_err());
        assert!(Periph::new(32).is_err());
        assert!(LoopCount::new(0).is_err());
        assert!(LoopCount::new(257).is_err());
        assert_eq!(LoopCount::new(256).unwrap().get(), 256);
    }

    #[test]
    fn truncated_and_empty_input() {
        assert_eq!(
            decode(&[]),
            Err(DecodeError::Truncated {
                opcode: None,
                needed: 1
            })
        );
        assert_eq!(
            decode(&[0xbc, 0, 1]),
            Err(DecodeError::Truncated {
                opcode: Some(0xbc),
                needed: 6
            })
        );
    }
}
