//! Case files: reading TOML, applying `key.path=value` overrides, and validating values.

mod estimate;
mod locate;
mod schema;

pub use estimate::{available_memory, SizeEstimate, FALLBACK_MEMORY_BYTES};
pub use locate::key_line;
pub use schema::*;

use std::path::Path;

use crate::error::{Error, Result};

/// One problem found by [`Case::problems`]: the key path and what is wrong with it.
#[derive(Clone, Debug, PartialEq)]
pub struct Problem {
    pub key: String,
    pub message: String,
}

impl std::fmt::Display for Problem {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "`{}`: {}", self.key, self.message)
    }
}

impl Case {
    /// Parses TOML text. Syntax errors, unknown keys and wrong types name the line.
    pub fn from_toml_str(text: &str) -> Result<Self> {
        Self::from_toml_str_with_overrides(text, &[])
    }

    /// Reads and parses a case file; the files it names are taken from its directory
    /// ([`Case::locate_files`]).
    pub fn from_path(path: &Path) -> Result<Self> {
        let text = std::fs::read_to_string(path)
            .map_err(|source| Error::Io { path: path.display().to_string(), source })?;
        let mut case = Self::from_toml_str(&text).map_err(|e| match e {
            Error::Parse { message } => Error::Parse { message: format!("{}: {message}", path.display()) },
            other => other,
        })?;
        case.locate_files(path);
        Ok(case)
    }

    /// Makes the relative paths of the files the case names (`wall.stl.file`) absolute, taken
    /// from the directory of `case_file`, so that the case as run (`DIR/case.toml`) and a run
    /// resumed from it find the same files from anywhere.
    pub fn locate_files(&mut self, case_file: &Path) {
        let directory = case_file.parent().unwrap_or(Path::new(""));
        for stl in self.wall.iter_mut().filter_map(|w| w.stl.as_mut()) {
            let file = Path::new(&stl.file);
            if file.is_relative() && !stl.file.trim().is_empty() {
                let joined = directory.join(file);
                stl.file = std::path::absolute(&joined).unwrap_or(joined).display().to_string();
            }
        }
    }

    /// Parses TOML text with overrides but without the value checks (for `cmps check`, which
    /// lists every problem with [`Case::problems`]).
    pub fn parse_unchecked(text: &str, overrides: &[(String, String)]) -> Result<Self> {
        let mut case: Self = if overrides.is_empty() {
            toml::from_str(text).map_err(parse_error)?
        } else {
            let mut table = parse_table(text)?;
            for (key, value) in overrides {
                set_key(&mut table, key, value)?;
            }
            toml::Value::Table(table).try_into().map_err(parse_error)?
        };
        crate::scheme::registry::fill_defaults(&mut case.method);
        Ok(case)
    }

    /// Parses TOML text after applying overrides `(key.path, value)`, where value is TOML
    /// (`0.002`, `"cmps"`, `[0, -9.81]`) or, failing that, a bare string.
    pub fn from_toml_str_with_overrides(text: &str, overrides: &[(String, String)]) -> Result<Self> {
        let case = Self::parse_unchecked(text, overrides)?;
        case.check()?;
        Ok(case)
    }

    /// This case with overrides applied (round trip through TOML, so the same checks apply).
    pub fn with_overrides(&self, overrides: &[(String, String)]) -> Result<Self> {
        Self::from_toml_str_with_overrides(&self.to_toml(), overrides)
    }

    /// The case as TOML with every default written out.
    pub fn to_toml(&self) -> String {
        toml::to_string(self).unwrap_or_else(|e| format!("# could not serialise the case: {e}\n"))
    }

    /// The first problem, as an error.
    pub fn check(&self) -> Result<()> {
        match self.problems().into_iter().next() {
            Some(p) => Err(Error::Case { key: p.key, message: p.message }),
            None => Ok(()),
        }
    }

    /// Every value problem in the case (empty if it is valid).
    pub fn problems(&self) -> Vec<Problem> {
        let mut v = Validator { problems: Vec::new(), dimension: self.domain.dimension };
        v.validate(self);
        v.problems
    }

