// SPDX-License-Identifier: MIT OR Apache-2.0
//! Ground truth of a synthetic frame: what the scene drew, for tests and the recorder.

/// Ground truth of one LED in one frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EmitterTruth {
    /// Emitter id = index of its sequence in the sequence set.
    pub id: usize,
    /// Index of the drone carrying it.
    pub drone: usize,
    /// Blob centre x (pixels).
    pub x: f64,
    /// Blob centre y (pixels).
    pub y: f64,
    /// The sequence bit of this frame (LED lit).
    pub on: bool,
    /// The centre lies inside the image.
    pub in_image: bool,
}

impl EmitterTruth {
    /// Lit and inside the image, i.e. drawn into the frame.
    pub fn visible(&self) -> bool {
        self.on && self.in_image
    }
}

/// Ground truth of one reflection (a non-blinking bright spot) in one frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ReflectionTruth {
    /// Centre x.
    pub x: f64,
    /// Centre y.
    pub y: f64,
    /// Drawn in this frame.
    pub on: bool,
    /// Flickers at random (else always on).
    pub flickering: bool,
}

/// Ground truth of one frame.
#[derive(Debug, Clone, PartialEq)]
pub struct FrameTruth {
    /// Frame number (0-based).
    pub frame: u64,
    /// Every LED of the scene, lit or not.
    pub emitters: Vec<EmitterTruth>,
    /// Every reflection.
    pub reflections: Vec<ReflectionTruth>,
    /// Sun centre and radius, if the scene has one.
    pub sun: Option<(f64, f64, f64)>,
}
