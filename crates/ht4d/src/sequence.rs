// SPDX-License-Identifier: MIT OR Apache-2.0
//! Blink-sequence files (ht4d-reference §11).
//!
//! The upstream reader is lenient: any token other than `1` is a 0, and an empty line is an empty
//! sequence. [`parse_sequences_raw`] reproduces exactly that; [`parse_sequences`] adds the checks
//! a tracker needs (at least one sequence, all of one length) and reports the offending line.
//! [`SequenceFormat::strict`] additionally rejects tokens other than `0`/`1`.

/// How to read a sequence file.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct SequenceFormat {
    /// `manchester_code`: every token becomes two bits, `1` → `0,1`, anything else → `1,0`.
    pub manchester: bool,
    /// Reject tokens other than `0` and `1` instead of reading them as 0 like upstream.
    pub strict: bool,
}

/// A malformed sequence file.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum SequenceError {
    /// Strict mode: a token that is neither `0` nor `1`.
    #[error("line {line}: token {token:?} is neither 0 nor 1")]
    InvalidToken {
        /// 1-based line number.
        line: usize,
        /// The offending token.
        token: String,
    },
    /// No sequence line at all (only comments, or an empty file).
    #[error("no sequences in the file")]
    NoSequences,
    /// An empty line, which upstream reads as an empty sequence.
    #[error("line {line}: empty sequence")]
    EmptySequence {
        /// 1-based line number.
        line: usize,
    },
    /// A sequence whose length differs from the first sequence's.
    #[error("line {line}: sequence has {length} bits, expected {expected} like the first one")]
    LengthMismatch {
        /// 1-based line number.
        line: usize,
        /// Its length in bits.
        length: usize,
        /// The first sequence's length.
        expected: usize,
    },
}

/// One sequence with the 1-based line it came from.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct SequenceLine {
    /// 1-based line number in the file.
    pub line: usize,
    /// The bits, in time order.
    pub bits: Vec<bool>,
}

/// Read a sequence file exactly like blink_processor: split on `\n` (a final newline adds no
/// line), skip lines starting with `#`, every other line (even an empty one) is a sequence of
/// `token == "1"` over its comma-separated tokens.
pub fn parse_sequences_raw(
    text: &str,
    format: SequenceFormat,
) -> Result<Vec<SequenceLine>, SequenceError> {
    let body = text.strip_suffix('\n').unwrap_or(text);
    let mut out = Vec::new();
    if text.is_empty() {
        return Ok(out);
    }
    for (i, raw) in body.split('\n').enumerate() {
        let line = i + 1;
        if raw.starts_with('#') {
            continue;
        }
        let mut bits = Vec::new();
        if !raw.is_empty() {
            for token in raw.split(',') {
                if format.strict && token != "0" && token != "1" {
                    return Err(SequenceError::InvalidToken {
                        line,
                        token: token.to_owned(),
                    });
                }
                let one = token == "1";
                if format.manchester {
                    bits.extend_from_slice(&[!one, one]);
                } else {
                    bits.push(one);
                }
            }
        }
        out.push(SequenceLine { line, bits });
    }
    Ok(out)
}

/// Read a sequence file (see [`parse_sequences_raw`]) and check that it holds at least one
/// sequence, none empty, all of the first one's length.
pub fn parse_sequences(
    text: &str,
    format: SequenceFormat,
) -> Result<Vec<Vec<bool>>, SequenceError> {
    let lines = parse_sequences_raw(text, format)?;
    let first = lines.first().ok_or(SequenceError::NoSequences)?;
    let expected = first.bits.len();
    for l in &lines {
        if l.bits.is_empty() {
            return Err(SequenceError::EmptySequence { line: l.line });
        }
        if l.bits.len() != expected {
            return Err(SequenceError::LengthMismatch {
                line: l.line,
                length: l.bits.len(),
                expected,
            });
        }
    }
    Ok(lines.into_iter().map(|l| l.bits).collect())
}

#[cfg(test)]
mod tests {
    use super::*;

    const LENIENT: SequenceFormat = SequenceFormat {
        manchester: false,
        strict: false,
    };

    #[test]
    fn reads_comments_and_final_newline() {
        let s = parse_sequences("# c\n0,1,1\n1,0,0\n", LENIENT).unwrap();
        assert_eq!(s, vec![vec![false, true, true], vec![true, false, false]]);
    }

    #[test]
    fn quirk_empty_line_is_an_empty_sequence() {
        let raw = parse_sequences_raw("0,1\n\n1,1", LENIENT).unwrap();
        assert_eq!(raw.len(), 3);
        assert_eq!(
            raw[1],
            SequenceLine {
                line: 2,
                bits: vec![]
            }
        );
        assert_eq!(
            parse_sequences("0,1\n\n1,1", LENIENT).unwrap_err(),
            SequenceError::EmptySequence { line: 2 }
        );
    }

    #[test]
    fn quirk_odd_tokens_read_as_zero() {
        let s = parse_sequences("1\r,1, 1,x\n", LENIENT).unwrap();
        assert_eq!(s, vec![vec![false, true, false, false]]);
    }

    #[test]
    fn strict_mode_names_the_line() {
        let f = SequenceFormat {
            strict: true,
            ..LENIENT
        };
        assert_eq!(
            parse_sequences("0,1\n1,2\n", f).unwrap_err(),
            SequenceError::InvalidToken {
                line: 2,
                token: "2".into()
            }
        );
    }

    #[test]
    fn manchester_doubles_each_token() {
        let f = SequenceFormat {
            manchester: true,
            ..LENIENT
        };
        assert_eq!(
            parse_sequences("1,0", f).unwrap(),
            vec![vec![false, true, true, false]]
        );
    }

    #[test]
    fn length_mismatch_and_empty_file() {
        assert_eq!(
            parse_sequences("# x\n0,1\n1\n", LENIENT).unwrap_err(),
            SequenceError::LengthMismatch {
                line: 3,
                length: 1,
                expected: 2
            }
        );
        assert_eq!(
            parse_sequences("", LENIENT).unwrap_err(),
            SequenceError::NoSequences
        );
        assert_eq!(
            parse_sequences("# only\n", LENIENT).unwrap_err(),
            SequenceError::NoSequences
        );
    }

    #[test]
    fn reads_the_shared_tbs_l14_file() {
        let text = std::fs::read_to_string(concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/../test-vectors/data/ht4d/s06_stress30/sequences.txt"
        ))
        .expect("the repository's vectors in crates/test-vectors/data");
        let s = parse_sequences(
            &text,
            SequenceFormat {
                strict: true,
                ..LENIENT
            },
        )
        .unwrap();
        assert_eq!((s.len(), s[0].len()), (21, 14));
    }
}