    /// The largest radius of the method, in metres.
    pub fn largest_radius(&self) -> f64 {
        let m = &self.method;
        m.radius_number_density.max(m.gradient_radius()).max(m.radius_laplacian) * self.particles.spacing
    }
}

fn parse_table(text: &str) -> Result<toml::Table> {
    text.parse::<toml::Table>().map_err(parse_error)
}

fn parse_error(e: toml::de::Error) -> Error {
    Error::Parse { message: e.to_string().trim_end().to_string() }
}

/// Sets `key` (dotted, with integer segments indexing arrays) to `value` in `table`.
fn set_key(table: &mut toml::Table, key: &str, value: &str) -> Result<()> {
    let parsed: toml::Value = format!("v = {value}")
        .parse::<toml::Table>()
        .ok()
        .and_then(|mut t| t.remove("v"))
        .unwrap_or_else(|| toml::Value::String(value.to_string()));
    let segments: Vec<&str> = key.split('.').collect();
    if segments.iter().any(|s| s.is_empty()) {
        return Err(Error::case(key, "override key has an empty segment"));
    }
    let mut root = toml::Value::Table(std::mem::take(table));
    let result = set_in(&mut root, &segments, parsed, key);
    if let toml::Value::Table(t) = root {
        *table = t;
    }
    result
}

fn set_in(node: &mut toml::Value, segments: &[&str], new: toml::Value, key: &str) -> Result<()> {
    let Some((head, rest)) = segments.split_first() else {
        *node = new;
        return Ok(());
    };
    let child = match node {
        toml::Value::Table(t) => t
            .entry((*head).to_string())
            .or_insert_with(|| toml::Value::Table(toml::Table::new())),
        toml::Value::Array(a) => {
            let index: usize = head
                .parse()
                .map_err(|_| Error::case(key, format!("`{head}` indexes an array: use a number")))?;
            let len = a.len();
            a.get_mut(index)
                .ok_or_else(|| Error::case(key, format!("index {index} is past the array's {len} items")))?
        }
        _ => return Err(Error::case(key, format!("`{head}` is inside a value that is not a table"))),
    };
    set_in(child, rest, new, key)
}

struct Validator {
    problems: Vec<Problem>,
    dimension: usize,
}

impl Validator {
    fn problem(&mut self, key: impl Into<String>, message: impl Into<String>) {
        self.problems.push(Problem { key: key.into(), message: message.into() });
    }

    fn positive(&mut self, key: &str, value: f64) {
        if !(value.is_finite() && value > 0.0) {
            self.problem(key, format!("must be a positive number, got {value}"));
        }
    }

    fn non_negative(&mut self, key: &str, value: f64) {
        if !(value.is_finite() && value >= 0.0) {
            self.problem(key, format!("must be zero or positive, got {value}"));
        }
    }

    fn vector(&mut self, key: &str, value: &[f64]) -> bool {
        if value.len() != self.dimension {
            self.problem(key, format!("has {} components but domain.dimension is {}", value.len(), self.dimension));
            return false;
        }
        if let Some(bad) = value.iter().find(|x| !x.is_finite()) {
            self.problem(key, format!("has a component that is not finite ({bad})"));
            return false;
        }
        true
    }

    /// Every check, table by table, in the order `cmps check` lists the problems. The dimension
    /// comes first (every table's vectors are checked against it); the checks that span tables
    /// (overlapping regions, the size estimate) come last, as they need a valid spacing and radii.
    fn validate(&mut self, case: &Case) {
        if case.schema_version != SCHEMA_VERSION {
            self.problem("schema_version", format!("must be {SCHEMA_VERSION}, got {}", case.schema_version));
        }
        let d = self.dimension;
        if d != 2 && d != 3 {
            self.problem("domain.dimension", format!("must be 2 or 3, got {d}"));
            return;
        }
        self.particles(&case.particles);
        let domain_ok = self.domain(case);
        self.fluid(case, domain_ok);
        self.walls(&case.wall, case.particles.spacing);
        self.wavemakers(case);
        let radii_ok = self.method(case);
        self.time(&case.time);
        self.divergence(&case.divergence);
        self.solver(&case.solver);
        self.output(case, domain_ok);
        let l0 = case.particles.spacing;
        if l0.is_finite() && l0 > 0.0 && radii_ok {
            self.overlapping_regions(&case.fluid.region, l0);
            let (available, source) = estimate::available_memory();
            if let Some((key, message)) = estimate::too_large(&case.estimate_size(), available, source) {
                self.problem(key, message);
            }
        }
    }

