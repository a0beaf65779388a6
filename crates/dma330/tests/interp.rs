// SPDX-License-Identifier: MIT OR Apache-2.0
//! Interpreter tests: generated copies of many sizes and alignments, loops, events, faults.
#![allow(clippy::tests_outside_test_module)] // an integration-test crate is all test code

use dma330::ccr::{BeatSize, Ccr};
use dma330::gen::{self, CopyOptions, PeriphDirection, FRAME_BYTES};
use dma330::interp::{self, ChannelState, Config, Memory, Shared, Stop, VecMemory};
use dma330::isa::{Cond, Event, Insn, LoopReg, MovReg, Periph};
use dma330::regs::{fault, ThreadState};
use dma330::ProgramBuilder;

const BASE: u32 = 0x3000_0000;
const PROG: u32 = BASE;
const SRC: u32 = BASE + 0x1_0000;

fn pattern(len: usize, seed: u32) -> Vec<u8> {
    let mut x = seed.wrapping_mul(2_654_435_761).wrapping_add(1);
    (0..len)
        .map(|_| {
            x ^= x << 13;
            x ^= x >> 17;
            x ^= x << 5;
            x as u8
        })
        .collect()
}

/// Run `code` at PROG over a memory holding `data` at `src`; returns memory and the stop.
fn exec(
    code: &[u8],
    mem_len: usize,
    src: u32,
    data: &[u8],
) -> (VecMemory, ChannelState, Stop, u32) {
    let mut mem = VecMemory::new(BASE, mem_len);
    mem.write(PROG, code).unwrap();
    mem.write(src, data).unwrap();
    let (ch, stop, ris) = interp::run_program(PROG, &Config::cyclone_v(), &mut mem);
    (mem, ch, stop, ris)
}

fn check_copy(len: u32, src_off: u32, dst_off: u32, opts: &CopyOptions) {
    let src = SRC + src_off;
    let dst = SRC + 0x20_0000 + dst_off;
    let data = pattern(len as usize, len ^ src_off << 8 ^ dst_off << 16);
    let code = gen::copy(src, dst, len, opts).unwrap();
    assert!(
        code.len() < 512,
        "program of {} bytes for {len}",
        code.len()
    );
    let (mem, ch, stop, ris) = exec(&code, 0x40_0000 + 64, src, &data);
    assert_eq!(stop, Stop::Stopped, "len {len} src+{src_off} dst+{dst_off}");
    assert!(
        mem.slice(dst, len as usize) == data.as_slice(),
        "data len {len} src+{src_off} dst+{dst_off}"
    );
    // Nothing around the destination was touched.
    assert!(mem
        .slice(dst - dst_off, dst_off as usize)
        .iter()
        .all(|&b| b == 0));
    assert!(mem.slice(dst + len, 16).iter().all(|&b| b == 0));
    assert_eq!(ch.sar, src + len);
    assert_eq!(ch.dar, dst + len);
    assert_eq!(ch.pc, PROG + code.len() as u32, "CPC after DMAEND");
    assert_eq!(ris, opts.event.map_or(0, Event::mask));
}

#[test]
fn copies_of_many_sizes_and_alignments() {
    let opts = CopyOptions::default();
    let sizes = [
        0u32,
        1,
        2,
        3,
        7,
        8,
        9,
        15,
        16,
        17,
        63,
        64,
        127,
        128,
        129,
        255,
        256,
        1000,
        4095,
        4096,
        4097,
        32_768 + 13,
    ];
    for &len in &sizes {
        for (s, d) in [
            (0, 0),
            (1, 1),
            (3, 3),
            (1, 0),
            (0, 5),
            (2, 6),
            (4, 0),
            (7, 1),
        ] {
            check_copy(len, s, d, &opts);
        }
    }
}

#[test]
fn large_copies_use_nested_loops() {
    let opts = CopyOptions {
        event: Some(Event::new(3).unwrap()),
        ..CopyOptions::default()
    };
    check_copy(FRAME_BYTES, 0, 0, &opts);
    check_copy(1 << 20, 0, 0, &opts);
    check_copy((1 << 20) - 3, 1, 2, &opts);
    // A misaligned 1 MiB copy falls back to byte beats: 65 536 bursts of 16 in LC1 x LC0.
    check_copy(1 << 20, 1, 0, &opts);
}

