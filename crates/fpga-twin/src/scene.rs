// SPDX-License-Identifier: MIT OR Apache-2.0
//! Synthetic UV scene: drones carrying blinking UV LEDs, reflections, an optional sun, noise.
//!
//! Everything is a pure function of the [`SceneConfig`] (seed included) and the frame number,
//! so frame k can be rendered without rendering frames 0..k and two runs give the same bytes.
//! Each drone moves on a Lissajous curve inside its own cell of a grid over the image, which
//! keeps drones apart (the tracker's emitters must not cross to be told apart) while every
//! drone's LEDs move rigidly and smoothly. Each LED blinks one sequence of the sequence set —
//! its emitter id is that sequence's index — advancing one bit per frame from a random phase.

use crate::frame::{Frame, HEIGHT, WIDTH};
use crate::layout::{grid, place_drone, shuffle, Drone};
use crate::render::Canvas;
use crate::rng::Rng;
use crate::sequences::Sequences;
pub use crate::truth::{EmitterTruth, FrameTruth, ReflectionTruth};

/// Errors of building a scene.
#[derive(Debug, thiserror::Error)]
pub enum SceneError {
    /// More LEDs than distinct usable sequences: two LEDs would share an id.
    #[error(
        "scene has {emitters} LEDs but the sequence set has only {sequences} usable sequences"
    )]
    TooManyEmitters {
        /// LEDs requested (drones × LEDs per drone).
        emitters: usize,
        /// Non-empty sequences available.
        sequences: usize,
    },
    /// A parameter outside its meaningful range.
    #[error("scene parameter {name} = {value} is out of range ({expected})")]
    BadParameter {
        /// Parameter name.
        name: &'static str,
        /// The value given.
        value: f64,
        /// What is accepted.
        expected: &'static str,
    },
}

/// A saturated sun disc, drifting slowly.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SunSpec {
    /// Centre x at frame 0 (pixels).
    pub x: f64,
    /// Centre y at frame 0 (pixels).
    pub y: f64,
    /// Radius of the flat part (pixels).
    pub radius: f64,
    /// Width of the soft edge (pixels).
    pub edge: f64,
    /// Drift per frame (pixels), x and y.
    pub drift: (f64, f64),
}

/// Scene parameters. `Default` gives three drones with three LEDs each, two static and two
/// flickering reflections, no sun, background 12 ± 2 grey levels (as in the FAST vectors).
#[derive(Debug, Clone)]
pub struct SceneConfig {
    /// Seed of every random choice (layout, motion, flicker, noise).
    pub seed: u64,
    /// The blink sequences; LED ids are indices into it.
    pub sequences: Sequences,
    /// Number of drones.
    pub drones: usize,
    /// LEDs per drone.
    pub leds_per_drone: usize,
    /// Largest speed of a drone centre (pixels per frame).
    pub max_speed: f64,
    /// Radius range of the circle the LEDs of one drone sit on (pixels).
    pub led_radius: (f64, f64),
    /// LED blob σ range (pixels).
    pub led_sigma: (f64, f64),
    /// LED blob amplitude range (grey levels before clipping).
    pub led_amp: (f64, f64),
    /// Reflections that are always on.
    pub static_reflections: usize,
    /// Reflections that are on in a random half of the frames.
    pub flickering_reflections: usize,
    /// Optional sun disc.
    pub sun: Option<SunSpec>,
    /// Background grey level.
    pub background: f32,
    /// Sensor noise standard deviation (grey levels).
    pub noise_sigma: f32,
}

impl SceneConfig {
    /// The default scene with the given seed and sequence set.
    pub fn new(seed: u64, sequences: Sequences) -> Self {
        Self {
            seed,
            sequences,
            drones: 3,
            leds_per_drone: 3,
            max_speed: 1.0,
            led_radius: (16.0, 24.0),
            led_sigma: (1.0, 1.4),
            led_amp: (240.0, 320.0),
            static_reflections: 2,
            flickering_reflections: 2,
            sun: None,
            background: 12.0,
            noise_sigma: 2.0,
        }
    }
}