    /// `[particles]`: the spacing l0, which sizes everything else.
    fn particles(&mut self, particles: &ParticleSpacing) {
        self.positive("particles.spacing", particles.spacing);
    }

    /// `[domain]`: its corners, and periodic axes whose period fits the lattice and the
    /// method's radius. Returns whether the corners are valid (the other tables' checks of
    /// "inside the domain" need them).
    fn domain(&mut self, case: &Case) -> bool {
        let d = self.dimension;
        let l0 = case.particles.spacing;
        let domain_ok = self.vector("domain.min", &case.domain.min) & self.vector("domain.max", &case.domain.max);
        if domain_ok {
            for k in 0..d {
                if case.domain.max[k] <= case.domain.min[k] {
                    self.problem("domain.max", format!("component {k} ({}) must exceed domain.min ({})", case.domain.max[k], case.domain.min[k]));
                }
            }
        }
        for (n, axis) in case.domain.periodic.iter().enumerate() {
            let k = axis.index();
            if k >= d {
                self.problem(format!("domain.periodic[{n}]"), format!("axis {axis:?} does not exist in {d}D"));
            } else if domain_ok && l0 > 0.0 {
                let period = case.domain.max[k] - case.domain.min[k];
                let cells = period / l0;
                if (cells - cells.round()).abs() > 1e-6 * cells {
                    self.problem("domain.periodic", format!("the period along {axis:?} ({period} m) must be a whole number of spacings ({cells:.4} × {l0} m): the lattice must close on itself"));
                }
                if period < 2.0 * case.largest_radius() {
                    self.problem("domain.periodic", format!("the period along {axis:?} ({period} m) must be at least twice the largest radius ({} m)", case.largest_radius()));
                }
            }
        }
        domain_ok
    }

    /// `[fluid]` and its `[[fluid.region]]`s (their overlaps are checked last, with valid
    /// spacing and radii).
    fn fluid(&mut self, case: &Case, domain_ok: bool) {
        let d = self.dimension;
        let l0 = case.particles.spacing;
        let f = &case.fluid;
        self.positive("fluid.density", f.density);
        self.non_negative("fluid.kinematic_viscosity", f.kinematic_viscosity);
        if !f.gravity.is_empty() {
            self.vector("fluid.gravity", &f.gravity);
        }
        if f.region.is_empty() {
            self.problem("fluid.region", "at least one [[fluid.region]] is needed");
        }
        for (n, region) in f.region.iter().enumerate() {
            let key = format!("fluid.region[{n}]");
            let (velocity, gradient) = match region {
                Region::Box { min, max, velocity, velocity_gradient, solitary_wave } => {
                    let box_ok = self.vector(&format!("{key}.min"), min) && self.vector(&format!("{key}.max"), max);
                    if box_ok {
                        if (0..d).any(|k| max[k] - min[k] < l0) {
                            self.problem(format!("{key}.max"), format!("the box is thinner than one spacing ({l0} m) along some axis: it would hold no particle"));
                        }
                        if domain_ok && (0..d).any(|k| min[k] < case.domain.min[k] || max[k] > case.domain.max[k]) {
                            self.problem(key.clone(), "the box is not inside the domain");
                        }
                    }
                    if let Some(wave) = solitary_wave {
                        let key = format!("{key}.solitary_wave");
                        if velocity.is_some() || velocity_gradient.is_some() {
                            self.problem(key.clone(), "gives the box's velocity: leave out `velocity` and `velocity_gradient`");
                        }
                        if box_ok {
                            self.solitary_wave(case, &key, wave, min, max, domain_ok);
                        }
                    }
                    (velocity, velocity_gradient)
                }
                Region::Circle { center, radius, lattice_offset, jitter, velocity, velocity_gradient, .. } => {
                    self.positive(&format!("{key}.radius"), *radius);
                    if let Some(jitter) = jitter
                        && !(0.0..0.5).contains(jitter)
                    {
                        self.problem(format!("{key}.jitter"), format!("is {jitter}; it is a fraction of the spacing, in [0, 0.5)"));
                    }
                    if let Some(offset) = lattice_offset
                        && self.vector(&format!("{key}.lattice_offset"), offset)
                        && offset.iter().any(|o| !(0.0..1.0).contains(o))
                    {
                        self.problem(format!("{key}.lattice_offset"), "components are fractions of the spacing, in [0, 1)");
                    }
                    if *radius < l0 {
                        self.problem(format!("{key}.radius"), format!("radius {radius} m is smaller than the spacing {l0} m"));
                    }
                    if self.vector(&format!("{key}.center"), center)
                        && domain_ok
                        && (0..d).any(|k| center[k] - radius < case.domain.min[k] || center[k] + radius > case.domain.max[k])
                    {
                        self.problem(key.clone(), "the circle is not inside the domain");
                    }
                    (velocity, velocity_gradient)
                }
            };
            if let Some(v) = velocity {
                self.vector(&format!("{key}.velocity"), v);
            }
            if let Some(g) = gradient {
                if g.len() != d {
                    self.problem(format!("{key}.velocity_gradient"), format!("must have {d} rows, got {}", g.len()));
                }
                for (r, row) in g.iter().enumerate() {
                    self.vector(&format!("{key}.velocity_gradient[{r}]"), row);
                }
            }
        }
    }

