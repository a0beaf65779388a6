// SPDX-License-Identifier: MIT OR Apache-2.0
//! Faulting cases: invalid operands and opcodes, MFIFO misuse, `DMAGO` where it is not
//! allowed (in a channel program, on a busy channel, with a bad operand, an instruction the
//! debug interface does not take), and bus errors at an address with no memory behind it.
//!
//! QEMU's model ignores AXI errors (platform.md §B.7): a read from nowhere returns zeros, a
//! write goes nowhere, a fetch reads `DMAEND`. The interpreter reports the bus error the TRM
//! specifies, so those three cases carry a [`Divergence`] that states what QEMU must do.

use dma330::gen::{self, CopyOptions};
use dma330::regs::{self, fault};

use crate::case::{all_done, fault_oracle, unchanged, Case, Divergence, Fill, Region, Step};
use crate::cases::{completing, Layout, GUARD};
use crate::error::ProofError;
use crate::outcome::{Outcome, Report};

/// `DMAMOV SAR, imm` bytes.
fn mov_sar(v: u32) -> Vec<u8> {
    let mut p = vec![0xbc, 0x00];
    p.extend_from_slice(&v.to_le_bytes());
    p
}

/// `DMAMOV CCR` for 4-byte × 4-beat incrementing bursts.
fn mov_ccr() -> Vec<u8> {
    // SI, SS=2, SB=3, DI, DS=2, DB=3, privileged both sides.
    let ccr: u32 = 1 | 2 << 1 | 3 << 4 | 1 << 8 | 1 << 14 | 2 << 15 | 3 << 18 | 1 << 22;
    let mut p = vec![0xbc, 0x01];
    p.extend_from_slice(&ccr.to_le_bytes());
    p
}

fn dst_region(l: &Layout) -> Region {
    Region {
        name: "dst",
        addr: l.dst() - GUARD,
        len: 2 * GUARD as usize + 64,
        fill: Fill::Random(0xfa17),
    }
}

/// A one-program fault case on channel `ch`: `body` raw bytes, then `DMAEND`.
fn raw(l: &Layout, name: &str, ch: u8, mut body: Vec<u8>, bits: u32) -> Case {
    body.push(0x00);
    let mut c = completing(
        name.to_owned(),
        vec![(l.prog(0), body)],
        vec![dst_region(l)],
        ch,
        ch,
    );
    c.oracle = fault_oracle;
    c.fault_bits = bits;
    c
}

/// QEMU completed without a fault and without an interrupt storm; memory per `zeros`.
fn qemu_ignores_bus_error(case: &Case, out: &Outcome) -> Result<(), String> {
    if out.abort_irq || out.reports.iter().any(|r| r.fault_bits().is_some()) {
        return Err(format!(
            "expected qemu to ignore the bus error: {}",
            out.summary()
        ));
    }
    all_done(case, out)
}

/// QEMU read zeros from nowhere: dst holds zeros over the copy, canaries elsewhere.
fn qemu_read_zeros(case: &Case, out: &Outcome) -> Result<(), String> {
    qemu_ignores_bus_error(case, out)?;
    crate::case::expect_blocks(case, out, true)
}

/// QEMU fetched DMAEND from nowhere: the parked channel is stopped, nothing changed.
fn qemu_fetch_end(case: &Case, out: &Outcome) -> Result<(), String> {
    match out.reports.first() {
        Some(Report::Done { state: 0, .. }) if !out.abort_irq => unchanged(case, out),
        _ => Err(format!("expected a stopped channel: {}", out.summary())),
    }
}

fn busy_oracle(_: &Case, out: &Outcome) -> Result<(), String> {
    let waiting = regs::ThreadState::WaitingEvent.code();
    match out.reports.as_slice() {
        [Report::Done { state, .. }, Report::Refused(why), Report::ManagerFault { fault }]
            if *state == waiting
                && why.contains("busy")
                && *fault == fault::OPERAND_INVALID | fault::DBG_INSTR
                && out.abort_irq =>
        {
            Ok(())
        }
        _ => Err(format!(
            "expected parked, refused, manager operand_invalid|dbg_instr: {}",
            out.summary()
        )),
    }
}

