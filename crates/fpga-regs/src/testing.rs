// SPDX-License-Identifier: MIT OR Apache-2.0
//! Test doubles for [`RegisterBus`] (feature `testing`).
//!
//! * [`FakeBus`]: a register file that models the side effects of the UVDAR block (read-only,
//!   read-to-clear, write-one-to-clear) from the access types in [`crate::regmap`], with a
//!   "hardware side" ([`FakeBus::poke`], [`FakeBus::latch_irq`]) for tests to play the FPGA, and
//!   a log of every access.
//! * [`ScriptedBus`]: an expectation list (embedded-hal-mock style). Each access must match the
//!   next expected one; [`ScriptedBus::done`] checks that none is left, and dropping an unfinished
//!   script fails the test.
//!
//! Both panic on misuse: they are test doubles, and a panic with the offending access is the
//! clearest report a test can give.

use std::collections::VecDeque;
use std::sync::Mutex;

use crate::bus::{check_access, BusError, RegisterBus};
use crate::regmap::{self, Access};
use crate::values::IrqSet;

/// One access seen by a fake bus.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum BusOp {
    /// A read returning `value`.
    Read {
        /// Byte offset.
        offset: usize,
        /// Value returned.
        value: u32,
    },
    /// A write of `value`.
    Write {
        /// Byte offset.
        offset: usize,
        /// Value written.
        value: u32,
    },
}

struct FakeState {
    regs: Vec<u32>,
    access: Vec<Access>,
    log: Vec<BusOp>,
    hooks: Vec<(usize, WriteHook)>,
}

/// A model of what the hardware does when software writes a register: called with the value
/// written and the register file (after the write took effect).
pub type WriteHook = Box<dyn FnMut(u32, &mut FakeRegs<'_>) + Send>;

/// The register file as a write hook sees it: plain access by byte offset, no side effects.
#[derive(Debug)]
pub struct FakeRegs<'a> {
    regs: &'a mut [u32],
}

impl FakeRegs<'_> {
    /// The register at `offset`.
    pub fn get(&self, offset: usize) -> u32 {
        self.regs[offset / 4]
    }
    /// Set the register at `offset`.
    pub fn set(&mut self, offset: usize, value: u32) {
        self.regs[offset / 4] = value;
    }
    /// Latch interrupt events in IRQ_EDGE.
    pub fn latch_irq(&mut self, events: IrqSet) {
        self.regs[regmap::IRQ_EDGE.offset / 4] |= events.bits();
    }
}

impl std::fmt::Debug for FakeState {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("FakeState")
            .field("regs", &self.regs)
            .field("log", &self.log.len())
            .field("hooks", &self.hooks.iter().map(|h| h.0).collect::<Vec<_>>())
            .finish()
    }
}

/// A register file with the UVDAR block's side effects.
#[derive(Debug)]
pub struct FakeBus {
    state: Mutex<FakeState>,
}

impl FakeBus {
    /// A plain read-write window of `len` bytes (all zero).
    pub fn plain(len: usize) -> Self {
        let words = len / 4;
        let state = FakeState {
            regs: vec![0; words],
            access: vec![Access::ReadWrite; words],
            log: Vec::new(),
            hooks: Vec::new(),
        };
        Self {
            state: Mutex::new(state),
        }
    }

    /// The UVDAR register block after reset: reset values and access types from the regmap.
    pub fn uvdar() -> Self {
        let bus = Self::plain(regmap::REGS_SIZE);
        {
            let mut s = bus.lock();
            for r in regmap::REGISTERS {
                s.regs[r.offset / 4] = r.reset;
                s.access[r.offset / 4] = r.access;
            }
        }
        bus
    }

