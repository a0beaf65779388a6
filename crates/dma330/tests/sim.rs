// SPDX-License-Identifier: MIT OR Apache-2.0
//! The register-level DMAC model: debug-interface starts, status, events, faults, kill.
#![allow(clippy::tests_outside_test_module)] // an integration-test crate is all test code

use dma330::gen::{self, CopyOptions};
use dma330::interp::{Config, Memory, VecMemory};
use dma330::isa::{Event, Insn};
use dma330::regs::{self, fault};
use dma330::sim::{Dmac, DBGCMD_IDLE};
use fpga_regs::RegisterBus;

const BASE: u32 = 0x3000_0000;
const PROG: u32 = BASE;

fn dmac_with(code: &[u8]) -> Dmac<VecMemory> {
    let mut mem = VecMemory::new(BASE, 0x10_0000);
    mem.write(PROG, code).unwrap();
    Dmac::new(mem, Config::cyclone_v())
}

fn go(d: &Dmac<VecMemory>, channel: u8, pc: u32) {
    d.write32(regs::DBGINST0, regs::dbginst0_manager(0xa0, channel))
        .unwrap();
    d.write32(regs::DBGINST1, pc).unwrap();
    d.write32(regs::DBGCMD, 0).unwrap();
}

fn rd(d: &Dmac<VecMemory>, off: usize) -> u32 {
    d.read32(off).unwrap()
}

#[test]
fn identifies_like_a_pl330() {
    let d = dmac_with(&[]);
    let id = (0..4).fold(0, |acc, i| {
        acc | (rd(&d, regs::PERIPH_ID + 4 * i) & 0xff) << (8 * i)
    });
    let cid = (0..4).fold(0, |acc, i| {
        acc | (rd(&d, regs::PCELL_ID + 4 * i) & 0xff) << (8 * i)
    });
    assert_eq!(id & 0xf_ffff, regs::PERIPH_ID_PART);
    assert_eq!(cid, regs::COMPONENT_ID);
    let cr0 = rd(&d, regs::CR0);
    assert_eq!(((cr0 >> 4) & 7) + 1, 8);
    assert_eq!(((cr0 >> 17) & 0x1f) + 1, 8);
    assert!(d.read32(0x1000).is_err() && d.read32(2).is_err());
}

#[test]
fn debug_start_runs_a_copy_and_raises_its_interrupt() {
    let opts = CopyOptions {
        event: Some(Event::new(2).unwrap()),
        ..CopyOptions::default()
    };
    let (src, dst) = (BASE + 0x1000, BASE + 0x8_0000);
    let code = gen::copy(src, dst, 5000, &opts).unwrap();
    let d = dmac_with(&code);
    d.with_memory(|m| m.write(src, &[0x5a; 5000])).unwrap();
    d.write32(regs::INTEN, 1 << 2).unwrap();
    go(&d, 3, PROG);
    assert_eq!(rd(&d, regs::csr(3)) & 0xf, 0, "stopped");
    assert_eq!(rd(&d, regs::cpc(3)), PROG + code.len() as u32);
    assert_eq!(rd(&d, regs::sar(3)), src + 5000);
    assert_eq!(rd(&d, regs::dar(3)), dst + 5000);
    assert_eq!(rd(&d, regs::INT_EVENT_RIS), 1 << 2);
    assert_eq!(rd(&d, regs::INTMIS), 1 << 2);
    assert_eq!(d.take_raised(), 1 << 2);
    assert_eq!(d.take_raised(), 0);
    assert!(d.with_memory(|m| m.slice(dst, 5000).iter().all(|&b| b == 0x5a)));
    d.write32(regs::INTCLR, 1 << 2).unwrap();
    assert_eq!(
        (
            rd(&d, regs::INT_EVENT_RIS),
            rd(&d, regs::INTMIS),
            d.irq_lines()
        ),
        (0, 0, 0)
    );
    assert!(d.steps() > 0);
}

