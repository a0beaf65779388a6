// SPDX-License-Identifier: MIT OR Apache-2.0
//! What a case is: programs placed in the arena, memory regions with their initial contents,
//! the steps a target executes, and an oracle that judges an outcome on its own.
//!
//! A case knows nothing about the executor: the same value runs on the interpreter and on the
//! hardware, and [`crate::compare`] then holds the two outcomes against each other.

use crate::outcome::{Outcome, Report};

pub use crate::fill::Fill;

/// The bus address of byte `at` of a region at `base` (for messages; u64, so it cannot wrap).
fn byte_addr(base: u32, at: usize) -> u64 {
    u64::from(base) + at as u64
}

/// A memory range the case initialises and whose final contents are compared.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Region {
    /// Name in reports (`src`, `dst`).
    pub name: &'static str,
    /// Physical address (4-byte aligned: the hardware path moves whole words).
    pub addr: u32,
    /// Length in bytes (a multiple of 4).
    pub len: usize,
    /// Initial contents.
    pub fill: Fill,
}

/// One thing a target does, in order.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Step {
    /// Start `channel` at program `program` through the driver, with completion event `event`
    /// routed to its interrupt, and wait until it signals and stops, faults or times out.
    Run {
        /// Channel.
        channel: u8,
        /// Index into [`Case::programs`].
        program: usize,
        /// Completion event (the program's `DMASEV`).
        event: u8,
    },
    /// Start `channel` without waiting (a program that parks, e.g. in `DMAWFE`); report its
    /// state afterwards.
    Park {
        /// Channel.
        channel: u8,
        /// Index into [`Case::programs`].
        program: usize,
    },
    /// Ask the driver to start `channel` again (it must refuse a busy channel).
    StartAgain {
        /// Channel.
        channel: u8,
        /// Index into [`Case::programs`].
        program: usize,
    },
    /// Write DBGINST0/DBGINST1 and DBGCMD directly, bypassing the driver's checks, then report
    /// the manager's and `channel`'s state.
    Debug {
        /// DBGINST0 value.
        inst0: u32,
        /// DBGINST1 value; `None` = the address of program 0.
        inst1: Option<u32>,
        /// Channel whose state is reported afterwards.
        channel: u8,
    },
}

/// The judgement of an outcome against what the case expects, independent of the other target.
pub type Oracle = fn(&Case, &Outcome) -> Result<(), String>;

/// A known, documented difference between QEMU's model and the interpreter (which follows the
/// TRM): on QEMU the hardware outcome is judged by `qemu` instead of being compared.
#[derive(Debug, Clone, Copy)]
pub struct Divergence {
    /// Why the two differ (printed with the result).
    pub reason: &'static str,
    /// What QEMU must do instead.
    pub qemu: Oracle,
}

/// One differential case.
#[derive(Debug, Clone)]
pub struct Case {
    /// Unique name (`copy-4097-s3-d5`).
    pub name: String,
    /// Programs and their physical addresses.
    pub programs: Vec<(u32, Vec<u8>)>,
    /// Regions initialised before and read back after the steps.
    pub regions: Vec<Region>,
    /// What the target does.
    pub steps: Vec<Step>,
    /// The stand-alone judgement (applied to both targets).
    pub oracle: Oracle,
    /// A known QEMU difference, if any.
    pub divergence: Option<Divergence>,
    /// Blocks the oracle expects copied, `(src, dst, len)` (zeroed, for the zero oracle).
    pub blocks: Vec<(u32, u32, usize)>,
    /// Fault bits the oracle expects in the first fault report (0: none expected).
    pub fault_bits: u32,
}

impl Case {
    /// Index of the region named `name`.
    pub fn region(&self, name: &str) -> Option<usize> {
        self.regions.iter().position(|r| r.name == name)
    }

    /// The initial bytes of region `i`.
    pub fn initial(&self, i: usize) -> Vec<u8> {
        let r = &self.regions[i];
        r.fill.bytes(r.len)
    }

    /// Events the `Run` steps signal on completion.
    pub fn completion_events(&self) -> u32 {
        self.steps.iter().fold(0, |m, s| match s {
            Step::Run { event, .. } => m | 1 << event,
            _ => m,
        })
    }

    /// Every channel the steps touch.
    pub fn channels(&self) -> Vec<u8> {
        let mut v: Vec<u8> = self
            .steps
            .iter()
            .map(|s| match *s {
                Step::Run { channel, .. }
                | Step::Park { channel, .. }
                | Step::StartAgain { channel, .. }
                | Step::Debug { channel, .. } => channel,
            })
            .collect();
        v.sort_unstable();
        v.dedup();
        v
    }
}