/// A debug-interface fault, after which DBGSTATUS is idle again.
fn debug_fault_oracle(case: &Case, out: &Outcome) -> Result<(), String> {
    fault_oracle(case, out)?;
    if out.debug_stuck {
        return Err(format!(
            "the debug interface stayed busy: {}",
            out.summary()
        ));
    }
    Ok(())
}

/// QEMU: the same fault, but DBGSTATUS stays busy until the next accepted debug instruction.
fn stuck_debug_oracle(case: &Case, out: &Outcome) -> Result<(), String> {
    fault_oracle(case, out)?;
    if !out.debug_stuck {
        return Err(format!("expected DBGSTATUS stuck busy: {}", out.summary()));
    }
    Ok(())
}

/// The fault cases for the DMAC `l.cfg` describes.
pub fn faults(l: &Layout) -> Result<Vec<Case>, ProofError> {
    let bad_event = l.cfg.events << 3;
    let mut out = vec![
        raw(
            l,
            "fault-undefined-opcode-ff",
            0,
            vec![0xff],
            fault::UNDEF_INSTR,
        ),
        raw(
            l,
            "fault-dmamov-register-3",
            1,
            vec![0xbc, 0x03, 0, 0, 0, 0],
            fault::OPERAND_INVALID,
        ),
        raw(
            l,
            "fault-dmamov-reserved-bits",
            2,
            vec![0xbc, 0x08, 0, 0, 0, 0],
            fault::OPERAND_INVALID,
        ),
        raw(
            l,
            "fault-dmasev-event-beyond-cr0",
            3,
            vec![0x34, bad_event],
            fault::OPERAND_INVALID,
        ),
        raw(
            l,
            "fault-dmasev-reserved-bits",
            4,
            vec![0x34, 0x01],
            fault::OPERAND_INVALID,
        ),
        raw(
            l,
            "fault-dmawfe-reserved-bits",
            5,
            vec![0x36, 0x01],
            fault::OPERAND_INVALID,
        ),
        raw(
            l,
            "fault-dmald-bs2",
            6,
            [mov_ccr(), vec![0x06]].concat(),
            fault::OPERAND_INVALID,
        ),
        raw(
            l,
            "fault-dmast-empty-mfifo",
            7,
            [mov_ccr(), vec![0x08]].concat(),
            fault::ST_DATA_UNAVAILABLE,
        ),
        raw(
            l,
            "fault-dmaend-with-mfifo-data",
            0,
            [mov_sar(l.src()), mov_ccr(), vec![0x04]].concat(),
            fault::LOCKUP_ERR,
        ),
        raw(
            l,
            "fault-dmago-in-channel-program",
            1,
            vec![0xa0, 0x02, 0, 0, 0, 0],
            fault::UNDEF_INSTR,
        ),
    ];
    if l.cfg.periphs < 32 {
        let p = l.cfg.periphs << 3;
        out.push(raw(
            l,
            "fault-dmaldp-periph-beyond-cr0",
            2,
            vec![0x25, p],
            fault::OPERAND_INVALID,
        ));
        out.push(raw(
            l,
            "fault-dmawfp-periph-beyond-cr0",
            3,
            vec![0x30, p],
            fault::OPERAND_INVALID,
        ));
    }
    // The source region must exist for the LD above to read defined bytes.
    if let Some(c) = out
        .iter_mut()
        .find(|c| c.name == "fault-dmaend-with-mfifo-data")
    {
        c.regions.push(Region {
            name: "src",
            addr: l.src(),
            len: 64,
            fill: Fill::Random(9),
        });
    }
    // A channel parked in DMAWFE on the last event (never signalled unrouted), then started
    // again: the driver refuses; a raw DMAGO through the debug registers makes the manager fault.
    // SAR/DAR are set because channel registers survive between runs on the hardware.
    let park = [
        mov_sar(l.src()),
        vec![0xbc, 0x02],
        l.dst().to_le_bytes().to_vec(),
    ]
    .concat();
    let park = [park, vec![0x36, (l.cfg.events - 1) << 3, 0x00, 0x00]].concat();
    let busy_go = Step::Debug {
        inst0: regs::dbginst0_manager(0xa0, 2),
        inst1: None,
        channel: 2,
    };
    out.push(Case {
        name: "fault-dmago-busy-channel".into(),
        programs: vec![(l.prog(0), park)],
        regions: Vec::new(),
        steps: vec![
            Step::Park {
                channel: 2,
                program: 0,
            },
            Step::StartAgain {
                channel: 2,
                program: 0,
            },
            busy_go,
        ],
        oracle: busy_oracle,
        divergence: None,
        blocks: Vec::new(),
        fault_bits: fault::OPERAND_INVALID | fault::DBG_INSTR,
    });
    for (name, inst0, bits) in [
        (
            "fault-debug-dmago-reserved-channel-bits",
            regs::dbginst0_manager(0xa0, 0x08),
            fault::OPERAND_INVALID,
        ),
        (
            "fault-debug-non-debug-instruction-dmanop",
            regs::dbginst0_manager(0x18, 0),
            fault::UNDEF_INSTR,
        ),
    ] {
        let divergence = (inst0 == regs::dbginst0_manager(0x18, 0)).then_some(Divergence {
            reason: "qemu leaves DBGSTATUS busy after rejecting a non-debug instruction",
            qemu: stuck_debug_oracle,
        });
        out.push(Case {
            name: name.into(),
            programs: vec![(l.prog(0), vec![0x00])],
            regions: Vec::new(),
            steps: vec![Step::Debug {
                inst0,
                inst1: None,
                channel: 0,
            }],
            oracle: debug_fault_oracle,
            divergence,
            blocks: Vec::new(),
            fault_bits: bits | fault::DBG_INSTR,
        });
    }
    out.extend(bus_errors(l)?);
    // Two cases leave QEMU's model damaged, so they run last (stable sort, in this order):
    // killing a channel with bytes in the MFIFO removes only part of them
    // (pl330_fifo_tagged_remove shrinks its own loop bound), and the stale bytes at the FIFO
    // head then block every other channel's stores; and a rejected debug instruction leaves
    // DBGSTATUS busy (which the runner clears again, see run::unwedge).
    out.sort_by_key(|c| match c.name.as_str() {
        "fault-dmaend-with-mfifo-data" => 1,
        n if n.contains("non-debug-instruction") => 2,
        _ => 0,
    });
    Ok(out)
}

