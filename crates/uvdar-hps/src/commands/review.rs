// SPDX-License-Identifier: MIT OR Apache-2.0
//! `uvdar-hps review info|export|sheet|rerun|recover`: offline tools for MCAP recordings.
//!
//! The logic lives in `uvdar-record`; this module parses arguments, reports progress and maps
//! errors to exit codes (bad or foreign files: 3).

use std::fs::File;
use std::io::BufWriter;
use std::path::{Path, PathBuf};

use clap::{Args, Subcommand};
use indicatif::{ProgressBar, ProgressStyle};
use uvdar_record::info::Info;
use uvdar_record::read::{Event, ReadError, Recording};
use uvdar_record::recover::recover;
use uvdar_record::render::{annotate, half, sheet};
use uvdar_record::rerun::{rerun, RerunConfig, RerunError};
use uvdar_record::Topic;

use crate::error::{CliError, CliResult};

/// Arguments of `uvdar-hps review`.
#[derive(Debug, Args)]
pub struct ReviewArgs {
    /// What to do.
    #[command(subcommand)]
    pub command: ReviewCommand,
}

/// `review` subcommands.
#[derive(Debug, Subcommand)]
pub enum ReviewCommand {
    /// Duration, channels, message counts, drops, ids seen and track length per id.
    Info {
        /// The recording.
        file: PathBuf,
        /// Print JSON instead of text.
        #[arg(long)]
        json: bool,
    },
    /// Write annotated frames (markers, sun points, blinker ids) as PNG files.
    Export {
        /// The recording.
        file: PathBuf,
        /// Output directory (created if missing).
        #[arg(long, value_name = "DIR")]
        png: PathBuf,
        /// Export every Nth recorded image.
        #[arg(long, default_value_t = 1, value_parser = clap::value_parser!(u64).range(1..))]
        every: u64,
    },
    /// A contact sheet: evenly spaced annotated frames, half size, in a grid.
    Sheet {
        /// The recording.
        file: PathBuf,
        /// Output PNG.
        out: PathBuf,
        /// Number of frames on the sheet.
        #[arg(long, default_value_t = 24, value_parser = clap::value_parser!(u32).range(1..=400))]
        count: u32,
        /// Columns of the grid.
        #[arg(long, default_value_t = 4, value_parser = clap::value_parser!(u32).range(1..=40))]
        columns: u32,
    },
    /// Run HT4D again over the recorded detections with other parameters.
    Rerun {
        /// The recording.
        file: PathBuf,
        /// TOML with a [tracker] table (the daemon's uvdar.toml works; `sequence_file` is
        /// relative to this file).
        #[arg(long, value_name = "C")]
        config: PathBuf,
        /// Output recording.
        out: PathBuf,
    },
    /// Salvage every complete chunk of a recording cut short (crash, power cut, full disk).
    Recover {
        /// The damaged recording.
        broken: PathBuf,
        /// Where the repaired copy goes.
        fixed: PathBuf,
    },
}

fn read_error(e: ReadError) -> CliError {
    match e {
        ReadError::Io { .. } => CliError::failure(crate::error::chain(&e)),
        other => CliError::bad_data(other.to_string()),
    }
}

fn open(path: &Path) -> Result<Recording, CliError> {
    Recording::open(path).map_err(read_error)
}

fn create(path: &Path) -> Result<BufWriter<File>, CliError> {
    File::create(path).map(BufWriter::new).map_err(|e| {
        CliError::failure(format!(
            "cannot create {}: {e}",
            path.display(),
            e = crate::error::chain(&e)
        ))
    })
}

fn count_images(rec: &Recording) -> Result<u64, CliError> {
    let mut n = 0;
    rec.scan(|ev| {
        n += u64::from(matches!(
            ev,
            Event::Message {
                topic: Topic::Image,
                ..
            }
        ));
        Ok(())
    })
    .map_err(read_error)?;
    Ok(n)
}

fn bar(total: u64) -> ProgressBar {
    let pb = ProgressBar::new(total);
    if let Ok(style) = ProgressStyle::with_template("{bar:40} {pos}/{len} frames {eta}") {
        pb.set_style(style);
    }
    pb
}

/// Run the subcommand.
pub fn run(args: ReviewArgs) -> CliResult {
    match args.command {
        ReviewCommand::Info { file, json } => info(&file, json),
        ReviewCommand::Export { file, png, every } => export(&file, &png, every),
        ReviewCommand::Sheet {
            file,
            out,
            count,
            columns,
        } => contact_sheet(&file, &out, count, columns),
        ReviewCommand::Rerun { file, config, out } => rerun_cmd(&file, &config, &out),
        ReviewCommand::Recover { broken, fixed } => recover_cmd(&broken, &fixed),
    }
}

fn info(file: &Path, json: bool) -> CliResult {
    let info = Info::of(&open(file)?).map_err(read_error)?;
    if json {
        let text = serde_json::to_string_pretty(&info).map_err(|e| {
            CliError::failure(format!(
                "cannot encode json: {e}",
                e = crate::error::chain(&e)
            ))
        })?;
        println!("{text}");
    } else {
        print!("{}", info.to_text(&file.display().to_string()));
    }
    Ok(())
}