    /// `[fluid.region.solitary_wave]` of a box with valid corners: a wave of the first-order
    /// theory's range on the box's still water, under gravity along the vertical, whole inside
    /// the box along x and inside the domain above it.
    fn solitary_wave(&mut self, case: &Case, key: &str, wave: &SolitaryWave, min: &[f64], max: &[f64], domain_ok: bool) {
        let d = self.dimension;
        let (big_h, depth, x0) = (wave.wave_height, wave.still_water_depth, wave.crest);
        self.positive(&format!("{key}.wave_height"), big_h);
        self.positive(&format!("{key}.still_water_depth"), depth);
        if !(big_h > 0.0 && depth > 0.0 && big_h.is_finite() && depth.is_finite()) {
            return;
        }
        if big_h > SOLITARY_MAX_RATIO * depth {
            self.problem(
                format!("{key}.wave_height"),
                format!("H/d = {:.3} is above {SOLITARY_MAX_RATIO}: no first-order solitary wave is that high (they break near H/d = 0.8)", big_h / depth),
            );
        }
        let height = max[d - 1] - min[d - 1];
        if (depth - height).abs() > SOLITARY_DEPTH_SLACK * depth {
            self.problem(
                format!("{key}.still_water_depth"),
                format!("is {depth} m, but the box is {height} m high: the box is the still water, its bottom the bed and its top the still-water level"),
            );
        }
        let half_length = crate::setup::solitary_wave::half_length(big_h, depth);
        if !x0.is_finite() {
            self.problem(format!("{key}.crest"), format!("must be a finite number, got {x0}"));
        } else if x0 - half_length < min[0] || x0 + half_length > max[0] {
            self.problem(
                format!("{key}.crest"),
                format!(
                    "the wave, its crest at x = {x0} m and its half-length arccosh(√20)/k = {half_length:.4} m (where η = H/20), does not fit in the box along x ({} to {} m)",
                    min[0], max[0]
                ),
            );
        }
        if domain_ok && max[d - 1] + big_h > case.domain.max[d - 1] {
            self.problem(format!("{key}.wave_height"), format!("the crest, at {} m, is above the domain ({} m)", max[d - 1] + big_h, case.domain.max[d - 1]));
        }
        let g = &case.fluid.gravity;
        if g.len() != d || !(g[d - 1] < 0.0 && g[..d - 1].iter().all(|x| *x == 0.0)) {
            self.problem(key.to_string(), "needs gravity down the last axis (fluid.gravity): its celerity is √(g(d + H))");
        }
    }