    fn lock(&self) -> std::sync::MutexGuard<'_, FakeState> {
        // A panicking test thread may poison the lock; the state is still usable for reporting.
        self.state.lock().unwrap_or_else(|e| e.into_inner())
    }

    /// Hardware side: set a register, bypassing access semantics. Panics if out of range.
    pub fn poke(&self, offset: usize, value: u32) {
        self.lock().regs[offset / 4] = value;
        if offset == regmap::IRQ_EDGE.offset || offset == regmap::IRQ_MASK.offset {
            self.update_irq_status();
        }
    }

    /// Hardware side: read a register without side effects.
    pub fn peek(&self, offset: usize) -> u32 {
        self.lock().regs[offset / 4]
    }

    /// Hardware side: latch interrupt events in IRQ_EDGE (as the FPGA does on an event).
    pub fn latch_irq(&self, events: IrqSet) {
        {
            let mut s = self.lock();
            s.regs[regmap::IRQ_EDGE.offset / 4] |= events.bits();
        }
        self.update_irq_status();
    }

    /// Whether any interrupt line is asserted (IRQ_EDGE & IRQ_MASK != 0).
    pub fn irq_asserted(&self) -> bool {
        self.peek(regmap::IRQ_STATUS.offset) != 0
    }

    /// Model the hardware's reaction to writes at `offset` (e.g. a doorbell register that
    /// starts work and raises an interrupt). Hooks run in the order they were added.
    pub fn on_write(
        &self,
        offset: usize,
        hook: impl FnMut(u32, &mut FakeRegs<'_>) + Send + 'static,
    ) {
        self.lock().hooks.push((offset, Box::new(hook)));
    }

    /// Every access so far, in order.
    pub fn log(&self) -> Vec<BusOp> {
        self.lock().log.clone()
    }

    /// Forget the access log.
    pub fn clear_log(&self) {
        self.lock().log.clear();
    }

    fn update_irq_status(&self) {
        let mut s = self.lock();
        let words = s.regs.len();
        let at = |r: regmap::Register| r.offset / 4;
        if at(regmap::IRQ_EDGE) < words && s.access[at(regmap::IRQ_EDGE)] == Access::WriteOneToClear
        {
            let pending = s.regs[at(regmap::IRQ_EDGE)] & s.regs[at(regmap::IRQ_MASK)];
            s.regs[at(regmap::IRQ_STATUS)] = pending;
        }
    }
}

impl RegisterBus for FakeBus {
    fn len(&self) -> usize {
        self.lock().regs.len() * 4
    }

    fn read32(&self, offset: usize) -> Result<u32, BusError> {
        let mut s = self.lock();
        check_access(offset, s.regs.len() * 4)?;
        let i = offset / 4;
        let value = s.regs[i];
        if s.access[i] == Access::ReadToClear {
            s.regs[i] = 0;
        }
        s.log.push(BusOp::Read { offset, value });
        Ok(value)
    }

    fn write32(&self, offset: usize, value: u32) -> Result<(), BusError> {
        {
            let mut s = self.lock();
            check_access(offset, s.regs.len() * 4)?;
            let i = offset / 4;
            match s.access[i] {
                Access::ReadWrite => s.regs[i] = value,
                Access::WriteOneToClear => s.regs[i] &= !value,
                Access::ReadOnly | Access::ReadToClear => {}
            }
            s.log.push(BusOp::Write { offset, value });
            let FakeState { regs, hooks, .. } = &mut *s;
            for (_, hook) in hooks.iter_mut().filter(|h| h.0 == offset) {
                hook(value, &mut FakeRegs { regs });
            }
        }
        self.update_irq_status();
        Ok(())
    }
}

/// An expectation list of accesses.
#[derive(Debug)]
pub struct ScriptedBus {
    len: usize,
    script: Mutex<VecDeque<BusOp>>,
    finished: Mutex<bool>,
}

impl ScriptedBus {
    /// A window of `len` bytes expecting exactly `script`, in order.
    pub fn new(len: usize, script: impl IntoIterator<Item = BusOp>) -> Self {
        Self {
            len,
            script: Mutex::new(script.into_iter().collect()),
            finished: Mutex::new(false),
        }
    }

    /// Panic unless every expected access happened.
    pub fn done(&self) {
        *self.finished.lock().unwrap_or_else(|e| e.into_inner()) = true;
        let left = self.script.lock().unwrap_or_else(|e| e.into_inner());
        assert!(
            left.is_empty(),
            "scripted bus: {} expected accesses left: {left:?}",
            left.len()
        );
    }

    fn next(&self, got: BusOp) -> BusOp {
        let mut s = self.script.lock().unwrap_or_else(|e| e.into_inner());
        match s.pop_front() {
            Some(want) => want,
            None => panic!("scripted bus: unexpected {got:?} after the end of the script"),
        }
    }
}

impl RegisterBus for ScriptedBus {
    fn len(&self) -> usize {
        self.len
    }

    fn read32(&self, offset: usize) -> Result<u32, BusError> {
        check_access(offset, self.len)?;
        match self.next(BusOp::Read { offset, value: 0 }) {
            BusOp::Read { offset: o, value } if o == offset => Ok(value),
            want => panic!("scripted bus: expected {want:?}, got a read at {offset:#x}"),
        }
    }

    fn write32(&self, offset: usize, value: u32) -> Result<(), BusError> {
        check_access(offset, self.len)?;
        let got = BusOp::Write { offset, value };
        let want = self.next(got);
        assert_eq!(want, got, "scripted bus: expected {want:?}, got {got:?}");
        Ok(())
    }
}

