// SPDX-License-Identifier: MIT OR Apache-2.0
//! The twin's model thread: register reconciliation, the DMA doorbell, delayed interrupts and
//! the frame clock, around one [`Pipeline`].

use std::collections::{BTreeMap, VecDeque};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Condvar, Mutex, MutexGuard};
use std::time::{Duration, Instant};

use fpga_regs::regmap;

use crate::dmac::DmaModel;
use crate::engine::{Pipeline, TickReport};
use crate::faults::{Faults, IrqFate};
use crate::guest::GicSink;
use crate::irq::{IrqLine, IrqServer, IrqStats};
use crate::scene::FrameTruth;
use crate::source::FrameSource;
use crate::twin::{Clock, TwinError, TwinStats};

/// State shared between the model thread and the [`crate::TwinHandle`].
#[derive(Debug, Default)]
pub(crate) struct Shared {
    pub(crate) faults: Faults,
    pub(crate) truth: BTreeMap<u32, FrameTruth>,
    pub(crate) last: Option<TickReport>,
    pub(crate) steps_wanted: u64,
    pub(crate) steps_done: u64,
    pub(crate) stats: TwinStats,
    pub(crate) failed: Option<String>,
}

/// Where the model's interrupts go.
#[derive(Debug)]
pub(crate) enum Interrupts {
    /// The devroot's socket endpoint, which also plays the module (masking, seqnos).
    Socket(IrqServer),
    /// Guest mode: the GIC's set-pending register, the real module does the rest.
    Gic(Box<GicSink>),
}

impl Interrupts {
    fn take_rearms(&mut self) -> u32 {
        match self {
            Interrupts::Socket(s) => s.take_rearms(),
            // The module unmasks on the daemon's ENABLE itself.
            Interrupts::Gic(_) => 0,
        }
    }

    fn is_masked(&mut self, line: IrqLine) -> bool {
        match self {
            Interrupts::Socket(s) => s.is_masked(line),
            Interrupts::Gic(g) => g.is_masked(line),
        }
    }

    fn raise(&mut self, line: IrqLine, lose: bool) {
        match self {
            Interrupts::Socket(s) => {
                s.raise(line, lose);
            }
            // A record cannot be lost on the way through a real GIC: `lose` does not apply.
            Interrupts::Gic(g) => g.raise(line),
        }
    }

    fn stats(&self) -> IrqStats {
        match self {
            Interrupts::Socket(s) => s.stats(),
            Interrupts::Gic(g) => g.stats(),
        }
    }
}

/// The model thread's state.
pub(crate) struct Core {
    pub(crate) pipeline: Pipeline,
    pub(crate) dma: DmaModel,
    pub(crate) irq: Interrupts,
    pub(crate) source: FrameSource,
    pub(crate) clock: Clock,
    pub(crate) poll: Duration,
    pub(crate) history: usize,
    /// Least time between the end of a real-time tick and the next ([`crate::TwinConfig`]).
    pub(crate) min_gap: Duration,
    pub(crate) shared: Arc<(Mutex<Shared>, Condvar)>,
    pub(crate) stop: Arc<AtomicBool>,
    pub(crate) delayed: VecDeque<(Instant, IrqLine)>,
    pub(crate) source_index: u64,
    /// Lines whose next record is lost (the `lose` fault), by line index.
    pub(crate) lose_next: [bool; crate::irq::LINE_NAMES.len()],
}