    /// `[[wall]]`: each a polyline (2D), a tank or a box, with at least one wall layer.
    fn walls(&mut self, walls: &[Wall], l0: f64) {
        let d = self.dimension;
        for (n, wall) in walls.iter().enumerate() {
            let key = format!("wall[{n}]");
            match (&wall.polyline, &wall.tank, &wall.solid_box, &wall.stl) {
                (Some(points), None, None, None) => {
                    if d != 2 {
                        self.problem(format!("{key}.polyline"), "polylines are 2D walls: use `tank`, `box` or `stl` in 3D");
                    }
                    if points.len() < 2 {
                        self.problem(format!("{key}.polyline"), format!("needs at least two points, got {}", points.len()));
                    }
                    for (p, point) in points.iter().enumerate() {
                        self.vector(&format!("{key}.polyline[{p}]"), point);
                    }
                    if points.len() >= 2 && points.iter().all(|p| p.len() == d) {
                        for s in 1..points.len() {
                            let length: f64 = (0..d).map(|k| (points[s][k] - points[s - 1][k]).powi(2)).sum::<f64>().sqrt();
                            if length == 0.0 {
                                self.problem(format!("{key}.polyline[{s}]"), "repeats the previous point (zero-length segment)");
                            }
                        }
                    }
                }
                (None, Some(tank), None, None) => {
                    if self.vector(&format!("{key}.tank.min"), &tank.min) && self.vector(&format!("{key}.tank.max"), &tank.max) && (0..d).any(|k| tank.max[k] <= tank.min[k]) {
                        self.problem(format!("{key}.tank.max"), "must exceed tank.min along every axis");
                    }
                }
                (None, None, Some(solid), None) => {
                    let (min_ok, max_ok) = (self.vector(&format!("{key}.box.min"), &solid.min), self.vector(&format!("{key}.box.max"), &solid.max));
                    if min_ok && max_ok {
                        if let Some(k) = (0..d).find(|&k| solid.max[k] <= solid.min[k]) {
                            self.problem(format!("{key}.box.max"), format!("must exceed box.min along every axis (axis {k}: {} ≤ {})", solid.max[k], solid.min[k]));
                        } else if let Some(k) = (0..d).find(|&k| l0 > 0.0 && solid.max[k] - solid.min[k] < l0 * (1.0 - 1e-6)) {
                            self.problem(
                                format!("{key}.box.max"),
                                format!("the box is {} m thick along axis {k}, thinner than the spacing {l0} m: it would hold no lattice layer", solid.max[k] - solid.min[k]),
                            );
                        }
                    }
                }
                (None, None, None, Some(stl)) => self.stl(&format!("{key}.stl"), stl),
                _ => self.problem(key.clone(), "give exactly one of `polyline`, `tank`, `box` or `stl`"),
            }
            if wall.wall_layers == 0 {
                self.problem(format!("{key}.wall_layers"), "must be at least 1");
            }
            if let Some(v) = &wall.velocity {
                self.vector(&format!("{key}.velocity"), v);
            }
        }
    }

    /// `[[wall]] stl`: a 3D case, a file named, a positive scale and 3D vectors. The mesh itself
    /// is read and checked when the particles are built (`crate::setup::stl`).
    fn stl(&mut self, key: &str, stl: &StlSurface) {
        if self.dimension != 3 {
            self.problem(key, "STL walls are 3D surfaces: use `polyline`, `tank` or `box` in 2D");
            return;
        }
        if stl.file.trim().is_empty() {
            self.problem(format!("{key}.file"), "names no file");
        }
        self.positive(&format!("{key}.scale"), stl.scale);
        for (name, v) in [("translate", &stl.translate), ("lattice_origin", &stl.lattice_origin)] {
            if let Some(v) = v {
                self.vector(&format!("{key}.{name}"), v);
            }
        }
    }

    /// `[[wavemaker]]`: each moves a 2D polyline wall of the case, under gravity.
    fn wavemakers(&mut self, case: &Case) {
        let d = self.dimension;
        for (n, wavemaker) in case.wavemaker.iter().enumerate() {
            let key = format!("wavemaker[{n}]");
            self.positive(&format!("{key}.wave_height"), wavemaker.wave_height);
            self.positive(&format!("{key}.still_water_depth"), wavemaker.still_water_depth);
            self.non_negative(&format!("{key}.start"), wavemaker.start);
            match case.wall.get(wavemaker.wall) {
                None => self.problem(format!("{key}.wall"), format!("there is no wall {} (the case has {})", wavemaker.wall, case.wall.len())),
                Some(w) if w.polyline.is_none() || d != 2 => self.problem(format!("{key}.wall"), "a wavemaker moves a 2D polyline wall"),
                Some(_) => {}
            }
            if case.fluid.gravity.iter().all(|g| *g == 0.0) {
                self.problem(key.clone(), "a solitary-wave paddle needs gravity (its celerity is √(g(h + H)))");
            }
        }
    }

