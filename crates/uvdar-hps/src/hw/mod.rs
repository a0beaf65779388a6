// SPDX-License-Identifier: MIT OR Apache-2.0
//! The hardware backend: the board's devices, or the twin's devroot through the same code.
//!
//! | what            | board                                   | twin devroot            |
//! |-----------------|-----------------------------------------|-------------------------|
//! | interrupts      | `/dev/uvdar-irq` (uvdar_irq char device)| `DEVROOT/uvdar-irq.sock`|
//! | registers, BRAM, DMAC | mmap of `/dev/uvdar-irq` at its declared windows | `DEVROOT/mem` at the windows the socket declares |
//! | (fallback)      | `/dev/mem` with `access = "devmem"` only | `DEVROOT/mem` anywhere  |
//! | u-dma-buf       | `/dev/udmabuf0` (cached, sync ioctls)   | `DEVROOT/mem` at phys   |
//! | u-dma-buf attrs | `/sys/class/u-dma-buf/udmabuf0`         | `DEVROOT/udmabuf0`      |
//!
//! Start-up refuses, with a message naming the device, a missing node, missing permissions, a
//! bitstream that is not the UVDAR design, a u-dma-buf too small for the rings, and a mapping
//! outside the interrupt device's declared windows ([`PhysMapper`]).
//!
//! Level-triggered lines: the module masks a level line after its record until user space
//! re-arms it. The backend re-arms every masked line at open (a daemon killed between a
//! record and its re-arm left it masked), re-arms each line after its record whether or not
//! servicing it succeeded, and re-arms every masked line after a record that says records were
//! lost (one of them may have been the record of a line now masked).

mod dma;
mod join;
mod layout;
mod paths;
mod udmabuf;
mod udmabuf_ioctl;
mod windows;

use std::path::Path;
use std::time::{Duration, Instant};

use fpga_regs::{
    map, regmap, Control, DetBufConfig, Fpga, FpgaError, IrqSet, MmioRegion, VideoSource,
};
use mio::unix::SourceFd;
use mio::{Interest, Registry, Token};
use uvdar_irq::{Event, IrqDevice};

use self::join::FrameJoin;
pub use self::layout::Layout;
pub use self::paths::DevicePaths;
use self::udmabuf::Direction;
pub use self::udmabuf::{SyncError, UdmaBuf, UdmabufMap};
pub use self::windows::PhysMapper;
use crate::config::MemAccess;
use crate::daemon::backend::{
    Backend, BackendError, DetectionFrame, HwEvent, HwFrame, ImageSource, SlotLease,
};
use crate::daemon::frame::ImageMiss;
use crate::error::chain;
use fpga_regs::Thresholds;

/// Names of the lines the pipeline needs.
const FRAME_LINE: &str = "frame";
const DET_LINE: &str = "detections";
const REPLAY_LINE: &str = "replay";
/// DMA-330 event 0: completion of a frame copy.
const DMA_LINE: &str = "dma0";
/// Reads of the interrupt endpoint per `ready` call (each returns what is queued, up to the
/// buffer's capacity).
const MAX_BATCHES: usize = 4;
/// Longest a frame's detections wait for its image copy. The copy takes about 1 ms on the
/// board, and in a stream the next frame's detections end the wait after one frame period, so
/// this only bounds the last frame before a stall (or a stepped twin). It is longer than the
/// DMA deadline (`device.dma_timeout_ms`, at most 2 s but 100 ms by default) for the usual
/// case, so a copy that never completes is reported as a DMA fault rather than as late.
const IMAGE_WAIT: Duration = Duration::from_millis(250);

/// The FPGA reached through mapped windows and the interrupt endpoint.
#[derive(Debug)]
pub struct HwBackend {
    irq: IrqDevice,
    names: Vec<String>,
    lines: [u32; 3],
    fpga: Fpga<MmioRegion>,
    bram: MmioRegion,
    buf: UdmaBuf,
    layout: Layout,
    design_id: u32,
    twin: bool,
    events: Vec<Event>,
    words: Vec<u32>,
    next_slot: usize,
    fpga_dropped: u64,
    source: VideoSource,
    /// DMA-330 frame copies; `None`: CPU copy (no `dma0` line or no DMAC).
    dma: Option<dma::FrameDma>,
    dma_line: Option<u32>,
    /// Joins each frame's detections with its image.
    join: FrameJoin,
    joined: Vec<HwFrame>,
    /// The frame each ring slot holds (what a lease is checked against).
    slot_frame: Vec<Option<u32>>,
    /// What goes through `/dev/mem` (empty by default), for `status`.
    dev_mem: Vec<String>,
    /// Last frame, detection frame and replay frame serviced: a level line that fires again
    /// for the same one (its clear had not reached the FPGA when it was re-armed: a posted
    /// write on the board, a W1C store the twin had not polled yet) is not serviced twice.
    last: [Option<u32>; 3],
}

