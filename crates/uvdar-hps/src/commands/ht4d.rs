// SPDX-License-Identifier: MIT OR Apache-2.0
//! `uvdar-hps ht4d`: replay a point stream through the HT4D tracker, or benchmark its engines.
//!
//! Input formats are those of the shared vectors (`config.json`, `sequences.txt`,
//! `stream.jsonl`); `replay` prints one line per input line in the schema of `expected.jsonl`,
//! doubles formatted like the reference (`%.17g`) so they round-trip exactly.

use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};
use std::time::Instant;

use ht4d::{
    parse_sequences, seconds_to_ns, Config, Engine, Params, Point, ReferenceEngine, Results,
    SequenceFormat, TimingFeeder, Tracker,
};
use serde::Deserialize;

use crate::error::{CliError, CliResult};

mod format;
use format::{format_g17, format_line};

/// Arguments of `uvdar-hps ht4d`.
#[derive(Debug, clap::Args)]
pub struct Ht4dArgs {
    /// What to do.
    #[command(subcommand)]
    pub command: Ht4dCommand,
}

/// `ht4d` subcommands.
#[derive(Debug, clap::Subcommand)]
pub enum Ht4dCommand {
    /// Replay STREAM.jsonl and print one JSON result line per input line (expected.jsonl schema).
    Replay(ReplayArgs),
    /// Time each result computation of an engine and check its outputs against the reference.
    Bench(BenchArgs),
}

/// Inputs shared by both subcommands.
#[derive(Debug, clap::Args)]
pub struct InputArgs {
    /// Tracker configuration (vectors' config.json format).
    #[arg(long, value_name = "CONFIG.json")]
    pub config: PathBuf,
    /// Blink sequence file (upstream format).
    #[arg(long, value_name = "SEQ.txt")]
    pub sequences: PathBuf,
    /// Point stream: one `{"t": seconds, "points": [[x, y], ...]}` per line.
    #[arg(value_name = "STREAM.jsonl")]
    pub stream: PathBuf,
    /// Only use the first N lines of the stream.
    #[arg(long, value_name = "N")]
    pub frames: Option<usize>,
    /// Most points one line may hold (1–4096); a line with more is refused as bad data. The
    /// default is the daemon's `detection.max_markers` default, which bounds its work per frame
    /// the same way.
    #[arg(long, value_name = "N", default_value_t = 30,
          value_parser = clap::value_parser!(u16).range(1..=4096))]
    pub max_points: u16,
}

/// Which engine to run.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum EngineKind {
    /// The production engine (`ht4d::Tracker`).
    Fast,
    /// The dense reference engine (`ht4d::ReferenceEngine`), slow.
    Reference,
}

/// Arguments of `uvdar-hps ht4d replay`.
#[derive(Debug, clap::Args)]
pub struct ReplayArgs {
    /// Input files.
    #[command(flatten)]
    pub input: InputArgs,
    /// Engine to replay with (outputs are identical).
    #[arg(long, value_enum, default_value = "fast")]
    pub engine: EngineKind,
}

/// Arguments of `uvdar-hps ht4d bench`.
#[derive(Debug, clap::Args)]
pub struct BenchArgs {
    /// Input files.
    #[command(flatten)]
    pub input: InputArgs,
    /// Engine to time; the other one runs alongside (untimed) to check the outputs.
    #[arg(long, value_enum)]
    pub engine: EngineKind,
    /// End with one JSON object: engine, median_ms, p99_ms, peak_bytes, exact.
    #[arg(long)]
    pub json: bool,
}

/// Run the subcommand.
pub fn run(args: Ht4dArgs) -> CliResult {
    match args.command {
        Ht4dCommand::Replay(a) => replay(&a),
        Ht4dCommand::Bench(a) => bench(&a),
    }
}

/// `config.json` of the vectors; missing keys take the FPGA launch file's values.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields, default)]
struct RawConfig {
    accumulator_length: usize,
    pitch_steps: usize,
    yaw_steps: usize,
    max_pixel_shift: u32,
    nullify_radius: u32,
    reasonable_radius: u32,
    #[serde(rename = "allowed_BER_per_seq")]
    allowed_ber_per_seq: u32,
    manchester_code: bool,
    image_width: u32,
    image_height: u32,
    constructor_framerate: f64,
    emulate_timing: bool,
}

