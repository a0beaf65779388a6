// SPDX-License-Identifier: MIT OR Apache-2.0
//! The interrupt endpoint: `DEVROOT/uvdar-irq.sock`, standing in for `/dev/uvdar-irq`.
//!
//! Protocol (uvdar-irq's `endpoint`): on connect, one packet with the line table, then one
//! packet per interrupt holding exactly one `struct uvdar_irq_event`. Every connected reader
//! gets every record, like every opener of the char device gets its own queue. Sequence numbers
//! are per line and global (1 = first interrupt since the twin started), as the kernel module
//! numbers them, so a reader that connects late sees its first seqno > 1.
//!
//! All lines are announced as edge-triggered: the socket has no re-arm ioctl, and the twin
//! never masks a line. A reader whose socket buffer is full loses the record (the send is
//! non-blocking, as the kernel's queue would overflow rather than stall the interrupt handler)
//! and gets `UVDAR_IRQ_EVENT_OVERFLOW` on its next record; the seqno gap tells how many.

use std::os::fd::{AsFd, AsRawFd};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex, MutexGuard};
use std::thread::JoinHandle;

use nix::errno::Errno;
use nix::poll::{poll, PollFd, PollFlags, PollTimeout};
use nix::sys::socket::{send, MsgFlags};
use uvdar_irq::abi::{RawEvent, EVENT_OVERFLOW};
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

    /// Deliver one interrupt of `line` to every reader, stamped now. `lose` models a record
    /// lost on the way (the seqno advances, nobody gets it).
    pub fn raise(&self, line: IrqLine, lose: bool) {
        let ts = monotonic_ns();
        let mut s = lock(&self.state);
        let i = line.index() as usize;
        s.seqno[i] = s.seqno[i].wrapping_add(1);
        if lose {
            return;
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
            ev.flags = if r.overflow { EVENT_OVERFLOW } else { 0 };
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

fn accept_loop(listener: &EndpointListener, state: &Mutex<State>, stop: &AtomicBool) {
    let table: Vec<(&str, Trigger)> = LINE_NAMES.iter().map(|&n| (n, Trigger::Edge)).collect();
    while !stop.load(Ordering::Relaxed) {
        let mut fds = [PollFd::new(listener.as_fd(), PollFlags::POLLIN)];
        // Wake up regularly to notice `stop`.
        match poll(&mut fds, PollTimeout::from(100u16)) {
            Ok(n) if n > 0 => {}
            _ => continue,
        }
        let Ok(conn) = listener.accept() else {
            continue;
        };
        if conn.send_line_table(&table).is_err() {
            continue;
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
    fn readers_get_the_line_table_then_records_with_global_seqnos() {
        let dir = std::env::temp_dir().join(format!("twin-irq-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let sock = dir.join("irq.sock");
        let _ = std::fs::remove_file(&sock);
        let server = IrqServer::start(&sock).unwrap();
        server.raise(IrqLine::Frame, false);
        let mut dev = IrqDevice::connect(&sock, Duration::from_secs(2)).unwrap();
        assert_eq!(dev.lines().len(), 11);
        assert_eq!(dev.line("dma7").unwrap().index, 10);
        assert!(wait_for(|| server.stats().readers == 1));
        server.raise(IrqLine::Frame, false);
        server.raise(IrqLine::Detections, false);
        server.raise(IrqLine::Detections, true);
        server.raise(IrqLine::Detections, false);
        let mut next = || {
            dev.next_event(Some(Duration::from_secs(2)))
                .unwrap()
                .unwrap()
        };
        let a = next();
        assert_eq!((a.line, a.seqno), (0, 2));
        let b = next();
        assert_eq!((b.line, b.seqno, b.lost), (1, 1, 0));
        let c = next();
        assert_eq!(
            (c.line, c.seqno, c.lost),
            (1, 3, 1),
            "a lost record shows as a gap"
        );
        assert!(c.timestamp_ns >= a.timestamp_ns);
        drop(dev);
        server.raise(IrqLine::Dma(3), false);
        assert_eq!(server.stats().readers, 0, "a closed reader is dropped");
        drop(server);
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