fn open_err(path: &Path, e: impl std::fmt::Display) -> BackendError {
    BackendError::Open {
        path: path.display().to_string(),
        reason: e.to_string(),
    }
}

fn bus(e: FpgaError) -> BackendError {
    BackendError::Bus(e)
}

impl HwBackend {
    /// Open every device, check the design and the buffer, and start the FPGA pipeline.
    pub fn open(paths: &DevicePaths, ring_slots: usize) -> Result<Self, BackendError> {
        let irq = if paths.twin {
            IrqDevice::connect(&paths.irq, Duration::from_secs(5))
        } else {
            IrqDevice::open(&paths.irq)
        }
        .map_err(|e| open_err(&paths.irq, e))?;
        let names: Vec<String> = irq.lines().iter().map(|l| l.name.clone()).collect();
        let find = |name: &str| {
            irq.line(name)
                .map(|l| l.index)
                .map_err(|_| BackendError::MissingLine {
                    line: name.into(),
                    offered: names.join(","),
                })
        };
        let lines = [find(FRAME_LINE)?, find(DET_LINE)?, find(REPLAY_LINE)?];
        let mut dev_mem = Vec::new();
        let mapper = match paths.access {
            MemAccess::Kmod => PhysMapper::Windows {
                path: paths.windows.clone(),
                windows: irq.windows().to_vec(),
            },
            MemAccess::Devmem => {
                tracing::warn!(
                    mem = %paths.mem.display(),
                    "device.access = \"devmem\": registers, frame BRAM and DMA-330 are mapped \
                     through /dev/mem (bring-up fallback, needs CAP_SYS_RAWIO)"
                );
                dev_mem.push("windows".to_owned());
                PhysMapper::DevMem(paths.mem.clone())
            }
        };
        if matches!(paths.udmabuf, UdmabufMap::DevMem(_)) {
            tracing::warn!(
                "device.udmabuf_access = \"mem\": the u-dma-buf is mapped through /dev/mem"
            );
            dev_mem.push("udmabuf".to_owned());
        }
        let regs = mapper.map("the FPGA registers", map::REGS_PHYS, regmap::REGS_SIZE)?;
        let fpga = Fpga::new(regs).map_err(bus)?;
        let design_id = fpga.design_id().map_err(bus)?;
        match fpga.check_design() {
            Ok(_) => {}
            Err(FpgaError::UnknownDesign { id, .. }) => {
                return Err(BackendError::WrongDesign {
                    found: id,
                    expected: regmap::DESIGN_ID,
                })
            }
            Err(FpgaError::UnsupportedVersion { found, .. }) => {
                return Err(BackendError::WrongVersion {
                    found_major: found.major,
                    found_minor: found.minor,
                    expected_major: regmap::VERSION_MAJOR,
                })
            }
            Err(e) => return Err(bus(e)),
        }
        let bram = mapper.map("the frame BRAM", map::FRAME_BRAM.base, map::FRAME_BYTES)?;
        let (phys, size) = udmabuf::attributes(&paths.udmabuf_attrs)?;
        let layout = Layout::new(ring_slots);
        let name = paths
            .udmabuf_attrs
            .file_name()
            .map_or("udmabuf", |n| n.to_str().unwrap_or("?"));
        if size < layout.total() as u64 {
            return Err(BackendError::BufferTooSmall {
                name: name.into(),
                size,
                needed: layout.total() as u64,
            });
        }
        let buf = UdmaBuf::open(&paths.udmabuf, &paths.udmabuf_attrs, phys, layout.total())?;
        let dma_line = irq.line(DMA_LINE).ok().map(|l| l.index);
        let dma = match dma_line
            .map(|_| dma::FrameDma::open(&mapper, &buf, &layout, paths.dma_timeout))
        {
            Some(Ok(d)) => Some(d),
            Some(Err(e)) => {
                let e = chain(&e);
                tracing::warn!(error = %e, "DMA-330 unavailable, frames are copied by the CPU");
                None
            }
            None => {
                tracing::warn!("no dma0 interrupt line, frames are copied by the CPU");
                None
            }
        };
        let mut hw = Self {
            irq,
            names,
            lines,
            fpga,
            bram,
            buf,
            layout,
            design_id,
            twin: paths.twin,
            events: Vec::with_capacity(64),
            words: Vec::new(),
            next_slot: 0,
            fpga_dropped: 0,
            source: VideoSource::Camera,
            dma,
            dma_line,
            join: FrameJoin::new(IMAGE_WAIT),
            joined: Vec::new(),
            slot_frame: vec![None; layout.slots()],
            dev_mem,
            last: [None; 3],
        };
        hw.start()?;
        // Sources are cleared and the pipeline runs: re-arm what a previous daemon left masked.
        let rearmed = hw.irq.rearm_masked().map_err(BackendError::Irq)?;
        if rearmed > 0 {
            tracing::info!(lines = rearmed, "re-armed masked interrupt lines");
        }
        Ok(hw)
    }

