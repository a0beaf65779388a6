// SPDX-License-Identifier: MIT OR Apache-2.0
//! The interrupt endpoint: `DEVROOT/uvdar-irq.sock`, standing in for `/dev/uvdar-irq`.
//!
//! Protocol (uvdar-irq's `endpoint`): on connect, one packet with the line table, then one
//! packet per interrupt holding exactly one `struct uvdar_irq_event`. Every connected reader
//! gets every record, like every opener of the char device gets its own queue. Sequence numbers
//! are per line and global (1 = first interrupt since the twin started), as the kernel module
//! numbers them, so a reader that connects late sees its first seqno > 1.
//!
//! **Level-triggered**, as every line of the board's device tree: the twin plays the kernel
//! module's handler, which masks a level line after delivering its record
//! (`UVDAR_IRQ_EVENT_MASKED`) until a reader re-arms it with a control packet (the socket's
//! `UVDAR_IRQ_IOC_ENABLE`). While masked, further assertions deliver nothing; a line still
//! asserted when it is re-armed (its source not cleared in the FPGA's registers) fires again at
//! once. Which lines are asserted is the model thread's business ([`crate::runner`]); this
//! endpoint keeps the mask, the seqnos and the readers. The line table sent on connect shows
//! the lines masked at that moment, and is followed by the window table (the devroot's `mem`
//! windows a reader may map, the device tree's `reg` entries of the uvdar-irq node).
//!
//! A reader whose socket buffer is full loses the record (the send is non-blocking, as the
//! kernel's queue would overflow rather than stall the interrupt handler) and gets
//! `UVDAR_IRQ_EVENT_OVERFLOW` on its next record; the seqno gap tells how many.

use std::os::fd::{AsFd, AsRawFd};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex, MutexGuard};
use std::thread::JoinHandle;

use nix::errno::Errno;
use nix::poll::{poll, PollFd, PollFlags, PollTimeout};
use nix::sys::socket::{send, MsgFlags};
use uvdar_irq::abi::{RawEvent, CONTROL_ENABLE, EVENT_MASKED, EVENT_OVERFLOW};
use uvdar_irq::endpoint::{EndpointConn, EndpointListener};
use uvdar_irq::{IrqError, Trigger};

/// Interrupt lines of the twin, in line-table order ("frame" is line 0).
pub const LINE_NAMES: [&str; 11] = [
    "frame",
    "detections",
    "replay",
    "dma0",
    "dma1",
    "dma2",
    "dma3",
    "dma4",
    "dma5",
    "dma6",
    "dma7",
];

/// The windows of `DEVROOT/mem` a reader may map: the device tree's `reg` entries of the
/// uvdar-irq node (dts/socfpga/socfpga_cyclone5_uvdar.dtsi), name, physical base, size.
pub fn windows() -> [(&'static str, u64, u64); 3] {
    use fpga_regs::map;
    let page_up = |n: u64| n.div_ceil(4096) * 4096;
    [
        ("fpga", map::LW_BRIDGE.base, map::LW_BRIDGE.size),
        ("dmac", map::DMA330_SECURE.base, map::DMA330_SECURE.size),
        ("bram", map::FRAME_BRAM.base, page_up(map::FRAME_BRAM.size)),
    ]
}

/// A twin interrupt line.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum IrqLine {
    /// A camera frame is stored in the frame BRAM.
    Frame,
    /// Detection words of a frame are in DDR.
    Detections,
    /// A replay frame was consumed.
    Replay,
    /// DMA-330 event 0..=7.
    Dma(u8),
}

impl IrqLine {
    /// Index in the line table.
    pub fn index(self) -> u32 {
        match self {
            IrqLine::Frame => 0,
            IrqLine::Detections => 1,
            IrqLine::Replay => 2,
            IrqLine::Dma(n) => 3 + u32::from(n.min(7)),
        }
    }

