// SPDX-License-Identifier: MIT OR Apache-2.0
//! Derived constants computed once per configuration (ht4d-reference §1).
//!
//! Every value is computed with the reference's operation order in `f64`; the exact bits matter
//! because masks and retrieval compare against them (ht4d-reference §12).

use std::f64::consts::{FRAC_PI_2, PI};

use crate::config::Config;

/// Pitch and yaw tables plus the scalar derived values.
#[derive(Debug, Clone, PartialEq)]
pub struct Tables {
    /// `1 + 2·S·(frame_scale − 1)`: side of the mask box.
    pub mask_width: usize,
    /// `mask_width div 2`: the box centre.
    pub center: usize,
    /// `S / (P + 0.5)`.
    pub step_div: f64,
    /// `2π / Y`.
    pub yaw_div: f64,
    /// `cot_i = step_div · (P − (i + 0.5))`: speed of pitch bin i in px/frame.
    pub cot: Vec<f64>,
    /// `acot(cot_i) = π/2 − atan(cot_i)`.
    pub pitch_vals: Vec<f64>,
    /// Lower speed bound of pitch bin i used by signal retrieval.
    pub cot_set_min: Vec<f64>,
    /// Upper speed bound of pitch bin i used by signal retrieval.
    pub cot_set_max: Vec<f64>,
    /// `j · yaw_div`.
    pub yaw_vals: Vec<f64>,
}

impl Tables {
    /// Compute the tables for `config`.
    pub fn new(config: &Config) -> Self {
        let p = config.params();
        let steps = p.pitch_steps as f64;
        let s = f64::from(p.max_pixel_shift);
        let mask_width = 1 + 2 * p.max_pixel_shift as usize * (config.frame_scale() as usize - 1);
        let step_div = s / (steps + 0.5);
        let yaw_div = (2.0 * PI) / p.yaw_steps as f64;
        let cot: Vec<f64> = (0..p.pitch_steps)
            .map(|i| step_div * (steps - (i as f64 + 0.5)))
            .collect();
        let pitch_vals = cot.iter().map(|&c| FRAC_PI_2 - c.atan()).collect();
        let last = p.pitch_steps - 1;
        let cot_set_min = (0..p.pitch_steps)
            .map(|i| {
                if i < last {
                    step_div * (steps - (i as f64 + 1.5))
                } else {
                    0.0
                }
            })
            .collect();
        let cot_set_max = (0..p.pitch_steps)
            .map(|i| {
                if i > 0 {
                    step_div * (steps - (i as f64 - 0.5))
                } else {
                    step_div * (steps + 0.5)
                }
            })
            .collect();
        let yaw_vals = (0..p.yaw_steps).map(|j| j as f64 * yaw_div).collect();
        Self {
            mask_width,
            center: mask_width / 2,
            step_div,
            yaw_div,
            cot,
            pitch_vals,
            cot_set_min,
            cot_set_max,
            yaw_vals,
        }
    }
}

impl Tables {
    /// Heap bytes held by the tables.
    pub fn heap_bytes(&self) -> usize {
        [
            &self.cot,
            &self.pitch_vals,
            &self.cot_set_min,
            &self.cot_set_max,
            &self.yaw_vals,
        ]
        .iter()
        .map(|v| v.capacity() * size_of::<f64>())
        .sum()
    }
}

/// Signed angle difference wrapped to [−π, π): `mod2(a − b + π, 2π) − π` with
/// `mod2(u, n) = u − floor(u/n)·n`, exactly as the reference evaluates it.
pub fn ang_diff(a: f64, b: f64) -> f64 {
    let d = a - b;
    let two_pi = 2.0 * PI;
    let u = d + PI;
    (u - (u / two_pi).floor() * two_pi) - PI
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::Params;

    fn tables(p: Params, len: usize) -> Tables {
        let seq = vec![vec![true; len]];
        Tables::new(&Config::new(p, seq).unwrap())
    }

    #[test]
    #[allow(clippy::approx_constant)] // the document's printed values, compared bit for bit
    fn fpga_tables_match_the_reference_document() {
        let t = tables(Params::default(), 14);
        assert_eq!((t.mask_width, t.center), (169, 84));
        assert_eq!(t.step_div, 0.24242424242424243);
        assert_eq!(t.yaw_div, 0.39269908169872414);
        assert_eq!(t.cot[0], 3.757575757575758);
        assert_eq!(t.pitch_vals[0], 0.260100383757383);
        assert_eq!(t.pitch_vals[10], 0.6435011087932843);
        assert_eq!(t.pitch_vals[15], 1.4501726582147938);
        assert_eq!(t.cot_set_min[9], 1.3333333333333335);
        assert_eq!(t.cot_set_min[15], 0.0);
        assert_eq!(t.cot_set_max[0], 4.0);
        assert_eq!(t.cot_set_max[11], 1.3333333333333335);
        // The fragile-looking products of §12.
        assert_eq!(t.cot_set_min[9] * 9.0, 12.000000000000002);
        assert_eq!(t.cot_set_max[11] * 9.0, 12.000000000000002);
    }

    #[test]
    #[allow(clippy::approx_constant)] // the document's printed values, compared bit for bit
    fn default_tables_match_the_reference_document() {
        let p = Params {
            accumulator_length: 23,
            yaw_steps: 8,
            max_pixel_shift: 1,
            ..Params::default()
        };
        let t = tables(p, 24);
        assert_eq!((t.mask_width, t.center), (43, 21));
        assert_eq!(t.step_div, 0.06060606060606061);
        assert_eq!(t.yaw_div, 0.7853981633974483);
        assert_eq!(t.pitch_vals[0], 0.8166379968277165);
        assert_eq!(t.pitch_vals[15], 1.5405025668761214);
        assert_eq!(t.cot_set_min[9], 0.33333333333333337);
        assert_eq!(t.cot_set_min[9] * 15.0, 5.000000000000001);
        assert_eq!(t.cot_set_max[0], 1.0);
        assert_eq!(t.yaw_vals[7], 7.0 * 0.7853981633974483);
    }

    #[test]
    fn fragile_product_p12_s3() {
        let p = Params {
            pitch_steps: 12,
            yaw_steps: 8,
            max_pixel_shift: 3,
            ..Params::default()
        };
        let t = tables(p, 14);
        assert_eq!(t.cot_set_min[3] * 15.0, 26.999999999999996);
    }

    #[test]
    fn ang_diff_wraps() {
        assert_eq!(ang_diff(0.0, 0.0), 0.0);
        assert!((ang_diff(3.0, -3.0) - (6.0 - 2.0 * PI)).abs() < 1e-15);
        assert!((ang_diff(-PI, 0.0) + PI).abs() < 1e-15);
        for i in -20..20 {
            let d = ang_diff(f64::from(i) * 0.7, 0.3);
            assert!((-PI..PI).contains(&d), "{d}");
        }
    }
}
