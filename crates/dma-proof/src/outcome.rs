// SPDX-License-Identifier: MIT OR Apache-2.0
//! What a target did with a case, and the comparison of two such outcomes.

use std::fmt;

use dma330::regs::fault;

use crate::case::first_difference;

/// The result of one step, normalised so that two targets can be compared field by field.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Report {
    /// The step completed: the channel stopped after its completion event (or was parked and
    /// left in `state`); final SAR and DAR.
    Done {
        /// CSR state code after the step.
        state: u32,
        /// Final SAR.
        sar: u32,
        /// Final DAR.
        dar: u32,
    },
    /// The channel faulted: FTR bits and CPC.
    ChannelFault {
        /// Channel.
        channel: u16,
        /// FTRn.
        fault: u32,
        /// CPCn.
        pc: u32,
    },
    /// The manager thread faulted: FTRD bits.
    ManagerFault {
        /// FTRD.
        fault: u32,
    },
    /// The driver refused (channel busy, no such channel, ...): its message.
    Refused(String),
    /// The channel neither completed nor faulted in time: its state code and CPC.
    Timeout {
        /// CSR state code.
        state: u32,
        /// CPC.
        pc: u32,
    },
}

impl Report {
    /// The fault bits, if this is a fault.
    pub fn fault_bits(&self) -> Option<u32> {
        match self {
            Report::ChannelFault { fault, .. } | Report::ManagerFault { fault } => Some(*fault),
            _ => None,
        }
    }
}

impl fmt::Display for Report {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Report::Done { state, sar, dar } => {
                write!(f, "done(state {state}, sar {sar:#010x}, dar {dar:#010x})")
            }
            Report::ChannelFault { channel, fault, pc } => write!(
                f,
                "channel {channel} fault {fault:#x} [{}] at pc {pc:#010x}",
                fault::describe(*fault)
            ),
            Report::ManagerFault { fault } => {
                write!(f, "manager fault {fault:#x} [{}]", fault::describe(*fault))
            }
            Report::Refused(why) => write!(f, "refused: {why}"),
            Report::Timeout { state, pc } => write!(f, "timeout(state {state}, pc {pc:#010x})"),
        }
    }
}

/// Everything a target observed while running a case.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Outcome {
    /// One report per step.
    pub reports: Vec<Report>,
    /// Events whose interrupts arrived during the case (on the hardware: records on the kernel
    /// module's `dmaN` lines), as a bit mask.
    pub irq_events: u32,
    /// The abort interrupt rose during the case.
    pub abort_irq: bool,
    /// Final contents of the case's regions, in order.
    pub regions: Vec<Vec<u8>>,
    /// DBGSTATUS still read busy after the steps (the runner then unwedged it with a raw
    /// manager `DMAKILL`; see the `fault-debug-non-debug-instruction` case).
    pub debug_stuck: bool,
}

impl Outcome {
    /// The reports on one line.
    pub fn summary(&self) -> String {
        let r: Vec<String> = self.reports.iter().map(Report::to_string).collect();
        format!(
            "{} (event irqs {:#x}, abort irq {}{})",
            r.join("; "),
            self.irq_events,
            self.abort_irq,
            if self.debug_stuck {
                ", debug interface stuck busy"
            } else {
                ""
            }
        )
    }
}

/// Compare two outcomes of the same case: reports, interrupts, then memory byte by byte.
/// `names` are the region names for the message.
pub fn compare(a: &Outcome, b: &Outcome, names: &[&str]) -> Result<(), String> {
    if a.reports != b.reports {
        return Err(format!(
            "reports differ: model {} / target {}",
            a.summary(),
            b.summary()
        ));
    }
    if a.debug_stuck != b.debug_stuck {
        return Err(format!(
            "debug interface states differ: model {} / target {}",
            a.summary(),
            b.summary()
        ));
    }
    if (a.irq_events, a.abort_irq) != (b.irq_events, b.abort_irq) {
        return Err(format!(
            "interrupts differ: model {} / target {}",
            a.summary(),
            b.summary()
        ));
    }
    for (i, (x, y)) in a.regions.iter().zip(&b.regions).enumerate() {
        if let Some(at) = first_difference(x, y) {
            let name = names.get(i).copied().unwrap_or("?");
            return Err(format!(
                "{name} differs at byte {at}: model {:?} / target {:?}",
                x.get(at),
                y.get(at)
            ));
        }
    }
    if a.regions.len() != b.regions.len() {
        return Err("different numbers of regions".into());
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn outcome(fault: Option<u32>, mem: &[u8]) -> Outcome {
        Outcome {
            reports: vec![match fault {
                Some(f) => Report::ChannelFault {
                    channel: 0,
                    fault: f,
                    pc: 0x100,
                },
                None => Report::Done {
                    state: 0,
                    sar: 1,
                    dar: 2,
                },
            }],
            irq_events: u32::from(fault.is_none()),
            abort_irq: fault.is_some(),
            regions: vec![mem.to_vec()],
            debug_stuck: false,
        }
    }

    #[test]
    fn equal_outcomes_compare_equal() {
        assert_eq!(
            compare(&outcome(None, &[1, 2]), &outcome(None, &[1, 2]), &["dst"]),
            Ok(())
        );
    }

    #[test]
    fn a_memory_difference_names_region_and_byte() {
        let e = compare(
            &outcome(None, &[1, 2, 3]),
            &outcome(None, &[1, 2, 4]),
            &["dst"],
        );
        assert_eq!(
            e.unwrap_err(),
            "dst differs at byte 2: model Some(3) / target Some(4)"
        );
    }

    #[test]
    fn a_different_fault_is_reported() {
        let e = compare(&outcome(Some(1), &[]), &outcome(Some(2), &[]), &[]).unwrap_err();
        assert!(e.starts_with("reports differ"), "{e}");
        assert!(e.contains("undef_instr") || e.contains("fault 0x1"), "{e}");
    }

    #[test]
    fn a_missing_interrupt_is_reported() {
        let mut b = outcome(None, &[1]);
        b.irq_events = 0;
        let e = compare(&outcome(None, &[1]), &b, &["dst"]).unwrap_err();
        assert!(e.starts_with("interrupts differ"), "{e}");
    }
}