    /// The line's name in the line table.
    pub fn name(self) -> &'static str {
        LINE_NAMES[self.index() as usize]
    }
}

/// Counters of the endpoint.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct IrqStats {
    /// Records sent (summed over readers).
    pub sent: u64,
    /// Records a reader lost because its socket buffer was full.
    pub overflowed: u64,
    /// Readers connected now.
    pub readers: usize,
    /// Records delivered, each masking its line (the module's `masks` counter).
    pub masks: u64,
    /// Re-arm requests received from readers.
    pub rearms: u64,
}

#[derive(Debug)]
struct Reader {
    conn: EndpointConn,
    overflow: bool,
}

#[derive(Debug, Default)]
struct State {
    readers: Vec<Reader>,
    seqno: [u32; LINE_NAMES.len()],
    masked: [bool; LINE_NAMES.len()],
    /// Lines re-armed by a reader since the model thread last asked (bit = line index).
    rearm: u32,
    stats: IrqStats,
}

/// The listening endpoint and its accept thread.
#[derive(Debug)]
pub struct IrqServer {
    state: Arc<Mutex<State>>,
    stop: Arc<AtomicBool>,
    thread: Option<JoinHandle<()>>,
}

fn lock(state: &Mutex<State>) -> MutexGuard<'_, State> {
    // The state stays consistent across a panicking sender (counters only); keep serving.
    state
        .lock()
        .unwrap_or_else(std::sync::PoisonError::into_inner)
}

impl IrqServer {
    /// Bind `path` and start accepting readers.
    pub fn start(path: &std::path::Path) -> Result<Self, IrqError> {
        let listener = EndpointListener::bind(path)?;
        let state = Arc::new(Mutex::new(State::default()));
        let stop = Arc::new(AtomicBool::new(false));
        let thread = {
            let (state, stop) = (state.clone(), stop.clone());
            std::thread::Builder::new()
                .name("twin-irq-accept".into())
                .spawn(move || accept_loop(&listener, &state, &stop))
                .map_err(|source| IrqError::Sys {
                    op: "spawn",
                    source,
                })?
        };
        Ok(Self {
            state,
            stop,
            thread: Some(thread),
        })
    }

    /// The handler of asserted `line`: if the line is masked, nothing (it waits for its re-arm);
    /// else mask it and deliver one record (flag `MASKED`) to every reader, stamped now, and
    /// return true. `lose` models a record lost on the way (the seqno advances and the line is
    /// masked, nobody gets the record, and every reader's next record carries the overflow
    /// flag, as after a kernel queue overflow).
    pub fn raise(&self, line: IrqLine, lose: bool) -> bool {
        let ts = monotonic_ns();
        let mut s = lock(&self.state);
        let i = line.index() as usize;
        if s.masked[i] {
            return false;
        }
        s.masked[i] = true;
        s.stats.masks += 1;
        s.seqno[i] = s.seqno[i].wrapping_add(1);
        if lose {
            for r in &mut s.readers {
                r.overflow = true;
            }
            return true;
        }
        let mut ev = RawEvent {
            line: line.index(),
            flags: 0,
            seqno: s.seqno[i],
            padding: 0,
            timestamp_ns: ts,
        };
        let State { readers, stats, .. } = &mut *s;
        readers.retain_mut(|r| {
            ev.flags = EVENT_MASKED | if r.overflow { EVENT_OVERFLOW } else { 0 };
            match send(
                r.conn.as_fd().as_raw_fd(),
                &ev.to_bytes(),
                MsgFlags::MSG_DONTWAIT | MsgFlags::MSG_NOSIGNAL,
            ) {
                Ok(_) => {
                    r.overflow = false;
                    stats.sent += 1;
                    true
                }
                Err(Errno::EAGAIN) => {
                    r.overflow = true;
                    stats.overflowed += 1;
                    true
                }
                // EPIPE, ECONNRESET...: the reader went away.
                Err(_) => false,
            }
        });
        stats.readers = readers.len();
        true
    }

