// SPDX-License-Identifier: MIT OR Apache-2.0
//! A recording's bytes: `review info` (every record decoded) and `review recover` never panic
//! and stay within their record limit; what recover writes is readable.
#![no_main]

use std::path::Path;

use libfuzzer_sys::fuzz_target;
use uvdar_record::info::Info;
use uvdar_record::read::Recording;
use uvdar_record::recover::recover;

fuzz_target!(|data: &[u8]| {
    let path = Path::new("fuzz.mcap");
    if let Ok(rec) = Recording::from_bytes(path, data.to_vec()) {
        let _ = Info::of(&rec);
    }
    let mut out = std::io::Cursor::new(Vec::new());
    if recover(path, data, &mut out).is_ok() {
        let rec = Recording::from_bytes(path, out.into_inner()).expect("recovered file has magic");
        let _ = Info::of(&rec);
    }
});
