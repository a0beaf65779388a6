// SPDX-License-Identifier: MIT OR Apache-2.0
//! Once warm, the recorder path allocates nothing per frame (issue 20): a counting global
//! allocator around the sender refilling recycled records, the queue, the recorder thread, the
//! protobuf encoding and the MCAP writer (LZ4 chunks, CRCs, file writes).
//!
//! Our code (the sender's refill, both queues, the recorder thread's loop, the protobuf encoder,
//! the in-place image header) allocates nothing per frame: exactly 0 over 600 frames. What is
//! left is per chunk, inside the mcap and lz4 crates: each chunk gets a new LZ4 encoder (its
//! 64 KiB buffer; liblz4's own context is C `malloc`, not counted here), a new message index (a
//! map node and, per channel, a vector that doubles 4 → 8 → 16 entries as the chunk fills) and
//! its header and index records; the file's summary index grows too. With 12 frames per chunk
//! that is 34–37 allocations per chunk, about 3 per frame on average, on the recorder thread; a
//! single allocation per frame anywhere on the path would add 12 per chunk and fail the bound
//! of 40 per chunk.
#![allow(clippy::tests_outside_test_module)]
// an integration-test crate is all test code
// The counting allocator below is the only unsafe code of the crate's tests: implementing
// `GlobalAlloc` is unsafe by definition.
#![allow(unsafe_code)]

mod common;

use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicU64, Ordering};
use std::time::{Duration, Instant};

use mcap::read::Summary;
use uvdar_record::{encode, FrameRecord, RecorderConfig, RecorderHandle, StatusRecord, Topic};

/// Counts every allocation and reallocation of the process.
struct Counting;

static ALLOCATIONS: AtomicU64 = AtomicU64::new(0);

