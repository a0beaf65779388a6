// SPDX-License-Identifier: MIT OR Apache-2.0
//! Runs one case on one target through the `dma330` driver, and both targets for the verdict.
//!
//! Per case: clear and unroute every event (QEMU keeps INTEN and unrouted event bits across
//! cases, a fresh model does not), place programs and regions, execute the steps, collect the
//! interrupts, read the regions back, then recover every channel the case used and the manager,
//! and re-arm the masked interrupt lines, so the next case starts from a stopped DMAC.

use std::time::Duration;

use dma330::driver::{DmaError, Driver};
use dma330::regs;
use dma330::{Channel, Event};
use fpga_regs::RegisterBus;

use crate::case::{Case, Step};
use crate::error::ProofError;
use crate::outcome::{compare, Outcome, Report};
use crate::sys as go;
use crate::target::Target;

/// How long a `Run` step may take (QEMU runs a program inside the DBGCMD write; the board
/// copies 1 MiB in a few milliseconds).
const RUN_TIMEOUT: Duration = Duration::from_secs(5);
/// How long to wait for an expected interrupt record.
const IRQ_TIMEOUT: Duration = Duration::from_millis(500);

fn dmac_err(path: &str, source: DmaError) -> ProofError {
    ProofError::Dmac {
        path: path.to_owned(),
        source,
    }
}

/// Map a driver error to a report; register access errors end the case.
fn report(e: DmaError, label: &str) -> Result<Report, ProofError> {
    Ok(match e {
        DmaError::ChannelFault { channel, fault, pc } => {
            Report::ChannelFault { channel, fault, pc }
        }
        DmaError::ManagerFault { fault, .. } => Report::ManagerFault { fault },
        DmaError::Timeout { state, pc, .. } => Report::Timeout {
            state: state.code(),
            pc,
        },
        DmaError::Bus { .. } | DmaError::NotPl330 { .. } | DmaError::Wait { .. } => {
            return Err(dmac_err(label, e))
        }
        other => Report::Refused(other.to_string()),
    })
}

fn channel(n: u8) -> Channel {
    // Case channels are 0..=7 by construction; fall back to 0 rather than panic.
    Channel::new(u16::from(n)).unwrap_or_else(|_| Channel::new(0).expect("channel 0"))
}

fn event(n: u8) -> Event {
    Event::new(u16::from(n)).unwrap_or_else(|_| Event::new(0).expect("event 0"))
}

/// The state of `ch` as a report: its fault if faulting, else its registers.
fn state_report<B: RegisterBus>(
    drv: &Driver<B>,
    ch: Channel,
    label: &str,
) -> Result<Report, ProofError> {
    if let Some(e) = drv.manager_fault().map_err(|e| dmac_err(label, e))? {
        return report(e, label);
    }
    if let Some(e) = drv.channel_fault(ch).map_err(|e| dmac_err(label, e))? {
        return report(e, label);
    }
    let st = drv.status(ch).map_err(|e| dmac_err(label, e))?;
    Ok(Report::Done {
        state: st.state.code(),
        sar: st.sar,
        dar: st.dar,
    })
}

fn step<T: Target>(
    t: &T,
    drv: &Driver<&T::Bus>,
    case: &Case,
    s: &Step,
) -> Result<Report, ProofError> {
    let label = t.label();
    let pc_of = |i: usize| case.programs.get(i).map_or(0, |p| p.0);
    match *s {
        Step::Run {
            channel: c,
            program,
            event: e,
        } => {
            let (ch, ev) = (channel(c), event(e));
            if let Err(err) = go::start(drv, ch, pc_of(program), Some(ev)) {
                return report(err, label);
            }
            let mut waiter = t.waiter();
            match drv.wait(ch, ev, &mut *waiter, RUN_TIMEOUT) {
                Ok(st) => Ok(Report::Done {
                    state: st.state.code(),
                    sar: st.sar,
                    dar: st.dar,
                }),
                Err(err) => report(err, label),
            }
        }
        Step::Park {
            channel: c,
            program,
        }
        | Step::StartAgain {
            channel: c,
            program,
        } => {
            let ch = channel(c);
            match go::start(drv, ch, pc_of(program), None) {
                Ok(()) => state_report(drv, ch, label),
                Err(err) => report(err, label),
            }
        }
        Step::Debug {
            inst0,
            inst1,
            channel: c,
        } => {
            let bus = drv.bus();
            let w = |off, v| bus.write32(off, v).map_err(|e| dmac_err(label, e.into()));
            w(regs::DBGINST0, inst0)?;
            w(regs::DBGINST1, inst1.unwrap_or(pc_of(0)))?;
            w(regs::DBGCMD, 0)?;
            state_report(drv, channel(c), label)
        }
    }
}