impl Default for RawConfig {
    fn default() -> Self {
        let p = Params::default();
        Self {
            accumulator_length: p.accumulator_length,
            pitch_steps: p.pitch_steps,
            yaw_steps: p.yaw_steps,
            max_pixel_shift: p.max_pixel_shift,
            nullify_radius: p.nullify_radius,
            reasonable_radius: p.reasonable_radius,
            allowed_ber_per_seq: p.allowed_ber_per_seq,
            manchester_code: false,
            image_width: p.image_width,
            image_height: p.image_height,
            constructor_framerate: p.constructor_framerate,
            emulate_timing: true,
        }
    }
}

/// One stream line.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawFrame {
    t: f64,
    points: Vec<[f64; 2]>,
}

/// A parsed stream line: time in seconds and nanoseconds, integer points.
#[derive(Debug, Clone, PartialEq)]
pub struct Frame {
    /// The line's time (s).
    pub t: f64,
    /// The same in ns.
    pub ns: i64,
    /// The points, rounded as OpenCV rounds them.
    pub points: Vec<Point>,
}

/// Everything loaded from the three input files.
struct Inputs {
    config: Config,
    emulate_timing: bool,
    frames: Vec<Frame>,
    stream: PathBuf,
}

fn read(path: &Path) -> Result<String, CliError> {
    std::fs::read_to_string(path).map_err(|e| {
        CliError::failure(format!(
            "{}: cannot read: {e}",
            path.display(),
            e = crate::error::chain(&e)
        ))
    })
}

fn load(a: &InputArgs) -> Result<Inputs, CliError> {
    let cfg_name = a.config.display();
    let raw: RawConfig = serde_json::from_str(&read(&a.config)?).map_err(|e| {
        CliError::bad_data(format!(
            "{cfg_name}:{}: {e}",
            e.line(),
            e = crate::error::chain(&e)
        ))
    })?;
    let format = SequenceFormat {
        manchester: raw.manchester_code,
        strict: false,
    };
    let sequences = parse_sequences(&read(&a.sequences)?, format).map_err(|e| {
        CliError::bad_data(format!(
            "{}: {e}",
            a.sequences.display(),
            e = crate::error::chain(&e)
        ))
    })?;
    let params = Params {
        accumulator_length: raw.accumulator_length,
        pitch_steps: raw.pitch_steps,
        yaw_steps: raw.yaw_steps,
        max_pixel_shift: raw.max_pixel_shift,
        nullify_radius: raw.nullify_radius,
        reasonable_radius: raw.reasonable_radius,
        allowed_ber_per_seq: raw.allowed_ber_per_seq,
        image_width: raw.image_width,
        image_height: raw.image_height,
        constructor_framerate: raw.constructor_framerate,
    };
    let config = Config::new(params, sequences)
        .map_err(|e| CliError::bad_data(format!("{cfg_name}: {e}", e = crate::error::chain(&e))))?;
    let text = read(&a.stream)?;
    let limit = a.frames.unwrap_or(usize::MAX);
    let frames = parse_stream(&text, limit, usize::from(a.max_points))
        .map_err(|(i, m)| bad_line(&a.stream, i + 1, &m))?;
    Ok(Inputs {
        config,
        emulate_timing: raw.emulate_timing,
        frames,
        stream: a.stream.clone(),
    })
}

fn bad_line(path: &Path, line: usize, msg: &str) -> CliError {
    CliError::bad_data(format!("{}:{line}: {msg}", path.display()))
}

/// The parser of `ht4d replay`'s stream (one `{"t": seconds, "points": [[x, y], …]}` per line):
/// the first `lines` lines, each parsed, times strictly increasing, at most `max_points`
/// points a line. On error: the 0-based line index and why.
pub fn parse_stream(
    text: &str,
    lines: usize,
    max_points: usize,
) -> Result<Vec<Frame>, (usize, String)> {
    let frames: Vec<Frame> = text
        .lines()
        .take(lines)
        .enumerate()
        .map(|(i, l)| parse_frame(l).map_err(|m| (i, m)))
        .collect::<Result<_, _>>()?;
    check_frames(&frames, max_points)?;
    Ok(frames)
}