/// Oracle of a copy: every step completed, `dst` holds `src`'s bytes over `len`, the bytes
/// around it kept their canary, and `src` is unchanged.
pub fn copy_oracle(case: &Case, out: &Outcome) -> Result<(), String> {
    all_done(case, out)?;
    expect_blocks(case, out, false)
}

/// Oracle of a zeroing program: `dst` holds zeros over the blocks, canaries elsewhere.
pub fn zero_oracle(case: &Case, out: &Outcome) -> Result<(), String> {
    all_done(case, out)?;
    expect_blocks(case, out, true)
}

/// Oracle of a faulting program: the first fault report carries the case's fault bits, the
/// abort interrupt rose, and no region changed.
pub fn fault_oracle(case: &Case, out: &Outcome) -> Result<(), String> {
    let fault = out
        .reports
        .iter()
        .find_map(Report::fault_bits)
        .ok_or_else(|| format!("no fault reported: {}", out.summary()))?;
    if fault & case.fault_bits != case.fault_bits {
        return Err(format!(
            "fault {fault:#x} lacks the expected bits {:#x}",
            case.fault_bits
        ));
    }
    if !out.abort_irq {
        return Err("the abort interrupt did not rise".into());
    }
    unchanged(case, out)
}

/// Every region still holds its initial bytes.
pub fn unchanged(case: &Case, out: &Outcome) -> Result<(), String> {
    for (i, got) in out.regions.iter().enumerate() {
        let r = &case.regions[i];
        if let Some(at) = first_difference(got, &case.initial(i)) {
            return Err(format!(
                "{} changed at {:#010x}",
                r.name,
                byte_addr(r.addr, at)
            ));
        }
    }
    Ok(())
}

/// Every step ended without a fault and every `Run` raised its completion interrupt.
pub fn all_done(case: &Case, out: &Outcome) -> Result<(), String> {
    let want = case.completion_events();
    let irqs_ok = out.irq_events & want == want;
    if out.reports.iter().all(|r| matches!(r, Report::Done { .. })) && irqs_ok {
        Ok(())
    } else if !irqs_ok {
        Err(format!(
            "missing completion interrupt {want:#x}: {}",
            out.summary()
        ))
    } else {
        Err(format!("not completed: {}", out.summary()))
    }
}

/// `dst` holds `src`'s bytes (or zeros) over every block, canaries elsewhere; `src` untouched.
pub fn expect_blocks(case: &Case, out: &Outcome, zeros: bool) -> Result<(), String> {
    let di = case.region("dst").ok_or("no dst region")?;
    let dr = &case.regions[di];
    let src = case.region("src").map(|si| (si, case.initial(si)));
    if let Some((si, init)) = &src {
        if let Some(at) = first_difference(&out.regions[*si], init) {
            let addr = byte_addr(case.regions[*si].addr, at);
            return Err(format!("src changed at {addr:#010x}"));
        }
    }
    let mut want = case.initial(di);
    let mut copied = vec![false; want.len()];
    for &(s, d, len) in &case.blocks {
        let d0 = (d - dr.addr) as usize;
        for i in 0..len {
            want[d0 + i] = match (&src, zeros) {
                (Some((si, init)), false) => init[(s - case.regions[*si].addr) as usize + i],
                _ => 0,
            };
            copied[d0 + i] = true;
        }
    }
    match first_difference(&out.regions[di], &want) {
        None => Ok(()),
        Some(at) => Err(format!(
            "dst byte {:#010x} is {:#04x}, expected {:#04x} ({})",
            byte_addr(dr.addr, at),
            out.regions[di].get(at).copied().unwrap_or(0),
            want.get(at).copied().unwrap_or(0),
            if copied.get(at) == Some(&true) {
                "copied range"
            } else {
                "canary"
            }
        )),
    }
}

/// Index of the first byte where `a` and `b` differ (or where one ends).
pub fn first_difference(a: &[u8], b: &[u8]) -> Option<usize> {
    a.iter()
        .zip(b)
        .position(|(x, y)| x != y)
        .or_else(|| (a.len() != b.len()).then(|| a.len().min(b.len())))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn random_fill_is_deterministic_and_varied() {
        let a = Fill::Random(7).bytes(64);
        assert_eq!(a, Fill::Random(7).bytes(64));
        assert_ne!(a, Fill::Random(8).bytes(64));
        assert!(a.iter().any(|&b| b != a[0]));
    }

    #[test]
    fn first_difference_finds_changes_and_length_mismatch() {
        assert_eq!(first_difference(&[1, 2, 3], &[1, 2, 3]), None);
        assert_eq!(first_difference(&[1, 9, 3], &[1, 2, 3]), Some(1));
        assert_eq!(first_difference(&[1, 2], &[1, 2, 3]), Some(2));
    }
}
