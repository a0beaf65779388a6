// SPDX-License-Identifier: MIT OR Apache-2.0
//! `uvdar-hps demo [--seconds N] [--out DIR]`: twin → daemon → HT4D → MCAP in one process, then
//! a summary with the blinker id recall and precision against the twin's ground truth.

use std::path::PathBuf;
use std::sync::{mpsc, Arc};
use std::time::{Duration, Instant};

use crate::config::Config;
use crate::daemon::frame::ProcessedFrame;
use crate::demo_score::Score;
use crate::error::{CliError, CliResult};
use crate::runner::{self, Setup, Target};
use crate::status::Status;

/// Frames before judging: the 14-frame accumulator fills, plus settling.
const WARMUP_FRAMES: u32 = 30;

/// Arguments of `uvdar-hps demo`.
#[derive(Debug, clap::Args)]
pub struct DemoArgs {
    /// Scene time to run, seconds (60 frames each).
    #[arg(long, default_value_t = 10.0)]
    pub seconds: f64,
    /// Directory for the recording.
    #[arg(long, value_name = "DIR", default_value = "uvdar-demo")]
    pub out: PathBuf,
    /// Scene seed.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Run as fast as the daemon keeps up instead of at 60 FPS real time.
    #[arg(long)]
    pub fast: bool,
    /// Exit with code 5 when the id recall is below this (0–1).
    #[arg(long)]
    pub min_recall: Option<f64>,
    /// The outputs that can be switched on from the command line.
    #[command(flatten)]
    pub outputs: super::common::OutputArgs,
}

/// Run the subcommand.
pub fn run(args: DemoArgs) -> CliResult {
    crate::logging::init_with("warn");
    if !(args.seconds > 0.0 && args.seconds <= 3600.0) {
        return Err(CliError::usage(format!(
            "--seconds {} is outside (0, 3600]",
            args.seconds
        )));
    }
    // (0, 3600] s checked above: at most 216 000 frames.
    #[allow(clippy::cast_possible_truncation, clippy::cast_sign_loss)]
    let frames = (args.seconds * 60.0).round() as u32;
    std::fs::create_dir_all(&args.out).map_err(|e| {
        CliError::failure(format!(
            "cannot create {}: {e}",
            args.out.display(),
            e = crate::error::chain(&e)
        ))
    })?;
    let sock_dir = tempfile::Builder::new()
        .prefix("uvdar-demo-")
        .tempdir()
        .map_err(|e| {
            CliError::failure(format!(
                "cannot create a socket directory: {e}",
                e = crate::error::chain(&e)
            ))
        })?;
    let socket = sock_dir.path().join("control.sock");
    let mut config = Config::default();
    config.recording.autostart = true;
    config.recording.directory = std::path::absolute(&args.out).unwrap_or(args.out.clone());
    args.outputs.apply(&mut config)?;
    let (tx, rx) = mpsc::channel::<Arc<ProcessedFrame>>();
    let setup = Setup {
        config,
        config_path: None,
        socket: socket.clone(),
        signals: true,
        observer: Some(tx),
    };
    let prepared = runner::prepare(
        setup,
        Target::Twin {
            seed: args.seed,
            fast: args.fast,
        },
    )?;
    let twin = prepared.twin.ok_or_else(|| CliError::failure("no twin"))?;
    let stop = prepared.daemon.stop_handle();
    let daemon = std::thread::Builder::new()
        .name("daemon".into())
        .spawn(move || prepared.daemon.run())
        .map_err(|e| {
            CliError::failure(format!(
                "cannot start the daemon thread: {e}",
                e = crate::error::chain(&e)
            ))
        })?;

    let started = Instant::now();
    let mut score = Score::default();
    let mut seen = 0u32;
    let judge = |p: Arc<ProcessedFrame>, score: &mut Score| {
        let Some(result) = &p.result else { return };
        if p.frame() < WARMUP_FRAMES {
            return;
        }
        if let Some(truth) = twin.truth(p.frame()) {
            score.add(&result.blinkers, &truth);
        }
    };
    let mut failure = None;
    while seen < frames && failure.is_none() {
        if args.fast {
            if let Err(e) = twin.handle.step(1) {
                failure = Some(format!("twin stopped: {e}", e = crate::error::chain(&e)));
                break;
            }
        }
        match rx.recv_timeout(Duration::from_secs(3)) {
            Ok(p) => {
                seen += 1;
                judge(p, &mut score);
            }
            Err(_) => failure = Some(format!("no processed frame for 3 s after {seen} frames")),
        }
    }
    let wall = started.elapsed();
    let status = crate::control::Client::connect(&socket, Duration::from_secs(5))
        .and_then(|mut c| c.call("status", serde_json::Value::Null))
        .ok()
        .and_then(|v| serde_json::from_value::<Status>(v).ok());
    stop.stop();
    let summary = daemon
        .join()
        .map_err(|_| CliError::failure("the daemon thread panicked"))?
        .map_err(|e| CliError::failure(crate::error::chain(&e)))?;
    while let Ok(p) = rx.try_recv() {
        judge(p, &mut score);
    }
    print_summary(
        &args,
        &twin,
        seen,
        wall,
        &score,
        status.as_ref(),
        &summary.recordings,
    );
    if let Some(f) = failure {
        return Err(CliError::failure(f));
    }
    if let Some(min) = args.min_recall {
        if score.recall() < min {
            return Err(CliError::check_failed(format!(
                "id recall {:.3} is below --min-recall {min}",
                score.recall()
            )));
        }
    }
    Ok(())
}