fn bus_errors(l: &Layout) -> Result<Vec<Case>, ProofError> {
    let opts = CopyOptions {
        event: dma330::Event::new(6).ok(),
        ..CopyOptions::default()
    };
    let build = |name: &str, src, dst| {
        gen::copy(src, dst, 64, &opts).map_err(|source| ProofError::Build {
            case: name.into(),
            source,
        })
    };
    let mut out = Vec::new();
    let name = "fault-bus-error-read";
    let mut c = completing(
        name.into(),
        vec![(l.prog(0), build(name, l.bad_addr, l.dst())?)],
        vec![dst_region(l)],
        6,
        6,
    );
    c.oracle = fault_oracle;
    c.fault_bits = fault::DATA_READ_ERR;
    c.blocks = vec![(0, l.dst(), 64)];
    c.divergence = Some(Divergence {
        reason: "qemu ignores AXI read errors and reads zeros",
        qemu: qemu_read_zeros,
    });
    out.push(c);
    let name = "fault-bus-error-write";
    let src = Region {
        name: "src",
        addr: l.src(),
        len: 64,
        fill: Fill::Random(11),
    };
    let mut c = completing(
        name.into(),
        vec![(l.prog(0), build(name, l.src(), l.bad_addr)?)],
        vec![src],
        6,
        6,
    );
    c.oracle = fault_oracle;
    c.fault_bits = fault::DATA_WRITE_ERR;
    c.divergence = Some(Divergence {
        reason: "qemu ignores AXI write errors",
        qemu: |case, out| {
            qemu_ignores_bus_error(case, out)?;
            unchanged(case, out)
        },
    });
    out.push(c);
    out.push(Case {
        name: "fault-bus-error-fetch".into(),
        programs: vec![(l.bad_addr, Vec::new())],
        regions: vec![dst_region(l)],
        steps: vec![Step::Park {
            channel: 7,
            program: 0,
        }],
        oracle: fault_oracle,
        divergence: Some(Divergence {
            reason: "qemu fetches zeros (DMAEND) from nowhere",
            qemu: qemu_fetch_end,
        }),
        blocks: Vec::new(),
        fault_bits: fault::INSTR_FETCH_ERR,
    });
    Ok(out)
}