impl Drop for ScriptedBus {
    fn drop(&mut self) {
        let finished = *self.finished.lock().unwrap_or_else(|e| e.into_inner());
        if !finished && !std::thread::panicking() {
            panic!("scripted bus dropped without calling done()");
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::Fpga;

    #[test]
    fn fake_models_w1c_read_to_clear_and_read_only() {
        let bus = FakeBus::uvdar();
        let mut fpga = Fpga::new(&bus).unwrap();
        bus.latch_irq(IrqSet::FRAME | IrqSet::DETECTIONS);
        assert_eq!(
            fpga.irq_pending().unwrap(),
            IrqSet::FRAME | IrqSet::DETECTIONS
        );
        assert!(!bus.irq_asserted(), "masked sources must not assert a line");
        fpga.set_irq_mask(IrqSet::DETECTIONS).unwrap();
        assert_eq!(fpga.irq_status().unwrap(), IrqSet::DETECTIONS);
        fpga.ack_irq(IrqSet::DETECTIONS).unwrap();
        assert_eq!(
            fpga.irq_pending().unwrap(),
            IrqSet::FRAME,
            "W1C clears only written bits"
        );
        assert!(!bus.irq_asserted());

        bus.poke(regmap::DET_OVERFLOWS.offset, 3);
        assert_eq!(fpga.take_det_overflows().unwrap(), 3);
        assert_eq!(fpga.take_det_overflows().unwrap(), 0, "read-to-clear");

        bus.write32(regmap::ID.offset, 0).unwrap();
        assert_eq!(
            fpga.design_id().unwrap(),
            regmap::DESIGN_ID,
            "RO ignores writes"
        );
        assert!(fpga.check_design().is_ok());
    }

    #[test]
    fn write_hooks_model_a_doorbell() {
        let bus = FakeBus::uvdar();
        // Replay: writing REPLAY_FRAME "consumes" the frame at once and raises REPLAY.
        bus.on_write(regmap::REPLAY_FRAME.offset, |n, regs| {
            regs.set(regmap::REPLAY_DONE.offset, n);
            regs.latch_irq(IrqSet::REPLAY);
        });
        let fpga = Fpga::new(&bus).unwrap();
        fpga.set_irq_mask(IrqSet::REPLAY).unwrap();
        fpga.submit_replay_frame(7).unwrap();
        assert_eq!(fpga.replay_done().unwrap(), 7);
        assert!(bus.irq_asserted());
        fpga.ack_irq(IrqSet::REPLAY).unwrap();
        assert!(!bus.irq_asserted());
        fpga.set_scratch(1).unwrap(); // other offsets do not run the hook
        assert_eq!(fpga.irq_pending().unwrap(), IrqSet::NONE);
    }

    #[test]
    fn fake_logs_accesses_and_checks_bounds() {
        let bus = FakeBus::plain(8);
        bus.write32(4, 9).unwrap();
        assert_eq!(bus.read32(4), Ok(9));
        assert_eq!(
            bus.read32(8),
            Err(BusError::OutOfBounds { offset: 8, len: 8 })
        );
        assert_eq!(
            bus.log(),
            vec![
                BusOp::Write {
                    offset: 4,
                    value: 9
                },
                BusOp::Read {
                    offset: 4,
                    value: 9
                }
            ]
        );
    }

    #[test]
    fn scripted_bus_checks_the_exact_sequence() {
        let bus = ScriptedBus::new(
            regmap::REGS_SIZE,
            [
                BusOp::Read {
                    offset: regmap::ID.offset,
                    value: regmap::DESIGN_ID,
                },
                BusOp::Read {
                    offset: regmap::VERSION.offset,
                    value: 0x0001_0002,
                },
                BusOp::Write {
                    offset: regmap::THRESHOLDS.offset,
                    value: 0x00F0_3C78,
                },
            ],
        );
        let (fpga, v) = Fpga::probe(&bus).unwrap();
        assert_eq!(v.minor, 2);
        fpga.set_thresholds(crate::Thresholds::DEFAULT).unwrap();
        bus.done();
    }

    #[test]
    #[should_panic(expected = "expected Write")]
    fn scripted_bus_rejects_a_wrong_value() {
        let bus = ScriptedBus::new(
            16,
            [BusOp::Write {
                offset: 0,
                value: 1,
            }],
        );
        let _ = bus.write32(0, 2);
    }

    #[test]
    #[should_panic(expected = "without calling done")]
    fn scripted_bus_must_be_finished() {
        let _bus = ScriptedBus::new(
            16,
            [BusOp::Read {
                offset: 0,
                value: 1,
            }],
        );
    }
}