    /// Whether `line` is masked (delivered, not re-armed yet).
    pub fn is_masked(&self, line: IrqLine) -> bool {
        lock(&self.state).masked[line.index() as usize]
    }

    /// Unmask the lines readers re-armed since the last call; returns them (bit = index).
    /// The model thread calls this before it looks at the sources, so a source a reader
    /// cleared before sending its re-arm is seen cleared.
    pub fn take_rearms(&self) -> u32 {
        let mut s = lock(&self.state);
        let bits = std::mem::take(&mut s.rearm);
        for (i, m) in s.masked.iter_mut().enumerate() {
            if bits & (1 << i) != 0 {
                *m = false;
            }
        }
        bits
    }

    /// Counters.
    pub fn stats(&self) -> IrqStats {
        let s = lock(&self.state);
        IrqStats {
            readers: s.readers.len(),
            ..s.stats
        }
    }

    /// Last seqno issued on `line` (0 before the first interrupt).
    pub fn seqno(&self, line: IrqLine) -> u32 {
        lock(&self.state).seqno[line.index() as usize]
    }
}

impl Drop for IrqServer {
    fn drop(&mut self) {
        self.stop.store(true, Ordering::Relaxed);
        if let Some(t) = self.thread.take() {
            // A panicked accept thread has nothing left to clean up.
            let _ = t.join();
        }
    }
}

/// Read the control packets readers sent; drop readers that went away or sent garbage.
fn serve_controls(controls: &mut Vec<EndpointConn>, state: &Mutex<State>) {
    controls.retain(|c| loop {
        match c.recv_control() {
            Ok(Some(ctl)) if ctl.op == CONTROL_ENABLE && (ctl.line as usize) < LINE_NAMES.len() => {
                let mut s = lock(state);
                s.rearm |= 1 << ctl.line;
                s.stats.rearms += 1;
            }
            // An unknown operation or line: ignored, as the module answers EINVAL.
            Ok(Some(_)) => {}
            Ok(None) => return true,
            Err(_) => return false,
        }
    });
}

fn accept_loop(listener: &EndpointListener, state: &Mutex<State>, stop: &AtomicBool) {
    let windows = windows();
    // Second handles of the readers' sockets, for their control packets.
    let mut controls: Vec<EndpointConn> = Vec::new();
    while !stop.load(Ordering::Relaxed) {
        let mut fds = vec![PollFd::new(listener.as_fd(), PollFlags::POLLIN)];
        fds.extend(
            controls
                .iter()
                .map(|c| PollFd::new(c.as_fd(), PollFlags::POLLIN)),
        );
        // Wake up regularly to notice `stop`.
        let ready = match poll(&mut fds, PollTimeout::from(100u16)) {
            Ok(n) if n > 0 => fds[0].revents().is_some_and(|r| !r.is_empty()),
            _ => continue,
        };
        drop(fds);
        serve_controls(&mut controls, state);
        if !ready {
            continue;
        }
        let Ok(conn) = listener.accept() else {
            continue;
        };
        let masked = lock(state).masked;
        let table: Vec<(&str, Trigger, bool)> = LINE_NAMES
            .iter()
            .zip(masked)
            .map(|(&n, m)| (n, Trigger::Level, m))
            .collect();
        if conn.send_line_states(&table).is_err() || conn.send_window_table(&windows).is_err() {
            continue;
        }
        match conn.as_fd().try_clone_to_owned() {
            Ok(fd) => controls.push(EndpointConn::from_fd(fd)),
            Err(_) => continue,
        }
        let nonblock = nix::fcntl::fcntl(
            conn.as_fd().as_raw_fd(),
            nix::fcntl::FcntlArg::F_SETFL(nix::fcntl::OFlag::O_NONBLOCK),
        );
        if nonblock.is_err() {
            continue;
        }
        let mut s = lock(state);
        s.readers.push(Reader {
            conn,
            overflow: false,
        });
        s.stats.readers = s.readers.len();
    }
}

