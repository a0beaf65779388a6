// SPDX-License-Identifier: MIT OR Apache-2.0
//! The HT4D worker thread and the bounded queues around it.
//!
//! The event loop must never wait for HT4D: it offers each frame with `try_send` and counts the
//! frames it had to drop when the worker is behind. Results come back on an unbounded channel
//! whose length is bounded by the job queue (one result per job) and wake the loop through a
//! `mio::Waker`.

use std::sync::mpsc::{self, Receiver, SyncSender, TrySendError};
use std::sync::Arc;
use std::thread::JoinHandle;
use std::time::Instant;

use ht4d::Track;

/// Why the engine could not take a frame.
#[derive(Debug, thiserror::Error)]
pub enum EngineError {
    /// The frame time does not fit the tracker's signed nanosecond clock.
    #[error("frame time {0} ns overflows the tracker clock")]
    Time(u64),
    /// HT4D refused the frame's points.
    #[error("ht4d refused the frame")]
    Frame(#[from] ht4d::FrameError),
}

/// The tracking engine behind the worker (HT4D in production).
pub trait Engine: Send {
    /// Insert the markers of one frame taken at `t_ns`; compute results when `compute`.
    fn step(
        &mut self,
        t_ns: u64,
        points: &[(i32, i32)],
        compute: bool,
    ) -> Result<Option<Vec<Track>>, EngineError>;
}

/// A frame for the worker.
#[derive(Debug, Clone)]
pub struct TrackJob {
    /// FPGA frame number.
    pub frame: u32,
    /// Interrupt time (CLOCK_MONOTONIC ns) for the latency figure.
    pub irq_ns: u64,
    /// Frame time given to the tracker's gap logic.
    pub t_ns: u64,
    /// Markers after post-processing.
    pub points: Vec<(i32, i32)>,
    /// Whether to compute results for this frame.
    pub compute: bool,
}

/// The worker's answer to one job.
#[derive(Debug, Clone)]
pub struct TrackResult {
    /// FPGA frame number.
    pub frame: u32,
    /// Interrupt time of the frame.
    pub irq_ns: u64,
    /// Blinkers, when results were computed.
    pub blinkers: Option<Vec<Track>>,
    /// Time HT4D took for this frame (insert + compute), ms.
    pub ht4d_ms: f64,
    /// The engine's error, if it failed on this frame (shown with its cause).
    pub error: Option<String>,
}

/// The worker thread.
#[derive(Debug)]
pub struct TrackerWorker {
    jobs: Option<SyncSender<TrackJob>>,
    results: Receiver<TrackResult>,
    handle: Option<JoinHandle<()>>,
}

impl TrackerWorker {
    /// Start the worker with a queue of `depth` jobs; `wake` is called after each result.
    pub fn spawn(
        mut engine: Box<dyn Engine>,
        depth: usize,
        wake: Arc<dyn Fn() + Send + Sync>,
    ) -> std::io::Result<Self> {
        let (jobs, job_rx) = mpsc::sync_channel::<TrackJob>(depth.max(1));
        let (res_tx, results) = mpsc::channel();
        let handle = std::thread::Builder::new()
            .name("ht4d".into())
            .spawn(move || {
                for job in job_rx {
                    let started = Instant::now();
                    let (blinkers, error) = match engine.step(job.t_ns, &job.points, job.compute) {
                        Ok(b) => (b, None),
                        Err(e) => (None, Some(crate::error::chain(&e))),
                    };
                    let ht4d_ms = started.elapsed().as_secs_f64() * 1e3;
                    let r = TrackResult {
                        frame: job.frame,
                        irq_ns: job.irq_ns,
                        blinkers,
                        ht4d_ms,
                        error,
                    };
                    if res_tx.send(r).is_err() {
                        break;
                    }
                    wake();
                }
            })?;
        Ok(Self {
            jobs: Some(jobs),
            results,
            handle: Some(handle),
        })
    }

