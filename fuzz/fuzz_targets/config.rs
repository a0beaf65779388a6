// SPDX-License-Identifier: MIT OR Apache-2.0
//! Configuration text: parsing and validation never panic; an accepted configuration
//! serialises and parses back to itself.
#![no_main]

use std::path::Path;

use libfuzzer_sys::fuzz_target;
use uvdar_hps::config::Config;

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    if let Ok(c) = Config::parse(text, Path::new("fuzz.toml")) {
        let again = toml::to_string(&c).expect("an accepted config serialises");
        let back = Config::parse(&again, Path::new("fuzz.toml")).expect("and parses back");
        assert_eq!(back, c);
    }
});