fn export(file: &Path, dir: &Path, every: u64) -> CliResult {
    let rec = open(file)?;
    let total = count_images(&rec)?;
    std::fs::create_dir_all(dir).map_err(|e| {
        CliError::failure(format!(
            "cannot create {}: {e}",
            dir.display(),
            e = crate::error::chain(&e)
        ))
    })?;
    let pb = bar(total.div_ceil(every));
    let (mut seen, mut written) = (0u64, 0u64);
    let mut failure: Option<CliError> = None;
    rec.frames(|frame| {
        if frame.image.is_none() || failure.is_some() {
            return Ok(());
        }
        seen += 1;
        if (seen - 1) % every != 0 {
            return Ok(());
        }
        match annotate(&frame) {
            Ok(Some(img)) => {
                let n = frame.number().unwrap_or(seen - 1);
                let path = dir.join(format!("frame_{n:06}.png"));
                if let Err(e) = img.save(&path) {
                    failure = Some(CliError::failure(format!(
                        "cannot write {}: {e}",
                        path.display(),
                        e = crate::error::chain(&e)
                    )));
                }
                written += 1;
                pb.inc(1);
            }
            Ok(None) => {}
            Err(e) => failure = Some(bad_frame(file, &e)),
        }
        Ok(())
    })
    .map_err(read_error)?;
    pb.finish_and_clear();
    if let Some(e) = failure {
        return Err(e);
    }
    println!("exported {written} of {total} images to {}", dir.display());
    Ok(())
}

fn contact_sheet(file: &Path, out: &Path, count: u32, columns: u32) -> CliResult {
    let rec = open(file)?;
    let total = count_images(&rec)?;
    if total == 0 {
        return Err(CliError::bad_data(format!(
            "{} has no images",
            file.display()
        )));
    }
    let count = u64::from(count).min(total);
    // Evenly spaced image indices, first and last included.
    let picks: Vec<u64> = (0..count)
        .map(|k| {
            if count == 1 {
                0
            } else {
                k * (total - 1) / (count - 1)
            }
        })
        .collect();
    let mut thumbs = Vec::new();
    let mut index = 0u64;
    let mut failure = None;
    rec.frames(|frame| {
        if frame.image.is_none() {
            return Ok(());
        }
        if picks.binary_search(&index).is_ok() {
            match annotate(&frame) {
                Ok(Some(img)) => thumbs.push(half(&img)),
                Ok(None) => {}
                Err(e) => failure = Some(bad_frame(file, &e)),
            }
        }
        index += 1;
        Ok(())
    })
    .map_err(read_error)?;
    if let Some(e) = failure {
        return Err(e);
    }
    let first = thumbs.first().map(|t| t.dimensions());
    thumbs.retain(|t| Some(t.dimensions()) == first);
    let Some(img) = sheet(&thumbs, columns) else {
        return Err(CliError::bad_data(format!(
            "{} has no drawable images",
            file.display()
        )));
    };
    img.save(out).map_err(|e| {
        CliError::failure(format!(
            "cannot write {}: {e}",
            out.display(),
            e = crate::error::chain(&e)
        ))
    })?;
    println!(
        "sheet of {} frames written to {}",
        thumbs.len(),
        out.display()
    );
    Ok(())
}

fn rerun_cmd(file: &Path, config: &Path, out: &Path) -> CliResult {
    let cfg = RerunConfig::load(config).map_err(|e| match e {
        RerunError::Io { .. } => CliError::failure(crate::error::chain(&e)),
        other => CliError::bad_data(other.to_string()),
    })?;
    let rec = open(file)?;
    let report = rerun(&rec, &cfg, create(out)?).map_err(|e| match e {
        RerunError::Read(r) => read_error(r),
        other => CliError::failure(other.to_string()),
    })?;
    println!(
        "rerun: {} frames, {} result computations, {} markers outside the image; wrote {}",
        report.frames,
        report.computations,
        report.points_outside,
        out.display()
    );
    Ok(())
}

fn recover_cmd(broken: &Path, fixed: &Path) -> CliResult {
    let bytes = std::fs::read(broken).map_err(|e| {
        CliError::failure(format!(
            "cannot read {}: {e}",
            broken.display(),
            e = crate::error::chain(&e)
        ))
    })?;
    let report = recover(broken, &bytes, create(fixed)?).map_err(read_error)?;
    println!(
        "recovered {} messages in {} chunks and {} metadata records into {}",
        report.messages,
        report.chunks,
        report.metadata,
        fixed.display()
    );
    if report.clean {
        println!("the input was complete");
    } else {
        let lost = report.total_bytes - report.good_bytes;
        let why = report.stopped_because.as_deref().unwrap_or("unknown");
        println!("dropped the last {lost} bytes: {why}");
    }
    Ok(())
}
/// A frame of `file` that cannot be drawn: bad data, named by the file.
fn bad_frame(file: &Path, e: &dyn std::error::Error) -> CliError {
    CliError::bad_data(format!("{}: {}", file.display(), crate::error::chain(e)))
}
