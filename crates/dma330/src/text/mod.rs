// SPDX-License-Identifier: MIT OR Apache-2.0
//! Text assembler for DMA-330 programs.
//!
//! Syntax: one instruction per line with TRM mnemonics, operands separated by commas, `;`
//! starts a comment, `label:` binds a label (an instruction may follow on the same line).
//! Mnemonics and keywords are case-insensitive, labels are not. Numbers are decimal or `0x`
//! hexadecimal.
//!
//! ```text
//! DMAMOV SAR|CCR|DAR, imm32        DMALP LC0|LC1, count (1..=256)
//! DMALPEND[S|B] LC0|LC1, label[, forever]   (a number instead of a label is the raw distance)
//! DMALD[S|B]  DMAST[S|B]  DMASTZ   DMALDPS|DMALDPB p   DMASTPS|DMASTPB p
//! DMAWFP p, single|burst|periph    DMAFLUSHP p   DMASEV e   DMAWFE e[, invalid]
//! DMAGO Cn, addr[, ns]             DMAADDH|DMAADNH SAR|DAR, imm16
//! DMAEND  DMAKILL  DMANOP  DMARMB  DMAWMB
//! ```

use std::collections::HashMap;

mod error;

pub use error::TextError;

use crate::isa::{
    AddrReg, Channel, Cond, Event, Insn, LoopCount, LoopReg, MovReg, Periph, PeriphCond, WfpMode,
};

/// A parsed line's instruction with its loop target still symbolic.
enum Target {
    Label(String),
    Raw(u8),
}

struct Parsed {
    line: usize,
    insn: Insn,
    target: Option<Target>,
}

fn is_ident(s: &str) -> bool {
    let mut chars = s.chars();
    chars
        .next()
        .is_some_and(|c| c.is_ascii_alphabetic() || c == '_' || c == '.')
        && chars.all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '.')
}

fn parse_number(s: &str) -> Option<u64> {
    let s = s.trim();
    match s.strip_prefix("0x").or_else(|| s.strip_prefix("0X")) {
        Some(hex) => u64::from_str_radix(hex, 16).ok(),
        None if s.bytes().all(|b| b.is_ascii_digit()) => s.parse().ok(),
        None => None,
    }
}

struct Line<'a> {
    line: usize,
    mnemonic: &'a str,
    ops: Vec<&'a str>,
}

impl Line<'_> {
    fn bad(&self, i: usize, expected: &'static str) -> TextError {
        TextError::BadOperand {
            line: self.line,
            operand: self.ops[i].to_owned(),
            expected,
        }
    }
    fn count(&self, min: usize, max: usize, expected: &'static str) -> Result<(), TextError> {
        if (min..=max).contains(&self.ops.len()) {
            Ok(())
        } else {
            let mnemonic = self.mnemonic.to_ascii_uppercase();
            Err(TextError::OperandCount {
                line: self.line,
                mnemonic,
                expected,
                found: self.ops.len(),
            })
        }
    }
    fn number(&self, i: usize, max: u64, expected: &'static str) -> Result<u64, TextError> {
        parse_number(self.ops[i])
            .filter(|&v| v <= max)
            .ok_or_else(|| self.bad(i, expected))
    }
    /// [`Self::number`] in the operand's type (`max` fits it, so the conversion cannot fail).
    fn number_as<T: TryFrom<u64>>(
        &self,
        i: usize,
        max: u64,
        expected: &'static str,
    ) -> Result<T, TextError> {
        T::try_from(self.number(i, max, expected)?).map_err(|_| self.bad(i, expected))
    }
    fn keyword(
        &self,
        i: usize,
        words: &[&str],
        expected: &'static str,
    ) -> Result<usize, TextError> {
        let w = self.ops[i];
        words
            .iter()
            .position(|k| k.eq_ignore_ascii_case(w))
            .ok_or_else(|| self.bad(i, expected))
    }
    fn flag(&self, i: usize, word: &'static str) -> Result<bool, TextError> {
        match self.ops.get(i) {
            None => Ok(false),
            Some(_) => self.keyword(i, &[word], word).map(|_| true),
        }
    }
    fn periph(&self, i: usize) -> Result<Periph, TextError> {
        let v = self.number_as(i, 31, "a peripheral number 0..=31")?;
        Periph::new(v).map_err(|_| self.bad(i, "a peripheral number 0..=31"))
    }
    fn event(&self, i: usize) -> Result<Event, TextError> {
        let v = self.number_as(i, 31, "an event number 0..=31")?;
        Event::new(v).map_err(|_| self.bad(i, "an event number 0..=31"))
    }
    fn lc(&self, i: usize) -> Result<LoopReg, TextError> {
        Ok([LoopReg::Lc0, LoopReg::Lc1][self.keyword(i, &["LC0", "LC1"], "LC0 or LC1")?])
    }
    fn addr_reg(&self, i: usize) -> Result<AddrReg, TextError> {
        Ok([AddrReg::Sar, AddrReg::Dar][self.keyword(i, &["SAR", "DAR"], "SAR or DAR")?])
    }
}