    fn start(&mut self) -> Result<(), BackendError> {
        let f = &self.fpga;
        f.set_control(Control::default()).map_err(bus)?;
        let det = DetBufConfig {
            slot_words: Layout::DET_SLOT_WORDS,
            slots: Layout::DET_SLOTS,
        };
        let addr = u32::try_from(self.buf.phys() + self.layout.det_offset() as u64)
            .map_err(|_| BackendError::Unsupported("u-dma-buf above 4 GiB".into()))?;
        f.set_det_buffer(addr, det).map_err(bus)?;
        // The FPGA writes the detection ring round-robin: all of it belongs to the device
        // until a slot's interrupt; each slot is handed back after it was read.
        self.buf
            .give_to_device(
                self.layout.det_offset(),
                Self::det_slot_bytes() * usize::from(Layout::DET_SLOTS),
                Direction::FromDevice,
            )
            .map_err(BackendError::Dma)?;
        f.ack_irq(IrqSet::ALL).map_err(bus)?;
        f.set_irq_mask(IrqSet::ALL).map_err(bus)?;
        let c = Control {
            run: true,
            source: self.source,
            pause: false,
        };
        f.set_control(c).map_err(bus)
    }

    fn det_slot_bytes() -> usize {
        usize::from(Layout::DET_SLOT_WORDS) * 4
    }

    fn line_name(&self, line: u32) -> &str {
        self.names.get(line as usize).map_or("?", String::as_str)
    }

    /// The image of `frame` is in ring slot `slot` and synced for the CPU.
    fn stored(&mut self, frame: u32, slot: usize) {
        if let Some(s) = self.slot_frame.get_mut(slot) {
            *s = Some(frame);
        }
        self.join
            .image(frame, Ok(SlotLease { slot, frame }), &mut self.joined);
    }

    fn missed(&mut self, frame: u32, cause: ImageMiss) {
        self.join.image(frame, Err(cause), &mut self.joined);
    }

    /// Service the frame line; `Ok(false)` for a re-fire of the frame already serviced.
    fn on_frame(&mut self, out: &mut Vec<HwEvent>) -> Result<bool, BackendError> {
        let frame = self.fpga.bram_frame().map_err(bus)?;
        self.fpga.ack_irq(IrqSet::FRAME).map_err(bus)?;
        if self.last[0].replace(frame) == Some(frame) {
            return Ok(false);
        }
        let slot = self.next_slot;
        // The slot is being overwritten: its old lease ends now.
        if let Some(d) = self.dma.as_mut() {
            match d.start(&self.buf, frame, slot, self.layout.slot_offset(slot)) {
                Ok(true) => {
                    self.slot_frame[slot] = None;
                    self.next_slot = (slot + 1) % self.layout.slots();
                }
                Ok(false) => self.missed(frame, ImageMiss::DmaBusy),
                Err(e) => {
                    // The next frame goes to the next slot: a refused slot must not stop
                    // the copies into the others.
                    self.slot_frame[slot] = None;
                    self.next_slot = (slot + 1) % self.layout.slots();
                    let message = chain(&e);
                    tracing::warn!(slot, error = %message, "frame copy not started");
                    d.stop();
                    out.push(HwEvent::DmaFault { message });
                    self.missed(frame, ImageMiss::DmaFault);
                }
            }
            return Ok(true);
        }
        // CPU copy from the BRAM window (without a DMAC): ~7 ms per frame at the measured
        // 51 MB/s of the H2F bridge under Linux (platform.md §G.2).
        self.slot_frame[slot] = None;
        self.next_slot = (slot + 1) % self.layout.slots();
        let mut px = vec![0u8; map::FRAME_BYTES];
        self.bram
            .read_bytes(0, &mut px)
            .map_err(BackendError::Window)?;
        self.buf.write(self.layout.slot_offset(slot), &px)?;
        self.stored(frame, slot);
        Ok(true)
    }