#[derive(Debug, Clone)]
struct Led {
    drone: usize,
    dx: f64,
    dy: f64,
    id: usize,
    phase: usize,
    sigma: f64,
    amp: f64,
}

#[derive(Debug, Clone)]
struct Reflection {
    x: f64,
    y: f64,
    sigma: f64,
    amp: f64,
    flickering: bool,
}

/// A generated scene: fixed layout, frames rendered on demand.
#[derive(Debug, Clone)]
pub struct Scene {
    cfg: SceneConfig,
    drones: Vec<Drone>,
    leds: Vec<Led>,
    reflections: Vec<Reflection>,
}

impl Scene {
    /// Lay out a scene from its configuration.
    pub fn new(cfg: SceneConfig) -> Result<Self, SceneError> {
        validate(&cfg)?;
        let mut rng = Rng::derive(cfg.seed, 0);
        let mut ids = cfg.sequences.usable();
        let emitters = cfg.drones * cfg.leds_per_drone;
        if emitters > ids.len() {
            return Err(SceneError::TooManyEmitters {
                emitters,
                sequences: ids.len(),
            });
        }
        shuffle(&mut ids, &mut rng);
        let cells = grid(cfg.drones);
        let mut drones = Vec::new();
        let mut leds = Vec::new();
        for (d, cell) in cells.iter().enumerate() {
            let r = rng.range(cfg.led_radius.0, cfg.led_radius.1);
            drones.push(place_drone(cell, r, cfg.max_speed, &mut rng));
            let rot = rng.range(0.0, std::f64::consts::TAU);
            for k in 0..cfg.leds_per_drone {
                #[allow(clippy::cast_precision_loss)]
                let a = rot + std::f64::consts::TAU * k as f64 / cfg.leds_per_drone as f64;
                let id = ids[d * cfg.leds_per_drone + k];
                let len = cfg.sequences.get(id).map_or(1, <[bool]>::len);
                leds.push(Led {
                    drone: d,
                    dx: r * a.cos(),
                    dy: r * a.sin(),
                    id,
                    #[allow(clippy::cast_possible_truncation)]
                    phase: rng.below(len as u64) as usize,
                    sigma: rng.range(cfg.led_sigma.0, cfg.led_sigma.1),
                    amp: rng.range(cfg.led_amp.0, cfg.led_amp.1),
                });
            }
        }
        let reflections = (0..cfg.static_reflections + cfg.flickering_reflections)
            .map(|k| Reflection {
                x: rng.range(20.0, 732.0),
                y: rng.range(20.0, 460.0),
                sigma: rng.range(1.2, 2.0),
                amp: rng.range(200.0, 280.0),
                flickering: k >= cfg.static_reflections,
            })
            .collect();
        Ok(Self {
            cfg,
            drones,
            leds,
            reflections,
        })
    }

    /// The configuration the scene was built from.
    pub fn config(&self) -> &SceneConfig {
        &self.cfg
    }

    /// Ground truth of frame `frame`.
    pub fn truth(&self, frame: u64) -> FrameTruth {
        #[allow(clippy::cast_precision_loss)]
        let t = frame as f64;
        let emitters = self
            .leds
            .iter()
            .map(|led| {
                let (cx, cy) = self.drones[led.drone].position(t);
                let (x, y) = (cx + led.dx, cy + led.dy);
                EmitterTruth {
                    id: led.id,
                    drone: led.drone,
                    x,
                    y,
                    on: self.cfg.sequences.bit(led.id, frame, led.phase),
                    in_image: inside(x, y),
                }
            })
            .collect();
        let reflections = self
            .reflections
            .iter()
            .enumerate()
            .map(|(k, r)| ReflectionTruth {
                x: r.x,
                y: r.y,
                on: !r.flickering
                    || Rng::derive(self.cfg.seed, flicker_stream(frame, k)).chance(0.5),
                flickering: r.flickering,
            })
            .collect();
        let sun = self
            .cfg
            .sun
            .map(|s| (s.x + s.drift.0 * t, s.y + s.drift.1 * t, s.radius));
        FrameTruth {
            frame,
            emitters,
            reflections,
            sun,
        }
    }