fn parse_frame(line: &str) -> Result<Frame, String> {
    let raw: RawFrame = serde_json::from_str(line).map_err(|e| crate::error::chain(&e))?;
    let ns = seconds_to_ns(raw.t).ok_or_else(|| format!("time {} is out of range", raw.t))?;
    let points = raw
        .points
        .iter()
        .map(|&[x, y]| {
            // OpenCV converts the detector's doubles with round-half-to-even.
            let (rx, ry) = (x.round_ties_even(), y.round_ties_even());
            let fits = |v: f64| v.is_finite() && v.abs() <= f64::from(i32::MAX);
            if fits(rx) && fits(ry) {
                // Integral and within i32 (checked just above).
                #[allow(clippy::cast_possible_truncation)]
                let point = Point::new(rx as i32, ry as i32);
                Ok(point)
            } else {
                Err(format!("point [{x}, {y}] is out of range"))
            }
        })
        .collect::<Result<_, _>>()?;
    Ok(Frame {
        t: raw.t,
        ns,
        points,
    })
}

/// Times must increase strictly from line to line (the tracker's timing logic assumes it), and
/// no line may hold more than `max_points` points. On error: the 0-based line index and why.
fn check_frames(frames: &[Frame], max_points: usize) -> Result<(), (usize, String)> {
    for (i, f) in frames.iter().enumerate() {
        if f.points.len() > max_points {
            return Err((
                i,
                format!(
                    "{} points, more than --max-points {max_points}",
                    f.points.len()
                ),
            ));
        }
        if let Some(prev) = i.checked_sub(1).and_then(|p| frames.get(p)) {
            if f.ns <= prev.ns {
                let what = if f.ns == prev.ns {
                    "repeats"
                } else {
                    "goes back from"
                };
                return Err((
                    i,
                    format!("time {} {what} the previous line's {}", f.t, prev.t),
                ));
            }
        }
    }
    Ok(())
}

/// Feed one frame (gap logic first) and return the number of empty frames inserted.
fn feed<E: Engine>(
    engine: &mut E,
    feeder: &mut TimingFeeder,
    inputs: &Inputs,
    k: usize,
) -> Result<u64, CliError> {
    let f = &inputs.frames[k];
    let gaps = if inputs.emulate_timing {
        feeder.on_message(f.ns)
    } else {
        0
    };
    engine.insert_empty_frames(gaps);
    engine
        .insert_frame(&f.points)
        .map_err(|e| bad_line(&inputs.stream, k + 1, &crate::error::chain(&e)))?;
    Ok(gaps)
}

fn replay(a: &ReplayArgs) -> CliResult {
    let inputs = load(&a.input)?;
    match a.engine {
        EngineKind::Fast => {
            let mut t = Tracker::new(inputs.config.clone());
            t.set_flat_stats(true);
            replay_with(&mut t, &inputs)
        }
        EngineKind::Reference => {
            replay_with(&mut ReferenceEngine::new(inputs.config.clone()), &inputs)
        }
    }
}

fn replay_with<E: Engine>(engine: &mut E, inputs: &Inputs) -> CliResult {
    let mut out = BufWriter::new(std::io::stdout().lock());
    let mut feeder = TimingFeeder::new();
    let mut line = String::new();
    for k in 0..inputs.frames.len() {
        let gaps = feed(engine, &mut feeder, inputs, k)?;
        line.clear();
        format_line(&mut line, k, inputs.frames[k].t, gaps, engine.compute());
        if let Err(e) = writeln!(out, "{line}") {
            return quiet_pipe(e);
        }
    }
    out.flush().or_else(quiet_pipe)
}

/// A closed stdout (e.g. `| head`) ends the command quietly.
fn quiet_pipe(e: std::io::Error) -> CliResult {
    if e.kind() == std::io::ErrorKind::BrokenPipe {
        Ok(())
    } else {
        Err(CliError::failure(format!(
            "stdout: {e}",
            e = crate::error::chain(&e)
        )))
    }
}

/// Results compared by `bench`: everything except the optional flattening statistics.
fn same(a: &Results, b: &Results) -> bool {
    a.tracks == b.tracks
        && a.diag.acc_size == b.diag.acc_size
        && a.diag.expected_matches == b.diag.expected_matches
}

fn bench(a: &BenchArgs) -> CliResult {
    let inputs = load(&a.input)?;
    let cfg = inputs.config.clone();
    match a.engine {
        EngineKind::Fast => bench_with(
            a,
            &inputs,
            Tracker::new(cfg.clone()),
            ReferenceEngine::new(cfg),
        ),
        EngineKind::Reference => bench_with(
            a,
            &inputs,
            ReferenceEngine::new(cfg.clone()),
            Tracker::new(cfg),
        ),
    }
}