    fn on_dma(&mut self, out: &mut Vec<HwEvent>) {
        let Some(d) = self.dma.as_mut() else { return };
        match d.complete() {
            dma::Completion::Done(job) => {
                // Step 3 of the protocol: invalidate before anyone reads the slot.
                let off = self.layout.slot_offset(job.slot);
                match self
                    .buf
                    .take_for_cpu(off, map::FRAME_BYTES, Direction::FromDevice)
                {
                    Ok(()) => self.stored(job.frame, job.slot),
                    Err(e) => {
                        out.push(HwEvent::DmaFault {
                            message: crate::error::chain(&e),
                        });
                        self.missed(job.frame, ImageMiss::DmaFault);
                    }
                }
            }
            dma::Completion::Fault(job, message) => {
                out.push(HwEvent::DmaFault { message });
                self.missed(job.frame, ImageMiss::DmaFault);
            }
            dma::Completion::Timeout(job, message) => {
                tracing::warn!(frame = job.frame, %message, "frame DMA timed out, channel killed");
                out.push(HwEvent::DmaFault {
                    message: format!("timeout: {message}"),
                });
                self.missed(job.frame, ImageMiss::DmaFault);
            }
            dma::Completion::Running | dma::Completion::Idle => {}
        }
    }

    /// Service the detections line; `Ok(false)` for a re-fire of the slot already serviced.
    fn on_detections(&mut self, ts: u64) -> Result<bool, BackendError> {
        let (last, frame) = self.fpga.det_last().map_err(bus)?;
        self.fpga.ack_irq(IrqSet::DETECTIONS).map_err(bus)?;
        if self.last[1].replace(frame) == Some(frame) {
            return Ok(false);
        }
        let count = usize::from(last.count).min(usize::from(Layout::DET_SLOT_WORDS) - 1);
        let slot = usize::from(last.slot) % usize::from(Layout::DET_SLOTS);
        self.words.resize(count, 0);
        let off = self.layout.det_offset() + slot * Self::det_slot_bytes();
        self.buf.read_words_after_device(off, &mut self.words)?;
        // Back to the FPGA for its next round over the ring.
        self.buf
            .give_to_device(off, Self::det_slot_bytes(), Direction::FromDevice)
            .map_err(BackendError::Dma)?;
        // Frames the FPGA dropped so far also advanced every LED's blink sequence.
        let dropped = self.fpga.dropped_frames().map_err(bus)?;
        let d = DetectionFrame {
            frame,
            camera_frame: frame.wrapping_add(dropped),
            irq_ns: ts,
            words: std::mem::take(&mut self.words),
            truncated: last.truncated,
        };
        if self.source == VideoSource::Replay {
            self.join.alone(d, ImageMiss::Replay, &mut self.joined);
        } else {
            self.join.detections(d, Instant::now(), &mut self.joined);
        }
        Ok(true)
    }

    /// Frames the joiner completed, as events.
    fn emit_joined(&mut self, out: &mut Vec<HwEvent>) {
        out.extend(self.joined.drain(..).map(HwEvent::Frame));
    }
}

impl ImageSource for HwBackend {
    fn read_image(&self, lease: SlotLease, into: &mut [u8]) -> bool {
        // The slot was synced for the CPU when its copy completed (on_dma); a lease whose
        // slot has been reused since is refused rather than read torn.
        if self.slot_frame.get(lease.slot) != Some(&Some(lease.frame))
            || into.len() != map::FRAME_BYTES
        {
            return false;
        }
        self.buf
            .read_bytes(self.layout.slot_offset(lease.slot), into)
            .is_ok()
    }
}

