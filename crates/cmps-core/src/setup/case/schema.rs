//! The case file schema: every key, its unit and its default, in one place.
//!
//! Vectors are TOML arrays whose length must equal `domain.dimension`. Enumerations are
//! lower-case strings. Unknown keys are errors ([`Method`]'s operator parameters are checked by
//! the operators' registry, `crate::scheme::registry`).

use serde::{Deserialize, Serialize};

/// The schema version this build reads.
pub const SCHEMA_VERSION: u32 = 1;

/// A whole case file.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Case {
    /// Must be 1.
    pub schema_version: u32,
    #[serde(default)]
    pub meta: Meta,
    pub domain: Domain,
    pub particles: ParticleSpacing,
    pub fluid: Fluid,
    /// Walls: polylines (2D), open-top tanks and solid boxes (2D and 3D), STL surfaces (3D).
    /// Default: none.
    #[serde(default)]
    pub wall: Vec<Wall>,
    /// Wavemakers, each moving one wall. Default: none.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub wavemaker: Vec<Wavemaker>,
    #[serde(default)]
    pub method: Method,
    pub time: Time,
    #[serde(default)]
    pub solver: Solver,
    #[serde(default)]
    pub output: Output,
    #[serde(default)]
    pub divergence: Divergence,
}

/// When a run has diverged and stops with exit 1, naming the step and the particle (besides
/// `time.dt_min` and non-finite values). The bounds are far beyond what a healthy run reaches
/// (docs/robustness.md measures both on the stress scenes) and are checked after every step.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Divergence {
    /// Largest speed [m/s] of a fluid particle. Default: `speed_factor` × the case's reference
    /// speed U = max(√(2|g|L), the fastest initial or wall speed, the wavemaker's peak speed),
    /// L the largest extent of the domain box.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub max_speed: Option<f64>,
    /// Multiple of U of the default `max_speed`. Default 10.
    #[serde(default = "default_speed_factor")]
    pub speed_factor: f64,
    /// Largest energy [J, J/m in 2D] one pressure stage may add to the fluid, as a fraction of
    /// ½MU² (M the fluid's mass). Default 0.5. A healthy pressure stage takes energy (it
    /// removes the compressing velocity); it adds some where it pushes packed particles apart.
    #[serde(default = "default_pressure_energy_gain")]
    pub pressure_energy_gain: f64,
}

impl Default for Divergence {
    fn default() -> Self {
        Self { max_speed: None, speed_factor: default_speed_factor(), pressure_energy_gain: default_pressure_energy_gain() }
    }
}