#[test]
fn copy_shapes_and_barriers() {
    for beat in [BeatSize::B1, BeatSize::B2, BeatSize::B4, BeatSize::B8] {
        for burst_len in [1u8, 2, 5, 16] {
            let opts = CopyOptions {
                max_beat: beat,
                burst_len,
                barrier_per_burst: burst_len == 5,
                ..CopyOptions::default()
            };
            for len in [1u32, 33, 1031, 5000] {
                check_copy(len, 0, 0, &opts);
                check_copy(len, 2, 6, &opts);
            }
        }
    }
}

#[test]
fn frame_copy_program_is_small_and_moves_a_frame() {
    let code = gen::frame_copy(SRC, SRC + 0x10_0000, &CopyOptions::default()).unwrap();
    // 2820 bursts of 128 B: LC1 11 x LC0 256 + LC0 4.
    assert!(code.len() < 64, "{} bytes", code.len());
    let data = pattern(FRAME_BYTES as usize, 7);
    let (mem, _, stop, _) = exec(&code, 0x20_0000, SRC, &data);
    assert_eq!(stop, Stop::Stopped);
    assert!(mem.slice(SRC + 0x10_0000, FRAME_BYTES as usize) == data.as_slice());
}

fn build(f: impl FnOnce(&mut ProgramBuilder)) -> Vec<u8> {
    let mut b = ProgramBuilder::new();
    f(&mut b);
    b.finish().unwrap()
}

/// The moves that start a memory-to-memory program: CCR, then source and destination.
fn movs(ccr: u32, sar: u32, dar: u32) -> [Insn; 3] {
    [
        Insn::Mov {
            reg: MovReg::Ccr,
            imm: ccr,
        },
        Insn::Mov {
            reg: MovReg::Sar,
            imm: sar,
        },
        Insn::Mov {
            reg: MovReg::Dar,
            imm: dar,
        },
    ]
}

fn push(b: &mut ProgramBuilder, insns: &[Insn]) {
    for &i in insns {
        b.push(i).unwrap();
    }
}

#[test]
fn loop_counts_are_exact() {
    // Count iterations with DMAADDH DAR, 1 in nested loops of every shape.
    for (outer, inner) in [
        (1u32, 1u32),
        (1, 256),
        (256, 1),
        (3, 7),
        (256, 256),
        (17, 200),
    ] {
        let code = build(|b| {
            push(
                b,
                &[Insn::Mov {
                    reg: MovReg::Dar,
                    imm: 0,
                }],
            );
            let o = b.loop_begin(LoopReg::Lc1, outer).unwrap();
            let i = b.loop_begin(LoopReg::Lc0, inner).unwrap();
            push(
                b,
                &[Insn::AddH {
                    reg: dma330::isa::AddrReg::Dar,
                    imm: 1,
                }],
            );
            b.loop_end(i).unwrap();
            b.loop_end(o).unwrap();
            push(b, &[Insn::End]);
        });
        let (_, ch, stop, _) = exec(&code, 0x1000, PROG + 0x800, &[]);
        assert_eq!(stop, Stop::Stopped);
        assert_eq!(ch.dar, outer * inner, "{outer} x {inner}");
        assert_eq!(ch.lc, [0, 0]);
    }
}

#[test]
fn addh_adnh_and_stz() {
    let ccr = Ccr::mem_to_mem(BeatSize::B4, 4).bits().unwrap();
    let dst = SRC + 0x100;
    let code = build(|b| {
        push(
            b,
            &[
                Insn::Mov {
                    reg: MovReg::Ccr,
                    imm: ccr,
                },
                Insn::Mov {
                    reg: MovReg::Dar,
                    imm: dst + 0x40,
                },
                Insn::AdNH {
                    reg: dma330::isa::AddrReg::Dar,
                    imm: 0xffc0,
                }, // -0x40
                Insn::StZ,
                Insn::AddH {
                    reg: dma330::isa::AddrReg::Dar,
                    imm: 0x10,
                },
                Insn::StZ,
                Insn::End,
            ],
        )
    });
    let mut mem = VecMemory::new(BASE, 0x2_0000);
    mem.write(PROG, &code).unwrap();
    mem.write(dst, &[0xff; 64]).unwrap();
    let (ch, stop, _) = interp::run_program(PROG, &Config::cyclone_v(), &mut mem);
    assert_eq!(stop, Stop::Stopped);
    assert_eq!(ch.dar, dst + 48);
    assert!(mem.slice(dst, 16).iter().all(|&b| b == 0));
    assert!(mem.slice(dst + 16, 16).iter().all(|&b| b == 0xff));
    assert!(mem.slice(dst + 32, 16).iter().all(|&b| b == 0));
    assert!(mem.slice(dst + 48, 16).iter().all(|&b| b == 0xff));
}