fn parse_insn(l: &Line<'_>) -> Result<(Insn, Option<Target>), TextError> {
    let m = l.mnemonic.to_ascii_uppercase();
    let cond = |s: &str| match s {
        "" => Some(Cond::Always),
        "S" => Some(Cond::Single),
        "B" => Some(Cond::Burst),
        _ => None,
    };
    let pcond = |s: &str| match s {
        "S" => Some(PeriphCond::Single),
        "B" => Some(PeriphCond::Burst),
        _ => None,
    };
    let none = |insn: Insn| l.count(0, 0, "no operands").map(|_| (insn, None));
    if let Some(p) = m.strip_prefix("DMALPEND").and_then(cond) {
        l.count(2, 3, "a loop counter, a label and optionally 'forever'")?;
        let lc = l.lc(0)?;
        let op = l.ops[1];
        let target = if is_ident(op) {
            Target::Label(op.to_owned())
        } else {
            Target::Raw(l.number_as(1, 255, "a label or a jump distance 0..=255")?)
        };
        let forever = l.flag(2, "forever")?;
        return Ok((
            Insn::LpEnd {
                lc,
                cond: p,
                forever,
                jump: 0,
            },
            Some(target),
        ));
    }
    if let Some(c) = m.strip_prefix("DMALDP").and_then(pcond) {
        l.count(1, 1, "a peripheral")?;
        return Ok((
            Insn::LdP {
                cond: c,
                periph: l.periph(0)?,
            },
            None,
        ));
    }
    if let Some(c) = m.strip_prefix("DMASTP").and_then(pcond) {
        l.count(1, 1, "a peripheral")?;
        return Ok((
            Insn::StP {
                cond: c,
                periph: l.periph(0)?,
            },
            None,
        ));
    }
    let insn = match m.as_str() {
        "DMAEND" => return none(Insn::End),
        "DMAKILL" => return none(Insn::Kill),
        "DMANOP" => return none(Insn::Nop),
        "DMARMB" => return none(Insn::Rmb),
        "DMAWMB" => return none(Insn::Wmb),
        "DMASTZ" => return none(Insn::StZ),
        "DMALD" | "DMALDS" | "DMALDB" => {
            return none(Insn::Ld {
                cond: cond(&m[5..]).unwrap_or(Cond::Always),
            })
        }
        "DMAST" | "DMASTS" | "DMASTB" => {
            return none(Insn::St {
                cond: cond(&m[5..]).unwrap_or(Cond::Always),
            })
        }
        "DMAMOV" => {
            l.count(2, 2, "a register and a 32-bit value")?;
            let reg = [MovReg::Sar, MovReg::Ccr, MovReg::Dar]
                [l.keyword(0, &["SAR", "CCR", "DAR"], "SAR, CCR or DAR")?];
            Insn::Mov {
                reg,
                imm: l.number_as(1, u64::from(u32::MAX), "a 32-bit value")?,
            }
        }
        "DMAADDH" | "DMAADNH" => {
            l.count(2, 2, "a register and a 16-bit value")?;
            let (reg, imm) = (l.addr_reg(0)?, l.number_as(1, 0xffff, "a 16-bit value")?);
            if m == "DMAADDH" {
                Insn::AddH { reg, imm }
            } else {
                Insn::AdNH { reg, imm }
            }
        }
        "DMALP" => {
            l.count(2, 2, "a loop counter and an iteration count")?;
            let lc = l.lc(0)?;
            let n = l.number_as(1, 256, "an iteration count 1..=256")?;
            let count = LoopCount::new(n).map_err(|_| l.bad(1, "an iteration count 1..=256"))?;
            Insn::Lp { lc, count }
        }
        "DMAFLUSHP" => {
            l.count(1, 1, "a peripheral")?;
            Insn::FlushP {
                periph: l.periph(0)?,
            }
        }
        "DMAWFP" => {
            l.count(2, 2, "a peripheral and single, burst or periph")?;
            let modes = [WfpMode::Single, WfpMode::Burst, WfpMode::Periph];
            let mode =
                modes[l.keyword(1, &["single", "burst", "periph"], "single, burst or periph")?];
            Insn::Wfp {
                periph: l.periph(0)?,
                mode,
            }
        }
        "DMASEV" => {
            l.count(1, 1, "an event")?;
            Insn::Sev { event: l.event(0)? }
        }
        "DMAWFE" => {
            l.count(1, 2, "an event and optionally 'invalid'")?;
            Insn::Wfe {
                event: l.event(0)?,
                invalidate: l.flag(1, "invalid")?,
            }
        }
        "DMAGO" => {
            l.count(2, 3, "a channel Cn, an address and optionally 'ns'")?;
            let ch = l.ops[0];
            let channel = ch
                .strip_prefix(['C', 'c'])
                .and_then(parse_number)
                .and_then(|n| Channel::new(u16::try_from(n).ok()?).ok())
                .ok_or_else(|| l.bad(0, "a channel C0..C7"))?;
            let pc = l.number_as(1, u64::from(u32::MAX), "a 32-bit address")?;
            Insn::Go {
                channel,
                pc,
                non_secure: l.flag(2, "ns")?,
            }
        }
        _ => {
            return Err(TextError::UnknownMnemonic {
                line: l.line,
                mnemonic: l.mnemonic.to_owned(),
            })
        }
    };
    Ok((insn, None))
}

