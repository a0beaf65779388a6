// SPDX-License-Identifier: MIT OR Apache-2.0
//! `play`: feed recorded frames to the FPGA's HPS replay source, one per replay-consumed
//! interrupt, so that the FPGA's detections are processed exactly as live ones.
//!
//! The event loop only opens the path (non-blocking, `fstat`: a regular file of at most
//! [`MCAP_MAX_BYTES`] or a folder) and never reads it. A reader thread counts the frames (one
//! streamed pass, for the reply's `frames`), then streams them into a queue of
//! [`QUEUE_FRAMES`] frames and blocks while it is full; the loop takes one frame per
//! replay-consumed interrupt without blocking and the thread wakes the loop when it queued one.
//! So the daemon holds at most the queue, one MCAP record or chunk of [`PLAY_RECORD_LIMIT`]
//! bytes and one PNG file however long or slow the input, and a file that changes size while it
//! is played ends the replay with an error.
//!
//! `--fps` holds a consumed frame's successor back until `1/fps` after the previous submission.

use std::fs::File;
use std::io::{Read, Seek};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc::{self, Receiver, SyncSender, TryRecvError};
use std::sync::Arc;
use std::time::{Duration, Instant};

use mio::Waker;

use super::backend::Backend;
use crate::control::protocol::{ControlError, ErrorCode};
use crate::control::server::ClientId;
use crate::input::InputError;

/// Largest MCAP file `play` accepts (it is streamed, never held).
pub const MCAP_MAX_BYTES: u64 = 64 << 30;
/// Largest record or chunk read from a played MCAP file (the recorder's chunks are at most
/// 4 MiB plus one frame).
pub const PLAY_RECORD_LIMIT: usize = 16 << 20;
/// Frames queued between the reader thread and the event loop (about 1.4 MB).
pub const QUEUE_FRAMES: usize = 4;
/// Most PNG files in a played folder (the listing is held: about 100 bytes a name).
pub const PNG_MAX_FILES: usize = 100_000;
const FRAME_BYTES: usize = fpga_regs::map::FRAME_BYTES;

/// What the reader thread sends.
#[derive(Debug)]
enum Msg {
    /// The input holds this many frames (sent once, before the first frame).
    Count(usize),
    /// The next frame's pixels.
    Frame(Vec<u8>),
    /// The input ended (without `--loop`).
    End,
    /// The input failed; the replay ends.
    Failed(ControlError),
}

/// The opened input.
#[derive(Debug)]
enum Source {
    Png(PathBuf),
    Mcap { path: PathBuf, file: File, len: u64 },
}

/// A replay in progress.
#[derive(Debug)]
pub struct Player {
    rx: Receiver<Msg>,
    /// Set when the player is dropped: the reader thread stops at its next frame.
    stop: Arc<AtomicBool>,
    frames: Option<usize>,
    buffered: Option<Vec<u8>>,
    ended: Option<Result<(), ControlError>>,
    /// Who waits for the `play` reply (until the first frame is submitted).
    requester: Option<(ClientId, Option<u64>)>,
    looped: bool,
    number: u32,
    /// Least time between two submissions (`--fps`).
    interval: Option<Duration>,
    last_submit: Option<Instant>,
    /// When the player was opened (the first frame is due from then).
    opened: Instant,
    /// The FPGA has consumed the last submitted frame.
    free: bool,
}

/// What [`Player::step`] did.
#[derive(Debug)]
pub enum Step {
    /// Nothing to do now.
    Idle,
    /// The first frame went to the FPGA: answer the requester with `{"frames": N, "loop": B}`.
    Started {
        /// The `play` request's client and id.
        requester: (ClientId, Option<u64>),
        /// Frames in the input.
        frames: usize,
        /// `--loop`.
        looped: bool,
    },
    /// The replay could not start: answer the requester with this error.
    Refused {
        /// The `play` request's client and id.
        requester: (ClientId, Option<u64>),
        /// Why.
        error: ControlError,
    },
    /// The replay ended (end of input, or an error); back to the camera.
    Ended(Result<(), String>),
}

impl Player {
    /// Open a PNG folder or an MCAP file (without reading it) and start the reader thread;
    /// `fps` limits the submission rate. A path that cannot be opened, or is neither a
    /// regular file nor a folder, is `invalid_argument`. The reply is owed to `requester`
    /// once [`Player::step`] says [`Step::Started`] or [`Step::Refused`].
    pub fn open(
        path: &Path,
        looped: bool,
        fps: Option<f64>,
        requester: (ClientId, Option<u64>),
        waker: Arc<Waker>,
    ) -> Result<Self, ControlError> {
        let source =
            open_source(path).map_err(|e| ControlError::invalid(crate::error::chain(&e)))?;
        let (tx, rx) = mpsc::sync_channel(QUEUE_FRAMES);
        let stop = Arc::new(AtomicBool::new(false));
        let reader = Reader {
            tx,
            waker,
            stop: stop.clone(),
            looped,
        };
        std::thread::Builder::new()
            .name("uvdar-play".into())
            .spawn(move || reader.run(source))
            .map_err(|e| ControlError::failed(format!("cannot start the replay reader: {e}")))?;
        let interval = fps
            .filter(|f| *f > 0.0)
            .map(|f| Duration::from_secs_f64(1.0 / f));
        Ok(Self {
            rx,
            stop,
            frames: None,
            buffered: None,
            ended: None,
            requester: Some(requester),
            looped,
            number: 0,
            interval,
            last_submit: None,
            opened: Instant::now(),
            free: true,
        })
    }

