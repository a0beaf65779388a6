// SPDX-License-Identifier: MIT OR Apache-2.0
//! Serves synthetic frames (tests/common/synth.rs) at 60 FPS on a live server, for the node and
//! Python client tests (tests/live) and for the figures of docs/live-view.md.
//!
//! `live_synth [--bind ADDR] [--seconds S] [--max-clients N] [--image-hz HZ] [--queue-kib K]
//! [--timeout-ms MS]` prints `listening ADDR`, then `status JSON` once a second, then `final
//! JSON` and the figures: bytes/s per client and the server's CPU per frame (all its threads,
//! plus the caller's time in `offer`).

use std::time::{Duration, Instant};

use nix::sys::resource::{getrusage, UsageWho};
use uvdar_live::{LiveConfig, LiveServer};
use uvdar_record::{channel_defs, FRAME_TOPICS};

#[path = "../tests/common/synth.rs"]
mod synth;

fn cpu_us(who: UsageWho) -> f64 {
    getrusage(who).map_or(0.0, |u| {
        let t = |tv: nix::sys::time::TimeVal| tv.tv_sec() as f64 * 1e6 + tv.tv_usec() as f64;
        t(u.user_time()) + t(u.system_time())
    })
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut config = LiveConfig {
        enabled: true,
        bind: "127.0.0.1:0".parse()?,
        ..LiveConfig::default()
    };
    let mut seconds = 10.0f64;
    let mut args = std::env::args().skip(1);
    while let Some(a) = args.next() {
        let v = args.next().ok_or_else(|| format!("{a} needs a value"))?;
        match a.as_str() {
            "--bind" => config.bind = v.parse()?,
            "--seconds" => seconds = v.parse()?,
            "--max-clients" => config.max_clients = v.parse()?,
            "--image-hz" => config.image_hz = v.parse()?,
            "--queue-kib" => config.queue_kib = v.parse()?,
            "--timeout-ms" => config.client_timeout_ms = v.parse()?,
            _ => return Err(format!("unknown option {a}").into()),
        }
    }
    let server = LiveServer::spawn(config, channel_defs(&FRAME_TOPICS))?;
    println!("listening {}", server.local_addr());
    let template = synth::template();
    let start = Instant::now();
    let (cpu0, main0) = (
        cpu_us(UsageWho::RUSAGE_SELF),
        cpu_us(UsageWho::RUSAGE_THREAD),
    );
    let mut offer_ns = 0u128;
    let mut n = 0u64;
    let mut next_status = 1.0;
    let end = Duration::from_secs_f64(seconds);
    while start.elapsed() < end {
        let due = start + Duration::from_nanos(n * synth::FRAME_NS);
        if let Some(wait) = due.checked_duration_since(Instant::now()) {
            std::thread::sleep(wait);
        }
        let rec = synth::frame(n, &template);
        let t = Instant::now();
        server.offer(&rec);
        offer_ns += t.elapsed().as_nanos();
        n += 1;
        if start.elapsed().as_secs_f64() >= next_status {
            next_status += 1.0;
            println!("status {}", serde_json::to_string(&server.status())?);
        }
    }
    let cpu = cpu_us(UsageWho::RUSAGE_SELF) - cpu0;
    let main = cpu_us(UsageWho::RUSAGE_THREAD) - main0;
    let status = server.status();
    let elapsed = start.elapsed().as_secs_f64();
    println!("final {}", serde_json::to_string(&status)?);
    for c in &status.clients {
        println!(
            "figure client {} ({}) {:.2} MB/s sent, {} messages, {} dropped",
            c.id,
            c.subprotocol,
            c.bytes_sent as f64 / c.connected_s.min(elapsed) / 1e6,
            c.sent,
            c.dropped
        );
    }
    let per_frame = (cpu - main) / n as f64 + offer_ns as f64 / n as f64 / 1e3;
    println!(
        "figure server CPU {per_frame:.1} us/frame over {n} frames with {} clients (encoder {:.1} us/frame){}",
        status.clients.len(),
        status.encode_us_mean,
        if cfg!(debug_assertions) {
            " [debug build]"
        } else {
            ""
        }
    );
    server.shutdown();
    Ok(())
}
