// SPDX-License-Identifier: MIT OR Apache-2.0
//! `uvdar-hps`: the UVDAR daemon and its command-line client. All logic lives in the library.

use std::process::ExitCode;

fn main() -> ExitCode {
    uvdar_hps::cli::main()
}
