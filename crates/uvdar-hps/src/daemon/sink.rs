// SPDX-License-Identifier: MIT OR Apache-2.0
//! The one seam every output plugs into: a [`Sink`] receives each processed frame.
//!
//! The pipeline offers every frame to every sink and never waits: a sink either takes the frame
//! into its own bounded queue (its thread does the slow part — encoding, disk, network) or drops
//! it. [`Sinks`] counts what each sink was offered and dropped, by name, for `status --json`
//! (`sinks.<name>`). Adding a sink touches no other sink: implement the trait and `add` it.

use std::any::Any;
use std::collections::BTreeMap;
use std::sync::mpsc::{self, SyncSender, TrySendError};
use std::sync::Arc;
use std::thread::JoinHandle;

use serde::{Deserialize, Serialize};

use super::frame::{FrameDetections, ProcessedFrame};

/// What became of one offered frame.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Delivery {
    /// The sink took it (into its queue).
    Taken,
    /// The sink was behind (its queue full) and lost this frame.
    Dropped,
    /// The sink takes nothing now (e.g. `recording` between sessions): not counted as offered.
    Skipped,
}

/// Downcasting for the owner of a sink (e.g. `record stop` takes the recording sink back).
pub trait AsAny {
    /// `&self` as `Any`.
    fn as_any(&self) -> &dyn Any;
    /// `&mut self` as `Any`.
    fn as_any_mut(&mut self) -> &mut dyn Any;
    /// The box as `Box<dyn Any>`.
    fn into_any(self: Box<Self>) -> Box<dyn Any>;
}

impl<T: Any> AsAny for T {
    fn as_any(&self) -> &dyn Any {
        self
    }
    fn as_any_mut(&mut self) -> &mut dyn Any {
        self
    }
    fn into_any(self: Box<Self>) -> Box<dyn Any> {
        self
    }
}

/// An output of the pipeline.
pub trait Sink: AsAny + Send + std::fmt::Debug {
    /// Its name in `status --json` (`sinks.<name>`); unique among the running sinks.
    fn name(&self) -> &str;

    /// Whether it wants the image of this frame. Asked when the frame arrives, before HT4D: the
    /// pipeline copies the image out of its ring slot once, for all the sinks that want it.
    fn wants_image(&mut self, _detections: &FrameDetections) -> bool {
        false
    }

    /// Take a frame or drop it; never blocks.
    fn offer(&mut self, frame: &Arc<ProcessedFrame>) -> Delivery;

    /// The sink is done (e.g. `grab` has its frames) and may be removed.
    fn finished(&self) -> bool {
        false
    }

    /// Its own part of `status --json`, if it has one (e.g. `ros`, `live`).
    fn detail(&mut self) -> Option<serde_json::Value> {
        None
    }
}

/// Per-sink counters in `status --json`.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct SinkReport {
    /// Frames offered.
    pub offered: u64,
    /// Frames it dropped (queue full).
    pub dropped: u64,
}

struct Entry {
    sink: Box<dyn Sink>,
    report: SinkReport,
}

/// The running sinks, in the order they were added, with their counters.
#[derive(Default)]
pub struct Sinks {
    entries: Vec<Entry>,
    /// Counters of removed sinks, kept so `status` keeps a sink's history across restarts.
    past: BTreeMap<String, SinkReport>,
}

impl std::fmt::Debug for Sinks {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let names: Vec<&str> = self.entries.iter().map(|e| e.sink.name()).collect();
        f.debug_struct("Sinks").field("running", &names).finish()
    }
}

impl Sinks {
    /// Add a sink; refuses (giving it back) when one of the same name runs.
    pub fn add(&mut self, sink: Box<dyn Sink>) -> Result<(), Box<dyn Sink>> {
        if self.contains(sink.name()) {
            return Err(sink);
        }
        let report = self.past.remove(sink.name()).unwrap_or_default();
        self.entries.push(Entry { sink, report });
        Ok(())
    }

    /// Whether a sink of this name runs.
    pub fn contains(&self, name: &str) -> bool {
        self.entries.iter().any(|e| e.sink.name() == name)
    }