impl Backend for HwBackend {
    fn kind(&self) -> &'static str {
        if self.twin {
            "twin"
        } else {
            "hw"
        }
    }

    fn design_id(&self) -> u32 {
        self.design_id
    }

    fn line_names(&self) -> Vec<String> {
        self.names.clone()
    }

    fn register(&mut self, registry: &Registry, token: Token) -> std::io::Result<()> {
        use std::os::fd::AsRawFd;
        registry.register(
            &mut SourceFd(&self.irq.as_raw_fd()),
            token,
            Interest::READABLE,
        )
    }

    fn ready(&mut self, out: &mut Vec<HwEvent>) -> Result<bool, BackendError> {
        for _ in 0..MAX_BATCHES {
            let mut events = std::mem::take(&mut self.events);
            events.clear();
            let n = self
                .irq
                .read_events(&mut events)
                .map_err(BackendError::Irq)?;
            for ev in &events {
                let name = self.line_name(ev.line).to_owned();
                if ev.lost > 0 {
                    out.push(HwEvent::Missed {
                        line: name.clone(),
                        count: u64::from(ev.lost),
                    });
                }
                let at = out.len();
                let served = if ev.line == self.lines[0] {
                    self.on_frame(out)
                } else if ev.line == self.lines[1] {
                    self.on_detections(ev.timestamp_ns)
                } else if Some(ev.line) == self.dma_line {
                    self.on_dma(out);
                    Ok(true)
                } else if ev.line == self.lines[2] {
                    self.fpga
                        .replay_done()
                        .and_then(|frame| {
                            self.fpga.ack_irq(IrqSet::REPLAY)?;
                            let new = self.last[2].replace(frame) != Some(frame);
                            if new {
                                out.push(HwEvent::ReplayConsumed { frame });
                            }
                            Ok(new)
                        })
                        .map_err(bus)
                } else {
                    Ok(true)
                };
                // A re-fire for what was already serviced is not counted as an interrupt.
                if !matches!(served, Ok(false)) {
                    out.insert(at, HwEvent::Interrupt { line: name });
                }
                // Re-arm whether or not servicing succeeded: an error must not leave the level
                // line masked for good (a source still asserted fires again at once).
                if ev.masked {
                    self.irq.enable(ev.line).map_err(BackendError::Irq)?;
                }
                if ev.overflow || ev.lost > 0 {
                    // A lost record may have been a level line's: it stays masked until re-armed.
                    self.irq.rearm_masked().map_err(BackendError::Irq)?;
                }
                if let Err(e) = served {
                    self.events = events;
                    self.emit_joined(out);
                    return Err(e);
                }
            }
            self.events = events;
            self.emit_joined(out);
            if n == 0 {
                return Ok(false);
            }
        }
        Ok(true)
    }

    fn set_thresholds(&mut self, t: Thresholds) -> Result<(), BackendError> {
        self.fpga.set_thresholds(t).map_err(bus)
    }

    fn thresholds(&self) -> Result<Thresholds, BackendError> {
        let t = self.fpga.thresholds().map_err(bus)?;
        t.validated().map_err(BackendError::Thresholds)
    }

    fn fpga_dropped(&self) -> u64 {
        self.fpga
            .dropped_frames()
            .map_or(self.fpga_dropped, u64::from)
    }

    fn set_replay(&mut self, replay: bool) -> Result<(), BackendError> {
        // A new replay session numbers its frames afresh.
        self.last[2] = None;
        self.source = if replay {
            VideoSource::Replay
        } else {
            VideoSource::Camera
        };
        let c = Control {
            run: true,
            source: self.source,
            pause: false,
        };
        self.fpga.set_control(c).map_err(bus)
    }

    fn submit_replay(&mut self, frame: u32, pixels: &[u8]) -> Result<(), BackendError> {
        if pixels.len() != map::FRAME_BYTES {
            return Err(BackendError::Unsupported(format!(
                "replay frame of {} bytes, expected {}",
                pixels.len(),
                map::FRAME_BYTES
            )));
        }
        self.bram
            .write_bytes(0, pixels)
            .map_err(BackendError::Window)?;
        self.fpga.submit_replay_frame(frame).map_err(bus)
    }

    fn poll_interval(&self) -> Option<Duration> {
        // A lost dma0 record must not wedge the copies: check a busy channel now and then.
        let dma = self
            .dma
            .as_ref()
            .filter(|d| d.busy())
            .map(|_| Duration::from_millis(20));
        // Detections waiting for their image go on at their deadline.
        let join = self
            .join
            .deadline()
            .map(|t| t.saturating_duration_since(Instant::now()));
        match (dma, join) {
            (Some(a), Some(b)) => Some(a.min(b)),
            (a, b) => a.or(b),
        }
    }

    fn poll(&mut self, out: &mut Vec<HwEvent>) -> Result<(), BackendError> {
        self.on_dma(out);
        self.join.expire(Instant::now(), &mut self.joined);
        self.emit_joined(out);
        Ok(())
    }

    fn dev_mem(&self) -> Vec<String> {
        self.dev_mem.clone()
    }

    fn dma_timeouts(&self) -> u64 {
        self.dma.as_ref().map_or(0, dma::FrameDma::timeouts)
    }

    fn stop(&mut self) {
        if let Some(d) = self.dma.as_mut() {
            d.stop();
        }
        self.fpga_dropped = self.fpga_dropped();
        if let Err(e) = self.fpga.set_control(Control::default()) {
            tracing::warn!(error = %e, "cannot stop the fpga pipeline");
        }
        let _ = self.fpga.set_irq_mask(IrqSet::NONE);
    }
}