#[test]
fn unaligned_beats_follow_axi_rules() {
    // A 4-byte x 2 burst at an address 1 past a boundary moves 3 + 4 bytes, SAR/DAR advance 7.
    let ccr = Ccr::mem_to_mem(BeatSize::B4, 2).bits().unwrap();
    let (src, dst) = (SRC + 1, SRC + 0x101);
    let code = build(|b| {
        push(b, &movs(ccr, src, dst));
        push(
            b,
            &[
                Insn::Ld { cond: Cond::Always },
                Insn::St { cond: Cond::Always },
                Insn::End,
            ],
        )
    });
    let data = pattern(16, 1);
    let (mem, ch, stop, _) = exec(&code, 0x2_0000, src, &data);
    assert_eq!(stop, Stop::Stopped);
    assert_eq!((ch.sar, ch.dar), (src + 7, dst + 7));
    assert_eq!(mem.slice(dst, 7), &data[..7]);
    assert_eq!(mem.slice(dst + 7, 1), &[0]);
}

#[test]
fn events_and_wait_for_event() {
    let e = Event::new(5).unwrap();
    let code = build(|b| push(b, &[Insn::Wmb, Insn::Sev { event: e }, Insn::End]));
    let (_, _, stop, ris) = exec(&code, 0x1000, PROG + 0x800, &[]);
    assert_eq!((stop, ris), (Stop::Stopped, 1 << 5));

    // WFE waits until the event is pending and unrouted, then consumes it.
    let mut mem = VecMemory::new(BASE, 0x1000);
    mem.write(
        PROG,
        &build(|b| {
            push(
                b,
                &[
                    Insn::Wfe {
                        event: e,
                        invalidate: true,
                    },
                    Insn::End,
                ],
            )
        }),
    )
    .unwrap();
    let cfg = Config::cyclone_v();
    let mut ch = ChannelState::default();
    ch.go(PROG, false);
    let mut shared = Shared::default();
    assert_eq!(
        interp::run(&mut ch, &cfg, &mut shared, &mut mem).0,
        Stop::WaitingEvent(5)
    );
    assert_eq!((ch.state, ch.pc), (ThreadState::WaitingEvent, PROG));
    interp::signal_event(&mut shared, e.mask());
    assert_eq!(
        interp::run(&mut ch, &cfg, &mut shared, &mut mem).0,
        Stop::Stopped
    );
    assert_eq!(shared.ris, 0, "event consumed");

    // An event above the configured count is an invalid operand.
    let code = build(|b| {
        push(
            b,
            &[
                Insn::Sev {
                    event: Event::new(8).unwrap(),
                },
                Insn::End,
            ],
        )
    });
    let (_, ch, stop, _) = exec(&code, 0x1000, PROG + 0x800, &[]);
    assert_eq!(
        stop,
        Stop::Faulted {
            fault: fault::OPERAND_INVALID,
            pc: PROG + 2
        }
    );
    assert_eq!(ch.state, ThreadState::Faulting);
}

fn fault_of(code: &[u8]) -> Stop {
    exec(code, 0x1000, PROG + 0x800, &[]).2
}