fn default_speed_factor() -> f64 {
    10.0
}
fn default_pressure_energy_gain() -> f64 {
    0.5
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Meta {
    /// Default "case".
    #[serde(default = "default_name")]
    pub name: String,
    /// Default "".
    #[serde(default)]
    pub description: String,
}

impl Default for Meta {
    fn default() -> Self {
        Self { name: default_name(), description: String::new() }
    }
}

fn default_name() -> String {
    "case".into()
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Domain {
    /// 2 or 3.
    pub dimension: usize,
    /// Lower corner [m]. Particles leaving the box along a bounded axis are removed and counted.
    pub min: Vec<f64>,
    /// Upper corner [m].
    pub max: Vec<f64>,
    /// Axes along which the box is periodic, e.g. `["x"]`. Default: none.
    #[serde(default)]
    pub periodic: Vec<Axis>,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Axis {
    X,
    Y,
    Z,
}

impl Axis {
    pub fn index(self) -> usize {
        self as usize
    }
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ParticleSpacing {
    /// Initial particle spacing l0 [m].
    pub spacing: f64,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Fluid {
    /// ρ [kg/m³]. Default 1000.
    #[serde(default = "default_density")]
    pub density: f64,
    /// ν [m²/s]. Default 1.0e-6 (water at 20 °C).
    #[serde(default = "default_viscosity")]
    pub kinematic_viscosity: f64,
    /// g [m/s²]. Default: zero.
    #[serde(default)]
    pub gravity: Vec<f64>,
    /// Regions filled with fluid on the l0 lattice. At least one.
    #[serde(default)]
    pub region: Vec<Region>,
}

fn default_density() -> f64 {
    1000.0
}
fn default_viscosity() -> f64 {
    1.0e-6
}

/// A fluid region. Its initial velocity is u = velocity + G·(x − c), with c the centre of the
/// circle or of the box.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "shape", rename_all = "lowercase", deny_unknown_fields)]
pub enum Region {
    /// Lattice points min + (k + ½)·l0 inside [min, max] [m].
    Box {
        min: Vec<f64>,
        max: Vec<f64>,
        #[serde(default, skip_serializing_if = "Option::is_none")]
        velocity: Option<Vec<f64>>,
        #[serde(default, skip_serializing_if = "Option::is_none")]
        velocity_gradient: Option<Vec<Vec<f64>>>,
        /// A solitary wave on the box's still water (`[fluid.region.solitary_wave]`): the box is
        /// the still water (its bottom the bed, its top the still-water level) and the wave's
        /// surface rises above it. Not with `velocity` or `velocity_gradient`. Default: none.
        #[serde(default, skip_serializing_if = "Option::is_none")]
        solitary_wave: Option<SolitaryWave>,
    },
    /// Lattice points center + (k + offset)·l0 with |x − center| < radius (a sphere in 3D) [m].
    Circle {
        center: Vec<f64>,
        radius: f64,
        /// Shift of the lattice against the centre, × l0 (each component in [0, 1)). Default
        /// zero: the lattice is mirror-symmetric about the centre, and so is every symmetric flow
        /// started on it — an offset breaks that symmetry (the elliptical-drop test uses it).
        #[serde(default, skip_serializing_if = "Option::is_none")]
        lattice_offset: Option<Vec<f64>>,
        /// Random displacement of every lattice point, × l0: each component uniform in
        /// [−jitter, jitter], in [0, 0.5). Default 0 (the plain lattice). A lattice keeps its
        /// rows under a stretching flow — no particle leaves a row's mirror plane — so a
        /// stretched drop cannot rearrange and grows in area; a jitter of about 0.15 breaks that
        /// (tests/elliptical_drop.rs). Above about 0.25 pairs start too close and collide.
        #[serde(default, skip_serializing_if = "Option::is_none")]
        jitter: Option<f64>,
        /// Seed of the jitter's random numbers (ChaCha8), so a run is reproducible. Default 0.
        #[serde(default, skip_serializing_if = "Option::is_none")]
        jitter_seed: Option<u64>,
        #[serde(default, skip_serializing_if = "Option::is_none")]
        velocity: Option<Vec<f64>>,
        #[serde(default, skip_serializing_if = "Option::is_none")]
        velocity_gradient: Option<Vec<Vec<f64>>>,
    },
}

/// A first-order solitary wave η = H sech²(k(x − x0)), k = √(3H/(4d³)), with its velocity,
/// started in a box of still water (`crate::setup::solitary_wave` derives the field). It travels
/// along x; the vertical is the last axis, along which gravity must point.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SolitaryWave {
    /// H [m], the crest's height above the still-water level; 0 < H ≤ 0.6 d.
    pub wave_height: f64,
    /// d [m], the still-water depth: the box's height (max − min along the vertical).
    pub still_water_depth: f64,
    /// x0 [m], the crest's position along x.
    pub crest: f64,
    /// "right" (towards +x) or "left" (towards −x).
    pub direction: Direction,
}

/// A direction of travel along x. Read from a string whose error names the key (inside a
/// `[[fluid.region]]`, whose shape tag makes serde's own error point at the region's line only).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Direction {
    Left,
    Right,
}

impl<'de> Deserialize<'de> for Direction {
    fn deserialize<D: serde::Deserializer<'de>>(deserializer: D) -> Result<Self, D::Error> {
        match String::deserialize(deserializer)?.as_str() {
            "left" => Ok(Direction::Left),
            "right" => Ok(Direction::Right),
            other => Err(serde::de::Error::custom(format!("solitary_wave.direction must be \"left\" or \"right\", got \"{other}\""))),
        }
    }
}

/// A wall: give exactly one of `polyline` (2D), `tank` or `box` (2D or 3D), or `stl` (3D).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Wall {
    /// Vertices [m] of the wall surface, in order (2D). Wall particles sit l0/2 behind it.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub polyline: Option<Vec<Vec<f64>>>,
    /// Side of the polyline's direction of travel that faces the fluid. Default "left".
    #[serde(default)]
    pub fluid_side: Side,
    /// An open-top box whose inner surface is the wall (top = max along the last axis).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub tank: Option<Tank>,
    /// A solid box whose outer surface is the wall: an obstacle, closed on every side (one
    /// standing on a tank's floor has its bottom face on the floor). Its wall and dummy layers
    /// lie inside it on the l0 lattice from `box.min`; fluid inside it is left out.
    #[serde(default, rename = "box", skip_serializing_if = "Option::is_none")]
    pub solid_box: Option<SolidBox>,
    /// A closed triangulated surface read from an STL file (3D), the wall of a solid obstacle or
    /// of a container: `stl = { file = "obstacle.stl", inside = "solid" }`. Its wall and dummy
    /// layers follow the surface on the l0 lattice, on the side `inside` says is solid
    /// (`docs/geometry.md`); fluid there is left out.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub stl: Option<StlSurface>,
    /// Layers of wall particles (solved in the PPE). Default 1.
    #[serde(default = "default_wall_layers")]
    pub wall_layers: usize,
    /// Layers of dummy particles behind them. Default 3 (covers r_e = 3.1 l0 seen from the wall layer).
    #[serde(default = "default_dummy_layers")]
    pub dummy_layers: usize,
    /// Velocity [m/s] of the wall and its dummy particles, constant in time (a plate sliding along
    /// a periodic axis). Default: zero (at rest).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub velocity: Option<Vec<f64>>,
}

fn default_wall_layers() -> usize {
    1
}
fn default_dummy_layers() -> usize {
    3
}

#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Side {
    #[default]
    Left,
    Right,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Tank {
    /// Inner lower corner [m].
    pub min: Vec<f64>,
    /// Inner upper corner [m]; the tank is open at max along the last axis.
    pub max: Vec<f64>,
}

/// A solid box obstacle (`[[wall]] box = { min = [...], max = [...] }`). Its lattice starts at
/// `min`: particles at min + (k + ½)·l0, round((max − min)/l0) of them along each axis, so a
/// box whose sides are multiples of l0 has its surface exactly l0/2 beyond its outer particles.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SolidBox {
    /// Lower corner [m] of the box's surface.
    pub min: Vec<f64>,
    /// Upper corner [m] of the box's surface; at least one spacing above `min` along every axis.
    pub max: Vec<f64>,
}

