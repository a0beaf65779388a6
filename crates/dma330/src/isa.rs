// SPDX-License-Identifier: MIT OR Apache-2.0
//! The DMA-330 instruction set as a typed enum, with byte-exact encode and decode.
//!
//! Encodings follow the PL330 TRM instruction table (restated in `platform.md` §B.3). Operand
//! checks on decode are the ones QEMU's model faults on (reserved bits set, `DMAMOV` to a
//! register other than SAR/CCR/DAR, burst/single selector `0b10`), so [`decode`] errors map
//! one-to-one onto the channel faults the interpreter raises.

use crate::error::{DecodeError, IsaError};

/// A DMA channel number (0..=7; the Cyclone V DMAC has eight).
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub struct Channel(u8);

/// A peripheral request interface number (0..=31; FPGA request lines are 0..=7 on Cyclone V).
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub struct Periph(u8);

/// An event / interrupt number (0..=31).
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub struct Event(u8);

/// A loop iteration count for `DMALP` (1..=256; the instruction stores count − 1 in one byte).
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub struct LoopCount(u16);

macro_rules! small_number {
    ($ty:ident, $min:expr, $max:expr, $what:literal) => {
        impl $ty {
            /// The largest valid value.
            pub const MAX: u16 = $max;
            #[doc = concat!("A ", $what, ", checked against its range.")]
            pub fn new(value: u16) -> Result<Self, IsaError> {
                if ($min..=$max).contains(&value) {
                    // The range check above bounds the value by MAX < 256.
                    Ok(Self(value as u8))
                } else {
                    Err(IsaError::OutOfRange {
                        what: $what,
                        value: u32::from(value),
                        max: $max,
                    })
                }
            }
            /// The number.
            pub fn get(self) -> u16 {
                u16::from(self.0)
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
    fn field(self) -> u8 {
        self.0 << 3
    }
}
impl Event {
    fn field(self) -> u8 {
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
    fn bits(self) -> u8 {
        match self {
            Cond::Always => 0b00,
            Cond::Single => 0b01,
            Cond::Burst => 0b11,
        }
    }
    fn from_bits(opcode: u8, mnemonic: &'static str) -> Result<Self, DecodeError> {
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
                let stored = (count.get() - 1) as u8;
                out.extend_from_slice(&[0x20 | ((lc.index() as u8) << 1), stored]);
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
                let lc = (lc.index() as u8) << 2;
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

/// Size of the instruction starting with `opcode`, or `None` for an undefined opcode.
///
/// The table order matters where encodings overlap: 0x29/0x2B are `DMASTP`, not `DMALPEND`
/// (QEMU's table checks `DMASTP` first, and the TRM reserves that `DMALPEND` form).
pub fn insn_len(opcode: u8) -> Option<usize> {
    Some(match opcode {
        0x54 | 0x56 | 0x5c | 0x5e => 3,
        0xa0 | 0xa2 | 0xbc => 6,
        0x00 | 0x01 | 0x04..=0x07 | 0x08..=0x0b | 0x0c | 0x12 | 0x13 | 0x18 => 1,
        0x20 | 0x22 | 0x25 | 0x27 | 0x29 | 0x2b | 0x30..=0x36 => 2,
        op if op & 0xe8 == 0x28 => 2,
        _ => return None,
    })
}

fn periph_operand(byte: u8, mnemonic: &'static str) -> Result<Periph, DecodeError> {
    if byte & 7 != 0 {
        return Err(DecodeError::InvalidOperand { mnemonic, byte });
    }
    Ok(Periph(byte >> 3))
}

/// Decode the instruction at the start of `bytes`; its size is [`Insn::len`].
pub fn decode(bytes: &[u8]) -> Result<Insn, DecodeError> {
    let opcode = *bytes.first().ok_or(DecodeError::Truncated {
        opcode: None,
        needed: 1,
    })?;
    let len = insn_len(opcode).ok_or(DecodeError::Undefined { opcode })?;
    if bytes.len() < len {
        return Err(DecodeError::Truncated {
            opcode: Some(opcode),
            needed: len,
        });
    }
    let arg = |i: usize| bytes[i];
    let imm16 = || u16::from_le_bytes([arg(1), arg(2)]);
    let imm32 = || u32::from_le_bytes([arg(2), arg(3), arg(4), arg(5)]);
    let addr_reg = if opcode & 2 != 0 {
        AddrReg::Dar
    } else {
        AddrReg::Sar
    };
    let pcond = if opcode & 2 != 0 {
        PeriphCond::Burst
    } else {
        PeriphCond::Single
    };
    let insn = match opcode {
        0x54 | 0x56 => Insn::AddH {
            reg: addr_reg,
            imm: imm16(),
        },
        0x5c | 0x5e => Insn::AdNH {
            reg: addr_reg,
            imm: imm16(),
        },
        0x00 => Insn::End,
        0x01 => Insn::Kill,
        0x35 => Insn::FlushP {
            periph: periph_operand(arg(1), "DMAFLUSHP")?,
        },
        0xa0 | 0xa2 => {
            if arg(1) >> 3 != 0 {
                return Err(DecodeError::InvalidOperand {
                    mnemonic: "DMAGO",
                    byte: arg(1),
                });
            }
            Insn::Go {
                channel: Channel(arg(1)),
                pc: imm32(),
                non_secure: opcode & 2 != 0,
            }
        }
        0x04..=0x07 => Insn::Ld {
            cond: Cond::from_bits(opcode, "DMALD")?,
        },
        0x08..=0x0b => Insn::St {
            cond: Cond::from_bits(opcode, "DMAST")?,
        },
        0x25 | 0x27 => Insn::LdP {
            cond: pcond,
            periph: periph_operand(arg(1), "DMALDP")?,
        },
        0x29 | 0x2b => Insn::StP {
            cond: pcond,
            periph: periph_operand(arg(1), "DMASTP")?,
        },
        0x20 | 0x22 => Insn::Lp {
            lc: if opcode & 2 != 0 {
                LoopReg::Lc1
            } else {
                LoopReg::Lc0
            },
            count: LoopCount(u16::from(arg(1)) + 1),
        },
        0xbc => Insn::Mov {
            reg: match arg(1) {
                0 => MovReg::Sar,
                1 => MovReg::Ccr,
                2 => MovReg::Dar,
                byte => {
                    return Err(DecodeError::InvalidOperand {
                        mnemonic: "DMAMOV",
                        byte,
                    })
                }
            },
            imm: imm32(),
        },
        0x18 => Insn::Nop,
        0x12 => Insn::Rmb,
        0x13 => Insn::Wmb,
        0x0c => Insn::StZ,
        0x34 => {
            let byte = arg(1);
            if byte & 7 != 0 {
                return Err(DecodeError::InvalidOperand {
                    mnemonic: "DMASEV",
                    byte,
                });
            }
            Insn::Sev {
                event: Event(byte >> 3),
            }
        }
        0x36 => {
            let byte = arg(1);
            if byte & 5 != 0 {
                return Err(DecodeError::InvalidOperand {
                    mnemonic: "DMAWFE",
                    byte,
                });
            }
            Insn::Wfe {
                event: Event(byte >> 3),
                invalidate: byte & 2 != 0,
            }
        }
        0x30..=0x33 => {
            let mode = match opcode & 3 {
                0 => WfpMode::Single,
                1 => WfpMode::Periph,
                2 => WfpMode::Burst,
                _ => {
                    return Err(DecodeError::InvalidOperand {
                        mnemonic: "DMAWFP",
                        byte: opcode,
                    })
                }
            };
            Insn::Wfp {
                periph: periph_operand(arg(1), "DMAWFP")?,
                mode,
            }
        }
        _ => Insn::LpEnd {
            // Remaining opcodes are the DMALPEND family (checked by insn_len).
            lc: if opcode & 4 != 0 {
                LoopReg::Lc1
            } else {
                LoopReg::Lc0
            },
            cond: Cond::from_bits(opcode, "DMALPEND")?,
            forever: opcode & 0x10 == 0,
            jump: arg(1),
        },
    };
    Ok(insn)
}

/// Decode a whole program into `(offset, instruction)` pairs, stopping at the first error.
pub fn decode_all(bytes: &[u8]) -> Result<Vec<(usize, Insn)>, (usize, DecodeError)> {
    let mut out = Vec::new();
    let mut pos = 0;
    while pos < bytes.len() {
        let insn = decode(&bytes[pos..]).map_err(|e| (pos, e))?;
        out.push((pos, insn));
        pos += insn.len();
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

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
