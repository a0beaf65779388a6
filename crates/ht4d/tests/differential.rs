// SPDX-License-Identifier: MIT OR Apache-2.0
//! Property tests: random scenes give identical outputs from the production and the reference
//! engine, and the outputs satisfy the invariants of ht4d-reference §7–§9.
// Integration-test crates are test-only by construction.
#![allow(clippy::tests_outside_test_module)]

use ht4d::{Config, Engine, Params, Point, ReferenceEngine, Results, Source, Tracker};
use proptest::prelude::*;

/// A tiny deterministic generator (splitmix64) so one seed describes a whole stream.
struct Rng(u64);

impl Rng {
    fn next(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }
    fn below(&mut self, n: u64) -> u64 {
        self.next() % n.max(1)
    }
    fn unit(&mut self) -> f64 {
        (self.next() >> 11) as f64 / (1u64 << 53) as f64
    }
}

/// One step of a random stream.
#[derive(Debug, Clone)]
enum Step {
    Gap(u64),
    Frame(Vec<Point>),
}

/// Markers moving on straight lines (some fast, some at the border), blinking random bits,
/// missed detections, static reflections and random clutter; some frames empty, some gaps.
fn stream(seed: u64, w: u32, h: u32, s: u32, frames: usize) -> Vec<Step> {
    let mut r = Rng(seed);
    let (wf, hf) = (f64::from(w), f64::from(h));
    let markers = 1 + r.below(5) as usize;
    let mut m: Vec<(f64, f64, f64, f64, u64)> = (0..markers)
        .map(|_| {
            let border = r.below(4) == 0;
            let x = if border {
                [0.0, wf - 1.0][r.below(2) as usize]
            } else {
                r.unit() * wf
            };
            let speed = f64::from(s) * 1.2 * r.unit();
            let dir = r.unit() * std::f64::consts::TAU;
            (
                x,
                r.unit() * hf,
                speed * dir.cos(),
                speed * dir.sin(),
                r.next(),
            )
        })
        .collect();
    let reflections: Vec<Point> = (0..r.below(3))
        .map(|_| Point::new(r.below(u64::from(w)) as i32, r.below(u64::from(h)) as i32))
        .collect();
    let mut out = Vec::new();
    for k in 0..frames {
        if r.below(12) == 0 {
            out.push(Step::Gap(r.below(4)));
        }
        let mut pts = Vec::new();
        if r.below(10) != 0 {
            for mk in &mut m {
                let on = (mk.4 >> (k % 64)) & 1 == 1;
                let missed = r.below(15) == 0;
                let (x, y) = (mk.0.round() as i32, mk.1.round() as i32);
                if on && !missed && x >= 0 && y >= 0 && x < w as i32 && y < h as i32 {
                    pts.push(Point::new(x, y));
                }
                mk.0 += mk.2;
                mk.1 += mk.3;
            }
            pts.extend(reflections.iter().filter(|_| r.below(4) != 0));
            for _ in 0..r.below(3) {
                pts.push(Point::new(
                    r.below(u64::from(w)) as i32,
                    r.below(u64::from(h)) as i32,
                ));
            }
            if r.below(20) == 0 && !pts.is_empty() {
                pts.push(pts[0]); // a duplicate point votes twice
            }
        }
        out.push(Step::Frame(pts));
    }
    out
}

prop_compose! {
    fn small_config()(
        // Up to M = 23: thresholds of 8 and more make the lazy path's bounds count in bytes.
        m in 2usize..24,
        p in 1usize..12,
        y in 1usize..12,
        s in 1u32..4,
        w in 24u32..120,
        h in 16u32..90,
        nullify in 0u32..7,
        reasonable in 0u32..9,
        ber in 0u32..2,
        extra in 0usize..3,
        nseq in 1usize..6,
        seed in any::<u64>(),
    ) -> Config {
        let mut r = Rng(seed);
        let len = m + extra;
        let seqs = (0..nseq).map(|_| (0..len).map(|_| r.below(2) == 1).collect()).collect();
        let params = Params {
            accumulator_length: m,
            pitch_steps: p,
            yaw_steps: y.min(256 / p),
            max_pixel_shift: s,
            nullify_radius: nullify,
            reasonable_radius: reasonable,
            allowed_ber_per_seq: ber,
            image_width: w,
            image_height: h,
            constructor_framerate: 72.0,
        };
        Config::new(params, seqs).expect("generated configs are valid")
    }
}

/// Invariants of one computation.
fn check_invariants(res: &Results, visible: &[Point], config: &Config) {
    let hough: Vec<_> = res
        .tracks
        .iter()
        .filter(|t| t.source == Source::Hough)
        .collect();
    assert_eq!(res.tracks.len(), visible.len() + hough.len());
    assert!(hough.len() <= res.diag.expected_matches);
    for (t, p) in res.tracks.iter().zip(visible) {
        assert_eq!((t.source, t.x, t.y), (Source::Visible, p.x, p.y));
        // The origin itself is accepted at age 0 and never culled.
        assert_eq!(t.signal.len(), res.diag.acc_size);
        assert!(t.signal.bit(t.signal.len() - 1));
        assert!(t.yaw.is_some() && !t.all_culled);
    }
    for t in &hough {
        assert!(t.peak_value.unwrap() >= config.hough_thresh());
        assert!(t.signal.is_empty() || t.signal.len() == res.diag.acc_size);
        assert_eq!(t.yaw.is_none(), t.signal.is_empty() || t.all_culled);
    }
    for t in &res.tracks {
        assert!(usize::from(t.index) < config.cells());
        assert!(t.id.is_none_or(|i| i < config.sequences().len()));
    }
}

