// SPDX-License-Identifier: MIT OR Apache-2.0
//! `grab`: copy camera frames from the ring to an MCAP file or a PNG folder.
//!
//! A grab is a sink (`grab`) of the pipeline: it asks for every frame's image while it runs and
//! hands the shared image to a small bounded queue; a helper thread encodes and writes them
//! (milliseconds each) and answers the client through the daemon's completion channel. Frames
//! the writer cannot keep up with are skipped and counted.

use std::fs::File;
use std::io::BufWriter;
use std::path::PathBuf;
use std::sync::mpsc::{self, Receiver, Sender, SyncSender};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use mio::Waker;
use serde_json::json;
use uvdar_record::{
    FrameRecord, Image, RecordingMetadata, RecordingWriter, WriterSettings, FRAME_HEIGHT,
    FRAME_WIDTH,
};

use super::frame::{FrameDetections, ProcessedFrame};
use super::sink::{Delivery, Sink};
use super::Completion;
use crate::control::protocol::ControlError;
use crate::control::server::ClientId;

/// Where grabbed frames go.
#[derive(Debug, Clone)]
pub enum GrabOutput {
    /// One MCAP file with `/camera/image`.
    Mcap(PathBuf),
    /// `frame_NNNNNN.png` files in a folder.
    Png(PathBuf),
}

type Requester = Arc<Mutex<Option<(ClientId, Option<u64>)>>>;

/// The grab sink's name.
pub const NAME: &str = "grab";

/// One grabbed image: FPGA frame number, wall-clock time, pixels.
type Grabbed = (u32, u64, Arc<Image>);

/// A running grab.
#[derive(Debug)]
pub struct Grab {
    tx: Option<SyncSender<Grabbed>>,
    wanted: u64,
    offered: u64,
    skipped: Arc<Mutex<u64>>,
    until: Option<Instant>,
    give_up: Instant,
    requester: Requester,
}

impl Grab {
    /// Validate the output and start the writer thread.
    pub fn start(
        output: GrabOutput,
        frames: u64,
        seconds: Option<f64>,
        now: Instant,
        done: Sender<Completion>,
        waker: Arc<Waker>,
    ) -> Result<Self, String> {
        let path = match &output {
            GrabOutput::Png(dir) => {
                std::fs::create_dir_all(dir).map_err(|e| {
                    format!(
                        "cannot create {}: {e}",
                        dir.display(),
                        e = crate::error::chain(&e)
                    )
                })?;
                dir.clone()
            }
            GrabOutput::Mcap(file) => {
                if file.extension().is_none_or(|e| e != "mcap") {
                    return Err(format!("{} does not end in .mcap", file.display()));
                }
                file.clone()
            }
        };
        let (tx, rx) = mpsc::sync_channel::<Grabbed>(8);
        let requester: Requester = Arc::new(Mutex::new(None));
        let skipped = Arc::new(Mutex::new(0u64));
        let (req2, skipped2) = (requester.clone(), skipped.clone());
        let writer = std::thread::Builder::new().name("grab".into());
        // The writer is opened on its thread: creating an MCAP file touches the disk.
        writer
            .spawn(move || {
                let result = write_all(&output, &rx).map(|n| {
                    let skipped = *skipped2.lock().unwrap_or_else(|e| e.into_inner());
                    json!({ "frames": n, "skipped": skipped, "path": path.display().to_string() })
                });
                let outcome = result.map_err(ControlError::failed);
                if let Some((client, id)) = *req2.lock().unwrap_or_else(|e| e.into_inner()) {
                    let _ = done.send((client, id, outcome));
                    let _ = waker.wake();
                }
            })
            .map_err(|e| {
                format!(
                    "cannot start the grab writer: {e}",
                    e = crate::error::chain(&e)
                )
            })?;
        let span = seconds.unwrap_or(frames as f64 / 60.0);
        Ok(Self {
            tx: Some(tx),
            wanted: frames,
            offered: 0,
            skipped,
            until: seconds.map(|s| now + Duration::from_secs_f64(s)),
            give_up: now + Duration::from_secs_f64(span * 2.0 + 2.0),
            requester,
        })
    }

    /// Who gets the reply.
    pub fn set_requester(&mut self, client: ClientId, id: Option<u64>) {
        *self.requester.lock().unwrap_or_else(|e| e.into_inner()) = Some((client, id));
    }

    fn taking(&self) -> bool {
        self.offered < self.wanted && self.until.is_none_or(|u| Instant::now() < u)
    }

    /// All frames taken, the time is up, or no frames came.
    pub fn expired(&self, now: Instant) -> bool {
        self.offered >= self.wanted || self.until.is_some_and(|u| now >= u) || now >= self.give_up
    }

    /// Close the queue; the writer finishes and replies.
    pub fn finish(mut self) {
        self.tx.take();
    }
}

impl Sink for Grab {
    fn name(&self) -> &str {
        NAME
    }

    fn wants_image(&mut self, _d: &FrameDetections) -> bool {
        self.taking()
    }

    fn offer(&mut self, frame: &Arc<ProcessedFrame>) -> Delivery {
        let (Some(image), Some(tx), true) = (&frame.image, &self.tx, self.taking()) else {
            return Delivery::Skipped;
        };
        let item = (frame.frame(), frame.detections.wall_ns, image.clone());
        if tx.try_send(item).is_ok() {
            self.offered += 1;
            Delivery::Taken
        } else {
            *self.skipped.lock().unwrap_or_else(|e| e.into_inner()) += 1;
            Delivery::Dropped
        }
    }

    fn finished(&self) -> bool {
        !self.taking()
    }
}

fn write_all(output: &GrabOutput, rx: &Receiver<Grabbed>) -> Result<u64, String> {
    let mut n = 0u64;
    match output {
        GrabOutput::Png(dir) => {
            for (frame, _, px) in rx {
                let path = dir.join(format!("frame_{frame:06}.png"));
                let img =
                    image::GrayImage::from_raw(FRAME_WIDTH, FRAME_HEIGHT, px.pixels().to_vec())
                        .ok_or_else(|| "frame of the wrong size".to_owned())?;
                img.save(&path).map_err(|e| {
                    format!(
                        "cannot write {}: {e}",
                        path.display(),
                        e = crate::error::chain(&e)
                    )
                })?;
                n += 1;
            }
        }
        GrabOutput::Mcap(file) => {
            let f = File::create(file).map_err(|e| {
                format!(
                    "cannot create {}: {e}",
                    file.display(),
                    e = crate::error::chain(&e)
                )
            })?;
            let settings = WriterSettings {
                image_every: 1,
                ..WriterSettings::default()
            };
            let meta = RecordingMetadata {
                daemon_version: env!("CARGO_PKG_VERSION").into(),
                ..RecordingMetadata::default()
            };
            let mut w = RecordingWriter::new(BufWriter::new(f), &settings, &meta).map_err(|e| {
                format!(
                    "cannot start {}: {e}",
                    file.display(),
                    e = crate::error::chain(&e)
                )
            })?;
            for (frame, wall_ns, px) in rx {
                let mut rec = FrameRecord {
                    frame: u64::from(frame),
                    log_time_ns: wall_ns,
                    image: Some(Image::clone(&px)),
                    ..FrameRecord::default()
                };
                w.write_frame(&mut rec, 0, "grab")
                    .map_err(|e| crate::error::chain(&e))?;
                n += 1;
            }
            w.finish().map_err(|e| {
                format!(
                    "cannot finish {}: {e}",
                    file.display(),
                    e = crate::error::chain(&e)
                )
            })?;
        }
    }
    Ok(n)
}