impl Core {
    fn lock(&self) -> MutexGuard<'_, Shared> {
        self.shared
            .0
            .lock()
            .unwrap_or_else(std::sync::PoisonError::into_inner)
    }

    /// Run until stopped; a failure is also recorded in [`Shared::failed`].
    pub(crate) fn run(mut self) -> Result<(), TwinError> {
        let res = self.run_loop();
        if let Err(e) = &res {
            let mut s = self.lock();
            s.failed = Some(error_report::chain(e));
            self.shared.1.notify_all();
        }
        res
    }

    fn run_loop(&mut self) -> Result<(), TwinError> {
        let period = match self.clock {
            Clock::RealTime { fps } if fps > 0.0 => Some(Duration::from_secs_f64(1.0 / fps)),
            _ => None,
        };
        let mut next_tick = Instant::now() + period.unwrap_or_default();
        while !self.stop.load(Ordering::Relaxed) {
            self.service()?;
            let due = match period {
                Some(p) => {
                    let now = Instant::now();
                    if now >= next_tick {
                        next_tick += p;
                        if now > next_tick + p {
                            // Far behind (a stopped debugger, an overloaded host): the camera
                            // does not queue frames, so skip rather than burst.
                            next_tick = now + p;
                        }
                        true
                    } else {
                        false
                    }
                }
                None => {
                    let s = self.lock();
                    s.steps_done < s.steps_wanted
                }
            };
            if due {
                self.tick()?;
                if period.is_some() && !self.min_gap.is_zero() {
                    next_tick = next_tick.max(Instant::now() + self.min_gap);
                }
                continue;
            }
            if period.is_none() {
                let s = self.lock();
                // Sleep until a step is asked for, waking at the poll interval for registers.
                let _ = self.shared.1.wait_timeout(s, self.poll);
            } else {
                std::thread::sleep(self.poll);
            }
        }
        Ok(())
    }

    /// Register reconciliation, DMA doorbell, delayed interrupts, then the level lines: every
    /// asserted line that is not masked fires (see [`crate::irq`]).
    fn service(&mut self) -> Result<(), TwinError> {
        // Re-arms first: a source the daemon cleared before re-arming is then seen cleared.
        self.irq.take_rearms();
        std::sync::atomic::fence(Ordering::SeqCst);
        self.pipeline.poll()?;
        let withhold = self.lock().faults.take_dma_withhold();
        self.dma.withhold_completions(withhold);
        let raised = self.dma.poll()?;
        for n in 0..8u8 {
            if raised & (1 << n) != 0 {
                self.raise(IrqLine::Dma(n))?;
            }
        }
        let now = Instant::now();
        while self.delayed.front().is_some_and(|&(t, _)| t <= now) {
            if let Some((_, line)) = self.delayed.pop_front() {
                self.assert_line(line)?;
            }
        }
        self.fire_asserted()?;
        let (dma_steps, dma_withheld) = (self.dma.steps(), self.dma.withheld());
        let irq = self.irq.stats();
        let mut s = self.lock();
        s.stats.dma_steps = dma_steps;
        s.stats.dma_withheld = dma_withheld;
        s.stats.irq = irq;
        Ok(())
    }

    fn tick(&mut self) -> Result<(), TwinError> {
        let stalled = self.lock().faults.take_stall();
        if stalled {
            let mut s = self.lock();
            s.stats.ticks += 1;
            s.stats.stalled += 1;
            s.steps_done += 1;
            self.shared.1.notify_all();
            return Ok(());
        }
        let (corrupt, overflow) = {
            let mut s = self.lock();
            (s.faults.take_corrupt(), s.faults.take_overflow())
        };
        let k = self.source_index;
        let source = &self.source;
        let mut source_err = None;
        let rep = self
            .pipeline
            .tick(corrupt, overflow, || match source.frame(k) {
                Ok(sf) => Some((sf.frame, sf.truth)),
                Err(e) => {
                    source_err = Some(e);
                    None
                }
            });
        // The camera runs whether or not the pipeline takes its frames.
        self.source_index += 1;
        let rep = rep?;
        for &line in &rep.irqs {
            self.raise(line)?;
        }
        self.fire_asserted()?;
        let mut s = self.lock();
        s.stats.ticks += 1;
        if let Some(e) = source_err {
            s.failed.get_or_insert_with(|| error_report::chain(&e));
        }
        if let Some(n) = rep.frame {
            s.stats.frames += 1;
            s.stats.truncated += u64::from(rep.truncated);
            if let Some(t) = &rep.truth {
                s.truth.insert(n, t.clone());
                while s.truth.len() > self.history {
                    s.truth.pop_first();
                }
            }
            s.last = Some(rep);
        } else if rep.dropped {
            s.stats.dropped += 1;
        }
        s.steps_done += 1;
        self.shared.1.notify_all();
        Ok(())
    }

    /// Assert an FPGA source's line (dmaN lines follow the DMAC's INTMIS instead).
    fn assert_line(&mut self, line: IrqLine) -> Result<(), TwinError> {
        let bit = match line {
            IrqLine::Frame => regmap::irq::FRAME.mask(),
            IrqLine::Detections => regmap::irq::DETECTIONS.mask(),
            IrqLine::Replay => regmap::irq::REPLAY.mask(),
            IrqLine::Dma(_) => return Ok(()),
        };
        self.pipeline.regs_mut().assert_lines(bit)?;
        Ok(())
    }

    /// The module's handler for every asserted, unmasked line: one record each, line masked.
    fn fire_asserted(&mut self) -> Result<(), TwinError> {
        let fpga = self.pipeline.regs_mut().asserted()?;
        let dma = self.dma.irq_lines();
        let lines = [
            (IrqLine::Frame, fpga & regmap::irq::FRAME.mask() != 0),
            (
                IrqLine::Detections,
                fpga & regmap::irq::DETECTIONS.mask() != 0,
            ),
            (IrqLine::Replay, fpga & regmap::irq::REPLAY.mask() != 0),
        ]
        .into_iter()
        .chain((0..8u8).map(|n| (IrqLine::Dma(n), dma & (1 << n) != 0)));
        for (line, asserted) in lines {
            if asserted {
                self.fire(line);
            }
        }
        Ok(())
    }

    /// [`Self::fire_asserted`] for one line.
    fn fire_asserted_line(&mut self, line: IrqLine) -> Result<(), TwinError> {
        let asserted = match line {
            IrqLine::Dma(n) => self.dma.irq_lines() & (1 << n) != 0,
            _ => {
                let bits = self.pipeline.regs_mut().asserted()?;
                let bit = match line {
                    IrqLine::Frame => regmap::irq::FRAME.mask(),
                    IrqLine::Detections => regmap::irq::DETECTIONS.mask(),
                    _ => regmap::irq::REPLAY.mask(),
                };
                bits & bit != 0
            }
        };
        if asserted {
            self.fire(line);
        }
        Ok(())
    }

    fn fire(&mut self, line: IrqLine) {
        if !self.irq.is_masked(line) {
            let lose = std::mem::take(&mut self.lose_next[line.index() as usize]);
            self.irq.raise(line, lose);
        }
    }

    /// One source event: FPGA sources follow IRQ_MASK (a disabled source latches in
    /// IRQ_EDGE), then the armed faults decide its fate; the line then fires through
    /// [`Self::fire_asserted`]. For dmaN lines the level is the DMAC's INTMIS, so only the
    /// `lose` fault applies to them.
    fn raise(&mut self, line: IrqLine) -> Result<(), TwinError> {
        let bit = match line {
            IrqLine::Frame => Some(regmap::irq::FRAME.mask()),
            IrqLine::Detections => Some(regmap::irq::DETECTIONS.mask()),
            IrqLine::Replay => Some(regmap::irq::REPLAY.mask()),
            IrqLine::Dma(_) => None,
        };
        if let Some(bit) = bit {
            if self.pipeline.regs_mut().irq_mask()? & bit == 0 {
                self.pipeline.regs_mut().latch(bit)?;
                return Ok(());
            }
        }
        let fate = self.lock().faults.irq_fate(line);
        match fate {
            IrqFate::Deliver => self.assert_line(line)?,
            IrqFate::Lose => {
                self.lose_next[line.index() as usize] = true;
                self.assert_line(line)?;
            }
            IrqFate::Drop => return Ok(()),
            IrqFate::Delay(d) => {
                self.delayed.push_back((Instant::now() + d, line));
                return Ok(());
            }
        }
        // Fire at once, in the order the events happened.
        self.fire_asserted_line(line)
    }
}
