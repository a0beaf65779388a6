// SPDX-License-Identifier: MIT OR Apache-2.0
//! The production [`Engine`]: `ht4d::Tracker` fed through blink_processor's gap logic.

use ht4d::{Engine as _, Point, TimingFeeder, Track, Tracker};

use super::tracker::{Engine, EngineError};
use crate::config::TrackerConfig;

/// HT4D with its timing feeder.
pub struct Ht4dEngine {
    tracker: Tracker,
    feeder: TimingFeeder,
    points: Vec<Point>,
    sequences: usize,
}

impl std::fmt::Debug for Ht4dEngine {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Ht4dEngine").finish_non_exhaustive()
    }
}

impl Ht4dEngine {
    /// Build the tracker from the configuration and the sequence file's text.
    pub fn new(cfg: &TrackerConfig, sequences_text: &str) -> Result<Self, String> {
        let format = ht4d::SequenceFormat {
            manchester: cfg.manchester_code,
            strict: true,
        };
        let sequences = ht4d::parse_sequences(sequences_text, format)
            .map_err(|e| format!("sequences: {e}", e = crate::error::chain(&e)))?;
        Self::with_sequences(cfg, sequences)
    }

    /// Build the tracker from parsed sequences.
    pub fn with_sequences(cfg: &TrackerConfig, sequences: Vec<Vec<bool>>) -> Result<Self, String> {
        let params = cfg.ht4d_params()?;
        let count = sequences.len();
        let config = ht4d::Config::new(params, sequences)
            .map_err(|e| format!("tracker: {e}", e = crate::error::chain(&e)))?;
        Ok(Self {
            tracker: Tracker::new(config),
            feeder: TimingFeeder::new(),
            points: Vec::new(),
            sequences: count,
        })
    }

    /// Number of blink sequences it matches (ids are `0..sequences`).
    pub fn sequences(&self) -> usize {
        self.sequences
    }

    /// Bytes of tracker state.
    pub fn state_bytes(&self) -> usize {
        self.tracker.state_bytes()
    }
}

impl Engine for Ht4dEngine {
    fn step(
        &mut self,
        t_ns: u64,
        points: &[(i32, i32)],
        compute: bool,
    ) -> Result<Option<Vec<Track>>, EngineError> {
        let stamp = i64::try_from(t_ns).map_err(|_| EngineError::Time(t_ns))?;
        let gap = self.feeder.on_message(stamp);
        // A wild gap (clock jump) would insert millions of frames; M empty frames already
        // clear the accumulator, so more change nothing.
        let gap = gap.min(self.tracker.config().params().accumulator_length as u64);
        self.tracker.insert_empty_frames(gap);
        self.points.clear();
        self.points
            .extend(points.iter().map(|&(x, y)| Point::new(x, y)));
        self.tracker.insert_frame(&self.points)?;
        if !compute {
            return Ok(None);
        }
        Ok(Some(self.tracker.compute().tracks.clone()))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bad_sequences_and_parameters_are_reported() {
        let cfg = TrackerConfig::default();
        assert!(Ht4dEngine::new(&cfg, "")
            .unwrap_err()
            .starts_with("sequences:"));
        let mut bad = cfg.clone();
        bad.accumulator_length = 0;
        assert!(Ht4dEngine::new(&bad, "1,0,1\n").is_err());
    }

    #[test]
    fn a_steady_blinker_is_reported_with_its_position() {
        let cfg = TrackerConfig::default();
        let mut e = Ht4dEngine::new(&cfg, "1,1,0,1,0,0,0,1,1,1,0,0,1,0\n").unwrap();
        let seq = [1, 1, 0, 1, 0, 0, 0, 1, 1, 1, 0, 0, 1, 0];
        let mut last = None;
        for f in 0..60u64 {
            let on = seq[(f % 14) as usize] == 1;
            let pts: Vec<(i32, i32)> = if on { vec![(200, 100)] } else { vec![] };
            last = e
                .step(1_000_000_000_000 + f * 16_666_667, &pts, true)
                .unwrap();
        }
        let b = last.unwrap();
        assert!(
            b.iter()
                .any(|b| (b.x - 200).abs() <= 1 && (b.y - 100).abs() <= 1),
            "{b:?}"
        );
    }
}