#[test]
fn faults_carry_type_and_pc() {
    // Undefined opcode: CPC stays on it.
    assert_eq!(
        fault_of(&[0x18, 0xff]),
        Stop::Faulted {
            fault: fault::UNDEF_INSTR,
            pc: PROG + 1
        }
    );
    // DMAMOV to register 3: operand invalid, CPC after it (QEMU).
    assert_eq!(
        fault_of(&[0xbc, 3, 0, 0, 0, 0, 0x00]),
        Stop::Faulted {
            fault: fault::OPERAND_INVALID,
            pc: PROG + 6
        }
    );
    // DMAGO on a channel thread is undefined there.
    assert_eq!(
        fault_of(
            &Insn::Go {
                channel: dma330::Channel::new(1).unwrap(),
                pc: 0,
                non_secure: false
            }
            .to_bytes()
            .unwrap()
        ),
        Stop::Faulted {
            fault: fault::UNDEF_INSTR,
            pc: PROG + 6
        }
    );
    // A store with an empty MFIFO.
    assert_eq!(
        fault_of(&[0x08, 0x00]),
        Stop::Faulted {
            fault: fault::ST_DATA_UNAVAILABLE,
            pc: PROG + 1
        }
    );
    // A load left in the MFIFO at DMAEND locks up (QEMU's DMAEND stalls forever).
    let code = build(|b| {
        push(
            b,
            &[
                Insn::Mov {
                    reg: MovReg::Sar,
                    imm: PROG,
                },
                Insn::Ld { cond: Cond::Always },
                Insn::End,
            ],
        )
    });
    assert_eq!(
        fault_of(&code),
        Stop::Faulted {
            fault: fault::LOCKUP_ERR,
            pc: PROG + 7
        }
    );
    // Loading from an address outside memory is an AXI read error.
    let code = build(|b| {
        push(
            b,
            &[
                Insn::Mov {
                    reg: MovReg::Sar,
                    imm: 0x1000,
                },
                Insn::Ld { cond: Cond::Always },
                Insn::End,
            ],
        )
    });
    assert_eq!(
        fault_of(&code),
        Stop::Faulted {
            fault: fault::DATA_READ_ERR,
            pc: PROG + 7
        }
    );
    // Running off the end of memory is an instruction fetch error.
    let mut mem = VecMemory::new(BASE, 4);
    mem.write(BASE, &[0x18; 4]).unwrap();
    let (_, stop, _) = interp::run_program(BASE, &Config::cyclone_v(), &mut mem);
    assert_eq!(
        stop,
        Stop::Faulted {
            fault: fault::INSTR_FETCH_ERR,
            pc: BASE + 4
        }
    );
    // Peripheral 4 does not exist on QEMU's zynq (4 request lines).
    let code = build(|b| {
        push(
            b,
            &[
                Insn::FlushP {
                    periph: Periph::new(4).unwrap(),
                },
                Insn::End,
            ],
        )
    });
    let mut mem = VecMemory::new(BASE, 0x100);
    mem.write(BASE, &code).unwrap();
    let (_, stop, _) = interp::run_program(BASE, &Config::zynq_qemu(), &mut mem);
    assert_eq!(
        stop,
        Stop::Faulted {
            fault: fault::OPERAND_INVALID,
            pc: BASE + 2
        }
    );
}

#[test]
fn forever_loop_hits_the_step_limit() {
    let code = build(|b| {
        let l = b.new_label();
        b.bind(l).unwrap();
        push(b, &[Insn::Nop]);
        b.lpend_to(LoopReg::Lc0, Cond::Always, true, l).unwrap();
    });
    let mut mem = VecMemory::new(BASE, 0x100);
    mem.write(BASE, &code).unwrap();
    let cfg = Config {
        step_limit: 10_000,
        ..Config::cyclone_v()
    };
    let (_, stop, _) = interp::run_program(BASE, &cfg, &mut mem);
    assert!(matches!(
        stop,
        Stop::Faulted {
            fault: fault::LOCKUP_ERR,
            ..
        }
    ));
}

#[test]
fn non_secure_channel_checks_events_and_periphs() {
    let code = build(|b| {
        push(
            b,
            &[
                Insn::Sev {
                    event: Event::new(1).unwrap(),
                },
                Insn::End,
            ],
        )
    });
    let mut mem = VecMemory::new(BASE, 0x100);
    mem.write(BASE, &code).unwrap();
    for (ns_events, expect) in [
        (
            0u32,
            Stop::Faulted {
                fault: fault::EVENT_ERR,
                pc: BASE + 2,
            },
        ),
        (2, Stop::Stopped),
    ] {
        let cfg = Config {
            ns_events,
            ..Config::cyclone_v()
        };
        let mut ch = ChannelState::default();
        ch.go(BASE, true);
        assert_eq!(
            interp::run(&mut ch, &cfg, &mut Shared::default(), &mut mem).0,
            expect
        );
    }
}