    /// Render frame `frame` and return it with its ground truth.
    pub fn render(&self, frame: u64) -> (Frame, FrameTruth) {
        let truth = self.truth(frame);
        let mut noise = Rng::derive(self.cfg.seed, noise_stream(frame));
        let mut canvas = Canvas::background(self.cfg.background, self.cfg.noise_sigma, &mut noise);
        for (led, e) in self.leds.iter().zip(&truth.emitters) {
            if e.on {
                canvas.add_gaussian(e.x, e.y, led.sigma, led.amp);
            }
        }
        for (r, t) in self.reflections.iter().zip(&truth.reflections) {
            if t.on {
                canvas.add_gaussian(r.x, r.y, r.sigma, r.amp);
            }
        }
        if let (Some(spec), Some((x, y, radius))) = (self.cfg.sun, truth.sun) {
            canvas.draw_disc(x, y, radius, spec.edge, 255.0);
        }
        (canvas.finish(), truth)
    }
}

fn validate(cfg: &SceneConfig) -> Result<(), SceneError> {
    let checks: [(&'static str, f64, bool, &'static str); 5] = [
        (
            "max_speed",
            cfg.max_speed,
            cfg.max_speed >= 0.0 && cfg.max_speed <= 20.0,
            "0..=20 px/frame",
        ),
        (
            "led_radius.0",
            cfg.led_radius.0,
            cfg.led_radius.0 >= 0.0
                && cfg.led_radius.0 <= cfg.led_radius.1
                && cfg.led_radius.1 <= 100.0,
            "0 ≤ min ≤ max ≤ 100",
        ),
        (
            "led_sigma.0",
            cfg.led_sigma.0,
            cfg.led_sigma.0 > 0.0 && cfg.led_sigma.0 <= cfg.led_sigma.1 && cfg.led_sigma.1 <= 10.0,
            "0 < min ≤ max ≤ 10",
        ),
        (
            "noise_sigma",
            f64::from(cfg.noise_sigma),
            cfg.noise_sigma >= 0.0 && cfg.noise_sigma <= 50.0,
            "0..=50",
        ),
        #[allow(clippy::cast_precision_loss)]
        ("drones", cfg.drones as f64, cfg.drones <= 16, "at most 16"),
    ];
    for (name, value, ok, expected) in checks {
        if !ok || value.is_nan() {
            return Err(SceneError::BadParameter {
                name,
                value,
                expected,
            });
        }
    }
    Ok(())
}

fn inside(x: f64, y: f64) -> bool {
    #[allow(clippy::cast_precision_loss)]
    let (w, h) = (WIDTH as f64, HEIGHT as f64);
    (0.0..w - 0.5).contains(&x) && (0.0..h - 0.5).contains(&y)
}

fn noise_stream(frame: u64) -> u64 {
    frame.wrapping_mul(2).wrapping_add(1)
}

