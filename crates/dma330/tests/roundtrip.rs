// SPDX-License-Identifier: MIT OR Apache-2.0
//! Property tests: encode → decode → disassemble → assemble round trips, and generated copies
//! moving exactly the requested bytes.
#![allow(clippy::tests_outside_test_module)] // an integration-test crate is all test code

use dma330::ccr::BeatSize;
use dma330::disasm::disassemble;
use dma330::gen::{self, CopyOptions};
use dma330::interp::{self, Config, Memory, Stop, VecMemory};
use dma330::isa::{
    decode, decode_all, AddrReg, Channel, Cond, Event, Insn, LoopCount, LoopReg, MovReg, Periph,
    PeriphCond, WfpMode,
};
use dma330::text::assemble;
use proptest::prelude::*;

fn cond() -> impl Strategy<Value = Cond> {
    prop_oneof![Just(Cond::Always), Just(Cond::Single), Just(Cond::Burst)]
}
fn lc() -> impl Strategy<Value = LoopReg> {
    prop_oneof![Just(LoopReg::Lc0), Just(LoopReg::Lc1)]
}
fn areg() -> impl Strategy<Value = AddrReg> {
    prop_oneof![Just(AddrReg::Sar), Just(AddrReg::Dar)]
}
fn pcond() -> impl Strategy<Value = PeriphCond> {
    prop_oneof![Just(PeriphCond::Single), Just(PeriphCond::Burst)]
}
fn periph() -> impl Strategy<Value = Periph> {
    (0u16..32).prop_map(|n| Periph::new(n).unwrap())
}
fn event() -> impl Strategy<Value = Event> {
    (0u16..32).prop_map(|n| Event::new(n).unwrap())
}

fn insn() -> impl Strategy<Value = Insn> {
    prop_oneof![
        (areg(), any::<u16>()).prop_map(|(reg, imm)| Insn::AddH { reg, imm }),
        (areg(), any::<u16>()).prop_map(|(reg, imm)| Insn::AdNH { reg, imm }),
        Just(Insn::End),
        periph().prop_map(|periph| Insn::FlushP { periph }),
        (0u16..8, any::<u32>(), any::<bool>()).prop_map(|(c, pc, non_secure)| Insn::Go {
            channel: Channel::new(c).unwrap(),
            pc,
            non_secure
        }),
        Just(Insn::Kill),
        cond().prop_map(|cond| Insn::Ld { cond }),
        (pcond(), periph()).prop_map(|(cond, periph)| Insn::LdP { cond, periph }),
        (lc(), 1u16..=256).prop_map(|(lc, n)| Insn::Lp {
            lc,
            count: LoopCount::new(n).unwrap()
        }),
        (lc(), cond(), any::<bool>(), any::<u8>())
            .prop_filter("encodes as DMASTP", |(lc, c, f, _)| !(*f
                && *lc == LoopReg::Lc0
                && *c != Cond::Always))
            .prop_map(|(lc, cond, forever, jump)| Insn::LpEnd {
                lc,
                cond,
                forever,
                jump
            }),
        (
            prop_oneof![Just(MovReg::Sar), Just(MovReg::Ccr), Just(MovReg::Dar)],
            any::<u32>()
        )
            .prop_map(|(reg, imm)| Insn::Mov { reg, imm }),
        Just(Insn::Nop),
        Just(Insn::Rmb),
        event().prop_map(|event| Insn::Sev { event }),
        cond().prop_map(|cond| Insn::St { cond }),
        (pcond(), periph()).prop_map(|(cond, periph)| Insn::StP { cond, periph }),
        Just(Insn::StZ),
        (event(), any::<bool>()).prop_map(|(event, invalidate)| Insn::Wfe { event, invalidate }),
        (
            periph(),
            prop_oneof![
                Just(WfpMode::Single),
                Just(WfpMode::Burst),
                Just(WfpMode::Periph)
            ]
        )
            .prop_map(|(periph, mode)| Insn::Wfp { periph, mode }),
        Just(Insn::Wmb),
    ]
}

