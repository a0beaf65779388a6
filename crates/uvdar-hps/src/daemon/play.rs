// SPDX-License-Identifier: MIT OR Apache-2.0
//! `play`: feed recorded frames to the FPGA's HPS replay source, one per replay-consumed
//! interrupt, so that the FPGA's detections are processed exactly as live ones.
//!
//! `--fps` holds a consumed frame's successor back until `1/fps` after the previous submission.
//!
//! PNG folders are decoded lazily, one file per frame (the folder may be long). MCAP files are
//! read once and at most [`MCAP_MAX_FRAMES`] images are kept in memory (the board has 1 GiB).

use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use super::backend::Backend;
use crate::control::protocol::{ControlError, ErrorCode};

/// Images kept from an MCAP file (about 43 MB).
pub const MCAP_MAX_FRAMES: usize = 120;
/// Largest MCAP file `play` reads (it is read whole, on the event loop).
pub const MCAP_MAX_BYTES: u64 = 256 << 20;
const FRAME_BYTES: usize = fpga_regs::map::FRAME_BYTES;

#[derive(Debug)]
enum Frames {
    Png(Vec<PathBuf>),
    Memory(Vec<Vec<u8>>),
}

/// A replay in progress.
#[derive(Debug)]
pub struct Player {
    frames: Frames,
    next: usize,
    looped: bool,
    number: u32,
    /// Least time between two submissions (`--fps`).
    interval: Option<Duration>,
    last_submit: Option<Instant>,
    /// The FPGA has consumed the last submitted frame.
    free: bool,
}

impl Player {
    /// Open a PNG folder or an MCAP file; `fps` limits the submission rate. A path that cannot
    /// be opened is `invalid_argument`; a file that is not a readable recording, or input
    /// without a frame, is `bad_data`.
    pub fn open(path: &Path, looped: bool, fps: Option<f64>) -> Result<Self, ControlError> {
        let frames = if path.is_dir() {
            let mut files: Vec<PathBuf> = std::fs::read_dir(path)
                .map_err(|e| ControlError::invalid(format!("cannot read {}: {e}", path.display())))?
                .filter_map(Result::ok)
                // Regular files only (the entry's own type: a link is not followed out).
                .filter(|e| e.file_type().is_ok_and(|t| t.is_file()))
                .map(|e| e.path())
                .filter(|p| p.extension().is_some_and(|x| x.eq_ignore_ascii_case("png")))
                .collect();
            files.sort();
            Frames::Png(files)
        } else {
            Frames::Memory(mcap_images(path)?)
        };
        let len = match &frames {
            Frames::Png(f) => f.len(),
            Frames::Memory(f) => f.len(),
        };
        if len == 0 {
            return Err(ControlError::new(
                ErrorCode::BadData,
                format!("{} holds no 752x480 mono8 frames", path.display()),
            ));
        }
        let interval = fps
            .filter(|f| *f > 0.0)
            .map(|f| Duration::from_secs_f64(1.0 / f));
        Ok(Self {
            frames,
            next: 0,
            looped,
            number: 0,
            interval,
            last_submit: None,
            free: false,
        })
    }

    /// Number of frames available.
    pub fn len(&self) -> usize {
        match &self.frames {
            Frames::Png(f) => f.len(),
            Frames::Memory(f) => f.len(),
        }
    }

    /// The replay-consumed interrupt: the BRAM is free for the next frame.
    pub fn consumed(&mut self) {
        self.free = true;
    }

    /// When the next submission may happen (None: the FPGA has not consumed the last frame).
    pub fn due(&self) -> Option<Instant> {
        if !self.free {
            return None;
        }
        // Without a pace the next frame is due as soon as the last one was submitted.
        let last = self.last_submit?;
        Some(self.interval.map_or(last, |i| last + i))
    }

    /// Whether the next frame may be submitted at `now`.
    pub fn ready(&self, now: Instant) -> bool {
        self.due().is_some_and(|d| d <= now)
    }

    /// Submit the next frame; `Err` ends the replay (end of input without `--loop`, bad file).
    pub fn next<B: Backend>(&mut self, backend: &mut B, now: Instant) -> Result<(), String> {
        if self.next >= self.len() {
            if !self.looped {
                return Err("end of replay input".into());
            }
            self.next = 0;
        }
        let pixels = match &self.frames {
            Frames::Png(files) => load_png(&files[self.next])?,
            Frames::Memory(f) => f[self.next].clone(),
        };
        self.next += 1;
        self.number = self.number.wrapping_add(1);
        self.free = false;
        self.last_submit = Some(now);
        backend
            .submit_replay(self.number, &pixels)
            .map_err(|e| crate::error::chain(&e))
    }
}

fn load_png(path: &Path) -> Result<Vec<u8>, String> {
    crate::input::load_frame_png(path).map_err(|e| error_chain(&e))
}

/// An error and its sources on one line.
fn error_chain(e: &dyn std::error::Error) -> String {
    let mut s = e.to_string();
    let mut cur = e.source();
    while let Some(c) = cur {
        s.push_str(": ");
        s.push_str(&c.to_string());
        cur = c.source();
    }
    s
}

fn mcap_images(path: &Path) -> Result<Vec<Vec<u8>>, ControlError> {
    // A regular file of bounded size, opened without blocking (not a FIFO, not /dev/zero).
    let bytes = crate::input::read_regular(path, MCAP_MAX_BYTES)
        .map_err(|e| ControlError::invalid(error_chain(&e)))?;
    let bad =
        |e: uvdar_record::read::ReadError| ControlError::new(ErrorCode::BadData, e.to_string());
    let rec = uvdar_record::read::Recording::from_bytes(path, bytes).map_err(bad)?;
    let mut out = Vec::new();
    rec.frames(|f| {
        if let Some(img) = f.image {
            if out.len() < MCAP_MAX_FRAMES && img.data.len() == FRAME_BYTES {
                out.push(img.data);
            }
        }
        Ok(())
    })
    .map_err(bad)?;
    Ok(out)
}