    /// `[method]`. Returns whether the radii are valid (the size estimate needs them).
    fn method(&mut self, case: &Case) -> bool {
        let m = &case.method;
        let radii = [("method.radius_number_density".to_string(), m.radius_number_density), ("method.radius_laplacian".to_string(), m.radius_laplacian)]
            .into_iter()
            .chain(m.radius_gradient.keyed());
        let radii_ok = radii.clone().all(|(_, r)| r.is_finite() && r > 1.0);
        for (key, r) in radii {
            if !(r.is_finite() && r > 1.0) {
                self.problem(key, format!("must exceed 1 (it is in units of the spacing), got {r}"));
            }
        }
        if !(m.surface_threshold > 0.0 && m.surface_threshold < 1.0) {
            self.problem("method.surface_threshold", format!("must be in (0, 1), got {}", m.surface_threshold));
        }
        self.non_negative("method.compressibility", m.compressibility);
        self.problems.extend(crate::scheme::registry::problems(m));
        radii_ok
    }

    /// `[time]`: the end, and the time step's bounds and stability factors.
    fn time(&mut self, t: &Time) {
        self.non_negative("time.end", t.end);
        self.positive("time.courant", t.courant);
        self.positive("time.dt_max", t.dt_max);
        if let Some(dt_min) = t.dt_min {
            self.positive("time.dt_min", dt_min);
            if dt_min > t.dt_max {
                self.problem("time.dt_min", format!("({}) exceeds time.dt_max ({})", dt_min, t.dt_max));
            }
        }
        self.positive("time.diffusion_number", t.diffusion_number);
        self.non_negative("time.pressure_courant", t.pressure_courant);
    }

    /// `[divergence]`: the bounds past which a run is stopped as diverged.
    fn divergence(&mut self, d: &Divergence) {
        if let Some(max_speed) = d.max_speed {
            self.positive("divergence.max_speed", max_speed);
        }
        self.positive("divergence.speed_factor", d.speed_factor);
        self.positive("divergence.pressure_energy_gain", d.pressure_energy_gain);
    }

    /// `[solver]`: the pressure solve's tolerances and iteration cap.
    fn solver(&mut self, s: &Solver) {
        self.positive("solver.tolerance", s.tolerance);
        self.non_negative("solver.absolute_tolerance", s.absolute_tolerance);
        if s.max_iterations == 0 {
            self.problem("solver.max_iterations", "must be at least 1");
        }
    }

    /// `[output]`: the intervals, gauges inside the domain along x, and the probes.
    fn output(&mut self, case: &Case, domain_ok: bool) {
        let o = &case.output;
        self.positive("output.interval", o.interval);
        self.non_negative("output.checkpoint_interval", o.checkpoint_interval);
        for (n, x) in o.gauges.iter().enumerate() {
            if !x.is_finite() || (domain_ok && (*x < case.domain.min[0] || *x > case.domain.max[0])) {
                self.problem(format!("output.gauges[{n}]"), format!("{x} is not inside the domain along x"));
            }
        }
        self.probes(case, domain_ok);
    }

    /// `[[output.probe]]`: unique names that make CSV columns, centres inside the domain,
    /// positive radii.
    fn probes(&mut self, case: &Case, domain_ok: bool) {
        let d = self.dimension;
        for (n, probe) in case.output.probes.iter().enumerate() {
            let key = format!("output.probe[{n}]");
            if probe.name.is_empty() {
                self.problem(format!("{key}.name"), "must not be empty (it names the probe's column of probes.csv)");
            } else if probe.name.contains([',', '"', '\n', '\r']) || probe.name == "time" {
                self.problem(format!("{key}.name"), format!("{:?} cannot name a column of probes.csv (no commas, quotes or line breaks, and not \"time\")", probe.name));
            } else if let Some(first) = case.output.probes[..n].iter().position(|p| p.name == probe.name) {
                self.problem(format!("{key}.name"), format!("{:?} is already the name of output.probe[{first}]", probe.name));
            }
            if self.vector(&format!("{key}.position"), &probe.position)
                && domain_ok
                && (0..d).any(|k| probe.position[k] < case.domain.min[k] || probe.position[k] > case.domain.max[k])
            {
                self.problem(format!("{key}.position"), format!("{:?} is not inside the domain", probe.position));
            }
            self.positive(&format!("{key}.radius"), probe.radius);
        }
    }