/// A wall's closed surface read from an STL file (`[[wall]] stl = { file = ..., inside = ... }`,
/// 3D only). The mesh must be closed and manifold (every edge shared by exactly two triangles),
/// consistently oriented, with its normals (the right-hand rule on each triangle's vertex order;
/// the facet normals written in the file are not read) pointing out of the volume it encloses.
/// It may hold several bodies (an ASCII file several `solid` blocks, read as one mesh), each
/// enclosing a positive volume but for a cavity inside another, whose normals point into the
/// cavity. Triangles of zero area are skipped. A lattice point is a wall particle where its
/// distance from the surface on the solid side is in (0, wall_layers·l0], a dummy one in
/// (wall_layers·l0, (wall_layers + dummy_layers)·l0].
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StlSurface {
    /// The STL file, ASCII or binary. A relative path is taken from the directory of the case
    /// file (as `cmps` and `Case::from_path` read it; a case parsed from text takes it from the
    /// working directory); the case as run (`DIR/case.toml`) records it made absolute.
    pub file: String,
    /// What the surface encloses: "solid" (an obstacle: the fluid is outside, the wall and dummy
    /// layers inside the surface) or "fluid" (a container: the fluid is inside, the layers
    /// outside).
    pub inside: Inside,
    /// Factor from the file's units to metres, > 0. Default 1 (0.001 for a file in millimetres).
    #[serde(default = "default_scale")]
    pub scale: f64,
    /// Displacement [m] of the scaled surface. Default: none.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub translate: Option<Vec<f64>>,
    /// The corner [m] of the lattice the particles sit on: they are at lattice_origin + (k + ½)·l0
    /// for integer k, half a spacing off it (the rule of a box region from its `min`: give the
    /// fluid region's `min` to put both on one lattice, not a point of the lattice). Default: the
    /// lower corner of the placed surface's bounding box, so a box-shaped surface gets the
    /// lattice of `box = { min, max }`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub lattice_origin: Option<Vec<f64>>,
}