proptest! {
    #[test]
    fn single_instruction_round_trip(i in insn()) {
        let bytes = i.to_bytes().unwrap();
        prop_assert_eq!(bytes.len(), i.len());
        prop_assert_eq!(decode(&bytes).unwrap(), i);
        prop_assert_eq!(assemble(&i.to_string()).unwrap(), bytes);
    }

    #[test]
    fn program_round_trip(prog in prop::collection::vec(insn(), 0..60)) {
        let mut bytes = Vec::new();
        for i in &prog {
            i.encode(&mut bytes).unwrap();
        }
        let decoded: Vec<Insn> = decode_all(&bytes).unwrap().into_iter().map(|(_, i)| i).collect();
        prop_assert_eq!(&decoded, &prog);
        let text = disassemble(&bytes).unwrap();
        prop_assert_eq!(assemble(&text).unwrap(), bytes);
    }

    #[test]
    fn arbitrary_bytes_never_panic(bytes in prop::collection::vec(any::<u8>(), 0..64)) {
        // Whatever decodes must re-encode to the same bytes and survive the text round trip.
        if let Ok(list) = decode_all(&bytes) {
            let mut again = Vec::new();
            for (_, i) in &list {
                i.encode(&mut again).unwrap();
            }
            prop_assert_eq!(&again, &bytes);
            prop_assert_eq!(assemble(&disassemble(&bytes).unwrap()).unwrap(), bytes);
        }
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(48))]

    #[test]
    fn generated_copies_move_exactly_the_requested_bytes(
        len in 0u32..70_000,
        src_off in 0u32..16,
        dst_off in 0u32..16,
        beat in prop_oneof![Just(BeatSize::B1), Just(BeatSize::B2), Just(BeatSize::B4), Just(BeatSize::B8)],
        burst_len in 1u8..=16,
    ) {
        const BASE: u32 = 0x3000_0000;
        let (src, dst) = (BASE + 0x1000 + src_off, BASE + 0x2_0000 + dst_off);
        let opts = CopyOptions { max_beat: beat, burst_len, ..CopyOptions::default() };
        let code = gen::copy(src, dst, len, &opts).unwrap();
        let mut mem = VecMemory::new(BASE, 0x4_0000);
        mem.write(BASE, &code).unwrap();
        let data: Vec<u8> = (0..len).map(|i| (i * 7 + 3) as u8 | 1).collect();
        mem.write(src, &data).unwrap();
        let (ch, stop, _) = interp::run_program(BASE, &Config::cyclone_v(), &mut mem);
        prop_assert_eq!(stop, Stop::Stopped);
        prop_assert!(mem.slice(dst, len as usize) == data.as_slice());
        prop_assert!(mem.slice(dst + len, 32).iter().all(|&b| b == 0));
        prop_assert!(mem.slice(BASE + 0x2_0000, dst_off as usize).iter().all(|&b| b == 0));
        prop_assert_eq!((ch.sar, ch.dar), (src + len, dst + len));
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(200))]

    #[test]
    fn random_programs_never_panic_the_interpreter(
        code in prop::collection::vec(any::<u8>(), 1..96),
        ccr in any::<u32>(),
    ) {
        const BASE: u32 = 0x3000_0000;
        let mut mem = VecMemory::new(BASE, 0x1000);
        // Give loads and stores a valid CCR and addresses half of the time.
        let mut prog = Insn::Mov { reg: MovReg::Ccr, imm: ccr & 0x7fff_ffff }.to_bytes().unwrap();
        prog.extend(Insn::Mov { reg: MovReg::Sar, imm: BASE + 0x800 }.to_bytes().unwrap());
        prog.extend(Insn::Mov { reg: MovReg::Dar, imm: BASE + 0xc00 }.to_bytes().unwrap());
        prog.extend(&code);
        mem.write(BASE, &prog).unwrap();
        let cfg = Config { step_limit: 5_000, ..Config::cyclone_v() };
        let (ch, stop, _) = interp::run_program(BASE, &cfg, &mut mem);
        match stop {
            Stop::Faulted { fault, pc } => prop_assert!(fault != 0 && pc == ch.pc),
            Stop::Stopped | Stop::WaitingEvent(_) | Stop::WaitingPeriph(_) => {}
        }
    }

    #[test]
    fn random_register_writes_never_panic_the_model(
        writes in prop::collection::vec((0usize..1024, any::<u32>()), 0..40),
    ) {
        use dma330::sim::Dmac;
        use fpga_regs::RegisterBus;
        const BASE: u32 = 0x3000_0000;
        let mut mem = VecMemory::new(BASE, 0x1000);
        mem.write(BASE, &[0x18, 0x34, 0x08, 0x00]).unwrap();
        let d = Dmac::new(mem, Config { step_limit: 5_000, ..Config::cyclone_v() });
        for (word, value) in writes {
            let off = word * 4;
            // Point debug commands at the program now and then.
            let value = if off == dma330::regs::DBGINST1 { BASE + (value & 3) } else { value };
            d.write32(off, value).unwrap();
            for r in (0..1024).step_by(97) {
                d.read32(r * 4).unwrap();
            }
        }
    }
}