#[test]
fn peripheral_transfers_follow_the_request_flag() {
    let p = Periph::new(2).unwrap();
    let opts = CopyOptions {
        event: Some(Event::new(0).unwrap()),
        ..CopyOptions::default()
    };
    // FPGA FIFO register at a fixed address: every 8-byte beat reads the same word.
    let fifo = SRC;
    let dst = SRC + 0x1000;
    let code =
        gen::periph_transfer(PeriphDirection::FromPeriph, p, fifo, dst, 1024, &opts).unwrap();
    let data = pattern(128, 3);
    let (mem, ch, stop, ris) = exec(&code, 0x2_0000, fifo, &data);
    assert_eq!((stop, ris), (Stop::Stopped, 1));
    for k in 0..128 {
        assert_eq!(mem.slice(dst + 8 * k, 8), &data[..8], "beat {k}");
    }
    assert_eq!((ch.sar, ch.dar, ch.request_burst), (fifo, dst + 1024, true));

    // A held request line parks the channel in DMAWFP; releasing it completes the transfer.
    let mut mem = VecMemory::new(BASE, 0x2_0000);
    let code = gen::periph_transfer(PeriphDirection::ToPeriph, p, fifo, dst, 256, &opts).unwrap();
    mem.write(PROG, &code).unwrap();
    let cfg = Config::cyclone_v();
    let mut ch = ChannelState::default();
    ch.go(PROG, false);
    let mut shared = Shared {
        periph_busy: 1 << 2,
        ..Shared::default()
    };
    assert_eq!(
        interp::run(&mut ch, &cfg, &mut shared, &mut mem).0,
        Stop::WaitingPeriph(2)
    );
    shared.periph_busy = 0;
    assert_eq!(
        interp::run(&mut ch, &cfg, &mut shared, &mut mem).0,
        Stop::Stopped
    );
    let err = gen::periph_transfer(PeriphDirection::ToPeriph, p, fifo, dst, 100, &opts);
    assert_eq!(
        err.unwrap_err(),
        dma330::AsmError::Length {
            len: 100,
            burst: 128
        }
    );
    let err = gen::periph_transfer(PeriphDirection::ToPeriph, p, fifo + 4, dst, 128, &opts);
    assert_eq!(
        err.unwrap_err(),
        dma330::AsmError::Misaligned {
            addr: fifo + 4,
            beat: 8
        }
    );
    let err = gen::copy(0xffff_ff00, 0, 0x100, &opts).map(|_| ());
    assert_eq!(err, Ok(()), "ending exactly at 4 GiB is fine");
    let err = gen::copy(0, 0xffff_ff00, 0x101, &opts).unwrap_err();
    assert_eq!(
        err,
        dma330::AsmError::AddressWrap {
            addr: 0xffff_ff00,
            len: 0x101
        }
    );
}

#[test]
fn conditional_transfers_are_nops_under_the_other_flag() {
    // Request flag starts "single": DMALDB/DMASTB do nothing, DMALDS moves one beat.
    let ccr = Ccr::mem_to_mem(BeatSize::B1, 4).bits().unwrap();
    let code = build(|b| {
        push(b, &movs(ccr, SRC, SRC + 0x100));
        push(
            b,
            &[
                Insn::Ld { cond: Cond::Burst },
                Insn::Ld { cond: Cond::Single },
                Insn::Ld { cond: Cond::Single },
                Insn::Ld { cond: Cond::Single },
                Insn::Ld { cond: Cond::Single },
                Insn::St { cond: Cond::Burst },
                Insn::St { cond: Cond::Single },
                Insn::End,
            ],
        )
    });
    let (mem, ch, stop, _) = exec(&code, 0x2_0000, SRC, &[1, 2, 3, 4]);
    assert_eq!(stop, Stop::Stopped);
    assert_eq!((ch.sar, ch.dar), (SRC + 4, SRC + 0x104));
    assert_eq!(mem.slice(SRC + 0x100, 5), &[1, 2, 3, 4, 0]);
}

#[test]
fn mfifo_limit_faults_loads_that_do_not_fit() {
    // Two 128-byte loads before any store: fine for QEMU, too much for a 192-byte MFIFO.
    let ccr = Ccr::mem_to_mem(BeatSize::B8, 16).bits().unwrap();
    let code = build(|b| {
        push(b, &movs(ccr, SRC, SRC + 0x400));
        push(
            b,
            &[
                Insn::Ld { cond: Cond::Always },
                Insn::Ld { cond: Cond::Always },
                Insn::St { cond: Cond::Always },
                Insn::St { cond: Cond::Always },
                Insn::End,
            ],
        )
    });
    let mut mem = VecMemory::new(BASE, 0x2_0000);
    mem.write(PROG, &code).unwrap();
    let (_, stop, _) = interp::run_program(PROG, &Config::cyclone_v(), &mut mem);
    assert_eq!(stop, Stop::Stopped);
    let cfg = Config {
        mfifo_limit: Some(192),
        ..Config::cyclone_v()
    };
    let (_, stop, _) = interp::run_program(PROG, &cfg, &mut mem);
    assert_eq!(
        stop,
        Stop::Faulted {
            fault: fault::MFIFO_ERR,
            pc: PROG + 20
        }
    );
    // Every generated copy keeps at most one burst in flight.
    let code = gen::frame_copy(SRC, SRC + 0x10_0000, &CopyOptions::default()).unwrap();
    let mut mem = VecMemory::new(BASE, 0x20_0000);
    mem.write(PROG, &code).unwrap();
    let cfg = Config {
        mfifo_limit: Some(128),
        ..Config::cyclone_v()
    };
    assert_eq!(interp::run_program(PROG, &cfg, &mut mem).1, Stop::Stopped);
}
