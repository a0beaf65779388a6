// SPDX-License-Identifier: MIT OR Apache-2.0
//! The PNG path of `detect` and `play DIR`: any bytes decode to one 752×480 frame or are
//! refused, within the decoder's limits.
#![no_main]

use std::path::Path;

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    if let Ok(px) = uvdar_hps::input::decode_frame_png(Path::new("fuzz.png"), data.to_vec()) {
        assert_eq!(px.len(), 752 * 480);
    }
});