    /// Fluid regions must not share volume: their particles would sit on top of each other.
    fn overlapping_regions(&mut self, regions: &[Region], l0: f64) {
        for b in 1..regions.len() {
            for a in 0..b {
                if overlap_depth(&regions[a], &regions[b], self.dimension).is_some_and(|depth| depth > OVERLAP_SLACK * l0) {
                    self.problem(format!("fluid.region[{b}]"), format!("overlaps fluid.region[{a}]: their particles would sit on top of each other"));
                }
            }
        }
    }
}

/// The first-order solitary wave is a long-wave approximation: above this H/d its celerity and
/// shape are off by more than the next order's correction (Synolakis 1987's data reach 0.63 only
/// for breaking waves).
const SOLITARY_MAX_RATIO: f64 = 0.6;
/// The still-water depth must be the box's height to round-off (a relative slack).
const SOLITARY_DEPTH_SLACK: f64 = 1e-9;

/// Regions that only touch (share a face) do not overlap; round-off in their corners is below
/// this fraction of the spacing.
const OVERLAP_SLACK: f64 = 1e-6;

/// How deep two regions overlap [m] (negative if apart); `None` if a vector is invalid.
fn overlap_depth(a: &Region, b: &Region, d: usize) -> Option<f64> {
    let valid = |v: &[f64]| v.len() == d && v.iter().all(|x| x.is_finite());
    let distance_to_box = |c: &[f64], min: &[f64], max: &[f64]| (0..d).map(|k| (c[k] - c[k].clamp(min[k].min(max[k]), max[k].max(min[k]))).powi(2)).sum::<f64>().sqrt();
    match (a, b) {
        (Region::Box { min: a0, max: a1, .. }, Region::Box { min: b0, max: b1, .. }) => {
            (valid(a0) && valid(a1) && valid(b0) && valid(b1))
                .then(|| (0..d).map(|k| a1[k].min(b1[k]) - a0[k].max(b0[k])).fold(f64::INFINITY, f64::min))
        }
        (Region::Circle { center: ca, radius: ra, .. }, Region::Circle { center: cb, radius: rb, .. }) => (valid(ca) && valid(cb))
            .then(|| ra + rb - (0..d).map(|k| (ca[k] - cb[k]).powi(2)).sum::<f64>().sqrt()),
        (Region::Box { min, max, .. }, Region::Circle { center, radius, .. })
        | (Region::Circle { center, radius, .. }, Region::Box { min, max, .. }) => {
            (valid(min) && valid(max) && valid(center)).then(|| radius - distance_to_box(center, min, max))
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const MINIMAL: &str = r#"
schema_version = 1
[domain]
dimension = 2
min = [0.0, 0.0]
max = [1.0, 1.0]
[particles]
spacing = 0.05
[fluid]
gravity = [0.0, -9.81]
[[fluid.region]]
shape = "box"
min = [0.0, 0.0]
max = [0.5, 0.5]
[time]
end = 0.1
"#;

    #[test]
    fn defaults_fill_in_and_round_trip() {
        let case = Case::from_toml_str(MINIMAL).unwrap();
        assert_eq!(case.method.radius_laplacian, 3.1);
        assert_eq!(case.solver.max_iterations, 5000);
        let again = Case::from_toml_str(&case.to_toml()).unwrap();
        assert_eq!(case, again);
    }

    #[test]
    fn overrides_reach_nested_keys_and_array_items() {
        let overrides = [
            ("particles.spacing".to_string(), "0.025".to_string()),
            ("method.pressure_gradient".to_string(), "cmps".to_string()),
            ("fluid.region.0.max".to_string(), "[0.4, 0.3]".to_string()),
        ];
        let case = Case::from_toml_str_with_overrides(MINIMAL, &overrides).unwrap();
        assert_eq!(case.particles.spacing, 0.025);
        assert_eq!(case.method.pressure_gradient, "cmps");
        match &case.fluid.region[0] {
            Region::Box { max, .. } => assert_eq!(max, &vec![0.4, 0.3]),
            other => panic!("unexpected region {other:?}"),
        }
    }

    #[test]
    fn unknown_keys_and_bad_values_are_named() {
        let err = Case::from_toml_str(&MINIMAL.replace("[time]", "[time]\nfinish = 2.0")).unwrap_err();
        assert!(err.to_string().contains("finish"), "{err}");
        let err = Case::from_toml_str(&MINIMAL.replace("spacing = 0.05", "spacing = -1.0")).unwrap_err();
        assert!(err.to_string().contains("particles.spacing"), "{err}");
        let err = Case::from_toml_str(&MINIMAL.replace("gravity = [0.0, -9.81]", "gravity = [0.0, -9.81, 0.0]")).unwrap_err();
        assert!(err.to_string().contains("fluid.gravity"), "{err}");
    }

    #[test]
    fn probes_read_round_trip_and_take_overrides() {
        let with_probes = MINIMAL.to_string() + "[[output.probe]]\nname = \"P1\"\nposition = [1.0, 0.2]\nradius = 0.05\n";
        let case = Case::from_toml_str(&with_probes).unwrap();
        assert_eq!(case.output.probes[0].particles, ProbeParticles::FluidAndWall);
        assert_eq!(Case::from_toml_str(&case.to_toml()).unwrap(), case);
        let overrides = [
            ("output.probe.0.radius".to_string(), "0.1".to_string()),
            ("output.probe.0.particles".to_string(), "fluid".to_string()),
        ];
        let changed = Case::from_toml_str_with_overrides(&with_probes, &overrides).unwrap();
        assert_eq!((changed.output.probes[0].radius, changed.output.probes[0].particles), (0.1, ProbeParticles::Fluid));
        // A whole array of probes in one override, as inline tables.
        let overrides = [("output.probe".to_string(), "[{ name = \"a\", position = [0.5, 0.5], radius = 0.1 }, { name = \"b\", position = [0.2, 0.5], radius = 0.1 }]".to_string())];
        let two = Case::from_toml_str_with_overrides(MINIMAL, &overrides).unwrap();
        assert_eq!(two.output.probes.iter().map(|p| p.name.as_str()).collect::<Vec<_>>(), ["a", "b"]);
    }

    #[test]
    fn the_gradient_radius_can_differ_between_the_gradients() {
        let per_gradient = MINIMAL.replace("[time]", "[method]\nradius_gradient = { mps = 2.1, cmps = 4.0 }\n[time]");
        let mps = Case::from_toml_str(&per_gradient).unwrap();
        assert_eq!(mps.method.gradient_radius(), 2.1);
        assert_eq!(mps.largest_radius(), 3.1 * 0.05);
        let overrides = [("method.pressure_gradient".to_string(), "cmps".to_string())];
        let cmps = Case::from_toml_str_with_overrides(&per_gradient, &overrides).unwrap();
        assert_eq!(cmps.method.gradient_radius(), 4.0);
        assert_eq!(cmps.largest_radius(), 4.0 * 0.05);
        assert_eq!(Case::from_toml_str(&cmps.to_toml()).unwrap(), cmps);
        // One number still sets both, and overrides a table.
        let overrides = [("method.radius_gradient".to_string(), "3.1".to_string())];
        let both = Case::from_toml_str_with_overrides(&per_gradient, &overrides).unwrap();
        assert_eq!(both.method.gradient_radius(), 3.1);

        let err = Case::from_toml_str(&per_gradient.replace("cmps = 4.0", "cmps = 0.5")).unwrap_err();
        assert!(err.to_string().contains("method.radius_gradient.cmps"), "{err}");
        let err = Case::from_toml_str(&per_gradient.replace("cmps = 4.0", "cmsp = 4.0")).unwrap_err();
        assert!(err.to_string().contains("radius_gradient") && err.to_string().contains("mps = R, cmps = R"), "{err}");
    }
}