#[test]
fn dmago_on_a_busy_channel_faults_the_manager_until_killed() {
    // Channel 0 waits for event 1, so it is not stopped when the second DMAGO arrives.
    let code = [
        Insn::Wfe {
            event: Event::new(1).unwrap(),
            invalidate: false,
        },
        Insn::End,
    ];
    let bytes: Vec<u8> = code.iter().flat_map(|i| i.to_bytes().unwrap()).collect();
    let d = dmac_with(&bytes);
    go(&d, 0, PROG);
    assert_eq!(rd(&d, regs::csr(0)) & 0xf, 4, "waiting for event");
    assert_eq!((rd(&d, regs::csr(0)) >> 4) & 0x1f, 1, "wakeup number");
    go(&d, 0, PROG);
    assert_eq!(rd(&d, regs::FSRD), 1);
    assert_eq!(
        rd(&d, regs::FTRD),
        fault::OPERAND_INVALID | fault::DBG_INSTR
    );
    assert_eq!(rd(&d, regs::DSR) & 0xf, 15);
    assert!(d.abort_line());
    // DMAKILL on the manager clears it.
    d.write32(regs::DBGINST0, regs::dbginst0_manager(0x01, 0))
        .unwrap();
    d.write32(regs::DBGCMD, 0).unwrap();
    assert_eq!((rd(&d, regs::FSRD), rd(&d, regs::FTRD)), (0, 0));
    // A DMASEV through the debug interface wakes the channel, which then finishes.
    d.write32(regs::DBGINST0, regs::dbginst0_manager(0x34, 1 << 3))
        .unwrap();
    d.write32(regs::DBGCMD, 0).unwrap();
    assert_eq!(rd(&d, regs::csr(0)) & 0xf, 0);
    assert_eq!(
        rd(&d, regs::INT_EVENT_RIS),
        0,
        "consumed by the waiting channel"
    );
}

#[test]
fn channel_fault_is_reported_and_killed() {
    let d = dmac_with(&[0x18, 0xbc, 7, 0, 0, 0, 0]);
    go(&d, 5, PROG);
    assert_eq!(rd(&d, regs::FSRC), 1 << 5);
    assert_eq!(rd(&d, regs::ftr(5)), fault::OPERAND_INVALID);
    assert_eq!(rd(&d, regs::csr(5)) & 0xf, 15);
    assert_eq!(rd(&d, regs::cpc(5)), PROG + 7);
    assert!(d.abort_line());
    d.write32(regs::DBGINST0, regs::dbginst0_channel(5, 0x01, 0))
        .unwrap();
    d.write32(regs::DBGCMD, 0).unwrap();
    assert_eq!(
        (
            rd(&d, regs::FSRC),
            rd(&d, regs::ftr(5)),
            rd(&d, regs::csr(5)) & 0xf
        ),
        (0, 0, 0)
    );
    assert!(!d.abort_line());
}

#[test]
fn only_go_kill_sev_are_debug_instructions() {
    let d = dmac_with(&[]);
    d.write32(regs::DBGINST0, regs::dbginst0_manager(0x18, 0))
        .unwrap();
    d.write32(regs::DBGCMD, 0).unwrap();
    assert_eq!(rd(&d, regs::FTRD), fault::UNDEF_INSTR | fault::DBG_INSTR);
    // DMAGO on a channel thread is undefined there.
    d.write32(regs::DBGINST0, regs::dbginst0_channel(2, 0xa0, 2))
        .unwrap();
    d.write32(regs::DBGCMD, 0).unwrap();
    assert_eq!(rd(&d, regs::ftr(2)), fault::UNDEF_INSTR | fault::DBG_INSTR);
    // A DBGCMD other than 0 does nothing.
    d.write32(regs::DBGINST0, regs::dbginst0_channel(2, 0x01, 0))
        .unwrap();
    d.write32(regs::DBGCMD, 1).unwrap();
    assert_eq!(rd(&d, regs::FSRC), 1 << 2);
}

