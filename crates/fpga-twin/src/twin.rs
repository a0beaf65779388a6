// SPDX-License-Identifier: MIT OR Apache-2.0
//! The running twin: [`Twin::start`] creates the device root and runs the FPGA model on its
//! own thread; the [`TwinHandle`] gives tests and the daemon's in-process mode the ground
//! truth, the fault hooks and, in stepped mode, the frame clock.

use std::collections::VecDeque;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Condvar, Mutex, MutexGuard};
use std::thread::JoinHandle;
use std::time::Duration;

use fpga_regs::{map, MmioRegion};

use crate::devroot::{Devroot, DevrootError};
use crate::dmac::DmaModel;
use crate::engine::{EngineError, Pipeline, TickReport};
use crate::faults::Faults;
use crate::guest::{GicSink, GuestConfig, GuestError};
use crate::irq::{IrqServer, IrqStats};
use crate::physmem::PhysMem;
use crate::regfile::RegFile;
use crate::runner::{Core, Interrupts, Shared};
use crate::scene::FrameTruth;
use crate::sensor::{SensorServer, I2C_SOCKET};
use crate::source::FrameSource;

/// Errors of starting or driving the twin.
#[derive(Debug, thiserror::Error)]
pub enum TwinError {
    /// The device root could not be created.
    #[error("cannot create the twin device root")]
    Devroot(#[from] DevrootError),
    /// A window of `DEVROOT/mem` could not be mapped.
    #[error("cannot map the twin memory")]
    Map(#[from] fpga_regs::MapError),
    /// The interrupt endpoint could not be bound.
    #[error("cannot start the interrupt endpoint")]
    Irq(#[from] uvdar_irq::IrqError),
    /// The pipeline failed (the twin stopped).
    #[error("twin pipeline failed")]
    Engine(#[from] EngineError),
    /// A register access failed while setting up.
    #[error("twin register setup failed")]
    Bus(#[from] fpga_regs::BusError),
    /// Guest mode could not attach to the module, the GIC or the u-dma-buf stand-in.
    #[error("cannot start the twin in guest mode")]
    Guest(#[from] GuestError),
    /// `step` was called on a twin with a real-time clock.
    #[error("step is only available with the stepped clock")]
    NotStepped,
    /// The twin thread is gone (it failed or was stopped).
    #[error("the twin thread has stopped")]
    Stopped,
    /// The twin thread could not be spawned.
    #[error("cannot spawn the twin thread")]
    Spawn(#[source] std::io::Error),
}

/// How frames are clocked.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Clock {
    /// Real time at this many frames per second (the camera's 60 FPS).
    RealTime {
        /// Frames per second.
        fps: f64,
    },
    /// As fast as possible: a frame is taken only when [`TwinHandle::step`] asks for one.
    Stepped,
}

/// Configuration of [`Twin::start`].
#[derive(Debug)]
pub struct TwinConfig {
    /// Directory for `mem`, `udmabuf0/` and `uvdar-irq.sock`.
    pub devroot: PathBuf,
    /// Camera frame source.
    pub source: FrameSource,
    /// Frame clock.
    pub clock: Clock,
    /// u-dma-buf physical base.
    pub udmabuf_phys: u64,
    /// u-dma-buf size.
    pub udmabuf_size: u64,
    /// How often the register model polls the shared memory.
    pub poll_interval: Duration,
    /// Ground-truth frames kept for [`TwinHandle::truth`].
    pub truth_history: usize,
    /// Least time from the end of one real-time tick to the start of the next (default 0).
    /// A twin slower than its frame clock otherwise ticks back to back with one register poll
    /// in between, before the daemon could answer the frame; guest mode under TCG sets this so
    /// the daemon's doorbells and acknowledgements are served between frames.
    pub min_gap: Duration,
}

impl TwinConfig {
    /// Defaults: 60 FPS real time, u-dma-buf at 0x3000_0000 (32 MiB), 200 µs polling.
    pub fn new(devroot: impl Into<PathBuf>, source: FrameSource) -> Self {
        Self {
            devroot: devroot.into(),
            source,
            clock: Clock::RealTime { fps: 60.0 },
            udmabuf_phys: map::UDMABUF_DEFAULT.base,
            udmabuf_size: map::UDMABUF_DEFAULT.size,
            poll_interval: Duration::from_micros(200),
            truth_history: 4096,
            min_gap: Duration::ZERO,
        }
    }
}

/// Counters of a running twin.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct TwinStats {
    /// Frame-clock ticks so far.
    pub ticks: u64,
    /// Frames processed.
    pub frames: u64,
    /// Frames dropped (paused).
    pub dropped: u64,
    /// Ticks swallowed by a stall fault.
    pub stalled: u64,
    /// Detection slots truncated.
    pub truncated: u64,
    /// DMA-330 channel instructions executed.
    pub dma_steps: u64,
    /// DMA-330 completions withheld by fault injection.
    pub dma_withheld: u64,
    /// Interrupt endpoint counters.
    pub irq: IrqStats,
}

/// Starts twins.
#[derive(Debug)]
pub struct Twin;

/// A running twin. Dropping it stops the twin thread and removes the socket.
#[derive(Debug)]
pub struct TwinHandle {
    devroot: Devroot,
    shared: Arc<(Mutex<Shared>, Condvar)>,
    stop: Arc<AtomicBool>,
    thread: Option<JoinHandle<Result<(), TwinError>>>,
    stepped: bool,
    sensor: SensorServer,
}

impl Twin {
    /// Create the device root, put the FPGA and the DMAC in their reset state and start the
    /// model thread. The socket exists when this returns, so a daemon may connect at once.
    pub fn start(cfg: TwinConfig) -> Result<TwinHandle, TwinError> {
        let (devroot, file) = Devroot::create(&cfg.devroot, cfg.udmabuf_phys, cfg.udmabuf_size)?;
        let mem_path = devroot.mem_path();
        let udmabuf_len = usize::try_from(cfg.udmabuf_size).unwrap_or(usize::MAX);
        let hot = [
            (cfg.udmabuf_phys, udmabuf_len),
            (map::FRAME_BRAM.base, map::FRAME_BYTES),
        ];
        let mem = PhysMem::new(Arc::new(file), &mem_path, &hot)?;
        let open = |w: map::Window| {
            MmioRegion::open_with(&mem_path, w.base, 4096, fpga_regs::Caching::Cached)
        };
        let regs = RegFile::reset(open(map::LW_BRIDGE)?)?;
        let dma = DmaModel::new(mem.clone(), open(map::DMA330_SECURE)?)?;
        let irq = IrqServer::start(&devroot.irq_socket_path())?;
        let sensor = SensorServer::start(&devroot.root().join(I2C_SOCKET)).map_err(|source| {
            DevrootError::Create {
                path: devroot.root().join(I2C_SOCKET),
                source,
            }
        })?;
        launch(
            cfg,
            devroot,
            Pipeline::new(regs, mem),
            dma,
            Interrupts::Socket(irq),
            sensor,
        )
    }

    /// Guest mode ([`crate::guest`]): the FPGA behind the real uvdar_irq module inside a QEMU
    /// guest. Registers, DMAC and frame BRAM are the module's windows, DDR writes go to the
    /// u-dma-buf stand-in file, interrupts are pended in the GIC. `cfg.devroot` only holds the
    /// camera's I²C socket (`i2c-1.sock`); no `mem` file and no interrupt socket are made.
    pub fn start_guest(cfg: TwinConfig, guest: &GuestConfig) -> Result<TwinHandle, TwinError> {
        let devroot = Devroot::sockets_only(&cfg.devroot)?;
        let map_err = |what: &'static str, path: &std::path::Path| {
            let path = path.to_owned();
            move |source| GuestError::Map { what, path, source }
        };
        let dev = &guest.device;
        let open = |what, w: map::Window, len| {
            MmioRegion::open_with(dev, w.base, len, fpga_regs::Caching::Uncached)
                .map_err(map_err(what, dev))
        };
        let regs = RegFile::reset(open("the fpga window", map::LW_BRIDGE, 4096)?)?;
        let dmac = open("the dmac window", map::DMA330_SECURE, 4096)?;
        let bram = open("the bram window", map::FRAME_BRAM, map::FRAME_BYTES)?;
        let udmabuf_len = usize::try_from(cfg.udmabuf_size).unwrap_or(usize::MAX);
        let ub = MmioRegion::open_with(&guest.udmabuf, 0, udmabuf_len, fpga_regs::Caching::Cached)
            .map_err(map_err("the u-dma-buf stand-in", &guest.udmabuf))?;
        let mem = PhysMem::from_windows(vec![(cfg.udmabuf_phys, ub), (map::FRAME_BRAM.base, bram)]);
        let dma = DmaModel::new(mem.clone(), dmac)?;
        let irq = Interrupts::Gic(Box::new(GicSink::open(guest)?));
        let sensor = SensorServer::start(&devroot.root().join(I2C_SOCKET)).map_err(|source| {
            DevrootError::Create {
                path: devroot.root().join(I2C_SOCKET),
                source,
            }
        })?;
        launch(cfg, devroot, Pipeline::new(regs, mem), dma, irq, sensor)
    }
}

/// Start the model thread over its pieces.
fn launch(
    cfg: TwinConfig,
    devroot: Devroot,
    pipeline: Pipeline,
    dma: DmaModel,
    irq: Interrupts,
    sensor: SensorServer,
) -> Result<TwinHandle, TwinError> {
    let shared = Arc::new((Mutex::new(Shared::default()), Condvar::new()));
    let stop = Arc::new(AtomicBool::new(false));
    let stepped = cfg.clock == Clock::Stepped;
    let core = Core {
        pipeline,
        dma,
        irq,
        source: cfg.source,
        clock: cfg.clock,
        poll: cfg.poll_interval,
        history: cfg.truth_history.max(1),
        min_gap: cfg.min_gap,
        shared: shared.clone(),
        stop: stop.clone(),
        delayed: VecDeque::new(),
        source_index: 0,
        lose_next: Default::default(),
    };
    let thread = std::thread::Builder::new()
        .name("fpga-twin".into())
        .spawn(move || core.run())
        .map_err(TwinError::Spawn)?;
    Ok(TwinHandle {
        devroot,
        shared,
        stop,
        thread: Some(thread),
        stepped,
        sensor,
    })
}

impl TwinHandle {
    fn lock(&self) -> MutexGuard<'_, Shared> {
        self.shared
            .0
            .lock()
            .unwrap_or_else(std::sync::PoisonError::into_inner)
    }

    /// The device root directory.
    pub fn devroot(&self) -> &Path {
        self.devroot.root()
    }

    /// `DEVROOT/mem`.
    pub fn mem_path(&self) -> PathBuf {
        self.devroot.mem_path()
    }

    /// `DEVROOT/uvdar-irq.sock`.
    pub fn irq_socket_path(&self) -> PathBuf {
        self.devroot.irq_socket_path()
    }

    /// Run `frames` frame-clock ticks (stepped clock) and wait until they are done. Register
    /// writes made before the call are seen by the first tick.
    pub fn step(&self, frames: u64) -> Result<(), TwinError> {
        if !self.stepped {
            return Err(TwinError::NotStepped);
        }
        let cv = &self.shared.1;
        let mut s = self.lock();
        s.steps_wanted += frames;
        let target = s.steps_wanted;
        cv.notify_all();
        while s.steps_done < target {
            if s.failed.is_some() || self.stop.load(Ordering::Relaxed) {
                return Err(TwinError::Stopped);
            }
            let (g, _) = cv
                .wait_timeout(s, Duration::from_millis(100))
                .unwrap_or_else(std::sync::PoisonError::into_inner);
            s = g;
        }
        Ok(())
    }

    /// Ground truth of FPGA frame `frame` (the FRAME_COUNT/DET_FRAME number), if it was a
    /// synthetic frame and is still in the history.
    pub fn truth(&self, frame: u32) -> Option<FrameTruth> {
        self.lock().truth.get(&frame).cloned()
    }

    /// What the last tick that processed a frame did.
    pub fn last_tick(&self) -> Option<TickReport> {
        self.lock().last.clone()
    }

    /// The MT9V034 model behind `DEVROOT/i2c-1.sock`.
    pub fn sensor(&self) -> &SensorServer {
        &self.sensor
    }

    /// Arm faults: `f` runs on the fault set under the twin's lock.
    pub fn faults<R>(&self, f: impl FnOnce(&mut Faults) -> R) -> R {
        f(&mut self.lock().faults)
    }

    /// Counters.
    pub fn stats(&self) -> TwinStats {
        self.lock().stats
    }

    /// Why the twin thread stopped, if it failed.
    pub fn failure(&self) -> Option<String> {
        self.lock().failed.clone()
    }

    /// Stop the twin and report how its thread ended.
    pub fn stop(mut self) -> Result<(), TwinError> {
        self.shutdown()
    }

    fn shutdown(&mut self) -> Result<(), TwinError> {
        self.stop.store(true, Ordering::Relaxed);
        self.shared.1.notify_all();
        let res = match self.thread.take() {
            Some(t) => t.join().unwrap_or(Err(TwinError::Stopped)),
            None => Ok(()),
        };
        // The endpoint is closed; a stale socket file would refuse connections confusingly.
        let _ = std::fs::remove_file(self.devroot.irq_socket_path());
        res
    }
}

impl Drop for TwinHandle {
    fn drop(&mut self) {
        // Errors were already recorded in `failure`; nothing more to report from drop.
        let _ = self.shutdown();
    }
}
