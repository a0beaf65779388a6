// SPDX-License-Identifier: MIT OR Apache-2.0
//! The stream of `uvdar-hps ht4d replay` (`STREAM.jsonl`): any text parses to frames whose
//! times increase strictly and that hold at most the point limit, or is refused; never a panic.
#![no_main]

use libfuzzer_sys::fuzz_target;
use uvdar_hps::commands::ht4d::parse_stream;

/// The point limit of the run (the CLI's default is higher; a small one reaches the check).
const MAX_POINTS: usize = 8;

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    match parse_stream(text, usize::MAX, MAX_POINTS) {
        Ok(frames) => {
            assert!(frames.len() <= text.lines().count());
            for w in frames.windows(2) {
                assert!(w[0].ns < w[1].ns, "times must increase: {} then {}", w[0].t, w[1].t);
            }
            assert!(frames.iter().all(|f| f.points.len() <= MAX_POINTS));
        }
        Err((line, why)) => {
            assert!(line < text.lines().count().max(1), "line {line} of {why}");
            assert!(!why.is_empty());
        }
    }
});
