// SPDX-License-Identifier: MIT OR Apache-2.0
//! Fault injection for the daemon's reliability tests.
//!
//! Hooks are set on a running twin through [`crate::TwinHandle::faults`] and consumed by the
//! pipeline as frames and interrupts happen.

use std::collections::HashMap;
use std::time::Duration;

use crate::irq::IrqLine;

/// The armed faults. Counters count down as they take effect.
#[derive(Debug, Clone, Default)]
pub struct Faults {
    /// Interrupts to drop at the source, per line: no record, no seqno (the interrupt never
    /// happened as far as the kernel module could tell).
    drop: HashMap<IrqLine, u32>,
    /// Records to lose on the way, per line: the seqno advances, no reader gets the record
    /// (what a kernel queue overflow looks like).
    lose: HashMap<IrqLine, u32>,
    /// Delay of every record of a line.
    delay: HashMap<IrqLine, Duration>,
    /// Frame-clock ticks to skip (the camera delivers nothing; counters do not move).
    stall: u32,
    /// Frames whose detection slot is cut to this many words (terminator included).
    overflow: Option<(u32, u32)>,
    /// Frames whose detection words are XORed with this pattern.
    corrupt: Option<(u32, u32)>,
    /// DMA-330 completions to withhold: the channel stops at its program's end but its event
    /// flag is cleared and no interrupt is raised.
    withhold_dma: u32,
}

/// What to do with one interrupt.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum IrqFate {
    /// Deliver now.
    Deliver,
    /// Deliver after this delay.
    Delay(Duration),
    /// Never happened.
    Drop,
    /// Lost on the way (seqno consumed).
    Lose,
}

impl Faults {
    /// Drop the next `n` interrupts of `line` at the source.
    pub fn drop_irqs(&mut self, line: IrqLine, n: u32) {
        *self.drop.entry(line).or_default() += n;
    }

    /// Lose the next `n` records of `line` (readers see a seqno gap).
    pub fn lose_irqs(&mut self, line: IrqLine, n: u32) {
        *self.lose.entry(line).or_default() += n;
    }

    /// Delay every record of `line` by `delay` (`None` delivers at once again).
    pub fn delay_irqs(&mut self, line: IrqLine, delay: Option<Duration>) {
        match delay {
            Some(d) => self.delay.insert(line, d),
            None => self.delay.remove(&line),
        };
    }

    /// Stall the frame clock for the next `ticks` frame periods.
    pub fn stall_frames(&mut self, ticks: u32) {
        self.stall += ticks;
    }

    /// Make the next `frames` frames overflow a detection slot of `slot_words` words
    /// (terminator included, at least 1), as if the ring were configured that small.
    pub fn overflow_detections(&mut self, frames: u32, slot_words: u32) {
        self.overflow = Some((frames, slot_words.max(1)));
    }

    /// XOR every detection word of the next `frames` frames with `pattern`.
    pub fn corrupt_words(&mut self, frames: u32, pattern: u32) {
        self.corrupt = Some((frames, pattern));
    }

    /// Withhold the next `n` DMA-330 completions (the channel stops without its completion
    /// flag and without an interrupt: the jammed DMA of issue 17).
    pub fn withhold_dma_completions(&mut self, n: u32) {
        self.withhold_dma = self.withhold_dma.saturating_add(n);
    }

    /// DMA completions armed to be withheld since the last call (hands them to the DMAC model).
    pub fn take_dma_withhold(&mut self) -> u32 {
        std::mem::take(&mut self.withhold_dma)
    }

    /// Disarm everything.
    pub fn clear(&mut self) {
        *self = Self::default();
    }

    /// Decide the fate of one interrupt of `line` (consumes drop/lose counters).
    pub fn irq_fate(&mut self, line: IrqLine) -> IrqFate {
        if take(self.drop.get_mut(&line)) {
            return IrqFate::Drop;
        }
        if take(self.lose.get_mut(&line)) {
            return IrqFate::Lose;
        }
        self.delay
            .get(&line)
            .map_or(IrqFate::Deliver, |&d| IrqFate::Delay(d))
    }

    /// Whether this tick is stalled (consumes one stall tick).
    pub fn take_stall(&mut self) -> bool {
        if self.stall > 0 {
            self.stall -= 1;
            true
        } else {
            false
        }
    }

    /// Slot size limit for this frame, if an overflow is armed (consumes one frame).
    pub fn take_overflow(&mut self) -> Option<u32> {
        take_frames(&mut self.overflow)
    }

    /// Corruption pattern for this frame, if armed (consumes one frame).
    pub fn take_corrupt(&mut self) -> Option<u32> {
        take_frames(&mut self.corrupt)
    }
}

fn take(counter: Option<&mut u32>) -> bool {
    match counter {
        Some(n) if *n > 0 => {
            *n -= 1;
            true
        }
        _ => false,
    }
}

fn take_frames(slot: &mut Option<(u32, u32)>) -> Option<u32> {
    let (frames, value) = (*slot)?;
    *slot = (frames > 1).then(|| (frames - 1, value));
    (frames > 0).then_some(value)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn counters_run_down() {
        let mut f = Faults::default();
        f.drop_irqs(IrqLine::Frame, 1);
        f.lose_irqs(IrqLine::Frame, 1);
        f.delay_irqs(IrqLine::Detections, Some(Duration::from_millis(5)));
        assert_eq!(f.irq_fate(IrqLine::Frame), IrqFate::Drop);
        assert_eq!(f.irq_fate(IrqLine::Frame), IrqFate::Lose);
        assert_eq!(f.irq_fate(IrqLine::Frame), IrqFate::Deliver);
        assert_eq!(
            f.irq_fate(IrqLine::Detections),
            IrqFate::Delay(Duration::from_millis(5))
        );
        f.stall_frames(2);
        assert!(f.take_stall() && f.take_stall() && !f.take_stall());
        f.overflow_detections(2, 3);
        assert_eq!(
            (f.take_overflow(), f.take_overflow(), f.take_overflow()),
            (Some(3), Some(3), None)
        );
        f.corrupt_words(1, 0x8000_0000);
        assert_eq!(
            (f.take_corrupt(), f.take_corrupt()),
            (Some(0x8000_0000), None)
        );
        f.delay_irqs(IrqLine::Detections, None);
        assert_eq!(f.irq_fate(IrqLine::Detections), IrqFate::Deliver);
    }
}
