//! Reading what a picture shows: the run directory's case (for l0 and the dimension) and the
//! frame nearest a time, flattened to the picture's plane by a [`Projection`].

use std::path::{Path, PathBuf};

use cmps_core::Error;
use cmps_core::io::{read_frame, read_times};
use cmps_core::model::particles::Kind;
use cmps_core::setup::case::Case;

use super::slice::Slice;
use super::view::View;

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
    /// `domain.dimension`: 2 or 3.
    pub dimension: usize,
    /// The case's domain box, `domain.min` and `domain.max` [m] (z = 0 in 2D): the fallback
    /// window when a frame has no particle.
    pub domain: [[f64; 3]; 2],
    times: Vec<f64>,
}

/// How a frame's positions become the picture's coordinates.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Projection {
    /// A 2D run: x to the right, y up.
    Plane,
    /// A 3D run seen from a direction, painted far to near.
    View(View),
    /// The particles of a 3D run about a cut plane, in the plane's two axes.
    Slice(Slice),
}

/// The particles of a frame as drawn: which, in painting order, where on the picture and (in a
/// view) how far back.
struct Flat {
    order: Vec<usize>,
    position: Vec<[f64; 2]>,
    depth: Option<Vec<f64>>,
}

impl Projection {
    /// The particles at `position` [m] on the picture, the lattice of spacing `l0` [m] (a slice
    /// keeps one layer of it).
    fn flatten(&self, position: &[[f64; 3]], l0: f64) -> Flat {
        match self {
            Projection::Plane => {
                Flat { order: (0..position.len()).collect(), position: position.iter().map(|p| [p[0], p[1]]).collect(), depth: None }
            }
            Projection::Slice(slice) => {
                let order: Vec<usize> = (0..position.len()).filter(|&i| slice.holds(position[i], l0)).collect();
                let position = order.iter().map(|&i| slice.place(position[i])).collect();
                Flat { order, position, depth: None }
            }
            Projection::View(view) => {
                let placed: Vec<([f64; 2], f64)> = position.iter().map(|&p| view.place(p)).collect();
                let mut order: Vec<usize> = (0..placed.len()).collect();
                // Far to near: the painter's algorithm.
                order.sort_by(|&a, &b| placed[b].1.total_cmp(&placed[a].1));
                let (near, far) = placed.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), &(_, d)| (lo.min(d), hi.max(d)));
                let fraction = |d: f64| if far > near { ((d - near) / (far - near)).clamp(0.0, 1.0) } else { 0.0 };
                let depth = Some(order.iter().map(|&i| fraction(placed[i].1)).collect());
                Flat { position: order.iter().map(|&i| placed[i].0).collect(), order, depth }
            }
        }
    }

    /// The picture's [xmin, xmax, ymin, ymax] that holds the box `min`..`max` [m].
    pub fn window_of_box(&self, [min, max]: [[f64; 3]; 2]) -> [f64; 4] {
        match self {
            Projection::Plane => [min[0], max[0], min[1], max[1]],
            Projection::Slice(slice) => {
                let [a, b] = slice.plane_axes();
                [min[a], max[a], min[b], max[b]]
            }
            Projection::View(view) => {
                let mut w = [f64::INFINITY, f64::NEG_INFINITY, f64::INFINITY, f64::NEG_INFINITY];
                for corner in 0..8 {
                    let p = std::array::from_fn(|k| if corner >> k & 1 == 0 { min[k] } else { max[k] });
                    let ([x, y], _) = view.place(p);
                    w = [w[0].min(x), w[1].max(x), w[2].min(y), w[3].max(y)];
                }
                w
            }
        }
    }
}

/// One frame, reduced to what is drawn, in painting order within each kind: picture
/// coordinates, kinds, the coloured value and, in a view, the depth.
pub struct Frame {
    pub index: usize,
    pub time: f64,
    pub position: Vec<[f64; 2]>,
    pub kind: Vec<Kind>,
    /// The quantity being drawn, per particle (0 for [`Quantity::Kind`]).
    pub value: Vec<f64>,
    /// In a view: each particle's depth as a fraction of the frame's, 0 for the nearest particle
    /// and 1 for the farthest; the particles come far to near. `None` for a flat picture.
    pub depth: Option<Vec<f64>>,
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
        let times = read_times(&particles).map_err(|e| bad_input(&particles, e))?;
        if times.is_empty() {
            return Err(bad_input(&particles, "the file holds no frame"));
        }
        let corner = |c: &[f64]| std::array::from_fn(|k| c.get(k).copied().unwrap_or(0.0));
        Ok(Self {
            dir: dir.to_path_buf(),
            particles,
            l0: case.particles.spacing,
            dimension: case.domain.dimension,
            domain: [corner(&case.domain.min), corner(&case.domain.max)],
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

    /// Frame `index` coloured by `quantity` and flattened by `projection`.
    pub fn frame(&self, index: usize, quantity: Quantity, projection: &Projection) -> Result<Frame, Error> {
        let data = read_frame(&self.particles, index).map_err(|e| bad_input(&self.particles, e))?;
        let mut kind = Vec::with_capacity(data.kind.len());
        for (i, &code) in data.kind.iter().enumerate() {
            let known = Kind::from_code(code);
            kind.push(known.ok_or_else(|| bad_input(&self.particles, format!("frame {index}: particle {i} has an unknown kind {code}")))?);
        }
        let Flat { order, position, depth } = projection.flatten(&data.position, self.l0);
        let value = match quantity {
            Quantity::Pressure => data.pressure,
            Quantity::Speed => data.velocity.iter().map(|v| (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt()).collect(),
            Quantity::Kind => vec![0.0; data.len()],
        };
        Ok(Frame {
            index,
            time: data.time,
            position,
            kind: order.iter().map(|&i| kind[i]).collect(),
            value: order.iter().map(|&i| value[i]).collect(),
            depth,
        })
    }
}

/// A nearest frame farther than this fraction of the frame spacing from the requested time is
/// reported.
const NOTE_FRACTION: f64 = 0.25;

impl Frame {
    /// Bounding box of the particles whose kind is `drawn`, [xmin, xmax, ymin, ymax], or `None`
    /// if there is none.
    pub fn bounds(&self, drawn: impl Fn(Kind) -> bool) -> Option<[f64; 4]> {
        let mut b = [f64::INFINITY, f64::NEG_INFINITY, f64::INFINITY, f64::NEG_INFINITY];
        let drawn = self.position.iter().zip(&self.kind).filter(|(_, k)| drawn(**k));
        for (p, _) in drawn.filter(|(p, _)| p[0].is_finite() && p[1].is_finite()) {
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