fn flicker_stream(frame: u64, k: usize) -> u64 {
    (frame.wrapping_mul(64).wrapping_add(k as u64))
        .wrapping_mul(2)
        .wrapping_add(2)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn seqs() -> Sequences {
        let text: String = (0..12u32)
            .map(|k| {
                let bits: Vec<&str> = (0..8)
                    .map(|b| {
                        if (k >> (b % 4)) & 1 == 1 || b == 7 {
                            "1"
                        } else {
                            "0"
                        }
                    })
                    .collect();
                bits.join(",") + "\n"
            })
            .collect();
        Sequences::parse(&text, false).unwrap()
    }

    #[test]
    fn same_seed_same_frames_other_seed_differs() {
        let a = Scene::new(SceneConfig::new(11, seqs())).unwrap();
        let b = Scene::new(SceneConfig::new(11, seqs())).unwrap();
        let c = Scene::new(SceneConfig::new(12, seqs())).unwrap();
        for k in [0, 1, 57] {
            assert_eq!(a.render(k), b.render(k));
        }
        assert_ne!(a.render(0).0, c.render(0).0);
        assert_ne!(a.render(0).0, a.render(1).0);
    }

    #[test]
    fn emitters_blink_their_sequences_and_move_smoothly() {
        let scene = Scene::new(SceneConfig::new(3, seqs())).unwrap();
        let t0 = scene.truth(0);
        assert_eq!(t0.emitters.len(), 9);
        let mut ids: Vec<usize> = t0.emitters.iter().map(|e| e.id).collect();
        ids.sort_unstable();
        ids.dedup();
        assert_eq!(ids.len(), 9, "ids are distinct sequence indices");
        for k in 0..200 {
            let (a, b) = (scene.truth(k), scene.truth(k + 1));
            for (ea, eb) in a.emitters.iter().zip(&b.emitters) {
                let step = ((eb.x - ea.x).powi(2) + (eb.y - ea.y).powi(2)).sqrt();
                assert!(step <= 1.01, "speed {step}");
                assert!(ea.in_image);
            }
        }
        // Over one sequence period every LED shows its sequence, rotated by its phase.
        for (i, e) in t0.emitters.iter().enumerate() {
            let seq = scene.config().sequences.get(e.id).unwrap();
            let shown: Vec<bool> = (0..8).map(|k| scene.truth(k).emitters[i].on).collect();
            let rotated = (0..8).any(|p| (0..8).all(|k| shown[k] == seq[(k + p) % 8]));
            assert!(rotated, "emitter {i} shows {shown:?}, sequence {seq:?}");
        }
    }

    #[test]
    fn lit_leds_are_bright_in_the_frame() {
        let scene = Scene::new(SceneConfig::new(5, seqs())).unwrap();
        let (frame, truth) = scene.render(4);
        for e in &truth.emitters {
            #[allow(clippy::cast_possible_truncation, clippy::cast_sign_loss)]
            let v = frame.at(e.x.round() as usize, e.y.round() as usize);
            if e.on {
                assert!(v > 120, "lit LED at ({}, {}) has value {v}", e.x, e.y);
            }
        }
    }

    #[test]
    fn sun_and_reflections() {
        let mut cfg = SceneConfig::new(8, seqs());
        cfg.sun = Some(SunSpec {
            x: 100.0,
            y: 100.0,
            radius: 30.0,
            edge: 5.0,
            drift: (0.5, 0.0),
        });
        cfg.flickering_reflections = 3;
        let scene = Scene::new(cfg).unwrap();
        let (frame, truth) = scene.render(10);
        assert_eq!(truth.sun, Some((105.0, 100.0, 30.0)));
        assert_eq!(frame.at(105, 100), 255);
        let flick: Vec<Vec<bool>> = (0..40)
            .map(|k| {
                scene
                    .truth(k)
                    .reflections
                    .iter()
                    .filter(|r| r.flickering)
                    .map(|r| r.on)
                    .collect()
            })
            .collect();
        let ons = flick.iter().flatten().filter(|&&on| on).count();
        assert!((30..=90).contains(&ons), "flicker on {ons} of 120");
        assert!(scene
            .truth(3)
            .reflections
            .iter()
            .filter(|r| !r.flickering)
            .all(|r| r.on));
    }

    #[test]
    fn bad_configs_are_rejected() {
        let mut cfg = SceneConfig::new(1, seqs());
        cfg.drones = 5;
        assert!(matches!(
            Scene::new(cfg),
            Err(SceneError::TooManyEmitters {
                emitters: 15,
                sequences: 12
            })
        ));
        let mut cfg = SceneConfig::new(1, seqs());
        cfg.led_sigma = (0.0, 1.0);
        assert!(matches!(
            Scene::new(cfg),
            Err(SceneError::BadParameter {
                name: "led_sigma.0",
                ..
            })
        ));
    }
}
