// SPDX-License-Identifier: MIT OR Apache-2.0
//! An error and its sources as one line: `outer: cause: root cause`.
//!
//! The project's `#[error]` texts describe their own layer only and keep the cause as a
//! `#[source]` (so a reader that walks the chain sees each message once). Wherever an error
//! becomes text — the CLI's stderr, a log line, a control-socket reply, a self-test detail, the
//! twin's failure note — it goes through [`chain`], so no cause is lost and none is repeated.

#![forbid(unsafe_code)]

use std::error::Error;

/// `e` and its sources, `: `-separated; a source whose message already ends the text (a layer
/// that still repeats its cause) is not appended twice.
pub fn chain(e: &dyn Error) -> String {
    let mut text = e.to_string();
    let mut cause = e.source();
    while let Some(c) = cause {
        let message = c.to_string();
        if !text.ends_with(&message) {
            text.push_str(": ");
            text.push_str(&message);
        }
        cause = c.source();
    }
    text
}

#[cfg(test)]
mod tests {
    use super::chain;

    #[derive(Debug, thiserror::Error)]
    #[error("cannot open the config")]
    struct Outer(#[source] Middle);

    #[derive(Debug, thiserror::Error)]
    #[error("reading /etc/uvdar/uvdar.toml")]
    struct Middle(#[source] std::io::Error);

    #[derive(Debug, thiserror::Error)]
    #[error("stage failed: {0}")]
    struct Repeats(#[source] std::io::Error);

    fn not_found() -> std::io::Error {
        std::io::Error::new(std::io::ErrorKind::NotFound, "no such file")
    }

    #[test]
    fn every_cause_appears_once_in_order() {
        let e = Outer(Middle(not_found()));
        assert_eq!(
            chain(&e),
            "cannot open the config: reading /etc/uvdar/uvdar.toml: no such file"
        );
        assert_eq!(chain(&not_found()), "no such file");
    }

    #[test]
    fn a_layer_that_repeats_its_cause_is_not_doubled() {
        assert_eq!(chain(&Repeats(not_found())), "stage failed: no such file");
    }
}