fn default_scale() -> f64 {
    1.0
}

/// What a closed STL surface encloses.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Inside {
    /// A solid obstacle: fluid outside, the wall and dummy layers inside.
    Solid,
    /// The fluid's container: fluid inside, the wall and dummy layers outside.
    Fluid,
}

/// Operator choices and the parameters every scheme shares. Each operator is chosen by name
/// among those of `crate::scheme::registry`, and its own parameters (the keys it documents on
/// its `Parameters` type, e.g. `source_relaxation` of the standard source) sit in this table
/// too; keys that no operator takes are errors.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Method {
    /// "mps" (eq 6) or "cmps" (eq 25). Default "mps".
    #[serde(default = "default_pressure_gradient")]
    pub pressure_gradient: String,
    /// "laplacian" (eq 4), "strain-based" (eqs 27–30) or "none". Default "laplacian". The
    /// strain-based viscosity takes the SPS turbulence model: `smagorinsky_constant` C_s
    /// (dimensionless, ≥ 0, usually 0.1–0.2; default 0, off) adds the Smagorinsky eddy viscosity
    /// ν_t = (C_s l0)² √(2 S:S) [m²/s] to ν (`docs/turbulence.md`).
    #[serde(default = "default_viscosity_name")]
    pub viscosity: String,
    /// The source of the PPE: "standard", γ(ρ/Δt²)(n* − n0)/n0 (the MPS textbook), or
    /// "higher-order" (HS, Khayyer & Gotoh 2009: the rate of change of n), or "mixed" (HS plus
    /// `mixed_relaxation` × the standard source), or "error-compensating" (ECS), or
    /// "divergence" (−(ρ/Δt)∇·u* with the gradient's adjoint divergence, plus the number
    /// density relaxed over `divergence_relaxation_time` [s], 0 for none). Default "standard".
    #[serde(default = "default_source")]
    pub source: String,
    /// The stage after the predictor for particles that come too close: "guard" (the MPS
    /// textbook's collision guard), "dynamic-stabilisation" (DS, Tsuruta, Khayyer & Gotoh 2013)
    /// or "none". Default "guard".
    #[serde(default = "default_collision")]
    pub collision: String,
    /// The stage after the corrector that regularises the arrangement: "none" or "fickian"
    /// (Fickian shifting, tangential at the free surface). Default "none".
    #[serde(default = "default_shifting")]
    pub shifting: String,
    /// Radius of the number density, × l0. Default 2.1.
    #[serde(default = "default_radius_small")]
    pub radius_number_density: f64,
    /// Radius of the pressure gradient, × l0: one number, or one per gradient,
    /// `{ mps = 2.1, cmps = 4.0 }`. Default 2.1. Read it with [`Method::gradient_radius`].
    #[serde(default)]
    pub radius_gradient: GradientRadius,
    /// The Laplacian's kernel (viscosity and PPE): "standard" (eq 4) or "higher-order" (HL,
    /// Khayyer & Gotoh 2010, normalised on the lattice). Default "standard".
    #[serde(default)]
    pub laplacian: crate::model::weight::LaplacianKernel,
    /// Radius of the Laplacian (viscosity and PPE), × l0. Default 3.1.
    #[serde(default = "default_radius_laplacian")]
    pub radius_laplacian: f64,
    /// β: a particle with n* < β·n0 is on the free surface (p = 0). Default 0.97.
    #[serde(default = "default_surface_threshold")]
    pub surface_threshold: f64,
    /// Artificial compressibility α [1/Pa] adding ρα/Δt² to the PPE diagonal. Default 0.45e-9
    /// (the MPS textbook). 0 disables it.
    #[serde(default = "default_compressibility")]
    pub compressibility: f64,
    /// Set negative pressures to zero after the solve. Default true (the MPS textbook).
    #[serde(default = "default_true")]
    pub clamp_negative_pressure: bool,
    /// How wall and dummy neighbours push on fluid particles in the pressure gradient:
    /// "radial" (the pair term along r_ij, as between fluid particles: the MPS textbook) or
    /// "normal" (the pair term's repulsion along the wall's normal, only the difference
    /// pⱼ − pᵢ along the wall, so the wall lattice is no egg crate that brakes the flow along
    /// it; `crate::scheme::operators::wall_normal`). Default "radial".
    #[serde(default)]
    pub wall_repulsion: crate::scheme::operators::WallRepulsion,
    /// The chosen operators' own parameters, by key (checked by the operators' registry).
    #[serde(flatten)]
    pub parameters: toml::Table,
}