fn print_summary(
    args: &DemoArgs,
    twin: &crate::twin_env::TwinEnv,
    frames: u32,
    wall: Duration,
    score: &Score,
    status: Option<&Status>,
    files: &[PathBuf],
) {
    let secs = wall.as_secs_f64().max(1e-9);
    println!(
        "uvdar-hps demo: twin scene seed {}, {} LEDs, {} mode",
        args.seed,
        twin.emitters,
        if args.fast {
            "as-fast-as-possible"
        } else {
            "60 FPS real-time"
        }
    );
    println!(
        "frames:            {frames} in {secs:.1} s ({:.1} fps)",
        f64::from(frames) / secs
    );
    if let Some(s) = status {
        let ms = |v: Option<f64>| v.map_or_else(|| "-".to_owned(), |v| format!("{v:.2} ms"));
        println!(
            "daemon:            {} frames, {} dropped, {} missed interrupts, {:.1} markers/frame",
            s.frames, s.dropped_frames, s.missed_interrupts, s.markers_per_frame
        );
        let missed: Vec<String> = s
            .images_missed
            .iter()
            .map(|(cause, n)| format!("{cause} {n}"))
            .collect();
        println!(
            "images:            {} stored; not stored: {}",
            s.images_stored,
            missed.join(", ")
        );
        println!(
            "ht4d:              p50 {} p99 {}",
            ms(s.ht4d_p50_ms),
            ms(s.ht4d_p99_ms)
        );
        println!(
            "irq -> blinkers:   p50 {} p99 {}",
            ms(s.latency_p50_ms),
            ms(s.latency_p99_ms)
        );
    }
    println!(
        "blinker id recall:    {:.3} ({} of {} lit LEDs in {} judged frames)",
        score.recall(),
        score.found,
        score.lit,
        score.frames
    );
    println!(
        "blinker id precision: {:.3} ({} of {} blinkers with an id)",
        score.precision(),
        score.correct,
        score.claimed
    );
    let per: Vec<String> = score
        .per_id
        .iter()
        .map(|(id, (f, l))| {
            format!(
                "{id}:{:.2}",
                if *l == 0 { 1.0 } else { *f as f64 / *l as f64 }
            )
        })
        .collect();
    println!("recall per id:     {}", per.join(" "));
    for f in files {
        println!("recording:         {}", f.display());
    }
}