/// CLOCK_MONOTONIC in nanoseconds (the kernel module's timestamp clock).
pub fn monotonic_ns() -> u64 {
    let ts = nix::time::clock_gettime(nix::time::ClockId::CLOCK_MONOTONIC);
    ts.map_or(0, |t| {
        let secs = u64::try_from(t.tv_sec()).unwrap_or(0);
        let nanos = u64::try_from(t.tv_nsec()).unwrap_or(0);
        secs * 1_000_000_000 + nanos
    })
}

/// Sleep helper for the accept loop's tests.
#[cfg(test)]
fn wait_for(mut cond: impl FnMut() -> bool) -> bool {
    for _ in 0..200 {
        if cond() {
            return true;
        }
        std::thread::sleep(std::time::Duration::from_millis(10));
    }
    false
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::time::Duration;
    use uvdar_irq::IrqDevice;

    #[test]
    fn level_lines_mask_after_a_record_until_a_reader_re_arms_them() {
        let dir = std::env::temp_dir().join(format!("twin-irq-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let sock = dir.join("irq.sock");
        let _ = std::fs::remove_file(&sock);
        let server = IrqServer::start(&sock).unwrap();
        // Fires with nobody listening: the line is masked all the same, as in the module.
        assert!(server.raise(IrqLine::Frame, false));
        assert!(server.is_masked(IrqLine::Frame));
        let mut dev = IrqDevice::connect(&sock, Duration::from_secs(2)).unwrap();
        assert_eq!(dev.lines().len(), 11);
        assert_eq!(dev.line("dma7").unwrap().index, 10);
        assert_eq!(dev.line("frame").unwrap().trigger, Trigger::Level);
        assert!(
            dev.line("frame").unwrap().masked,
            "the table shows the masked line"
        );
        let names: Vec<&str> = dev.windows().iter().map(|w| w.name.as_str()).collect();
        assert_eq!(names, ["fpga", "dmac", "bram"]);
        assert!(wait_for(|| server.stats().readers == 1));
        assert!(
            !server.raise(IrqLine::Frame, false),
            "masked: nothing delivered"
        );
        assert!(server.raise(IrqLine::Detections, false));
        let mut next = || {
            dev.next_event(Some(Duration::from_secs(2)))
                .unwrap()
                .unwrap()
        };
        let b = next();
        assert_eq!((b.line, b.seqno, b.masked), (1, 1, true));
        // Re-arm everything masked, as the daemon does at start.
        assert_eq!(dev.rearm_masked().unwrap(), 1);
        assert!(wait_for(|| server.stats().rearms >= 11));
        assert_eq!(server.take_rearms().count_ones(), 11);
        assert!(!server.is_masked(IrqLine::Frame));
        assert!(server.raise(IrqLine::Frame, false));
        assert!(server.raise(IrqLine::Detections, true), "lost on the way");
        server.take_rearms();
        let a = dev
            .next_event(Some(Duration::from_secs(2)))
            .unwrap()
            .unwrap();
        assert_eq!((a.line, a.seqno, a.masked), (0, 2, true));
        dev.enable(1).unwrap();
        assert!(wait_for(|| server.stats().rearms >= 12));
        server.take_rearms();
        assert!(server.raise(IrqLine::Detections, false));
        let c = dev
            .next_event(Some(Duration::from_secs(2)))
            .unwrap()
            .unwrap();
        assert_eq!(
            (c.line, c.seqno, c.lost),
            (1, 3, 1),
            "a lost record shows as a gap"
        );
        assert!(c.overflow, "and the next record says records were lost");
        assert!(c.timestamp_ns >= a.timestamp_ns);
        drop(dev);
        server.take_rearms();
        server.raise(IrqLine::Dma(3), false);
        assert_eq!(server.stats().readers, 0, "a closed reader is dropped");
        drop(server);
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