impl Default for Method {
    fn default() -> Self {
        Self {
            pressure_gradient: default_pressure_gradient(),
            viscosity: default_viscosity_name(),
            source: default_source(),
            collision: default_collision(),
            shifting: default_shifting(),
            radius_number_density: default_radius_small(),
            radius_gradient: GradientRadius::default(),
            laplacian: Default::default(),
            radius_laplacian: default_radius_laplacian(),
            surface_threshold: default_surface_threshold(),
            compressibility: default_compressibility(),
            clamp_negative_pressure: true,
            wall_repulsion: Default::default(),
            parameters: toml::Table::new(),
        }
    }
}

impl Method {
    /// The pressure gradient's radius for the chosen gradient, × l0 (the default where a
    /// per-gradient table lacks it, which validation reports).
    pub fn gradient_radius(&self) -> f64 {
        self.radius_gradient.for_gradient(&self.pressure_gradient).unwrap_or_else(default_radius_small)
    }
}

/// The radius of the pressure gradient, × l0: the same for every gradient, or one for each, so
/// that a case can be run with either (`--set method.pressure_gradient=…`) at the radius that
/// suits it (CMPS keeps a wave's height better at a wider radius: `docs/breaker.md`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(untagged, expecting = "a number, or a table { mps = R, cmps = R } (radii × l0)")]
pub enum GradientRadius {
    Both(f64),
    /// By the gradient's name.
    PerGradient(std::collections::BTreeMap<String, f64>),
}

impl Default for GradientRadius {
    fn default() -> Self {
        GradientRadius::Both(default_radius_small())
    }
}

impl GradientRadius {
    /// The radius of the gradient named `gradient`, if set.
    pub fn for_gradient(&self, gradient: &str) -> Option<f64> {
        match self {
            GradientRadius::Both(r) => Some(*r),
            GradientRadius::PerGradient(radii) => radii.get(gradient).copied(),
        }
    }