/// Both production paths against the reference: with flattening statistics (the full row
/// engine) and without (the lazy path, which computes no statistics).
fn run_both(config: &Config, steps: &[Step]) {
    run_both_with(config, steps, true);
    run_both_with(config, steps, false);
}

fn run_both_with(config: &Config, steps: &[Step], flat_stats: bool) {
    let mut fast = Tracker::new(config.clone());
    fast.set_flat_stats(flat_stats);
    let mut reference = ReferenceEngine::new(config.clone());
    for (k, step) in steps.iter().enumerate() {
        match step {
            Step::Gap(n) => {
                fast.insert_empty_frames(*n);
                reference.insert_empty_frames(*n);
            }
            Step::Frame(pts) => {
                fast.insert_frame(pts).unwrap();
                reference.insert_frame(pts).unwrap();
                let a = fast.compute().clone();
                let mut b = reference.compute().clone();
                if !flat_stats {
                    b.diag.flat = None;
                }
                assert_eq!(a, b, "step {k}, flat stats {flat_stats}");
                check_invariants(&a, pts, config);
            }
        }
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 48, ..ProptestConfig::default() })]

    #[test]
    fn engines_agree_on_random_small_scenes(config in small_config(), seed in any::<u64>(), frames in 1usize..40) {
        let p = *config.params();
        let steps = stream(seed, p.image_width, p.image_height, p.max_pixel_shift, frames);
        run_both(&config, &steps);
    }

    #[test]
    fn fast_engine_is_deterministic(config in small_config(), seed in any::<u64>()) {
        let p = *config.params();
        let steps = stream(seed, p.image_width, p.image_height, p.max_pixel_shift, 25);
        let results = || {
            let mut t = Tracker::new(config.clone());
            steps.iter().filter_map(|s| match s {
                Step::Gap(n) => { t.insert_empty_frames(*n); None }
                Step::Frame(pts) => { t.insert_frame(pts).unwrap(); Some(t.compute().clone()) }
            }).collect::<Vec<_>>()
        };
        prop_assert_eq!(results(), results());
    }
}

proptest! {
    // Full-size FPGA configuration: few cases, the reference engine costs ~50 ms per frame.
    #![proptest_config(ProptestConfig { cases: 3, ..ProptestConfig::default() })]

    #[test]
    fn engines_agree_on_full_size_fpga_scenes(seed in any::<u64>()) {
        let seqs = (0..4).map(|i| (0..14).map(|j| (i * 7 + j * 3) % 5 < 2).collect()).collect();
        let config = Config::new(Params::default(), seqs).unwrap();
        run_both(&config, &stream(seed, 752, 480, 4, 22));
    }
}

#[test]
fn empty_accumulator_gives_no_tracks() {
    let config = Config::new(Params::default(), vec![vec![true; 14]]).unwrap();
    let mut t = Tracker::new(config.clone());
    assert!(t.compute().tracks.is_empty());
    let mut r = ReferenceEngine::new(config);
    assert!(r.compute().tracks.is_empty());
}

#[test]
fn points_outside_the_image_are_rejected() {
    let config = Config::new(Params::default(), vec![vec![true; 14]]).unwrap();
    let mut t = Tracker::new(config);
    for p in [Point::new(-1, 0), Point::new(0, 480), Point::new(752, 3)] {
        assert!(t.insert_frame(&[Point::new(1, 1), p]).is_err());
    }
    assert_eq!(t.accumulator_size(), 0);
    let many = vec![Point::new(1, 1); ht4d::MAX_FRAME_POINTS + 1];
    assert!(t.insert_frame(&many).is_err());
}

#[test]
fn quirk_stale_index_at_untouched_origin() {
    // A marker moving right writes index cells along its path. After 14 empty frames nothing
    // votes any more; a new point on that path is an untouched origin and reads the stale cell.
    let config = Config::new(Params::default(), vec![vec![true; 14]]).unwrap();
    let mut t = Tracker::new(config.clone());
    t.set_flat_stats(true);
    let mut r = ReferenceEngine::new(config);
    let mut feed = |pts: &[Point]| {
        t.insert_frame(pts).unwrap();
        r.insert_frame(pts).unwrap();
        let a = t.compute().clone();
        assert_eq!(&a, r.compute());
        a
    };
    for k in 0..14 {
        feed(&[Point::new(100 + 2 * k, 200)]);
    }
    for _ in 0..13 {
        feed(&[]);
    }
    let a = feed(&[Point::new(100 + 2 * 12, 200)]);
    assert_eq!(
        a.diag.flat.unwrap().touched,
        0,
        "nothing votes in this computation"
    );
    assert_ne!(
        a.tracks[0].index, 0,
        "the stale cell of the marker's motion, not the initial 0"
    );
    // A pixel never touched still reads 0.
    let b = feed(&[Point::new(600, 50)]);
    assert_eq!(b.tracks[0].index, 0);
}

#[test]
fn more_voters_than_the_lazy_bound_takes_fall_back_to_the_row_engine_exactly() {
    // 25 points per frame × 13 voting ages = 325 voters: more than the bound's byte
    // counters hold, so the production engine votes row by row for these computations.
    let params = Params {
        image_width: 160,
        image_height: 120,
        ..Params::default()
    };
    let config = Config::new(params, vec![vec![true; 14], vec![false; 14]]).unwrap();
    let mut rng = Rng(7);
    let steps: Vec<Step> = (0..20)
        .map(|k| {
            Step::Frame(
                (0..25)
                    .map(|i| {
                        let x = 20 + (i % 5) * 25 + k + rng.below(3) as i32;
                        let y = 15 + (i / 5) * 20 + rng.below(3) as i32;
                        Point::new(x.min(159), y.min(119))
                    })
                    .collect(),
            )
        })
        .collect();
    run_both(&config, &steps);
}
