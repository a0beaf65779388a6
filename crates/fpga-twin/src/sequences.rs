// SPDX-License-Identifier: MIT OR Apache-2.0
//! Blink sequence files in the upstream format, as the scene generator's LEDs blink them.
//!
//! Reading rules follow blink_processor (ht4d-reference §11) so that an emitter's index here is
//! the index the tracker reports: lines are split on `\n` (a final newline adds no line), lines
//! starting with `#` are skipped, every other line, even an empty one, is a sequence whose
//! elements are `token == "1"`.

use std::path::{Path, PathBuf};

/// Errors of reading a sequence file.
#[derive(Debug, thiserror::Error)]
pub enum SequenceError {
    /// The file could not be read.
    #[error("cannot read sequence file {path}")]
    Read {
        /// The file.
        path: PathBuf,
        /// The I/O error.
        #[source]
        source: std::io::Error,
    },
    /// The file holds no non-empty sequence, so no LED could blink anything.
    #[error("sequence file holds no non-empty sequence ({lines} sequence lines)")]
    NoSequences {
        /// Number of sequence lines (empty ones included).
        lines: usize,
    },
}

/// A set of blink sequences; index = emitter id as the tracker reports it.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Sequences {
    seqs: Vec<Vec<bool>>,
}

impl Sequences {
    /// Parse sequence-file text. With `manchester`, every token becomes two bits (`1` → 0,1,
    /// anything else → 1,0), as blink_processor expands them.
    pub fn parse(text: &str, manchester: bool) -> Result<Self, SequenceError> {
        let body = text.strip_suffix('\n').unwrap_or(text);
        let seqs: Vec<Vec<bool>> = body
            .split('\n')
            .filter(|line| !line.starts_with('#'))
            .map(|line| {
                if line.is_empty() {
                    return Vec::new();
                }
                line.split(',')
                    .flat_map(|tok| {
                        let one = tok == "1";
                        if manchester {
                            vec![!one, one]
                        } else {
                            vec![one]
                        }
                    })
                    .collect()
            })
            .collect();
        if seqs.iter().all(Vec::is_empty) {
            return Err(SequenceError::NoSequences { lines: seqs.len() });
        }
        Ok(Self { seqs })
    }

    /// Read and parse a sequence file.
    pub fn load(path: &Path, manchester: bool) -> Result<Self, SequenceError> {
        let text = std::fs::read_to_string(path).map_err(|source| SequenceError::Read {
            path: path.to_owned(),
            source,
        })?;
        Self::parse(&text, manchester)
    }

    /// Number of sequences (empty lines included, as in the tracker).
    pub fn len(&self) -> usize {
        self.seqs.len()
    }

    /// Whether there are no sequences (never true for a parsed set).
    pub fn is_empty(&self) -> bool {
        self.seqs.is_empty()
    }

    /// Sequence `id`, if it exists.
    pub fn get(&self, id: usize) -> Option<&[bool]> {
        self.seqs.get(id).map(Vec::as_slice)
    }

    /// Indices of the non-empty sequences (the ones an LED can blink).
    pub fn usable(&self) -> Vec<usize> {
        (0..self.seqs.len())
            .filter(|&i| !self.seqs[i].is_empty())
            .collect()
    }

    /// The bit sequence `id` shows at frame `frame` when it started at `phase` (bits advance one
    /// per frame and wrap around). `false` for an unknown or empty sequence.
    pub fn bit(&self, id: usize, frame: u64, phase: usize) -> bool {
        match self.get(id) {
            Some(s) if !s.is_empty() => {
                let len = s.len() as u64;
                // The remainder is < len, which came from a usize.
                #[allow(clippy::cast_possible_truncation)]
                let k = ((frame % len + phase as u64 % len) % len) as usize;
                s[k]
            }
            _ => false,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn upstream_reading_rules() {
        let s = Sequences::parse("# comment\n0,1,1\n\n1,0, 1\n", false).unwrap();
        assert_eq!(s.len(), 3);
        assert_eq!(s.get(0), Some(&[false, true, true][..]));
        assert_eq!(s.get(1), Some(&[][..]));
        // " 1" is not "1".
        assert_eq!(s.get(2), Some(&[true, false, false][..]));
        assert_eq!(s.usable(), vec![0, 2]);
    }

    #[test]
    fn manchester_expands_each_token() {
        let s = Sequences::parse("1,0", true).unwrap();
        assert_eq!(s.get(0), Some(&[false, true, true, false][..]));
    }

    #[test]
    fn bits_advance_per_frame_with_phase() {
        let s = Sequences::parse("1,0,0\n", false).unwrap();
        let bits: Vec<bool> = (0..6).map(|f| s.bit(0, f, 0)).collect();
        assert_eq!(bits, [true, false, false, true, false, false]);
        assert!(s.bit(0, 0, 3));
        assert!(s.bit(0, 2, 1));
        assert!(!s.bit(5, 0, 0));
    }

    #[test]
    fn empty_file_is_an_error() {
        assert!(matches!(
            Sequences::parse("#only\n\n", false),
            Err(SequenceError::NoSequences { lines: 1 })
        ));
    }

    #[test]
    fn shared_tbs_l14_set_loads() {
        let path = test_vectors::dir("sequences").join("TBS-L14-P0.500000-HD3-NO3-NZ3-N21.txt");
        let s = Sequences::load(&path, false).unwrap();
        assert_eq!(s.len(), 21);
        assert!(s.usable().iter().all(|&i| s.get(i).unwrap().len() == 14));
        assert!(matches!(
            Sequences::load(Path::new("/nonexistent/seq.txt"), false),
            Err(SequenceError::Read { .. })
        ));
    }
}