    /// Every radius it holds, with the key that sets it.
    pub fn keyed(&self) -> Vec<(String, f64)> {
        match self {
            GradientRadius::Both(r) => vec![("method.radius_gradient".to_string(), *r)],
            GradientRadius::PerGradient(radii) => radii.iter().map(|(name, r)| (format!("method.radius_gradient.{name}"), *r)).collect(),
        }
    }
}

fn default_pressure_gradient() -> String {
    "mps".to_string()
}
fn default_viscosity_name() -> String {
    "laplacian".to_string()
}
fn default_source() -> String {
    "standard".to_string()
}
fn default_shifting() -> String {
    "none".to_string()
}

fn default_collision() -> String {
    "guard".to_string()
}
fn default_radius_small() -> f64 {
    2.1
}
fn default_radius_laplacian() -> f64 {
    3.1
}
fn default_surface_threshold() -> f64 {
    0.97
}
fn default_compressibility() -> f64 {
    0.45e-9
}
fn default_true() -> bool {
    true
}

/// A wall that moves along x on a prescribed trajectory (2D).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Wavemaker {
    /// "piston-solitary": Goring's (1978) piston for a first-order solitary wave.
    pub kind: WavemakerKind,
    /// H0 [m].
    pub wave_height: f64,
    /// h0 [m], the still-water depth in front of the paddle.
    pub still_water_depth: f64,
    /// Index of the `[[wall]]` it moves (0-based). Default 0.
    #[serde(default)]
    pub wall: usize,
    /// Time the paddle starts [s]. Default 0.
    #[serde(default)]
    pub start: f64,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum WavemakerKind {
    PistonSolitary,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Time {
    /// Simulated end time [s].
    pub end: f64,
    /// Courant number C in Δt ≤ C·l0/|u|max. Default 0.2.
    #[serde(default = "default_courant")]
    pub courant: f64,
    /// Largest time step [s]. Default 1.0e-3.
    #[serde(default = "default_dt_max")]
    pub dt_max: f64,
    /// Smallest time step [s]: a run needing less has diverged and stops (exit 1). Default:
    /// the Courant step at the divergence speed bound, courant·l0/`divergence.max_speed`, or
    /// 10⁻³·dt_max if that is smaller (`scheme::divergence::DivergenceBounds`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub dt_min: Option<f64>,
    /// Diffusion number in Δt ≤ D·l0²/ν. Default 0.125.
    #[serde(default = "default_diffusion_number")]
    pub diffusion_number: f64,
    /// Pressure Courant number C_p in Δt ≤ C_p·l0·√(ρ/P_s), P_s the largest stiffness pressure
    /// of the pressure gradient (2p̂ᵢ for CMPS, pᵢ − p̂ᵢ for MPS; see `scheme::operators::stiffness`).
    /// A step whose solve breaks it is taken again with a smaller Δt. Default 0.5; 0 disables.
    #[serde(default = "default_pressure_courant")]
    pub pressure_courant: f64,
}

fn default_courant() -> f64 {
    0.2
}
fn default_dt_max() -> f64 {
    1.0e-3
}
fn default_pressure_courant() -> f64 {
    0.5
}
fn default_diffusion_number() -> f64 {
    0.125
}

/// The pressure Poisson solve.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Solver {
    /// Relative residual ‖Ap − b‖ ≤ tolerance·‖b‖. Default 1.0e-9.
    #[serde(default = "default_tolerance")]
    pub tolerance: f64,
    /// Absolute residual [Pa/m²] that also counts as converged. Default 0 (off).
    #[serde(default)]
    pub absolute_tolerance: f64,
    /// Conjugate-gradient iteration cap. Default 5000.
    #[serde(default = "default_max_iterations")]
    pub max_iterations: usize,
    /// "amg" (aggregation multigrid), "ic0" (incomplete Cholesky), "jacobi" or "none".
    /// Default "amg".
    #[serde(default)]
    pub preconditioner: Preconditioner,
    /// What a solve that does not converge does: "fail" (exit 1) or "warn" (continue with the
    /// best iterate; the residual is in diagnostics.csv). Default "fail".
    #[serde(default)]
    pub on_failure: OnFailure,
}