    /// Remove the sink `name` and give it back as its concrete type.
    pub fn take<T: Sink + 'static>(&mut self, name: &str) -> Option<Box<T>> {
        let i = self.entries.iter().position(|e| e.sink.name() == name)?;
        if !(*self.entries[i].sink).as_any().is::<T>() {
            return None;
        }
        let e = self.entries.remove(i);
        self.past.insert(name.to_owned(), e.report);
        e.sink.into_any().downcast().ok()
    }

    /// The sink `name` as its concrete type.
    pub fn get_mut<T: Sink + 'static>(&mut self, name: &str) -> Option<&mut T> {
        self.entries
            .iter_mut()
            .find(|e| e.sink.name() == name)
            .and_then(|e| (*e.sink).as_any_mut().downcast_mut())
    }

    /// Whether any sink wants this frame's image.
    pub fn want_image(&mut self, d: &FrameDetections) -> bool {
        // Every sink is asked (throttles count their frames), not only up to the first yes.
        self.entries
            .iter_mut()
            .fold(false, |any, e| e.sink.wants_image(d) | any)
    }

    /// Offer a frame to every sink; finished sinks are removed and returned.
    pub fn offer(&mut self, frame: &Arc<ProcessedFrame>) -> Vec<Box<dyn Sink>> {
        for e in &mut self.entries {
            match e.sink.offer(frame) {
                Delivery::Taken => e.report.offered += 1,
                Delivery::Dropped => {
                    e.report.offered += 1;
                    e.report.dropped += 1;
                }
                Delivery::Skipped => {}
            }
        }
        self.remove_finished()
    }

    /// Remove and return the sinks that are done.
    pub fn remove_finished(&mut self) -> Vec<Box<dyn Sink>> {
        let mut done = Vec::new();
        let mut i = 0;
        while i < self.entries.len() {
            if self.entries[i].sink.finished() {
                let e = self.entries.remove(i);
                self.past.insert(e.sink.name().to_owned(), e.report);
                done.push(e.sink);
            } else {
                i += 1;
            }
        }
        done
    }

    /// Counters of every sink that ran, by name.
    pub fn reports(&self) -> BTreeMap<String, SinkReport> {
        let mut all = self.past.clone();
        for e in &self.entries {
            all.insert(e.sink.name().to_owned(), e.report);
        }
        all
    }

    /// The running sinks' own status parts, by name.
    pub fn details(&mut self) -> BTreeMap<String, serde_json::Value> {
        self.entries
            .iter_mut()
            .filter_map(|e| Some((e.sink.name().to_owned(), e.sink.detail()?)))
            .collect()
    }

    /// Remove every sink (shutdown), newest first.
    pub fn drain(&mut self) -> Vec<Box<dyn Sink>> {
        let mut all = Vec::new();
        while let Some(e) = self.entries.pop() {
            self.past.insert(e.sink.name().to_owned(), e.report);
            all.push(e.sink);
        }
        all
    }
}

/// A sink that runs `work` on its own thread behind a queue of `depth` frames.
///
/// Dropping it closes the queue and waits for the thread to finish the frames it holds.
pub struct QueuedSink {
    name: String,
    tx: Option<SyncSender<Arc<ProcessedFrame>>>,
    thread: Option<JoinHandle<()>>,
}

impl std::fmt::Debug for QueuedSink {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("QueuedSink")
            .field("name", &self.name)
            .finish_non_exhaustive()
    }
}

impl QueuedSink {
    /// Start the thread. `work` returns false to stop taking frames (its receiver is gone).
    pub fn spawn(
        name: &str,
        depth: usize,
        mut work: impl FnMut(Arc<ProcessedFrame>) -> bool + Send + 'static,
    ) -> std::io::Result<Self> {
        let (tx, rx) = mpsc::sync_channel::<Arc<ProcessedFrame>>(depth.max(1));
        let thread = std::thread::Builder::new()
            .name(format!("sink-{name}"))
            .spawn(move || {
                for f in rx {
                    if !work(f) {
                        break;
                    }
                }
            })?;
        Ok(Self {
            name: name.to_owned(),
            tx: Some(tx),
            thread: Some(thread),
        })
    }

    /// A sink that forwards every frame to `tx` (tests and `demo` read the frames there);
    /// bounded by `depth` like every other sink.
    pub fn forward(
        name: &str,
        depth: usize,
        tx: mpsc::Sender<Arc<ProcessedFrame>>,
    ) -> std::io::Result<Self> {
        Self::spawn(name, depth, move |f| tx.send(f).is_ok())
    }
}

impl Sink for QueuedSink {
    fn name(&self) -> &str {
        &self.name
    }

    fn offer(&mut self, frame: &Arc<ProcessedFrame>) -> Delivery {
        match self.tx.as_ref().map(|tx| tx.try_send(frame.clone())) {
            Some(Ok(())) => Delivery::Taken,
            Some(Err(TrySendError::Full(_))) => Delivery::Dropped,
            Some(Err(TrySendError::Disconnected(_))) | None => {
                self.tx = None;
                Delivery::Dropped
            }
        }
    }

