// SPDX-License-Identifier: MIT OR Apache-2.0
//! The FPGA pipeline, one frame-clock tick at a time: take a camera frame (or consume the
//! replay frame in BRAM), store it in the frame BRAM, run the streaming detector, write the
//! detection slot into DDR, update the registers and raise the interrupts.

use fpga_regs::regmap;
use fpga_regs::{map, BusError, Control, DetBufConfig, DetLast, Status, Thresholds, VideoSource};

use crate::detector::{FrameStats, StreamingDetector};
use crate::frame::{Frame, FRAME_BYTES};
use crate::irq::IrqLine;
use crate::physmem::PhysMem;
use crate::regfile::RegFile;
use crate::scene::FrameTruth;

/// Errors of the pipeline.
#[derive(Debug, thiserror::Error)]
pub enum EngineError {
    /// A register access to the mapped block failed (the mapping is too small: a bug).
    #[error("register access failed")]
    Bus(#[from] BusError),
    /// Reading or writing the memory file failed.
    #[error("twin memory access at {addr:#x} failed")]
    Mem {
        /// Physical address.
        addr: u64,
        /// The I/O error.
        #[source]
        source: std::io::Error,
    },
}

/// What one tick did.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct TickReport {
    /// FPGA frame number processed (FRAME_COUNT before the tick), if any.
    pub frame: Option<u32>,
    /// The frame was received but dropped (paused).
    pub dropped: bool,
    /// Interrupts to raise, in order.
    pub irqs: Vec<IrqLine>,
    /// Detector counters of the processed frame.
    pub stats: FrameStats,
    /// Words written to the slot (terminator excluded).
    pub words: usize,
    /// The slot was truncated.
    pub truncated: bool,
    /// Ground truth of the processed camera frame.
    pub truth: Option<FrameTruth>,
}

/// Register-visible state of the pipeline plus its working buffers.
#[derive(Debug)]
pub struct Pipeline {
    regs: RegFile,
    mem: PhysMem,
    detector: StreamingDetector,
    words: Vec<u32>,
    running: bool,
    frame_count: u32,
    dropped: u32,
    overflows: u32,
    replay_pending: Option<u32>,
}

impl Pipeline {
    /// A pipeline over a reset register block.
    pub fn new(regs: RegFile, mem: PhysMem) -> Self {
        Self {
            regs,
            mem,
            detector: StreamingDetector::new(),
            words: Vec::new(),
            running: false,
            frame_count: 0,
            dropped: 0,
            overflows: 0,
            replay_pending: None,
        }
    }

    /// Reconcile registers with the daemon's writes; track CONTROL.RUN and the replay doorbell.
    pub fn poll(&mut self) -> Result<(), EngineError> {
        let res = self.regs.poll()?;
        let control = self.control()?;
        if control.run && !self.running {
            // RUN rising clears the counters (regmap CONTROL.RUN).
            self.frame_count = 0;
            self.dropped = 0;
            self.overflows = 0;
            self.replay_pending = None;
            self.regs.set(regmap::FRAME_COUNT, 0)?;
            self.regs.set(regmap::DROPPED_FRAMES, 0)?;
            self.regs.set(regmap::DET_OVERFLOWS, 0)?;
        }
        self.running = control.run;
        if let Some(n) = res.replay_doorbell {
            if control.run && control.source == VideoSource::Replay {
                self.replay_pending = Some(n);
            }
        }
        let mut status = Status::from_bits(self.regs.get(regmap::STATUS)?);
        status.running = control.run;
        status.paused = control.pause;
        status.replay_ready = self.replay_pending.is_none();
        self.regs.set(regmap::STATUS, status.to_bits())?;
        Ok(())
    }

    fn control(&self) -> Result<Control, EngineError> {
        Ok(Control::from_bits(self.regs.get(regmap::CONTROL)?))
    }

    /// The register block (for the interrupt mask and latching).
    pub fn regs_mut(&mut self) -> &mut RegFile {
        &mut self.regs
    }