/// Run `case` on `t`.
pub fn run_case<T: Target>(t: &mut T, case: &Case) -> Result<Outcome, ProofError> {
    t.begin()?;
    let label = t.label();
    for (addr, prog) in case.programs.iter().filter(|p| !p.1.is_empty()) {
        let mut bytes = prog.clone();
        // Pad with DMAEND (0x00) to whole words; programs sit 4-aligned with room after them.
        bytes.resize(prog.len().next_multiple_of(4), 0);
        t.write(*addr, &bytes)?;
    }
    for r in &case.regions {
        t.write(r.addr, &r.fill.bytes(r.len))?;
    }
    let drv = Driver::probe(t.bus()).map_err(|e| dmac_err(label, e))?;
    {
        let bus = drv.bus();
        let w = |off, v| bus.write32(off, v).map_err(|e| dmac_err(label, e.into()));
        w(regs::INTCLR, u32::MAX)?;
        w(regs::INTEN, 0)?;
    }
    // Leftover records (e.g. of the previous case's cleanup) must not count for this one.
    t.take_irqs(0, false, Duration::ZERO)?;
    let mut reports = Vec::with_capacity(case.steps.len());
    for s in &case.steps {
        reports.push(step(t, &drv, case, s)?);
    }
    let faulted = reports.iter().any(|r| r.fault_bits().is_some());
    let want = reports
        .iter()
        .zip(&case.steps)
        .fold(0, |m, (r, s)| match (r, s) {
            (Report::Done { .. }, Step::Run { event, .. }) => m | 1 << event,
            _ => m,
        });
    let (irq_events, abort_irq) = t.take_irqs(want, faulted, IRQ_TIMEOUT)?;
    let mut regions = Vec::with_capacity(case.regions.len());
    for r in &case.regions {
        let mut buf = vec![0; r.len];
        t.read(r.addr, &mut buf)?;
        regions.push(buf);
    }
    let debug_stuck = unwedge(drv.bus()).map_err(|e| dmac_err(label, e.into()))?;
    for c in case.channels() {
        drv.recover(channel(c)).map_err(|e| dmac_err(label, e))?;
    }
    if drv
        .manager_fault()
        .map_err(|e| dmac_err(label, e))?
        .is_some()
    {
        drv.kill_manager().map_err(|e| dmac_err(label, e))?;
    }
    drv.bus()
        .write32(regs::INTCLR, u32::MAX)
        .map_err(|e| dmac_err(label, e.into()))?;
    // The cleanup lowers the abort line; its record (if any) is drained at the next case.
    t.rearm()?;
    Ok(Outcome {
        reports,
        irq_events,
        abort_irq,
        regions,
        debug_stuck,
    })
}

/// If DBGSTATUS still reads busy, issue a manager `DMAKILL` with raw register writes (the
/// driver refuses to touch a busy debug interface): QEMU's model leaves DBGSTATUS set after it
/// rejected an instruction the debug interface does not take, and any instruction it does
/// take clears it again. Returns whether it was stuck.
fn unwedge<B: RegisterBus>(bus: &B) -> Result<bool, fpga_regs::BusError> {
    if bus.read32(regs::DBGSTATUS)? & 1 == 0 {
        return Ok(false);
    }
    bus.write32(regs::DBGINST0, regs::dbginst0_manager(0x01, 0))?;
    bus.write32(regs::DBGINST1, 0)?;
    bus.write32(regs::DBGCMD, 0)?;
    Ok(true)
}

/// The verdict on one case.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Verdict {
    /// Case name.
    pub name: String,
    /// `Ok(note)` or `Err(why)`.
    pub result: Result<String, String>,
}

/// Run `case` on the model and on `target`, judge each outcome by the oracle (or the QEMU
/// divergence) and compare them.
pub fn check<M: Target, T: Target>(model: &mut M, target: &mut T, case: &Case) -> Verdict {
    let result = (|| {
        let a = run_case(model, case)
            .map_err(|e| format!("model: {e}", e = error_report::chain(&e)))?;
        (case.oracle)(case, &a).map_err(|e| format!("model: {e}"))?;
        let b = run_case(target, case)
            .map_err(|e| format!("{}: {e}", target.label(), e = error_report::chain(&e)))?;
        match (&case.divergence, target.label()) {
            (Some(d), "qemu") => {
                (d.qemu)(case, &b).map_err(|e| format!("qemu: {e}"))?;
                Ok(format!(
                    "known qemu divergence: {}; model {}",
                    d.reason,
                    a.summary()
                ))
            }
            _ => {
                (case.oracle)(case, &b).map_err(|e| format!("{}: {e}", target.label()))?;
                let names: Vec<&str> = case.regions.iter().map(|r| r.name).collect();
                compare(&a, &b, &names)?;
                Ok(b.summary())
            }
        }
    })();
    Verdict {
        name: case.name.clone(),
        result,
    }
}
