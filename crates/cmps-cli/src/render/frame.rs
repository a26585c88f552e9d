//! Reading what a picture shows: the run directory's case (for l0) and the frame nearest a time.

use std::path::{Path, PathBuf};

use cmps_core::Error;
use cmps_core::io::{read_frame, read_times};
use cmps_core::model::particles::Kind;
use cmps_core::setup::case::Case;

/// What the particles are coloured by.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum Quantity {
    /// Pressure p [Pa] (viridis).
    Pressure,
    /// Speed |u| [m/s] (viridis).
    Speed,
    /// Particle kind: fluid blue, wall grey, dummy light grey.
    Kind,
}

impl Quantity {
    /// The colour bar's caption: name and unit.
    pub fn caption(self) -> &'static str {
        match self {
            Quantity::Pressure => "pressure [Pa]",
            Quantity::Speed => "speed [m/s]",
            Quantity::Kind => "particle kind",
        }
    }

    pub fn unit(self) -> &'static str {
        match self {
            Quantity::Pressure => "Pa",
            Quantity::Speed => "m/s",
            Quantity::Kind => "",
        }
    }
}

/// A run directory written by `cmps run`, opened for drawing.
pub struct RunDir {
    pub dir: PathBuf,
    particles: PathBuf,
    /// Particle spacing l0 [m] (`particles.spacing` of DIR/case.toml).
    pub l0: f64,
    /// Fallback window when a frame has no particle: the case's domain box.
    pub domain: [f64; 4],
    times: Vec<f64>,
}

/// One frame, reduced to what is drawn (2D positions, kinds, the coloured value).
pub struct Frame {
    pub index: usize,
    pub time: f64,
    pub position: Vec<[f64; 2]>,
    pub kind: Vec<Kind>,
    /// The quantity being drawn, per particle (0 for [`Quantity::Kind`]).
    pub value: Vec<f64>,
}

/// A path problem: the user named the wrong directory or file (exit 2).
fn bad_input(path: &Path, message: impl std::fmt::Display) -> Error {
    Error::Parse { message: format!("{}: {message}", path.display()) }
}

impl RunDir {
    pub fn open(dir: &Path) -> Result<Self, Error> {
        if !dir.is_dir() {
            return Err(bad_input(dir, "no such directory (expected the output directory of `cmps run`)"));
        }
        let case_path = dir.join("case.toml");
        let particles = dir.join("particles.vtkhdf");
        for file in [&case_path, &particles] {
            if !file.is_file() {
                return Err(bad_input(file, "not found (is this the output directory of `cmps run`?)"));
            }
        }
        let case = Case::from_path(&case_path).map_err(|e| match e {
            Error::Io { source, .. } => bad_input(&case_path, source),
            other => other,
        })?;
        if case.domain.dimension != 2 {
            return Err(Error::Case {
                key: "domain.dimension".into(),
                message: format!(
                    "{}: cmps render draws 2D runs only, this one is {}D (open particles.vtkhdf in ParaView)",
                    case_path.display(),
                    case.domain.dimension
                ),
            });
        }
        let times = read_times(&particles).map_err(|e| bad_input(&particles, e))?;
        if times.is_empty() {
            return Err(bad_input(&particles, "the file holds no frame"));
        }
        let (min, max) = (&case.domain.min, &case.domain.max);
        Ok(Self {
            dir: dir.to_path_buf(),
            particles,
            l0: case.particles.spacing,
            domain: [min[0], max[0], min[1], max[1]],
            times,
        })
    }

    /// Index of the frame nearest `time`, and a note for the user when it is not at `time`.
    pub fn nearest(&self, time: f64) -> (usize, Option<String>) {
        let mut best = 0;
        for (i, t) in self.times.iter().enumerate() {
            if (t - time).abs() < (self.times[best] - time).abs() {
                best = i;
            }
        }
        let (first, last) = (self.times[0], self.times[self.times.len() - 1]);
        let found = self.times[best];
        // Frames come at the first step past each output time, so the nearest frame is usually a
        // time step away from a round time: say so only when it is outside the frames or far off.
        let spacing = match (best.checked_sub(1).map(|i| self.times[i]), self.times.get(best + 1)) {
            (Some(before), Some(after)) => (found - before).min(after - found),
            (Some(before), None) => found - before,
            (None, Some(after)) => after - found,
            (None, None) => f64::INFINITY,
        };
        let outside = time < first || time > last;
        let far = (found - time).abs() > NOTE_FRACTION * spacing;
        let note = (outside || far).then(|| {
            let why = if outside {
                format!("t = {time} s is outside its frames ({first:.4} .. {last:.4} s)")
            } else {
                format!("no frame near t = {time} s")
            };
            format!("{}: {why}; drawing the nearest, t = {found:.4} s", self.dir.display())
        });
        (best, note)
    }

    pub fn frame(&self, index: usize, quantity: Quantity) -> Result<Frame, Error> {
        let data = read_frame(&self.particles, index).map_err(|e| bad_input(&self.particles, e))?;
        let value = match quantity {
            Quantity::Pressure => data.pressure,
            Quantity::Speed => data.velocity.iter().map(|v| (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt()).collect(),
            Quantity::Kind => vec![0.0; data.len()],
        };
        let mut kind = Vec::with_capacity(data.kind.len());
        for (i, &code) in data.kind.iter().enumerate() {
            let known = Kind::from_code(code);
            kind.push(known.ok_or_else(|| bad_input(&self.particles, format!("frame {index}: particle {i} has an unknown kind {code}")))?);
        }
        Ok(Frame {
            index,
            time: data.time,
            position: data.position.iter().map(|p| [p[0], p[1]]).collect(),
            kind,
            value,
        })
    }
}

/// A nearest frame farther than this fraction of the frame spacing from the requested time is
/// reported.
const NOTE_FRACTION: f64 = 0.25;

impl Frame {
    /// Bounding box of the particles, [xmin, xmax, ymin, ymax], or `None` if there is none.
    pub fn bounds(&self) -> Option<[f64; 4]> {
        let mut b = [f64::INFINITY, f64::NEG_INFINITY, f64::INFINITY, f64::NEG_INFINITY];
        for p in self.position.iter().filter(|p| p[0].is_finite() && p[1].is_finite()) {
            b = [b[0].min(p[0]), b[1].max(p[0]), b[2].min(p[1]), b[3].max(p[1])];
        }
        (b[0] <= b[1]).then_some(b)
    }

    /// Smallest and largest finite value over the fluid particles.
    pub fn fluid_range(&self) -> Option<(f64, f64)> {
        let values = self.kind.iter().zip(&self.value).filter(|(k, v)| **k == Kind::Fluid && v.is_finite());
        values.fold(None, |range, (_, &v)| match range {
            None => Some((v, v)),
            Some((lo, hi)) => Some((f64::min(lo, v), f64::max(hi, v))),
        })
    }
}