// SAFETY: every call is passed on unchanged to the system allocator; the counter is an atomic.
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        ALLOCATIONS.fetch_add(1, Ordering::Relaxed);
        // SAFETY: the caller's contract for `alloc` is passed on.
        unsafe { System.alloc(layout) }
    }

    unsafe fn alloc_zeroed(&self, layout: Layout) -> *mut u8 {
        ALLOCATIONS.fetch_add(1, Ordering::Relaxed);
        // SAFETY: the caller's contract for `alloc_zeroed` is passed on.
        unsafe { System.alloc_zeroed(layout) }
    }

    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        ALLOCATIONS.fetch_add(1, Ordering::Relaxed);
        // SAFETY: the caller's contract for `realloc` is passed on.
        unsafe { System.realloc(ptr, layout, new_size) }
    }

    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        // SAFETY: the caller's contract for `dealloc` is passed on.
        unsafe { System.dealloc(ptr, layout) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

/// The counter is process-wide: the tests take turns.
static SERIAL: std::sync::Mutex<()> = std::sync::Mutex::new(());

/// Refills `dst` from `src` in place (what a sender of recycled records does).
fn refill(dst: &mut FrameRecord, src: &FrameRecord) {
    dst.frame = src.frame;
    dst.log_time_ns = src.log_time_ns;
    match (&mut dst.image, &src.image) {
        (Some(d), Some(s)) => d.pixels_mut().copy_from_slice(s.pixels()),
        (d, s) => d.clone_from(s),
    }
    dst.words.clone_from(&src.words);
    dst.markers.clone_from(&src.markers);
    dst.sun_points.clone_from(&src.sun_points);
    match (&mut dst.blinkers, &src.blinkers) {
        (Some(d), Some(s)) if d.len() == s.len() => {
            for (d, s) in d.iter_mut().zip(s) {
                let signal = std::mem::take(&mut d.signal);
                *d = s.clone_with_signal(signal);
            }
        }
        (d, s) => d.clone_from(s),
    }
    match (&mut dst.truth, &src.truth) {
        (Some(d), Some(s)) => d.clone_from(s),
        (d, s) => d.clone_from(s),
    }
    match (&mut dst.status, &src.status) {
        (Some(d), Some(s)) => {
            let (mut state, mut ids, mut design) = (
                std::mem::take(&mut d.state),
                std::mem::take(&mut d.ids),
                std::mem::take(&mut d.fpga_design_id),
            );
            state.clone_from(&s.state);
            ids.clone_from(&s.ids);
            design.clone_from(&s.fpga_design_id);
            *d = StatusRecord {
                state,
                ids,
                fpga_design_id: design,
                ..*s
            };
        }
        (d, s) => d.clone_from(s),
    }
}

trait CloneWithSignal {
    fn clone_with_signal(&self, signal: Vec<bool>) -> Self;
}

impl CloneWithSignal for uvdar_record::BlinkerRecord {
    fn clone_with_signal(&self, mut signal: Vec<bool>) -> Self {
        signal.clone_from(&self.signal);
        Self { signal, ..*self }
    }
}

fn wait_recycled(h: &RecorderHandle) -> Box<FrameRecord> {
    let deadline = Instant::now() + Duration::from_secs(20);
    loop {
        if let Some(r) = h.recycled() {
            return r;
        }
        assert!(
            Instant::now() < deadline,
            "the recorder gave no record back"
        );
        std::thread::sleep(Duration::from_micros(200));
    }
}

#[test]
fn the_frame_encoder_allocates_nothing_once_warm() {
    let _turn = SERIAL
        .lock()
        .unwrap_or_else(std::sync::PoisonError::into_inner);
    let sources: Vec<FrameRecord> = (0..60).map(common::frame).collect();
    let mut enc = encode::FrameEncoder::default();
    let mut image = sources[0].image.clone().expect("frames have images");
    let mut bytes = 0usize;
    let mut run = |enc: &mut encode::FrameEncoder, image: &mut uvdar_record::Image| {
        for (n, rec) in (0u64..).zip(&sources) {
            bytes += encode::raw_image_in_place(image, rec.log_time_ns + n).len();
            enc.frame_messages(rec, n, "", |_: Topic, b| {
                bytes += b.len();
                Ok::<_, ()>(())
            })
            .expect("encodes");
        }
    };
    run(&mut enc, &mut image);
    let before = ALLOCATIONS.load(Ordering::Relaxed);
    for _ in 0..10 {
        run(&mut enc, &mut image);
    }
    let allocations = ALLOCATIONS.load(Ordering::Relaxed) - before;
    assert!(bytes > 600 * 360_960, "{bytes} bytes encoded");
    assert_eq!(allocations, 0, "allocations in 600 warm frames");
}

#[test]
fn the_recorder_path_allocates_nothing_per_frame_once_warm() {
    let _turn = SERIAL
        .lock()
        .unwrap_or_else(std::sync::PoisonError::into_inner);
    const WARM: u64 = 120;
    const MEASURED: u64 = 600;
    let dir = tempfile::tempdir().expect("tempdir");
    let mut cfg = RecorderConfig::new(dir.path());
    cfg.writer.sync_on_flush = false;
    cfg.free_space_floor = 0;
    // Images every frame, status every 60th (common::frame): 2 MiB chunks close every ~6 frames.
    let sources: Vec<FrameRecord> = (0..60).map(common::frame).collect();
    let h = RecorderHandle::spawn(cfg, common::metadata()).expect("spawn");
    let next = |n: u64| {
        let mut s = sources[(n % 60) as usize].clone();
        s.frame = n;
        s.log_time_ns = common::T0 + n * common::PERIOD_NS;
        s
    };
    let mut per_frame = Vec::new();
    let mut rec = Box::new(next(0));
    let prepared: Vec<FrameRecord> = (0..WARM + MEASURED).map(next).collect();
    for (n, src) in (0..).zip(&prepared) {
        let before = ALLOCATIONS.load(Ordering::Relaxed);
        refill(&mut rec, src);
        h.send_boxed(rec).expect("queue has room");
        rec = wait_recycled(&h);
        if n >= WARM {
            per_frame.push(ALLOCATIONS.load(Ordering::Relaxed) - before);
        }
    }
    let summary = h.stop().expect("stop");
    let bytes = std::fs::read(&summary.files[0]).expect("read");
    let chunks = Summary::read(&bytes)
        .expect("summary")
        .expect("present")
        .chunk_indexes;
    let t_warm = common::T0 + WARM * common::PERIOD_NS;
    let measured_chunks = chunks
        .iter()
        .filter(|c| c.message_start_time >= t_warm)
        .count() as u64;
    let total: u64 = per_frame.iter().sum();
    let zero = per_frame.iter().filter(|&&a| a == 0).count();
    eprintln!(
        "allocations in {MEASURED} frames after {WARM}: {total} in {measured_chunks} chunks \
         ({:.1} per chunk); frames without any: {zero}; per frame: {per_frame:?}",
        total as f64 / measured_chunks.max(1) as f64
    );
    assert!(measured_chunks >= 40, "{measured_chunks} chunks");
    assert!(
        total <= 40 * (measured_chunks + 1),
        "{total} allocations in {measured_chunks} chunks: more than mcap's per-chunk constant"
    );
    // Inside a chunk, the frames that allocate are those where a message index vector grows.
    assert!(
        zero as u64 * 3 >= MEASURED,
        "only {zero} of {MEASURED} frames allocate nothing"
    );
}
