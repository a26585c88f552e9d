//! Test support of the cmps workspace, in one place: [`CaseToml`], the case-file builder of the
//! tests' fixtures, [`cli`], how the `cmps` binary's integration tests spawn it, and [`impact`],
//! the measures of the wall-pressure validations.
//!
//! A dev-dependency only. It does not depend on cmps-core, so cmps-core's own unit tests can use
//! it: the builder writes TOML text, which the caller parses with its `Case`.

pub mod cli;
pub mod impact;

use std::fmt::{self, Display};

/// A case file built key by key: the smallest valid case (schema version, domain, spacing, end
/// time, at least one fluid region), then whatever a fixture adds. Every key not set takes its
/// documented default (`crates/cmps-core/src/setup/case/schema.rs`).
///
/// ```
/// let text = cmps_test_support::CaseToml::new(&[0.0, 0.0], &[1.0, 1.0], 0.05, 0.1)
///     .fluid_box(&[0.0, 0.0], &[0.5, 0.5])
///     .set("fluid.gravity", "[0.0, -9.81]")
///     .to_string();
/// assert!(text.contains("[[fluid.region]]\nshape = \"box\"\nmin = [0.0, 0.0]\nmax = [0.5, 0.5]\n"));
/// ```
#[derive(Clone, Debug)]
pub struct CaseToml {
    /// Plain tables in the order written, `[domain]` and `[particles]` first.
    tables: Vec<(String, Vec<String>)>,
    /// The `[[fluid.region]]` items.
    regions: Vec<Vec<String>>,
    /// The `[[wall]]` items.
    walls: Vec<Vec<String>>,
}

impl CaseToml {
    /// A case in the box `min`..`max` [m] (its dimension is their length) at spacing `l0` [m],
    /// run to `end` [s]. It needs a fluid region before it is valid.
    pub fn new(min: &[f64], max: &[f64], l0: f64, end: f64) -> Self {
        assert_eq!(min.len(), max.len(), "domain corners of different dimensions");
        let mut case = Self { tables: Vec::new(), regions: Vec::new(), walls: Vec::new() };
        case = case.set("domain.dimension", min.len()).set("domain.min", vector(min)).set("domain.max", vector(max));
        case.set("particles.spacing", number(l0)).set("time.end", number(end))
    }

    /// Adds a `[[fluid.region]]` box from `min` to `max` [m].
    pub fn fluid_box(mut self, min: &[f64], max: &[f64]) -> Self {
        self.regions.push(vec!["shape = \"box\"".into(), format!("min = {}", vector(min)), format!("max = {}", vector(max))]);
        self
    }

    /// Adds a `[[fluid.region]]` circle (a sphere in 3D) of `radius` [m] about `center`.
    pub fn fluid_circle(mut self, center: &[f64], radius: f64) -> Self {
        self.regions.push(vec![
            "shape = \"circle\"".into(),
            format!("center = {}", vector(center)),
            format!("radius = {}", number(radius)),
        ]);
        self
    }

    /// Adds a `[[wall]]`: an open-top tank from `min` to `max` [m].
    pub fn tank(mut self, min: &[f64], max: &[f64]) -> Self {
        self.walls.push(vec![format!("tank = {{ min = {}, max = {} }}", vector(min), vector(max))]);
        self
    }

    /// Adds a `[[wall]]`: a solid box obstacle from `min` to `max` [m].
    pub fn solid_box(mut self, min: &[f64], max: &[f64]) -> Self {
        self.walls.push(vec![format!("box = {{ min = {}, max = {} }}", vector(min), vector(max))]);
        self
    }

    /// Adds a `[[wall]]`: a closed STL surface, `fields` the keys of its inline table
    /// (`file = "cube.stl", inside = "solid", scale = 0.2`).
    pub fn stl(mut self, fields: &str) -> Self {
        self.walls.push(vec![format!("stl = {{ {fields} }}")]);
        self
    }

    /// Adds a `[[wall]]` along a 2D polyline through `points` [m].
    pub fn polyline(mut self, points: &[[f64; 2]]) -> Self {
        let points: Vec<String> = points.iter().map(|p| vector(p)).collect();
        self.walls.push(vec![format!("polyline = [{}]", points.join(", "))]);
        self
    }

    /// Sets `key = value`, `value` written as TOML (`"[0.0, -9.81]"`, `"\"cmps\""`, `1.0e-3`).
    /// The key names its table: `"time.dt_max"` is `dt_max` of `[time]`; `"fluid.region.velocity"`
    /// and `"wall.velocity"` are keys of the region or wall added last. Setting a key again
    /// replaces it.
    pub fn set(mut self, key: &str, value: impl Display) -> Self {
        let (lines, name) = if let Some(name) = key.strip_prefix("fluid.region.") {
            (self.regions.last_mut().expect("a key of fluid.region before any region"), name)
        } else if let Some(name) = key.strip_prefix("wall.") {
            (self.walls.last_mut().expect("a key of wall before any wall"), name)
        } else {
            let (table, name) = key.rsplit_once('.').expect("a key names its table: `table.key`");
            let index = match self.tables.iter().position(|(t, _)| t == table) {
                Some(index) => index,
                None => {
                    self.tables.push((table.to_string(), Vec::new()));
                    self.tables.len() - 1
                }
            };
            (&mut self.tables[index].1, name)
        };
        let line = format!("{name} = {value}");
        match lines.iter_mut().find(|l| l.split_once(" = ").is_some_and(|(k, _)| k == name)) {
            Some(old) => *old = line,
            None => lines.push(line),
        }
        self
    }
}

/// The case file: the plain tables, with `[fluid]` (if any) before the regions and the walls.
impl Display for CaseToml {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        writeln!(f, "schema_version = 1")?;
        let table = |f: &mut fmt::Formatter<'_>, header: &str, lines: &[String]| {
            writeln!(f, "{header}")?;
            lines.iter().try_for_each(|l| writeln!(f, "{l}"))
        };
        let (before, after): (Vec<_>, Vec<_>) = self
            .tables
            .iter()
            .partition(|(t, _)| ["meta", "domain", "particles", "fluid"].contains(&t.as_str()));
        for (name, lines) in before {
            table(f, &format!("[{name}]"), lines)?;
        }
        for lines in &self.regions {
            table(f, "[[fluid.region]]", lines)?;
        }
        for lines in &self.walls {
            table(f, "[[wall]]", lines)?;
        }
        for (name, lines) in after {
            table(f, &format!("[{name}]"), lines)?;
        }
        Ok(())
    }
}

/// A finite `f64` as a TOML float that parses back to the same value (`1.0`, not `1`).
pub fn number(x: f64) -> String {
    format!("{x:?}")
}

/// A vector as a TOML array of floats.
pub fn vector(v: &[f64]) -> String {
    format!("[{}]", v.iter().map(|&x| number(x)).collect::<Vec<_>>().join(", "))
}
