// SPDX-License-Identifier: MIT OR Apache-2.0
//! Publishes synthetic UVDAR data through [`uvdar_ros::RosPublisher`], for the tests with a real
//! rosmaster (scripts/test.d/70-ros.sh) and for trying a flight computer's set-up without a board.
//!
//! `ros_synthetic MASTER_URI [SECONDS] [HZ]`: markers, sun points, blinkers and the frame rate at
//! HZ (default 60) for SECONDS (default 10; 0 = until stdin closes), and a 752×480 image at
//! `UVDAR_ROS_IMAGE_HZ` (default 0 = off). Every frame f has 3 markers at
//! `(100 + f % 500, 200 + i·10)`, i = 0..3, blinker ids `i` (value via `blinker_value` with 2
//! sequences, so id 3 would be -2), one sun point at `(f % 700, 5)`; stamps are the wall-clock time
//! of the frame. Each second it prints the status as one JSON line; at the end the mean offer
//! time per frame.

use std::io::Read;
use std::time::{Duration, Instant, SystemTime, UNIX_EPOCH};
use uvdar_ros::{blinker_value, RosConfig, RosPublisher};

fn wall_ns() -> u64 {
    SystemTime::now()
        .duration_since(UNIX_EPOCH)
        .map(|d| u64::try_from(d.as_nanos()).unwrap_or(u64::MAX))
        .unwrap_or(0)
}

/// CPU time of the calling thread (ns): the sink's own cost, without preemption.
fn thread_cpu_ns() -> u64 {
    nix::time::clock_gettime(nix::time::ClockId::CLOCK_THREAD_CPUTIME_ID).map_or(0, |t| {
        u64::try_from(t.tv_sec()).unwrap_or(0) * 1_000_000_000
            + u64::try_from(t.tv_nsec()).unwrap_or(0)
    })
}

fn percentiles(v: &mut [u64]) -> (u64, u64) {
    v.sort_unstable();
    let at = |p: usize| {
        v.get((v.len() * p / 100).min(v.len().saturating_sub(1)))
            .copied()
            .unwrap_or(0)
    };
    (at(50), at(99))
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().collect();
    let master = args
        .get(1)
        .ok_or("usage: ros_synthetic MASTER_URI [SECONDS] [HZ]")?;
    let seconds: f64 = args.get(2).map_or(Ok(10.0), |s| s.parse())?;
    let hz: f64 = args.get(3).map_or(Ok(60.0), |s| s.parse())?;
    let mut cfg = RosConfig::new(master, "uav1", 752, 480);
    cfg.image_hz = std::env::var("UVDAR_ROS_IMAGE_HZ")
        .ok()
        .map_or(Ok(0.0), |s| s.parse())?;
    let ros = RosPublisher::spawn(cfg)?;
    let stop = std::sync::Arc::new(std::sync::atomic::AtomicBool::new(false));
    if seconds == 0.0 {
        let stop = stop.clone();
        std::thread::spawn(move || {
            let mut sink = Vec::new();
            let _ = std::io::stdin().read_to_end(&mut sink);
            stop.store(true, std::sync::atomic::Ordering::SeqCst);
        });
    }
    let image = vec![7u8; 752 * 480];
    let t0 = Instant::now();
    let period = Duration::from_secs_f64(1.0 / hz);
    let mut next_status = t0;
    let mut frame: u64 = 0;
    let (mut points_cpu, mut image_cpu): (Vec<u64>, Vec<u64>) = (Vec::new(), Vec::new());
    loop {
        let now = Instant::now();
        if stop.load(std::sync::atomic::Ordering::SeqCst)
            || (seconds > 0.0 && now.duration_since(t0).as_secs_f64() >= seconds)
        {
            break;
        }
        let stamp = wall_ns();
        #[allow(clippy::cast_precision_loss)]
        let f = (frame % 500) as f64;
        let markers: Vec<(f64, f64)> = (0..3)
            .map(|i| (100.0 + f, 200.0 + f64::from(i) * 10.0))
            .collect();
        #[allow(clippy::cast_precision_loss)]
        let sun = [((frame % 700) as f64, 5.0)];
        let o0 = thread_cpu_ns();
        ros.offer_markers(stamp, &markers, &sun);
        let blinkers: Vec<(f64, f64, f64)> = markers
            .iter()
            .zip(0usize..)
            .map(|(&(x, y), id)| (x, y, blinker_value(Some(id), 2)))
            .collect();
        #[allow(clippy::cast_possible_truncation)]
        ros.offer_blinkers(stamp, &blinkers, hz as f32);
        points_cpu.push(thread_cpu_ns() - o0);
        let o1 = thread_cpu_ns();
        if ros.offer_image(stamp, &image, 752, 480) {
            image_cpu.push(thread_cpu_ns() - o1);
        }
        frame += 1;
        if now >= next_status {
            println!("{}", serde_json::to_string(&ros.status())?);
            next_status += Duration::from_secs(1);
        }
        let target = t0 + period.mul_f64(frame as f64);
        if let Some(d) = target.checked_duration_since(Instant::now()) {
            std::thread::sleep(d);
        }
    }
    let st = ros.status();
    println!("{}", serde_json::to_string(&st)?);
    let build = if cfg!(debug_assertions) {
        "debug"
    } else {
        "release"
    };
    let (p50, p99) = percentiles(&mut points_cpu);
    let (i50, i99) = percentiles(&mut image_cpu);
    eprintln!(
        "ros_synthetic: {frame} frames; ROS sink CPU per frame (markers + sun + blinkers + frame rate, thread CPU time): p50 {p50} ns, p99 {p99} ns; per image p50 {i50} ns, p99 {i99} ns ({} images; host, {build} build)",
        image_cpu.len()
    );
    let t = Instant::now();
    ros.shutdown();
    eprintln!(
        "ros_synthetic: shutdown took {} ms",
        t.elapsed().as_millis()
    );
    Ok(())
}