impl Default for Solver {
    fn default() -> Self {
        Self {
            tolerance: default_tolerance(),
            absolute_tolerance: 0.0,
            max_iterations: default_max_iterations(),
            preconditioner: Preconditioner::default(),
            on_failure: OnFailure::default(),
        }
    }
}

fn default_tolerance() -> f64 {
    1.0e-9
}
fn default_max_iterations() -> usize {
    5000
}

#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Preconditioner {
    /// z = D⁻¹r.
    Jacobi,
    /// Incomplete Cholesky with zero fill (Saad 2003, §10.3; see `scheme::ppe::Ic0`): about 4× fewer
    /// CG iterations than Jacobi on the dam break, 2–3× less solve time.
    Ic0,
    /// One V-cycle of aggregation multigrid (see `scheme::ppe::Amg`): 20 CG iterations per step
    /// against IC(0)'s 83 on the 2.25·10⁴-particle dam break, and parallel.
    #[default]
    Amg,
    None,
}

#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum OnFailure {
    #[default]
    Fail,
    Warn,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Output {
    /// Simulated seconds between particle frames. Default 0.01.
    #[serde(default = "default_interval")]
    pub interval: f64,
    /// x positions [m] of wave gauges: the free-surface height y there (see
    /// `analysis::gauges::surface_height`) is written to DIR/gauges.csv every step, in columns
    /// `surface_at_x=<x>`. Default: none.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub gauges: Vec<f64>,
    /// Pressure probes, `[[output.probe]]`: the mean pressure near a point (see
    /// `analysis::probes::probe_pressure`) is written to DIR/probes.csv every step, in a column
    /// named after each probe. Default: none.
    #[serde(default, rename = "probe", skip_serializing_if = "Vec::is_empty")]
    pub probes: Vec<Probe>,
    /// Simulated seconds between checkpoints (DIR/checkpoint.bin, the full state, from which
    /// `cmps run --resume` continues bit-identically). Default 0: none, except when the run is
    /// interrupted (SIGINT, SIGTERM).
    #[serde(default)]
    pub checkpoint_interval: f64,
    /// Also write the arrays the chosen operators keep to the frames (`p_hat` of the pressure
    /// gradient, eq 7), to look at a method in ParaView. Default false.
    #[serde(default)]
    pub operator_arrays: bool,
}

impl Default for Output {
    fn default() -> Self {
        Self { interval: default_interval(), gauges: Vec::new(), probes: Vec::new(), checkpoint_interval: 0.0, operator_arrays: false }
    }
}

fn default_interval() -> f64 {
    0.01
}

/// A pressure probe (a wall sensor, or a point in the fluid): every step, the mean pressure of
/// the particles of the kinds `particles` names within `radius` of `position`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Probe {
    /// The probe's column in DIR/probes.csv: unique, not empty, without commas, quotes or
    /// line breaks.
    pub name: String,
    /// Centre [m]; for a wall sensor, the point of the wall's surface at the sensor's centre.
    pub position: Vec<f64>,
    /// Radius [m] of the disc (ball in 3D) averaged over, > 0.
    pub radius: f64,
    /// Which particles count. Default "fluid-and-wall" (docs/impact_pressure.md measures the
    /// choice on a wall sensor).
    #[serde(default)]
    pub particles: ProbeParticles,
}

/// The particles a probe averages. Dummy particles never count: their pressure is extrapolated
/// from the wall particles' (`scheme::operators::extrapolate_dummy_pressure`), not solved.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum ProbeParticles {
    /// Fluid particles only.
    Fluid,
    /// Wall particles only (the wall layers, solved in the PPE like fluid).
    Wall,
    /// Fluid and wall particles.
    #[default]
    FluidAndWall,
}
