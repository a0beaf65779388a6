// SPDX-License-Identifier: MIT OR Apache-2.0
//! Output lines of `uvdar-hps ht4d replay` in the schema of the vectors' `expected.jsonl`.
//!
//! Written by hand rather than through serde so that key order and number formatting match the
//! reference's output byte for byte (doubles as C's `%.17g`).

use std::fmt::Write as _;

use ht4d::Results;

/// C's `%.17g`: enough digits to round-trip, trailing zeros dropped, as expected.jsonl prints.
pub(super) fn format_g17(v: f64) -> String {
    if !v.is_finite() {
        return "null".into();
    }
    if v == 0.0 {
        return if v.is_sign_negative() {
            "-0".into()
        } else {
            "0".into()
        };
    }
    let sci = format!("{v:.16e}");
    let (mantissa, exp) = sci.split_once('e').unwrap_or((&sci, "0"));
    let exp: i32 = exp.parse().unwrap_or(0);
    let strip = |s: &str| -> String {
        if s.contains('.') {
            s.trim_end_matches('0').trim_end_matches('.').to_owned()
        } else {
            s.to_owned()
        }
    };
    if !(-4..17).contains(&exp) {
        let sign = if exp < 0 { '-' } else { '+' };
        format!("{}e{sign}{:02}", strip(mantissa), exp.abs())
    } else {
        // exp is within -4..17 here, so 16 - exp is 0..=20.
        #[allow(clippy::cast_sign_loss)]
        let decimals = (16 - exp) as usize;
        strip(&format!("{v:.*}", decimals))
    }
}

fn opt_g17(v: Option<f64>) -> String {
    v.map_or_else(|| "null".into(), format_g17)
}

/// One output line in the schema of expected.jsonl.
pub(super) fn format_line(s: &mut String, frame: usize, t: f64, gaps: u64, r: &Results) {
    let _ = write!(
        s,
        r#"{{"frame":{frame},"t":{},"empty_frames_inserted":{gaps},"acc_size":{},"expected_matches":{},"results":["#,
        format_g17(t),
        r.diag.acc_size,
        r.diag.expected_matches
    );
    for (i, tr) in r.tracks.iter().enumerate() {
        let sep = if i == 0 { "" } else { "," };
        let _ = write!(
            s,
            r#"{sep}{{"x":{},"y":{},"id":{},"src":"{}","signal":"{}","yaw":{},"pitch":{}"#,
            tr.x,
            tr.y,
            tr.id_raw(),
            tr.source.as_str(),
            tr.signal,
            opt_g17(tr.yaw),
            opt_g17(tr.pitch)
        );
        if tr.all_culled {
            s.push_str(r#","all_culled":true"#);
        }
        let _ = write!(s, r#","index":{}"#, tr.index);
        if let Some(v) = tr.peak_value {
            let _ = write!(s, r#","peak_value":{v}"#);
        }
        s.push('}');
    }
    s.push(']');
    if let Some(f) = r.diag.flat {
        let _ = write!(
            s,
            r#","diag":{{"flat_hash":"{:016x}","maxima_max":{},"maxima_sum":{},"touched":{}}}"#,
            f.flat_hash, f.maxima_max, f.maxima_sum, f.touched
        );
    }
    s.push('}');
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    #[allow(clippy::excessive_precision)] // 17-digit literals exactly as expected.jsonl has them
    fn g17_matches_c_printf() {
        assert_eq!(format_g17(0.0), "0");
        assert_eq!(format_g17(1000.0), "1000");
        assert_eq!(format_g17(1000.016666667), "1000.016666667");
        assert_eq!(format_g17(0.42285392613294071), "0.42285392613294071");
        assert_eq!(format_g17(-0.049958395721942758), "-0.049958395721942758");
        assert_eq!(format_g17(0.5880026035475675), "0.5880026035475675");
        assert_eq!(format_g17(1e-5), "1.0000000000000001e-05");
        assert_eq!(format_g17(1e20), "1e+20");
        for v in [0.1, 1.0 / 3.0, std::f64::consts::PI, -2.5e-7, 123456.789] {
            assert_eq!(format_g17(v).parse::<f64>().unwrap(), v);
        }
    }
}