    /// One frame-clock tick. `camera` is called for the camera frame only when one is needed.
    /// `corrupt` XORs every detection word, `slot_limit` caps the slot (fault injection).
    pub fn tick(
        &mut self,
        corrupt: Option<u32>,
        slot_limit: Option<u32>,
        camera: impl FnOnce() -> Option<(Frame, Option<FrameTruth>)>,
    ) -> Result<TickReport, EngineError> {
        self.poll()?;
        let control = self.control()?;
        let mut rep = TickReport::default();
        if !control.run {
            return Ok(rep);
        }
        let (frame, truth, replay) = match control.source {
            VideoSource::Camera => match camera() {
                Some((f, t)) => (f, t, None),
                None => return Ok(rep),
            },
            VideoSource::Replay => match self.replay_pending {
                Some(n) => (self.read_bram()?, None, Some(n)),
                None => return Ok(rep),
            },
        };
        if control.pause {
            self.dropped = self.dropped.wrapping_add(1);
            self.regs.set(regmap::DROPPED_FRAMES, self.dropped)?;
            self.replay_pending = None;
            rep.dropped = true;
            return Ok(rep);
        }
        let n = self.frame_count;
        rep.frame = Some(n);
        rep.truth = truth;
        if let Some(number) = replay {
            self.replay_pending = None;
            self.regs.set(regmap::REPLAY_DONE, number)?;
            rep.irqs.push(IrqLine::Replay);
        } else {
            self.write_mem(map::FRAME_BRAM.base, frame.pixels())?;
            self.regs.set(regmap::BRAM_FRAME, n)?;
            rep.irqs.push(IrqLine::Frame);
        }
        let th = Thresholds::from_bits(self.regs.get(regmap::THRESHOLDS)?);
        self.words.clear();
        rep.stats = self.detector.process(&frame, th, &mut self.words);
        if let Some(pattern) = corrupt {
            self.words.iter_mut().for_each(|w| *w ^= pattern);
        }
        if self.write_slot(n, slot_limit, &mut rep)? {
            rep.irqs.push(IrqLine::Detections);
        }
        self.frame_count = n.wrapping_add(1);
        self.regs.set(regmap::FRAME_COUNT, self.frame_count)?;
        self.poll()?;
        Ok(rep)
    }

    /// Write the detection slot of frame `n`; false if the ring is not usable.
    fn write_slot(
        &mut self,
        n: u32,
        limit: Option<u32>,
        rep: &mut TickReport,
    ) -> Result<bool, EngineError> {
        let cfg = DetBufConfig::from_bits(self.regs.get(regmap::DET_BUF_CONFIG)?);
        if !cfg.is_usable() {
            return Ok(false);
        }
        let base = u64::from(self.regs.get(regmap::DET_BUF_ADDR)? & !7);
        let slot = u8::try_from(n % u32::from(cfg.slots)).unwrap_or(0);
        let mut cap = usize::from(cfg.slot_words);
        if let Some(l) = limit {
            cap = cap.min(l as usize);
        }
        // Room for the words plus the terminator.
        let room = cap.saturating_sub(1);
        let count = self.words.len().min(room);
        let truncated = self.words.len() > room;
        self.words.truncate(count);
        self.words.push(fpga_regs::detection::TERMINATOR);
        let addr = base + cfg.slot_offset(slot) as u64;
        if !PhysMem::is_backed(addr, self.words.len() * 4) {
            // The FPGA's AXI write to an address nothing decodes fails; no slot, no interrupt.
            return Ok(false);
        }
        let bytes: Vec<u8> = self.words.iter().flat_map(|w| w.to_le_bytes()).collect();
        self.write_mem(addr, &bytes)?;
        if truncated {
            self.overflows = self.overflows.saturating_add(1);
            self.regs.set(regmap::DET_OVERFLOWS, self.overflows)?;
        }
        let mut status = Status::from_bits(self.regs.get(regmap::STATUS)?);
        status.det_overflow = truncated;
        self.regs.set(regmap::STATUS, status.to_bits())?;
        let last = DetLast {
            count: u16::try_from(count).unwrap_or(u16::MAX),
            slot,
            truncated,
        };
        self.regs.set(regmap::DET_LAST, last.to_bits())?;
        self.regs.set(regmap::DET_FRAME, n)?;
        rep.words = count;
        rep.truncated = truncated;
        Ok(true)
    }

    fn read_bram(&self) -> Result<Frame, EngineError> {
        let mut px = vec![0; FRAME_BYTES];
        let addr = map::FRAME_BRAM.base;
        self.mem
            .read(addr, &mut px)
            .map_err(|source| EngineError::Mem { addr, source })?;
        Ok(Frame::new(px).expect("the BRAM holds exactly one frame"))
    }

    fn write_mem(&self, addr: u64, data: &[u8]) -> Result<(), EngineError> {
        self.mem
            .write(addr, data)
            .map_err(|source| EngineError::Mem { addr, source })
    }
}
