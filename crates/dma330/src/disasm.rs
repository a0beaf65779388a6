// SPDX-License-Identifier: MIT OR Apache-2.0
//! Disassembler: bytes to the text syntax of [`crate::text`], which assembles back to the same
//! bytes.
//!
//! Every loop end whose target is an instruction boundary inside the program gets a label
//! `Lxxxx:` (xxxx = hexadecimal offset); any other target is printed as the raw jump distance.
//! Each instruction line carries a comment with its offset and bytes.

use std::fmt::{self, Write as _};

use crate::isa::{self, AddrReg, Insn, LoopReg, MovReg, PeriphCond, WfpMode};
use crate::DecodeError;

/// Bytes that do not disassemble.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum DisasmError {
    /// The bytes at `offset` are not an instruction.
    #[error("at offset {offset:#x}")]
    Decode {
        /// Offset of the bad instruction.
        offset: usize,
        /// What is wrong with it.
        source: DecodeError,
    },
}

fn lc(l: LoopReg) -> &'static str {
    match l {
        LoopReg::Lc0 => "LC0",
        LoopReg::Lc1 => "LC1",
    }
}

fn addr_reg(r: AddrReg) -> &'static str {
    match r {
        AddrReg::Sar => "SAR",
        AddrReg::Dar => "DAR",
    }
}

fn pc_suffix(c: PeriphCond) -> &'static str {
    match c {
        PeriphCond::Single => "S",
        PeriphCond::Burst => "B",
    }
}

/// Text of one instruction; a loop end shows its raw jump distance.
impl fmt::Display for Insn {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match *self {
            Insn::AddH { reg, imm } => write!(f, "DMAADDH {}, {imm:#06x}", addr_reg(reg)),
            Insn::AdNH { reg, imm } => write!(f, "DMAADNH {}, {imm:#06x}", addr_reg(reg)),
            Insn::End => f.write_str("DMAEND"),
            Insn::FlushP { periph } => write!(f, "DMAFLUSHP {}", periph.get()),
            Insn::Go {
                channel,
                pc,
                non_secure,
            } => {
                write!(
                    f,
                    "DMAGO C{}, {pc:#010x}{}",
                    channel.get(),
                    if non_secure { ", ns" } else { "" }
                )
            }
            Insn::Kill => f.write_str("DMAKILL"),
            Insn::Ld { cond } => write!(f, "DMALD{}", cond.suffix()),
            Insn::LdP { cond, periph } => write!(f, "DMALDP{} {}", pc_suffix(cond), periph.get()),
            Insn::Lp { lc: l, count } => write!(f, "DMALP {}, {}", lc(l), count.get()),
            Insn::LpEnd {
                lc: l,
                cond,
                forever,
                jump,
            } => {
                write!(f, "DMALPEND{} {}, {jump}", cond.suffix(), lc(l))?;
                if forever {
                    f.write_str(", forever")?;
                }
                Ok(())
            }
            Insn::Mov { reg, imm } => {
                let r = match reg {
                    MovReg::Sar => "SAR",
                    MovReg::Ccr => "CCR",
                    MovReg::Dar => "DAR",
                };
                write!(f, "DMAMOV {r}, {imm:#010x}")
            }
            Insn::Nop => f.write_str("DMANOP"),
            Insn::Rmb => f.write_str("DMARMB"),
            Insn::Sev { event } => write!(f, "DMASEV {}", event.get()),
            Insn::St { cond } => write!(f, "DMAST{}", cond.suffix()),
            Insn::StP { cond, periph } => write!(f, "DMASTP{} {}", pc_suffix(cond), periph.get()),
            Insn::StZ => f.write_str("DMASTZ"),
            Insn::Wfe { event, invalidate } => {
                write!(
                    f,
                    "DMAWFE {}{}",
                    event.get(),
                    if invalidate { ", invalid" } else { "" }
                )
            }
            Insn::Wfp { periph, mode } => {
                let m = match mode {
                    WfpMode::Single => "single",
                    WfpMode::Burst => "burst",
                    WfpMode::Periph => "periph",
                };
                write!(f, "DMAWFP {}, {m}", periph.get())
            }
            Insn::Wmb => f.write_str("DMAWMB"),
        }
    }
}

/// The label name the disassembler gives offset `off`.
pub fn label_name(off: usize) -> String {
    format!("L{off:04x}")
}

/// Disassemble a whole program.
pub fn disassemble(bytes: &[u8]) -> Result<String, DisasmError> {
    let insns = isa::decode_all(bytes)
        .map_err(|(offset, source)| DisasmError::Decode { offset, source })?;
    let target_of = |off: usize, insn: &Insn| match *insn {
        Insn::LpEnd { jump, .. } => off
            .checked_sub(usize::from(jump))
            .filter(|t| insns.binary_search_by_key(t, |(o, _)| *o).is_ok()),
        _ => None,
    };
    let mut targets: Vec<usize> = insns.iter().filter_map(|(o, i)| target_of(*o, i)).collect();
    targets.sort_unstable();
    targets.dedup();
    let mut out = String::new();
    for (off, insn) in &insns {
        if targets.binary_search(off).is_ok() {
            // Writing to a String cannot fail.
            let _ = writeln!(out, "{}:", label_name(*off));
        }
        let text = match (insn, target_of(*off, insn)) {
            (
                Insn::LpEnd {
                    lc: l,
                    cond,
                    forever,
                    ..
                },
                Some(t),
            ) => format!(
                "DMALPEND{} {}, {}{}",
                cond.suffix(),
                lc(*l),
                label_name(t),
                if *forever { ", forever" } else { "" }
            ),
            _ => insn.to_string(),
        };
        let hex: Vec<String> = bytes[*off..off + insn.len()]
            .iter()
            .map(|b| format!("{b:02x}"))
            .collect();
        let _ = writeln!(out, "    {text:<32} ; {off:04x}: {}", hex.join(" "));
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn labels_for_loop_targets() {
        let code = [0x20, 0x3f, 0x04, 0x08, 0x38, 0x02, 0x00];
        let text = disassemble(&code).unwrap();
        let lines: Vec<&str> = text.lines().collect();
        assert_eq!(
            lines[0].trim_end(),
            "    DMALP LC0, 64                    ; 0000: 20 3f"
        );
        assert_eq!(lines[1], "L0002:");
        assert!(
            lines[4].starts_with("    DMALPEND LC0, L0002 "),
            "{}",
            lines[4]
        );
        assert!(lines[5].starts_with("    DMAEND "));
    }

    #[test]
    fn target_outside_the_program_stays_numeric() {
        let text = disassemble(&[0x18, 0x38, 0x09]).unwrap();
        assert!(text.contains("DMALPEND LC0, 9 "), "{text}");
    }

    #[test]
    fn bad_bytes_name_the_offset() {
        assert_eq!(
            disassemble(&[0x18, 0xff]),
            Err(DisasmError::Decode {
                offset: 1,
                source: DecodeError::Undefined { opcode: 0xff }
            })
        );
    }
}