    fn finished(&self) -> bool {
        self.tx.is_none()
    }
}

impl Drop for QueuedSink {
    fn drop(&mut self) {
        self.tx.take();
        if let Some(t) = self.thread.take() {
            if t.join().is_err() {
                tracing::error!(sink = %self.name, "sink thread panicked");
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::sync::{Condvar, Mutex};

    fn frame(n: u32) -> Arc<ProcessedFrame> {
        Arc::new(ProcessedFrame {
            detections: FrameDetections {
                frame: n,
                ..FrameDetections::default()
            },
            image: None,
            image_miss: None,
            result: None,
            latency_ms: 0.0,
            fps: 0.0,
            status: None,
            truth: None,
        })
    }

    /// Takes `limit` frames, then reports itself finished.
    #[derive(Debug)]
    struct Counting {
        name: &'static str,
        seen: Vec<u32>,
        limit: usize,
    }

    impl Sink for Counting {
        fn name(&self) -> &str {
            self.name
        }
        fn wants_image(&mut self, d: &FrameDetections) -> bool {
            d.frame % 2 == 0
        }
        fn offer(&mut self, f: &Arc<ProcessedFrame>) -> Delivery {
            self.seen.push(f.frame());
            Delivery::Taken
        }
        fn finished(&self) -> bool {
            self.seen.len() >= self.limit
        }
    }

    #[test]
    fn sinks_are_counted_by_name_removed_when_done_and_taken_back_typed() {
        let mut s = Sinks::default();
        let a = Counting {
            name: "a",
            seen: vec![],
            limit: 2,
        };
        let b = Counting {
            name: "b",
            seen: vec![],
            limit: 100,
        };
        s.add(Box::new(a)).unwrap();
        s.add(Box::new(b)).unwrap();
        let dup = Counting {
            name: "a",
            seen: vec![],
            limit: 1,
        };
        assert!(s.add(Box::new(dup)).is_err(), "names are unique");
        assert!(s.want_image(&FrameDetections::default()));
        assert_eq!(s.offer(&frame(1)).len(), 0);
        let done = s.offer(&frame(2));
        assert_eq!(done.len(), 1);
        assert_eq!(done[0].name(), "a");
        s.offer(&frame(3));
        let r = s.reports();
        assert_eq!(r["a"].offered, 2);
        assert_eq!(r["b"].offered, 3);
        assert!(s.take::<QueuedSink>("b").is_none(), "wrong type");
        let b = s.take::<Counting>("b").expect("typed");
        assert_eq!(b.seen, vec![1, 2, 3]);
        assert_eq!(s.reports()["b"].offered, 3, "history kept");
    }

    #[test]
    fn a_queued_sink_drops_when_its_thread_is_behind_and_never_blocks() {
        let gate = Arc::new((Mutex::new(false), Condvar::new()));
        let g2 = gate.clone();
        let (tx, rx) = mpsc::channel();
        let q = QueuedSink::spawn("slow", 2, move |f| {
            let (lock, cv) = &*g2;
            let mut open = lock.lock().unwrap();
            while !*open {
                open = cv.wait(open).unwrap();
            }
            tx.send(f.frame()).is_ok()
        })
        .unwrap();
        let mut s = Sinks::default();
        s.add(Box::new(q)).unwrap();
        for n in 0..10 {
            s.offer(&frame(n));
        }
        let r = s.reports()["slow"];
        // The thread holds one frame, the queue two: the other seven are dropped.
        assert_eq!(r.offered, 10);
        assert!((7..=8).contains(&r.dropped), "{r:?}");
        *gate.0.lock().unwrap() = true;
        gate.1.notify_all();
        drop(s);
        let got: Vec<u32> = rx.try_iter().collect();
        assert_eq!(got.len() as u64, 10 - r.dropped);
        assert_eq!(got[0], 0);
    }

    #[test]
    fn a_forwarding_sink_whose_reader_left_finishes() {
        let (tx, rx) = mpsc::channel();
        let mut q = QueuedSink::forward("obs", 4, tx).unwrap();
        drop(rx);
        q.offer(&frame(0));
        // The thread sees the closed receiver and stops; the next offers find it gone.
        for _ in 0..200 {
            if q.offer(&frame(1)) == Delivery::Dropped && q.finished() {
                return;
            }
            std::thread::sleep(std::time::Duration::from_millis(5));
        }
        panic!("never finished");
    }
}
