// SPDX-License-Identifier: MIT OR Apache-2.0
//! `uvdar-hps dma`: DMA-330 microcode tools.
//!
//! - `dma asm FILE.s [-o FILE.bin]`: assemble; print the program as lowercase hex on one line.
//! - `dma disasm FILE.bin` or `dma disasm --hex HEX`: print text that assembles back to the
//!   same bytes.
//! - `dma gen --src A --dst A --len N [--event E]`: print the copy program the daemon would use.
//!
//! Malformed input (syntax, undecodable bytes, bad hex) exits with 3 and names the line or
//! offset; unreadable files exit with 1.

use std::path::{Path, PathBuf};

use dma330::gen::{self, CopyOptions};
use dma330::{disasm, text, Event};

use crate::error::{CliError, CliResult};

/// Arguments of `uvdar-hps dma`.
#[derive(Debug, clap::Args)]
pub struct DmaArgs {
    /// The dma tool to run.
    #[command(subcommand)]
    pub command: DmaCommand,
}

/// `uvdar-hps dma` subcommands.
#[derive(Debug, clap::Subcommand)]
pub enum DmaCommand {
    /// Assemble a text program and print it as lowercase hex.
    Asm {
        /// Source file (TRM mnemonics, one instruction per line, `;` comments, `label:`).
        file: PathBuf,
        /// Also write the raw program bytes here.
        #[arg(short, long)]
        output: Option<PathBuf>,
    },
    /// Disassemble a binary program into text that assembles back to the same bytes.
    Disasm {
        /// Binary program file.
        #[arg(required_unless_present = "hex", conflicts_with = "hex")]
        file: Option<PathBuf>,
        /// The program as hex digits instead of a file (whitespace allowed).
        #[arg(long, value_name = "HEX")]
        hex: Option<String>,
    },
    /// Print the generated program for a memory copy (e.g. a 752x480 frame: --len 360960).
    Gen {
        /// Source physical address.
        #[arg(long, value_parser = parse_u32)]
        src: u32,
        /// Destination physical address.
        #[arg(long, value_parser = parse_u32)]
        dst: u32,
        /// Bytes to copy.
        #[arg(long, value_parser = parse_u32)]
        len: u32,
        /// Signal this event (0..=31) when done.
        #[arg(long)]
        event: Option<u16>,
    },
}

fn parse_u32(s: &str) -> Result<u32, String> {
    let r = match s.strip_prefix("0x").or_else(|| s.strip_prefix("0X")) {
        Some(hex) => u32::from_str_radix(hex, 16),
        None => s.parse(),
    };
    r.map_err(|e| {
        format!(
            "{s:?} is not a 32-bit number: {e}",
            e = crate::error::chain(&e)
        )
    })
}

/// Decode hex digits (whitespace ignored) into bytes.
fn parse_hex(s: &str) -> Result<Vec<u8>, CliError> {
    let digits: Vec<u8> = s.bytes().filter(|b| !b.is_ascii_whitespace()).collect();
    if digits.len() % 2 != 0 {
        return Err(CliError::bad_data(format!(
            "odd number of hex digits ({})",
            digits.len()
        )));
    }
    digits
        .chunks(2)
        .enumerate()
        .map(|(i, pair)| {
            let txt = std::str::from_utf8(pair).unwrap_or("??");
            u8::from_str_radix(txt, 16)
                .map_err(|_| CliError::bad_data(format!("bad hex digits {txt:?} at byte {i}")))
        })
        .collect()
}

fn read(path: &Path) -> Result<Vec<u8>, CliError> {
    std::fs::read(path).map_err(|e| {
        CliError::failure(format!(
            "{}: {e}",
            path.display(),
            e = crate::error::chain(&e)
        ))
    })
}

/// Run the subcommand.
pub fn run(args: DmaArgs) -> CliResult {
    match args.command {
        DmaCommand::Asm { file, output } => {
            let src = String::from_utf8(read(&file)?)
                .map_err(|_| CliError::bad_data(format!("{}: not utf-8 text", file.display())))?;
            let code = text::assemble(&src).map_err(|e| {
                CliError::bad_data(format!(
                    "{}: {e}",
                    file.display(),
                    e = crate::error::chain(&e)
                ))
            })?;
            if let Some(out) = output {
                std::fs::write(&out, &code).map_err(|e| {
                    CliError::failure(format!(
                        "{}: {e}",
                        out.display(),
                        e = crate::error::chain(&e)
                    ))
                })?;
            }
            let hex: String = code.iter().map(|b| format!("{b:02x}")).collect();
            println!("{hex}");
            Ok(())
        }
        DmaCommand::Disasm { file, hex } => {
            let (bytes, name) = match (file, hex) {
                (_, Some(h)) => (parse_hex(&h)?, "--hex".to_owned()),
                (Some(f), None) => (read(&f)?, f.display().to_string()),
                (None, None) => return Err(CliError::usage("give a file or --hex")),
            };
            let text = disasm::disassemble(&bytes).map_err(|e| {
                CliError::bad_data(format!("{name}: {e}", e = crate::error::chain(&e)))
            })?;
            print!("{text}");
            Ok(())
        }
        DmaCommand::Gen {
            src,
            dst,
            len,
            event,
        } => {
            let event = event.map(Event::new).transpose().map_err(|e| {
                CliError::usage(format!("--event: {e}", e = crate::error::chain(&e)))
            })?;
            let opts = CopyOptions {
                event,
                ..CopyOptions::default()
            };
            let code = gen::copy(src, dst, len, &opts).map_err(|e| {
                CliError::usage(format!(
                    "cannot generate the copy: {e}",
                    e = crate::error::chain(&e)
                ))
            })?;
            let text = disasm::disassemble(&code).map_err(|e| {
                CliError::failure(format!(
                    "generated program: {e}",
                    e = crate::error::chain(&e)
                ))
            })?;
            print!("{text}");
            Ok(())
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn hex_parsing() {
        assert_eq!(parse_hex("bc 00\n0A").unwrap(), [0xbc, 0x00, 0x0a]);
        assert_eq!(
            parse_hex("abc").unwrap_err().exit,
            crate::error::Exit::BadData
        );
        assert_eq!(
            parse_hex("zz").unwrap_err().exit,
            crate::error::Exit::BadData
        );
        assert_eq!(parse_u32("0x10").unwrap(), 16);
        assert!(parse_u32("0x1_0000_0000").is_err());
    }
}
