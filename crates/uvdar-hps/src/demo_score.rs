// SPDX-License-Identifier: MIT OR Apache-2.0
//! Scoring the daemon's blinkers against the twin's ground truth (`demo`, tests).
//!
//! Per judged frame (results computed, accumulator full): a lit LED counts as found when a
//! blinker with its id lies within [`TOLERANCE_PX`] of it (recall); a blinker with an id counts
//! as correct when an LED with that id, lit or not, lies within the tolerance (precision —
//! the tracker reports LEDs that are off through their Hough peak).

use std::collections::BTreeMap;

use uvdar_record::EmitterRecord;

use ht4d::Track;

/// Position tolerance, px.
pub const TOLERANCE_PX: f64 = 3.0;

/// Accumulated score.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Score {
    /// Frames judged.
    pub frames: u64,
    /// Lit LEDs judged.
    pub lit: u64,
    /// Lit LEDs found with their id.
    pub found: u64,
    /// Blinkers with an id.
    pub claimed: u64,
    /// Blinkers with an id that sit on an LED of that id.
    pub correct: u64,
    /// Per id: (found, lit).
    pub per_id: BTreeMap<i32, (u64, u64)>,
}

/// The track's id as the twin numbers its LEDs (`None`: unmatched).
fn id(b: &Track) -> Option<i32> {
    b.id.and_then(|i| i32::try_from(i).ok())
}

fn near(b: &Track, l: &EmitterRecord) -> bool {
    (f64::from(b.x) - l.x).abs() <= TOLERANCE_PX && (f64::from(b.y) - l.y).abs() <= TOLERANCE_PX
}

impl Score {
    /// Judge one frame.
    pub fn add(&mut self, blinkers: &[Track], truth: &[EmitterRecord]) {
        self.frames += 1;
        for l in truth.iter().filter(|l| l.visible) {
            let hit = blinkers.iter().any(|b| id(b) == Some(l.id) && near(b, l));
            self.lit += 1;
            self.found += u64::from(hit);
            let e = self.per_id.entry(l.id).or_default();
            e.0 += u64::from(hit);
            e.1 += 1;
        }
        for (b, bid) in blinkers.iter().filter_map(|b| Some((b, id(b)?))) {
            self.claimed += 1;
            self.correct += u64::from(truth.iter().any(|l| l.id == bid && near(b, l)));
        }
    }

    /// found / lit (1 when nothing was lit).
    pub fn recall(&self) -> f64 {
        ratio(self.found, self.lit)
    }

    /// correct / claimed (1 when nothing was claimed).
    pub fn precision(&self) -> f64 {
        ratio(self.correct, self.claimed)
    }
}

fn ratio(a: u64, b: u64) -> f64 {
    if b == 0 {
        1.0
    } else {
        a as f64 / b as f64
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn blinker(x: i32, y: i32, id: i32) -> Track {
        crate::daemon::tracker::tests::track(x, y, usize::try_from(id).ok())
    }

    #[test]
    fn recall_and_precision_count_ids_at_the_right_place() {
        let truth = [
            EmitterRecord {
                id: 1,
                x: 100.4,
                y: 50.0,
                visible: true,
            },
            EmitterRecord {
                id: 2,
                x: 300.0,
                y: 200.0,
                visible: true,
            },
            EmitterRecord {
                id: 3,
                x: 500.0,
                y: 400.0,
                visible: false,
            },
        ];
        let mut s = Score::default();
        s.add(
            &[
                blinker(101, 51, 1),  // found
                blinker(300, 210, 2), // wrong place: not found, not correct
                blinker(500, 401, 3), // off LED recovered: correct, not counted in recall
                blinker(10, 10, -1),  // unmatched: ignored
            ],
            &truth,
        );
        assert_eq!((s.lit, s.found, s.claimed, s.correct), (2, 1, 3, 2));
        assert!((s.recall() - 0.5).abs() < 1e-12);
        assert!((s.precision() - 2.0 / 3.0).abs() < 1e-12);
        assert_eq!(s.per_id[&2], (0, 1));
        assert_eq!(Score::default().recall(), 1.0);
    }
}