/// Assemble source text into program bytes.
pub fn assemble(src: &str) -> Result<Vec<u8>, TextError> {
    let mut parsed: Vec<(usize, Parsed)> = Vec::new();
    let mut labels: HashMap<String, (usize, usize)> = HashMap::new();
    let mut offset = 0usize;
    for (idx, raw) in src.lines().enumerate() {
        let line = idx + 1;
        let mut text = raw.split(';').next().unwrap_or("").trim();
        if let Some((label, rest)) = text.split_once(':') {
            let label = label.trim();
            if !is_ident(label) {
                return Err(TextError::BadLabel {
                    line,
                    label: label.to_owned(),
                });
            }
            if let Some(&(_, first)) = labels.get(label) {
                return Err(TextError::DuplicateLabel {
                    line,
                    label: label.to_owned(),
                    first,
                });
            }
            labels.insert(label.to_owned(), (offset, line));
            text = rest.trim();
        }
        if text.is_empty() {
            continue;
        }
        let (mnemonic, rest) = text.split_once(char::is_whitespace).unwrap_or((text, ""));
        let rest = rest.trim();
        let ops = if rest.is_empty() {
            Vec::new()
        } else {
            rest.split(',').map(str::trim).collect()
        };
        let (insn, target) = parse_insn(&Line {
            line,
            mnemonic,
            ops,
        })?;
        parsed.push((offset, Parsed { line, insn, target }));
        offset += insn.len();
    }
    let mut out = Vec::with_capacity(offset);
    for (at, p) in parsed {
        let mut insn = p.insn;
        if let (Insn::LpEnd { jump, .. }, Some(target)) = (&mut insn, p.target) {
            *jump = match target {
                Target::Raw(j) => j,
                Target::Label(label) => {
                    let Some(&(to, _)) = labels.get(&label) else {
                        return Err(TextError::UndefinedLabel {
                            line: p.line,
                            label,
                        });
                    };
                    // A program is a few KiB: offsets are far below i64::MAX.
                    #[allow(clippy::cast_possible_wrap)]
                    let distance = at as i64 - to as i64;
                    u8::try_from(distance).map_err(|_| TextError::JumpRange {
                        line: p.line,
                        label,
                        distance,
                    })?
                }
            };
        }
        insn.encode(&mut out).map_err(|source| TextError::Isa {
            line: p.line,
            source,
        })?;
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn assembles_the_qemu_lab_program() {
        let src = "\
            ; qemu-lab §5 microcode\n\
            DMAMOV SAR, 0xfffc1000\n\
            DMAMOV DAR, 0xfffc2000\n\
            dmamov ccr, 0x007d41f5\n\
            DMALP LC0, 64\n\
            body: DMALD\n\
            DMAST\n\
            DMALPEND LC0, body ; back\n\
            DMAWMB\n\
            DMASEV 0\n\
            DMAEND\n";
        let code = assemble(src).unwrap();
        let expect = [
            0xbc, 0, 0, 0x10, 0xfc, 0xff, 0xbc, 2, 0, 0x20, 0xfc, 0xff, 0xbc, 1, 0xf5, 0x41, 0x7d,
            0, 0x20, 0x3f, 0x04, 0x08, 0x38, 0x02, 0x13, 0x34, 0x00, 0x00,
        ];
        assert_eq!(code, expect);
    }

    #[test]
    fn errors_name_the_line() {
        let e = |s: &str| assemble(s).unwrap_err();
        assert!(matches!(
            e("DMANOP\nDMAFOO"),
            TextError::UnknownMnemonic { line: 2, .. }
        ));
        assert!(matches!(
            e("DMAMOV XAR, 1"),
            TextError::BadOperand { line: 1, .. }
        ));
        assert!(matches!(
            e("DMALP LC0, 257"),
            TextError::BadOperand { line: 1, .. }
        ));
        assert!(matches!(
            e("DMASEV"),
            TextError::OperandCount {
                line: 1,
                found: 0,
                ..
            }
        ));
        assert!(matches!(
            e("\n\nDMALPEND LC0, nowhere"),
            TextError::UndefinedLabel { line: 3, .. }
        ));
        assert!(matches!(
            e("a:\na:"),
            TextError::DuplicateLabel {
                line: 2,
                first: 1,
                ..
            }
        ));
        assert!(matches!(
            e("DMALPEND LC0, x\nx:"),
            TextError::JumpRange {
                line: 1,
                distance: -2,
                ..
            }
        ));
        assert!(matches!(
            e("1x: DMANOP"),
            TextError::BadLabel { line: 1, .. }
        ));
        assert!(matches!(
            e("x: DMALPENDS LC0, x, forever"),
            TextError::Isa { line: 1, .. }
        ));
        assert!(matches!(
            e("DMAGO C8, 0"),
            TextError::BadOperand { line: 1, .. }
        ));
        assert!(matches!(
            e("DMAWFE 1, valid"),
            TextError::BadOperand { line: 1, .. }
        ));
        let far = format!("x:\n{}DMALPEND LC0, x", "DMANOP\n".repeat(256));
        assert!(matches!(
            e(&far),
            TextError::JumpRange {
                line: 258,
                distance: 256,
                ..
            }
        ));
    }
}