    /// Whether the first frame went to the FPGA (the source is the replay).
    pub fn started(&self) -> bool {
        self.requester.is_none()
    }

    /// The requester of a replay that has not started yet (it is owed a reply).
    pub fn take_requester(&mut self) -> Option<(ClientId, Option<u64>)> {
        self.requester.take()
    }

    /// The replay-consumed interrupt: the BRAM is free for the next frame.
    pub fn consumed(&mut self) {
        self.free = true;
    }

    /// When [`Player::step`] next has work (None: it waits for the FPGA or the reader, which
    /// wakes the loop).
    pub fn due(&self) -> Option<Instant> {
        if !self.free || (self.buffered.is_none() && self.ended.is_none()) {
            return None;
        }
        // Without a pace the next frame is due as soon as the last one was submitted.
        match (self.last_submit, self.interval) {
            (Some(last), Some(i)) => Some(last + i),
            (Some(last), None) => Some(last),
            (None, _) => Some(self.opened),
        }
    }

    /// Take what the reader sent, without blocking, until a frame is buffered.
    fn pump(&mut self) {
        while self.buffered.is_none() && self.ended.is_none() {
            match self.rx.try_recv() {
                Ok(Msg::Count(n)) => self.frames = Some(n),
                Ok(Msg::Frame(f)) => self.buffered = Some(f),
                Ok(Msg::End) => self.ended = Some(Ok(())),
                Ok(Msg::Failed(e)) => self.ended = Some(Err(e)),
                Err(TryRecvError::Empty) => break,
                Err(TryRecvError::Disconnected) => {
                    self.ended = Some(Err(ControlError::failed("the replay reader stopped")));
                }
            }
        }
    }

    /// Submit the next frame if the FPGA took the last one and the pace allows; never blocks.
    /// The first submission switches the FPGA to the replay source.
    pub fn step<B: Backend>(&mut self, backend: &mut B, now: Instant) -> Step {
        self.pump();
        if self.due().is_none_or(|d| d > now) {
            return Step::Idle;
        }
        if let Some(frame) = self.buffered.take() {
            if let Some(requester) = self.requester.take() {
                let frames = self.frames.unwrap_or(0);
                if let Err(e) = backend.set_replay(true) {
                    return Step::Refused {
                        requester,
                        error: ControlError::failed(crate::error::chain(&e)),
                    };
                }
                return match self.submit(backend, &frame, now) {
                    Ok(()) => Step::Started {
                        requester,
                        frames,
                        looped: self.looped,
                    },
                    Err(e) => {
                        let _ = backend.set_replay(false);
                        Step::Refused {
                            requester,
                            error: ControlError::failed(e),
                        }
                    }
                };
            }
            return match self.submit(backend, &frame, now) {
                Ok(()) => Step::Idle,
                Err(e) => Step::Ended(Err(e)),
            };
        }
        let ended = self.ended.take().unwrap_or(Ok(()));
        match self.requester.take() {
            Some(requester) => Step::Refused {
                requester,
                error: ended.err().unwrap_or_else(|| {
                    ControlError::new(ErrorCode::BadData, "the input holds no frames")
                }),
            },
            None => Step::Ended(ended.map_err(|e| e.message)),
        }
    }

    fn submit<B: Backend>(
        &mut self,
        backend: &mut B,
        pixels: &[u8],
        now: Instant,
    ) -> Result<(), String> {
        self.number = self.number.wrapping_add(1);
        self.free = false;
        self.last_submit = Some(now);
        backend
            .submit_replay(self.number, pixels)
            .map_err(|e| crate::error::chain(&e))
    }
}

impl Drop for Player {
    fn drop(&mut self) {
        // The reader stops at its next frame, or at once when it waits on the full queue
        // (the receiver is gone).
        self.stop.store(true, Ordering::SeqCst);
    }
}

/// Open `path` without blocking: a folder, or a regular file of at most [`MCAP_MAX_BYTES`].
fn open_source(path: &Path) -> Result<Source, InputError> {
    let (file, meta) = crate::input::open_nonblocking(path)?;
    if meta.is_dir() {
        return Ok(Source::Png(path.to_owned()));
    }
    crate::input::check_regular(path, &meta, MCAP_MAX_BYTES)?;
    Ok(Source::Mcap {
        path: path.to_owned(),
        file,
        len: meta.len(),
    })
}

/// The reader thread's side.
struct Reader {
    tx: SyncSender<Msg>,
    waker: Arc<Waker>,
    stop: Arc<AtomicBool>,
    looped: bool,
}

