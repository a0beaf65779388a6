// SPDX-License-Identifier: MIT OR Apache-2.0
//! Decoding bytes into [`Insn`]s, with the operand checks QEMU's model faults on.

use super::{
    AddrReg, Channel, Cond, Event, Insn, LoopCount, LoopReg, MovReg, Periph, PeriphCond, WfpMode,
};
use crate::error::DecodeError;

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