    /// Offer a job; gives it back when the queue is full (the caller counts a drop).
    pub fn submit(&self, job: TrackJob) -> Result<(), TrackJob> {
        match self.jobs.as_ref().map(|j| j.try_send(job)) {
            Some(Ok(())) => Ok(()),
            Some(Err(TrySendError::Full(j) | TrySendError::Disconnected(j))) => Err(j),
            None => unreachable!("jobs sender lives until shutdown"),
        }
    }

    /// Results that are ready.
    pub fn drain(&self) -> Vec<TrackResult> {
        self.results.try_iter().collect()
    }

    /// Finish the queued jobs, stop the thread and return the last results.
    pub fn shutdown(mut self) -> Vec<TrackResult> {
        self.jobs.take();
        if let Some(h) = self.handle.take() {
            if h.join().is_err() {
                tracing::error!("the ht4d worker panicked");
            }
        }
        self.drain()
    }
}

impl Drop for TrackerWorker {
    fn drop(&mut self) {
        self.jobs.take();
        if let Some(h) = self.handle.take() {
            let _ = h.join();
        }
    }
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use std::sync::atomic::{AtomicUsize, Ordering};
    use std::sync::{Condvar, Mutex};

    /// Echoes the points as blinkers; optionally blocks until released.
    struct Echo {
        gate: Arc<(Mutex<bool>, Condvar)>,
    }

    impl Engine for Echo {
        fn step(
            &mut self,
            _t: u64,
            p: &[(i32, i32)],
            c: bool,
        ) -> Result<Option<Vec<Track>>, EngineError> {
            let (lock, cv) = &*self.gate;
            let mut open = lock.lock().unwrap();
            while !*open {
                open = cv.wait(open).unwrap();
            }
            if p.is_empty() {
                return Err(EngineError::Time(u64::MAX));
            }
            Ok(c.then(|| p.iter().map(|&(x, y)| track(x, y, None)).collect()))
        }
    }

    /// A visible, unmatched track at (x, y) with matched id `id`.
    pub(crate) fn track(x: i32, y: i32, id: Option<usize>) -> Track {
        Track {
            x,
            y,
            id,
            source: ht4d::Source::Visible,
            signal: ht4d::Signal::from_ages(0, 0),
            yaw: None,
            pitch: None,
            all_culled: false,
            index: 0,
            peak_value: None,
        }
    }

    fn job(frame: u32, points: Vec<(i32, i32)>) -> TrackJob {
        TrackJob {
            frame,
            irq_ns: 0,
            t_ns: 0,
            points,
            compute: true,
        }
    }

    #[test]
    fn full_queue_gives_the_job_back_and_results_arrive_in_order() {
        let gate = Arc::new((Mutex::new(false), Condvar::new()));
        let wakes = Arc::new(AtomicUsize::new(0));
        let w2 = wakes.clone();
        let worker = TrackerWorker::spawn(
            Box::new(Echo { gate: gate.clone() }),
            2,
            Arc::new(move || {
                w2.fetch_add(1, Ordering::SeqCst);
            }),
        )
        .unwrap();
        // The worker takes one job and blocks; two more fill the queue; the fourth bounces.
        let mut accepted = 0;
        let mut refused = 0;
        for f in 0..4 {
            match worker.submit(job(f, vec![(f as i32, 1)])) {
                Ok(()) => accepted += 1,
                Err(j) => {
                    assert_eq!(j.frame, f);
                    refused += 1;
                }
            }
            std::thread::sleep(std::time::Duration::from_millis(20));
        }
        assert_eq!((accepted, refused), (3, 1));
        *gate.0.lock().unwrap() = true;
        gate.1.notify_all();
        // The queue drains once the gate is open.
        let mut last = job(9, vec![]);
        while let Err(j) = worker.submit(last) {
            last = j;
            std::thread::sleep(std::time::Duration::from_millis(5));
        }
        let results = worker.shutdown();
        let frames: Vec<u32> = results.iter().map(|r| r.frame).collect();
        assert_eq!(frames, vec![0, 1, 2, 9]);
        assert_eq!(results[1].blinkers.as_ref().unwrap()[0].x, 1);
        assert!(results[3].error.as_deref().unwrap().contains("overflows"));
        assert_eq!(wakes.load(Ordering::SeqCst), 4);
    }
}
