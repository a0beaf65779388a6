// SPDX-License-Identifier: MIT OR Apache-2.0
//! Golden encodings of every instruction, from the TRM instruction table (`platform.md` §B.3):
//! text → bytes, typed value → bytes, bytes → typed value, bytes → text.
#![allow(clippy::tests_outside_test_module)] // an integration-test crate is all test code

use dma330::disasm::disassemble;
use dma330::isa::{
    decode, AddrReg, Channel, Cond, Event, Insn, LoopCount, LoopReg, MovReg, Periph, PeriphCond,
    WfpMode,
};
use dma330::text::assemble;

fn p(n: u16) -> Periph {
    Periph::new(n).unwrap()
}
fn e(n: u16) -> Event {
    Event::new(n).unwrap()
}

fn golden() -> Vec<(&'static str, Insn, Vec<u8>)> {
    use Cond::*;
    use LoopReg::*;
    let lpend = |lc, cond, forever, jump| Insn::LpEnd {
        lc,
        cond,
        forever,
        jump,
    };
    vec![
        (
            "DMAADDH SAR, 0x1234",
            Insn::AddH {
                reg: AddrReg::Sar,
                imm: 0x1234,
            },
            vec![0x54, 0x34, 0x12],
        ),
        (
            "DMAADDH DAR, 0xffff",
            Insn::AddH {
                reg: AddrReg::Dar,
                imm: 0xffff,
            },
            vec![0x56, 0xff, 0xff],
        ),
        (
            "DMAADNH SAR, 0x0010",
            Insn::AdNH {
                reg: AddrReg::Sar,
                imm: 0x10,
            },
            vec![0x5c, 0x10, 0x00],
        ),
        (
            "DMAADNH DAR, 0x8000",
            Insn::AdNH {
                reg: AddrReg::Dar,
                imm: 0x8000,
            },
            vec![0x5e, 0x00, 0x80],
        ),
        ("DMAEND", Insn::End, vec![0x00]),
        (
            "DMAFLUSHP 5",
            Insn::FlushP { periph: p(5) },
            vec![0x35, 0x28],
        ),
        (
            "DMAGO C3, 0x30000000",
            Insn::Go {
                channel: Channel::new(3).unwrap(),
                pc: 0x3000_0000,
                non_secure: false,
            },
            vec![0xa0, 0x03, 0x00, 0x00, 0x00, 0x30],
        ),
        (
            "DMAGO C7, 0x12345678, ns",
            Insn::Go {
                channel: Channel::new(7).unwrap(),
                pc: 0x1234_5678,
                non_secure: true,
            },
            vec![0xa2, 0x07, 0x78, 0x56, 0x34, 0x12],
        ),
        ("DMAKILL", Insn::Kill, vec![0x01]),
        ("DMALD", Insn::Ld { cond: Always }, vec![0x04]),
        ("DMALDS", Insn::Ld { cond: Single }, vec![0x05]),
        ("DMALDB", Insn::Ld { cond: Burst }, vec![0x07]),
        (
            "DMALDPS 7",
            Insn::LdP {
                cond: PeriphCond::Single,
                periph: p(7),
            },
            vec![0x25, 0x38],
        ),
        (
            "DMALDPB 31",
            Insn::LdP {
                cond: PeriphCond::Burst,
                periph: p(31),
            },
            vec![0x27, 0xf8],
        ),
        (
            "DMALP LC0, 256",
            Insn::Lp {
                lc: Lc0,
                count: LoopCount::new(256).unwrap(),
            },
            vec![0x20, 0xff],
        ),
        (
            "DMALP LC1, 1",
            Insn::Lp {
                lc: Lc1,
                count: LoopCount::new(1).unwrap(),
            },
            vec![0x22, 0x00],
        ),
        (
            "DMALPEND LC0, 2",
            lpend(Lc0, Always, false, 2),
            vec![0x38, 0x02],
        ),
        (
            "DMALPEND LC1, 255",
            lpend(Lc1, Always, false, 255),
            vec![0x3c, 0xff],
        ),
        (
            "DMALPENDS LC0, 4",
            lpend(Lc0, Single, false, 4),
            vec![0x39, 0x04],
        ),
        (
            "DMALPENDB LC0, 4",
            lpend(Lc0, Burst, false, 4),
            vec![0x3b, 0x04],
        ),
        (
            "DMALPENDS LC1, 4",
            lpend(Lc1, Single, false, 4),
            vec![0x3d, 0x04],
        ),
        (
            "DMALPENDB LC1, 4",
            lpend(Lc1, Burst, false, 4),
            vec![0x3f, 0x04],
        ),
        (
            "DMALPEND LC0, 1, forever",
            lpend(Lc0, Always, true, 1),
            vec![0x28, 0x01],
        ),
        (
            "DMALPEND LC1, 1, forever",
            lpend(Lc1, Always, true, 1),
            vec![0x2c, 0x01],
        ),
        (
            "DMALPENDS LC1, 1, forever",
            lpend(Lc1, Single, true, 1),
            vec![0x2d, 0x01],
        ),
        (
            "DMALPENDB LC1, 1, forever",
            lpend(Lc1, Burst, true, 1),
            vec![0x2f, 0x01],
        ),
        (
            "DMAMOV SAR, 0xfffc1000",
            Insn::Mov {
                reg: MovReg::Sar,
                imm: 0xfffc_1000,
            },
            vec![0xbc, 0, 0x00, 0x10, 0xfc, 0xff],
        ),
        (
            "DMAMOV CCR, 0x007d41f5",
            Insn::Mov {
                reg: MovReg::Ccr,
                imm: 0x007d_41f5,
            },
            vec![0xbc, 1, 0xf5, 0x41, 0x7d, 0x00],
        ),
        (
            "DMAMOV DAR, 0x00000000",
            Insn::Mov {
                reg: MovReg::Dar,
                imm: 0,
            },
            vec![0xbc, 2, 0, 0, 0, 0],
        ),
        ("DMANOP", Insn::Nop, vec![0x18]),
        ("DMARMB", Insn::Rmb, vec![0x12]),
        ("DMASEV 0", Insn::Sev { event: e(0) }, vec![0x34, 0x00]),
        ("DMASEV 31", Insn::Sev { event: e(31) }, vec![0x34, 0xf8]),
        ("DMAST", Insn::St { cond: Always }, vec![0x08]),
        ("DMASTS", Insn::St { cond: Single }, vec![0x09]),
        ("DMASTB", Insn::St { cond: Burst }, vec![0x0b]),
        (
            "DMASTPS 3",
            Insn::StP {
                cond: PeriphCond::Single,
                periph: p(3),
            },
            vec![0x29, 0x18],
        ),
        (
            "DMASTPB 0",
            Insn::StP {
                cond: PeriphCond::Burst,
                periph: p(0),
            },
            vec![0x2b, 0x00],
        ),
        ("DMASTZ", Insn::StZ, vec![0x0c]),
        (
            "DMAWFE 4",
            Insn::Wfe {
                event: e(4),
                invalidate: false,
            },
            vec![0x36, 0x20],
        ),
        (
            "DMAWFE 4, invalid",
            Insn::Wfe {
                event: e(4),
                invalidate: true,
            },
            vec![0x36, 0x22],
        ),
        (
            "DMAWFP 1, single",
            Insn::Wfp {
                periph: p(1),
                mode: WfpMode::Single,
            },
            vec![0x30, 0x08],
        ),
        (
            "DMAWFP 1, periph",
            Insn::Wfp {
                periph: p(1),
                mode: WfpMode::Periph,
            },
            vec![0x31, 0x08],
        ),
        (
            "DMAWFP 1, burst",
            Insn::Wfp {
                periph: p(1),
                mode: WfpMode::Burst,
            },
            vec![0x32, 0x08],
        ),
        ("DMAWMB", Insn::Wmb, vec![0x13]),
    ]
}