fn bench_with<E: Engine, O: Engine>(
    a: &BenchArgs,
    inputs: &Inputs,
    mut timed: E,
    mut other: O,
) -> CliResult {
    let (mut f1, mut f2) = (TimingFeeder::new(), TimingFeeder::new());
    let mut times = Vec::with_capacity(inputs.frames.len());
    let (mut peak, mut exact, mut first_diff) = (timed.state_bytes(), true, None);
    for k in 0..inputs.frames.len() {
        feed(&mut timed, &mut f1, inputs, k)?;
        feed(&mut other, &mut f2, inputs, k)?;
        let start = Instant::now();
        let r = timed.compute();
        times.push(start.elapsed().as_secs_f64() * 1e3);
        if !same(r, other.compute()) {
            exact = false;
            first_diff.get_or_insert(k + 1);
        }
        peak = peak.max(timed.state_bytes());
    }
    let name = match a.engine {
        EngineKind::Fast => "fast",
        EngineKind::Reference => "reference",
    };
    times.sort_by(f64::total_cmp);
    let (median, p99) = (percentile(&times, 0.5), percentile(&times, 0.99));
    println!(
        "engine {name}: {} computations, median {median:.3} ms, p99 {p99:.3} ms, \
         peak state {peak} bytes ({:.2} MiB, engine accounting), identical to the other engine: {}",
        times.len(),
        peak as f64 / 1_048_576.0,
        if exact { "yes" } else { "no" }
    );
    if a.json {
        println!(
            r#"{{"engine":"{name}","median_ms":{},"p99_ms":{},"peak_bytes":{peak},"exact":{exact}}}"#,
            format_g17(median),
            format_g17(p99)
        );
    }
    match first_diff {
        Some(line) => Err(CliError::check_failed(format!(
            "{}:{line}: outputs of the two engines differ",
            inputs.stream.display()
        ))),
        None => Ok(()),
    }
}

/// Nearest-rank percentile of sorted values (0 for none).
fn percentile(sorted: &[f64], q: f64) -> f64 {
    crate::stats::nearest_rank(sorted, q).unwrap_or(0.0)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn percentiles_are_nearest_rank() {
        let v: Vec<f64> = (1..=100).map(f64::from).collect();
        assert_eq!(percentile(&v, 0.5), 50.0);
        assert_eq!(percentile(&v, 0.99), 99.0);
        assert_eq!(percentile(&[3.0], 0.99), 3.0);
        assert_eq!(percentile(&[], 0.5), 0.0);
    }

    #[test]
    fn frame_lines_are_checked() {
        assert!(parse_frame(r#"{"t": 1.0, "points": [[1, 2]]}"#).is_ok());
        assert!(parse_frame(r#"{"t": 1.0, "points": [[1.5, 2.5]]}"#)
            .is_ok_and(|f| f.points[0] == Point::new(2, 2)));
        assert!(parse_frame(r#"{"t": 1.0}"#).is_err());
        assert!(parse_frame(r#"{"t": 1.0, "points": [[1]]}"#).is_err());
        assert!(parse_frame(r#"{"t": 1e300, "points": []}"#).is_err());
        assert!(parse_frame(r#"{"t": 1.0, "points": [[1e12, 0]]}"#).is_err());
    }

    #[test]
    fn times_must_increase_and_points_are_bounded() {
        let f = |l: &str| parse_frame(l).unwrap();
        let ok = [
            f(r#"{"t": 1.0, "points": [[1, 2]]}"#),
            f(r#"{"t": 1.1, "points": []}"#),
        ];
        assert!(check_frames(&ok, 30).is_ok());
        let rep = [
            f(r#"{"t": 1.0, "points": []}"#),
            f(r#"{"t": 1.0, "points": []}"#),
        ];
        let (i, m) = check_frames(&rep, 30).unwrap_err();
        assert!(i == 1 && m.contains("repeats"), "{m}");
        let back = [
            f(r#"{"t": 2.0, "points": []}"#),
            f(r#"{"t": 1.0, "points": []}"#),
        ];
        assert!(check_frames(&back, 30).unwrap_err().1.contains("goes back"));
        let many = [f(r#"{"t": 1.0, "points": [[1, 2], [3, 4]]}"#)];
        let (i, m) = check_frames(&many, 1).unwrap_err();
        assert!(i == 0 && m.contains("--max-points 1"), "{m}");
    }
}
