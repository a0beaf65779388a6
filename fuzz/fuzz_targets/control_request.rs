// SPDX-License-Identifier: MIT OR Apache-2.0
//! A control request line: decoding to a typed command never panics, and whatever decodes
//! encodes back to a request that decodes to the same command.
#![no_main]

use libfuzzer_sys::fuzz_target;
use uvdar_hps::control::protocol::{decode_request, encode_request, Command};

fuzz_target!(|line: &[u8]| {
    if let Ok(r) = decode_request(line) {
        let v = serde_json::to_value(&r.command).expect("a command serialises");
        let args = v.get("args").cloned().unwrap_or_default();
        let again = encode_request(r.id, r.command.name(), args);
        let back = decode_request(&again[..again.len() - 1]).expect("re-encoded request decodes");
        assert_eq!(back.command, r.command);
        let _: &Command = &back.command;
    }
});