#[test]
fn every_instruction_has_its_trm_encoding() {
    for (text, insn, bytes) in golden() {
        assert_eq!(insn.to_bytes().unwrap(), bytes, "encode {text}");
        assert_eq!(insn.len(), bytes.len(), "len {text}");
        assert_eq!(decode(&bytes).unwrap(), insn, "decode {text}");
        assert_eq!(assemble(text).unwrap(), bytes, "assemble {text}");
        assert_eq!(insn.to_string(), text, "display {text}");
        // The disassembly of the single instruction assembles back to it.
        assert_eq!(
            assemble(&disassemble(&bytes).unwrap()).unwrap(),
            bytes,
            "disasm {text}"
        );
    }
}

#[test]
fn golden_table_covers_every_mnemonic() {
    let table = golden();
    for m in [
        "DMAADDH",
        "DMAADNH",
        "DMAEND",
        "DMAFLUSHP",
        "DMAGO",
        "DMAKILL",
        "DMALD",
        "DMALDS",
        "DMALDB",
        "DMALDPS",
        "DMALDPB",
        "DMALP",
        "DMALPEND",
        "DMALPENDS",
        "DMALPENDB",
        "DMAMOV",
        "DMANOP",
        "DMARMB",
        "DMASEV",
        "DMAST",
        "DMASTS",
        "DMASTB",
        "DMASTPS",
        "DMASTPB",
        "DMASTZ",
        "DMAWFE",
        "DMAWFP",
        "DMAWMB",
    ] {
        assert!(
            table.iter().any(|(t, _, _)| t.split(' ').next() == Some(m)),
            "{m} missing"
        );
    }
}

#[test]
fn overlapping_and_reserved_encodings() {
    // 0x29/0x2B are DMASTP, never a forever DMALPEND on LC0.
    assert!(matches!(decode(&[0x29, 0x08]).unwrap(), Insn::StP { .. }));
    let forever_s = Insn::LpEnd {
        lc: LoopReg::Lc0,
        cond: Cond::Single,
        forever: true,
        jump: 1,
    };
    assert!(forever_s.to_bytes().is_err());
    // Reserved operand bits are invalid operands (QEMU faults them with operand_invalid).
    for bad in [
        [0x34, 0x01],
        [0x35, 0x04],
        [0x36, 0x01],
        [0x30, 0x02],
        [0x25, 0x01],
        [0x33, 0x00],
    ] {
        assert!(
            matches!(
                decode(&bad),
                Err(dma330::DecodeError::InvalidOperand { .. })
            ),
            "{bad:02x?}"
        );
    }
    assert!(matches!(
        decode(&[0xbc, 3, 0, 0, 0, 0]),
        Err(dma330::DecodeError::InvalidOperand { .. })
    ));
    assert!(matches!(
        decode(&[0xa0, 8, 0, 0, 0, 0]),
        Err(dma330::DecodeError::InvalidOperand { .. })
    ));
    assert!(matches!(
        decode(&[0x06]),
        Err(dma330::DecodeError::InvalidOperand { .. })
    ));
}
