// SPDX-License-Identifier: MIT OR Apache-2.0
//! The live view as a pipeline sink (`live` in `status --json`): frames go through a small
//! queue to this sink's thread, which builds the frame's record (the recorder's
//! [`frame_record_with`], copying the image only when the live view sends it) and offers it to
//! the [`LiveServer`] (its own encoder thread and per-client queues, `docs/live-view.md`).

use std::net::SocketAddr;
use std::sync::Arc;

use uvdar_live::{LiveConfig, LiveError, LiveServer};
use uvdar_record::{channel_defs, Topic, FRAME_TOPICS};

use super::frame::{FrameDetections, ProcessedFrame};
use super::recording::frame_record_with;
use super::sink::{Delivery, QueuedSink, Sink};

/// Frames waiting for the sink's thread (records are built there, off the pipeline): about
/// 270 ms at 60 FPS; the frames share their image with the other sinks (no copy).
const QUEUE: usize = 16;

/// The `live` sink.
#[derive(Debug)]
pub struct LiveSink {
    server: Arc<LiveServer>,
    queue: QueuedSink,
}

impl LiveSink {
    /// Starts the server on `config.bind` with the recordings' channels (`/twin/truth` only on
    /// the twin) and the sink's thread.
    pub fn start(config: &LiveConfig, on_twin: bool) -> Result<Self, LiveError> {
        let topics: Vec<Topic> = FRAME_TOPICS
            .into_iter()
            .filter(|&t| on_twin || t != Topic::Truth)
            .collect();
        let server = Arc::new(LiveServer::spawn(config.clone(), channel_defs(&topics))?);
        let s = Arc::clone(&server);
        let queue = QueuedSink::spawn("live", QUEUE, move |f: Arc<ProcessedFrame>| {
            let t = f.detections.wall_ns;
            let image = if s.takes_image(t) {
                f.image.as_deref().cloned()
            } else {
                None
            };
            s.offer_owned(frame_record_with(&f, image));
            true
        })
        .map_err(|source| LiveError::Start {
            what: "sink thread",
            source,
        })?;
        Ok(Self { server, queue })
    }

    /// Where the server listens.
    pub fn local_addr(&self) -> SocketAddr {
        self.server.local_addr()
    }
}

impl Sink for LiveSink {
    fn name(&self) -> &str {
        "live"
    }

    fn wants_image(&mut self, d: &FrameDetections) -> bool {
        self.server.wants_image(d.wall_ns)
    }

    fn offer(&mut self, frame: &Arc<ProcessedFrame>) -> Delivery {
        if !self.server.has_subscribers() {
            return Delivery::Skipped;
        }
        self.queue.offer(frame)
    }

    fn detail(&mut self) -> Option<serde_json::Value> {
        serde_json::to_value(self.server.status()).ok()
    }
}