#[test]
fn periph_busy_parks_and_release_resumes() {
    let p = dma330::Periph::new(1).unwrap();
    let opts = CopyOptions {
        event: Some(Event::new(0).unwrap()),
        ..CopyOptions::default()
    };
    let code = gen::periph_transfer(
        gen::PeriphDirection::FromPeriph,
        p,
        BASE + 0x100,
        BASE + 0x1000,
        256,
        &opts,
    )
    .unwrap();
    let d = dmac_with(&code);
    d.write32(regs::INTEN, 1).unwrap();
    d.set_periph_busy(1, true);
    go(&d, 0, PROG);
    assert_eq!(rd(&d, regs::csr(0)) & 0xf, 7, "waiting for peripheral");
    assert_eq!(rd(&d, regs::csr(0)) >> 14 & 3, 1, "dmawfp burst");
    d.set_periph_busy(1, false);
    assert_eq!(rd(&d, regs::csr(0)) & 0xf, 0);
    assert_eq!(d.take_raised(), 1);
}

#[test]
fn sync_window_implements_the_doorbell_protocol() {
    let code = gen::copy(
        BASE + 0x1000,
        BASE + 0x2000,
        64,
        &CopyOptions {
            event: Some(Event::new(4).unwrap()),
            ..CopyOptions::default()
        },
    )
    .unwrap();
    let d = dmac_with(&code);
    let mut w = vec![0u32; 1024];
    d.sync_window(&mut w).unwrap();
    assert_eq!(w[regs::DBGCMD / 4], DBGCMD_IDLE);
    assert_eq!(w[regs::PCELL_ID / 4], 0x0d);
    // The "driver" writes plain words into the window.
    w[regs::INTEN / 4] = 1 << 4;
    w[regs::DBGINST0 / 4] = regs::dbginst0_manager(0xa0, 1);
    w[regs::DBGINST1 / 4] = PROG;
    w[regs::DBGCMD / 4] = 0;
    d.sync_window(&mut w).unwrap();
    assert_eq!(w[regs::DBGCMD / 4], DBGCMD_IDLE);
    assert_eq!(w[regs::INTMIS / 4], 1 << 4);
    assert_eq!(w[regs::cpc(1) / 4], PROG + code.len() as u32);
    w[regs::INTCLR / 4] = 1 << 4;
    d.sync_window(&mut w).unwrap();
    assert_eq!((w[regs::INTMIS / 4], w[regs::INTCLR / 4]), (0, 0));
    assert!(d.sync_window(&mut [0u32; 16]).is_err());
}

#[test]
fn ping_pong_threads_lock_up_instead_of_spinning() {
    // Channel 0: loop { WFE 0; SEV 1 }, channel 1: loop { WFE 1; SEV 0 }, started with event 0.
    let a = dma330::text::assemble("a: DMAWFE 0\nDMASEV 1\nDMALPEND LC1, a, forever").unwrap();
    let b = dma330::text::assemble("b: DMAWFE 1\nDMASEV 0\nDMALPEND LC1, b, forever").unwrap();
    let mut mem = VecMemory::new(BASE, 0x1000);
    mem.write(PROG, &a).unwrap();
    mem.write(PROG + 0x100, &b).unwrap();
    let d = Dmac::new(
        mem,
        Config {
            step_limit: 10_000,
            ..Config::cyclone_v()
        },
    );
    go(&d, 0, PROG);
    go(&d, 1, PROG + 0x100);
    d.write32(regs::DBGINST0, regs::dbginst0_manager(0x34, 0))
        .unwrap();
    d.write32(regs::DBGCMD, 0).unwrap();
    assert_eq!(rd(&d, regs::FSRC) & 3, 3, "both channels locked up");
    assert_eq!(rd(&d, regs::ftr(0)) & fault::LOCKUP_ERR, fault::LOCKUP_ERR);
}
