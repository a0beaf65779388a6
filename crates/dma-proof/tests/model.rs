// SPDX-License-Identifier: MIT OR Apache-2.0
//! The harness on the host: every case satisfies its oracle on the interpreter, and the
#![allow(clippy::tests_outside_test_module)] // an integration-test crate is all test code
//! comparison catches a target that gets one byte, one fault or one interrupt wrong.

use std::time::Duration;

use dma330::driver::EventWaiter;
use dma330::interp::Config;
use dma_proof::case::Case;
use dma_proof::cases::{Layout, ARENA_LEN};
use dma_proof::model::ModelTarget;
use dma_proof::run::{check, run_case};
use dma_proof::target::Target;
use dma_proof::ProofError;

const BASE: u32 = 0x1c40_0000;

fn layout(cfg: Config) -> Layout {
    Layout {
        base: BASE,
        bad_addr: 0x6000_0000,
        cfg,
    }
}

fn cases(cfg: Config) -> Vec<Case> {
    dma_proof::all_cases(&layout(cfg)).expect("the case list builds")
}

/// A model whose memory reads flip one byte at a chosen address, or that hides interrupts.
struct Broken {
    inner: ModelTarget,
    flip: Option<u32>,
    hide_irqs: bool,
}

impl Target for Broken {
    type Bus = <ModelTarget as Target>::Bus;
    fn label(&self) -> &'static str {
        "broken"
    }
    fn begin(&mut self) -> Result<(), ProofError> {
        self.inner.begin()
    }
    fn bus(&self) -> &Self::Bus {
        self.inner.bus()
    }
    fn write(&self, addr: u32, bytes: &[u8]) -> Result<(), ProofError> {
        self.inner.write(addr, bytes)
    }
    fn read(&self, addr: u32, out: &mut [u8]) -> Result<(), ProofError> {
        self.inner.read(addr, out)?;
        if let Some(f) = self.flip {
            if let Some(b) = f.checked_sub(addr).and_then(|i| out.get_mut(i as usize)) {
                *b ^= 0x40;
            }
        }
        Ok(())
    }
    fn waiter(&self) -> Box<dyn EventWaiter + '_> {
        self.inner.waiter()
    }
    fn take_irqs(&self, e: u32, a: bool, t: Duration) -> Result<(u32, bool), ProofError> {
        let (ev, ab) = self.inner.take_irqs(e, a, t)?;
        Ok(if self.hide_irqs { (0, ab) } else { (ev, ab) })
    }
    fn rearm(&self) -> Result<(), ProofError> {
        self.inner.rearm()
    }
}

#[test]
fn every_case_passes_its_oracle_on_the_interpreter_for_both_platforms() {
    for cfg in [Config::zynq_qemu(), Config::cyclone_v()] {
        let l = layout(cfg);
        let mut a = ModelTarget::new(cfg, BASE, ARENA_LEN);
        let mut b = ModelTarget::new(cfg, BASE, ARENA_LEN);
        let list = cases(cfg);
        assert!(list.len() > 150, "{} cases", list.len());
        for case in &list {
            let v = check(&mut a, &mut b, case);
            assert!(v.result.is_ok(), "{}: {:?}", v.name, v.result);
        }
        // Names are unique: the report must say which case failed.
        let mut names: Vec<&str> = list.iter().map(|c| c.name.as_str()).collect();
        names.sort_unstable();
        names.dedup();
        assert_eq!(names.len(), list.len());
        let _ = l;
    }
}

#[test]
fn the_list_covers_what_the_issue_asks_for() {
    let list = cases(Config::zynq_qemu());
    let has = |p: &str| list.iter().any(|c| c.name.starts_with(p));
    for p in [
        "copy-1-",
        "copy-3-s3-d5",
        "copy-65539-",
        "copy-1048576-",
        "frame-752x480",
        "nested-",
        "stz-",
        "fault-dmago-busy-channel",
        "fault-bus-error-read",
        "fault-dmamov-register-3",
    ] {
        assert!(has(p), "no case {p}*");
    }
    // Every DMASEV completion line dma0..dma7 is used.
    let events = list.iter().fold(0, |m, c| m | c.completion_events());
    assert_eq!(events & 0xff, 0xff);
}

fn find(list: &[Case], name: &str) -> Case {
    list.iter()
        .find(|c| c.name == name)
        .cloned()
        .expect("case exists")
}

#[test]
fn a_target_that_corrupts_one_byte_fails_the_oracle() {
    let cfg = Config::zynq_qemu();
    let case = find(&cases(cfg), "copy-4097-s3-d5");
    let l = layout(cfg);
    let mut model = ModelTarget::new(cfg, BASE, ARENA_LEN);
    let mut broken = Broken {
        inner: ModelTarget::new(cfg, BASE, ARENA_LEN),
        flip: Some(l.dst() + 5 + 4000),
        hide_irqs: false,
    };
    let v = check(&mut model, &mut broken, &case);
    let e = v.result.expect_err("a flipped byte is caught");
    assert!(e.contains("copied range"), "{e}");
}

#[test]
fn a_target_that_corrupts_a_canary_fails() {
    let cfg = Config::zynq_qemu();
    let case = find(&cases(cfg), "copy-17-s1-d1");
    let l = layout(cfg);
    let mut model = ModelTarget::new(cfg, BASE, ARENA_LEN);
    let mut broken = Broken {
        inner: ModelTarget::new(cfg, BASE, ARENA_LEN),
        flip: Some(l.dst() + 1 + 17),
        hide_irqs: false,
    };
    let e = check(&mut model, &mut broken, &case).result.unwrap_err();
    assert!(e.contains("canary"), "{e}");
}

#[test]
fn a_missing_completion_interrupt_fails() {
    let cfg = Config::zynq_qemu();
    let case = find(&cases(cfg), "copy-128-s0-d0");
    let mut model = ModelTarget::new(cfg, BASE, ARENA_LEN);
    let mut broken = Broken {
        inner: ModelTarget::new(cfg, BASE, ARENA_LEN),
        flip: None,
        hide_irqs: true,
    };
    let e = check(&mut model, &mut broken, &case).result.unwrap_err();
    assert!(e.contains("missing completion interrupt"), "{e}");
}

#[test]
fn fault_reports_carry_bits_and_pc() {
    let cfg = Config::zynq_qemu();
    let list = cases(cfg);
    let mut t = ModelTarget::new(cfg, BASE, ARENA_LEN);
    let out = run_case(&mut t, &find(&list, "fault-dmamov-register-3")).unwrap();
    assert_eq!(
        out.reports[0].to_string(),
        "channel 1 fault 0x2 [operand_invalid] at pc 0x1c400006"
    );
    assert!(out.abort_irq);
    let out = run_case(&mut t, &find(&list, "fault-dmago-busy-channel")).unwrap();
    assert_eq!(out.reports.len(), 3);
    assert_eq!(
        out.reports[1].to_string(),
        "refused: channel 2 is busy (WaitingEvent)"
    );
}

#[test]
fn qemu_divergences_are_the_bus_errors_and_the_stuck_debug_interface() {
    let list = cases(Config::zynq_qemu());
    let div: Vec<&str> = list
        .iter()
        .filter(|c| c.divergence.is_some())
        .map(|c| c.name.as_str())
        .collect();
    assert_eq!(
        div,
        [
            "fault-bus-error-read",
            "fault-bus-error-write",
            "fault-bus-error-fetch",
            "fault-debug-non-debug-instruction-dmanop"
        ]
    );
}