/// Why a pass over the input ended early.
enum Halt {
    /// The player is gone.
    Stopped,
    /// The input failed.
    Failed(ControlError),
}

impl Reader {
    /// Send `m` and wake the loop; false when the player is gone.
    fn send(&self, m: Msg) -> bool {
        if self.stop.load(Ordering::SeqCst) || self.tx.send(m).is_err() {
            return false;
        }
        let _ = self.waker.wake();
        true
    }

    fn run(self, source: Source) {
        let result = match source {
            Source::Png(dir) => self.run_png(&dir),
            Source::Mcap { path, file, len } => self.run_mcap(&path, file, len),
        };
        match result {
            Ok(()) => {
                self.send(Msg::End);
            }
            Err(Halt::Failed(e)) => {
                self.send(Msg::Failed(e));
            }
            Err(Halt::Stopped) => {}
        }
    }

    fn run_png(&self, dir: &Path) -> Result<(), Halt> {
        let invalid = |m: String| Halt::Failed(ControlError::invalid(m));
        let mut files = Vec::new();
        let entries = std::fs::read_dir(dir)
            .map_err(|e| invalid(format!("cannot read {}: {e}", dir.display())))?;
        for e in entries.filter_map(Result::ok) {
            // Regular files only (the entry's own type: a link is not followed out).
            if !e.file_type().is_ok_and(|t| t.is_file()) {
                continue;
            }
            let p = e.path();
            if !p.extension().is_some_and(|x| x.eq_ignore_ascii_case("png")) {
                continue;
            }
            if files.len() == PNG_MAX_FILES {
                return Err(invalid(format!(
                    "{} holds more than {PNG_MAX_FILES} PNG files",
                    dir.display()
                )));
            }
            files.push(p);
        }
        files.sort();
        self.count(files.len(), dir)?;
        loop {
            for f in &files {
                let pixels = crate::input::load_frame_png(f).map_err(|e| {
                    Halt::Failed(ControlError::new(
                        ErrorCode::BadData,
                        crate::error::chain(&e),
                    ))
                })?;
                if !self.send(Msg::Frame(pixels)) {
                    return Err(Halt::Stopped);
                }
            }
            if !self.looped {
                return Ok(());
            }
        }
    }

    fn count(&self, n: usize, path: &Path) -> Result<(), Halt> {
        if n == 0 {
            return Err(Halt::Failed(ControlError::new(
                ErrorCode::BadData,
                format!("{} holds no 752x480 mono8 frames", path.display()),
            )));
        }
        if self.send(Msg::Count(n)) {
            Ok(())
        } else {
            Err(Halt::Stopped)
        }
    }

    fn run_mcap(&self, path: &Path, mut file: File, len: u64) -> Result<(), Halt> {
        let mut n = 0usize;
        self.pass(path, &mut file, len, |_| {
            n += 1;
            true
        })?;
        self.count(n, path)?;
        loop {
            self.pass(path, &mut file, len, |pixels| self.send(Msg::Frame(pixels)))?;
            if !self.looped {
                return Ok(());
            }
        }
    }

    /// One pass over the file from its start: `frame` gets each 752×480 image and returns
    /// false to stop.
    fn pass(
        &self,
        path: &Path,
        file: &mut File,
        len: u64,
        mut frame: impl FnMut(Vec<u8>) -> bool,
    ) -> Result<(), Halt> {
        let bad = |e: &dyn std::error::Error| {
            Halt::Failed(ControlError::new(
                ErrorCode::BadData,
                crate::error::chain(e),
            ))
        };
        file.rewind().map_err(|e| bad(&e))?;
        let mut src = SizeGuard { file, len };
        let mut stopped = false;
        let r = uvdar_record::read::stream_frames(path, &mut src, PLAY_RECORD_LIMIT, |f| {
            if let Some(img) = f.image {
                if img.data.len() == FRAME_BYTES && !frame(img.data) {
                    stopped = true;
                }
            }
            if stopped || self.stop.load(Ordering::SeqCst) {
                stopped = true;
                // Ends the read; the error is not reported.
                return Err(uvdar_record::read::ReadError::Foreign { path: path.into() });
            }
            Ok(())
        });
        match r {
            _ if stopped => Err(Halt::Stopped),
            Ok(()) => Ok(()),
            // The read error's text already holds its cause.
            Err(e) => Err(Halt::Failed(ControlError::new(
                ErrorCode::BadData,
                e.to_string(),
            ))),
        }
    }
}

/// Reads a file that must keep the size it had when it was opened: a file that grows or is
/// truncated while it is played fails the read.
struct SizeGuard<'a> {
    file: &'a mut File,
    len: u64,
}

impl Read for SizeGuard<'_> {
    fn read(&mut self, buf: &mut [u8]) -> std::io::Result<usize> {
        let now = self.file.metadata()?.len();
        if now != self.len {
            return Err(std::io::Error::other(format!(
                "the file changed size while it was played ({} to {now} bytes)",
                self.len
            )));
        }
        self.file.read(buf)
    }
}
