//! `cmps render`: one frame of a run, or a montage of frames from several runs, drawn as a PNG.
//!
//! Particles are discs of diameter l0 (so the lattice shows as touching discs), coloured by
//! pressure or speed (viridis, over a colour bar) or by kind; fluid is drawn over walls. A 2D run
//! is drawn in its x–y plane. A 3D run is flattened first ([`frame::Projection`]), then drawn by
//! the same picture code: either as an orthographic view from a direction (`--view`, the default:
//! [`view`]), its particles painted far to near and darkened with depth, walls faint; or as the
//! lattice layer about a cut plane (`--slice`: [`slice`]), a 2D picture in the plane's two axes.
//! The window, colour scale, captions and montage are the same in every case. Drawing lives here,
//! outside the numerics; the frames come from [`cmps_core::io::read_frame`].

mod canvas;
mod colour;
mod frame;
mod picture;
mod slice;
mod view;

use std::path::{Path, PathBuf};

use cmps_core::Error;

use self::canvas::Typeface;
use self::frame::{Frame, Projection, Quantity, RunDir};
use self::picture::{Panel, Picture, Walls};
use self::slice::Slice;
use self::view::{DEFAULT_VIEW, View};

/// Arguments of `cmps render`.
#[derive(clap::Args)]
#[command(after_help = "Examples:\n  \
    cmps render out/db --time 0.4 --color pressure -o db.png\n  \
    cmps render --grid out/mps,out/cmps --times 0.2,0.4 --labels MPS,CMPS -o montage.png\n  \
    cmps render out/hydrostatic_box_3d --time 0.3 --view 30,20 -o view.png     (3D: seen from a direction)\n  \
    cmps render out/hydrostatic_box_3d --time 0.3 --slice y=0.1375 -o slice.png (3D: the layer about y = 0.1375 m)")]
pub struct RenderArgs {
    /// Output directory of `cmps run` (DIR/particles.vtkhdf, DIR/case.toml). Or use --grid.
    #[arg(conflicts_with = "grid")]
    dir: Option<PathBuf>,
    /// Time of the frame [s]; the nearest frame is drawn.
    #[arg(long, allow_hyphen_values = true)]
    time: Option<f64>,
    /// A montage: run directories, one column each (one row each with --transpose).
    #[arg(long, value_delimiter = ',', value_name = "DIR1,DIR2,..")]
    grid: Vec<PathBuf>,
    /// Times of a montage's rows [s] (columns with --transpose).
    #[arg(long, value_delimiter = ',', value_name = "T1,T2,..", allow_hyphen_values = true, conflicts_with = "time")]
    times: Vec<f64>,
    /// Montage labels, one per --grid directory [default: the directory names].
    #[arg(long, value_delimiter = ',', value_name = "L1,L2,..")]
    labels: Vec<String>,
    /// Montage with one row per run and one column per time.
    #[arg(long)]
    transpose: bool,
    /// What colours the particles.
    #[arg(long, visible_alias = "colour", value_enum, default_value_t = Quantity::Pressure)]
    color: Quantity,
    /// A 3D run seen from the direction AZIMUTH (about z, from -y towards +x) and ELEVATION
    /// (above the x-y plane) in degrees, z up; painted far to near, darker farther back
    /// [default for 3D runs: 30,20; 0,0 is the front view, x right, z up; 0,90 the view from above].
    #[arg(long, allow_hyphen_values = true, value_name = "AZIMUTH,ELEVATION", conflicts_with = "slice")]
    view: Option<String>,
    /// A 3D run cut by the plane AXIS = VALUE [m] (AXIS x, y or z): the particles within half a
    /// spacing of it (VALUE - l0/2 <= AXIS < VALUE + l0/2, one lattice layer), drawn as a 2D
    /// picture in the other two axes (x: y right, z up; y: x and z; z: x and y).
    #[arg(long, allow_hyphen_values = true, value_name = "AXIS=VALUE")]
    slice: Option<String>,
    /// How walls and dummies are drawn under the fluid [default: solid in 2D runs and slices,
    /// faint in 3D views].
    #[arg(long, value_enum)]
    walls: Option<Walls>,
    /// Region drawn [m]: x and y of a 2D run, the plane's two axes in a --slice, and in a --view the
    /// picture's own right and up coordinates, as printed [default: the particles' bounding box
    /// with a margin].
    #[arg(long, allow_hyphen_values = true, value_name = "XMIN,XMAX,YMIN,YMAX")]
    window: Option<String>,
    /// Colour scale [default: the fluid's min and max over the panels drawn].
    #[arg(long, allow_hyphen_values = true, value_name = "MIN,MAX")]
    range: Option<String>,
    /// Image width [px].
    #[arg(long, default_value_t = 1200)]
    width: u32,
    /// Title above the picture.
    #[arg(long)]
    title: Option<String>,
    /// The PNG written.
    #[arg(short, long)]
    output: PathBuf,
}

/// Image widths accepted [px].
const WIDTHS: std::ops::RangeInclusive<u32> = 200..=10_000;
/// Margin around the particles' bounding box in the default window, as a fraction of its larger
/// side (plus half a spacing, so edge discs are whole).
const WINDOW_MARGIN: f64 = 0.03;

fn input(key: &str, message: impl Into<String>) -> Error {
    Error::Case { key: key.into(), message: message.into() }
}

/// `n` comma-separated finite numbers.
fn parse_numbers(key: &str, text: &str, n: usize, what: &str) -> Result<Vec<f64>, Error> {
    let values: Vec<f64> = text
        .split(',')
        .map(|s| s.trim().parse::<f64>().ok().filter(|v| v.is_finite()))
        .collect::<Option<_>>()
        .ok_or_else(|| input(key, format!("`{text}` is not {n} comma-separated numbers ({what})")))?;
    if values.len() != n {
        return Err(input(key, format!("`{text}` has {} numbers, expected {n} ({what})", values.len())));
    }
    Ok(values)
}

fn parse_window(text: &str) -> Result<[f64; 4], Error> {
    let v = parse_numbers("--window", text, 4, "xmin,xmax,ymin,ymax in metres")?;
    if v[0] >= v[1] || v[2] >= v[3] {
        return Err(input("--window", format!("`{text}`: need xmin < xmax and ymin < ymax")));
    }
    Ok([v[0], v[1], v[2], v[3]])
}

fn parse_range(text: &str) -> Result<(f64, f64), Error> {
    let v = parse_numbers("--range", text, 2, "min,max")?;
    if v[0] >= v[1] {
        return Err(input("--range", format!("`{text}`: need min < max")));
    }
    Ok((v[0], v[1]))
}

/// Runs `cmps render`: checks every argument, reads the frames, writes the PNG and prints what
/// it drew (frames, window and its pixels, colour range) on stdout.
pub fn render(args: &RenderArgs) -> Result<(), Error> {
    let montage = !args.grid.is_empty();
    let dirs: Vec<PathBuf> = match (&args.dir, montage) {
        (Some(dir), false) => vec![dir.clone()],
        (None, true) => args.grid.clone(),
        _ => return Err(input("DIR", "name a run directory, or several with --grid DIR1,DIR2,..")),
    };
    let times: Vec<f64> = args.time.into_iter().chain(args.times.iter().copied()).collect();
    if times.is_empty() {
        return Err(input(if montage { "--times" } else { "--time" }, "say which time to draw [s]"));
    }
    if !montage && times.len() > 1 {
        return Err(input("--times", "several times need a montage: --grid DIR1,.. --times T1,.."));
    }
    if let Some(t) = times.iter().find(|t| !t.is_finite()) {
        return Err(input("--time", format!("{t} is not a time")));
    }
    if !args.labels.is_empty() && args.labels.len() != dirs.len() {
        return Err(input(
            "--labels",
            format!("{} labels for {} directories in --grid", args.labels.len(), dirs.len()),
        ));
    }
    if !montage && !args.labels.is_empty() {
        return Err(input("--labels", "labels name the columns of a montage (--grid); use --title"));
    }
    if !WIDTHS.contains(&args.width) {
        return Err(input("--width", format!("{} px: choose {} to {} px", args.width, WIDTHS.start(), WIDTHS.end())));
    }
    let window = args.window.as_deref().map(parse_window).transpose()?;
    let range = args.range.as_deref().map(parse_range).transpose()?;
    if range.is_some() && args.color == Quantity::Kind {
        eprintln!("note: --range does not apply to --color kind");
    }
    let view = args.view.as_deref().map(View::parse).transpose()?;
    let slice = args.slice.as_deref().map(Slice::parse).transpose()?;

    let runs: Vec<RunDir> = dirs.iter().map(|d| RunDir::open(d)).collect::<Result<_, _>>()?;
    let projection = projection(&runs, view, slice)?;
    let walls = args.walls.unwrap_or(match projection {
        Projection::View(_) => Walls::Faint,
        Projection::Plane | Projection::Slice(_) => Walls::Solid,
    });
    let labels: Vec<String> = match args.labels.is_empty() {
        true => dirs.iter().map(|d| dir_label(d)).collect(),
        false => args.labels.clone(),
    };

    // Panels row by row: rows are times (or runs with --transpose).
    let (rows, columns) = if args.transpose { (runs.len(), times.len()) } else { (times.len(), runs.len()) };
    let mut panels = Vec::with_capacity(rows * columns);
    let mut sources = Vec::with_capacity(rows * columns);
    for r in 0..rows {
        for c in 0..columns {
            let (run, time) = if args.transpose { (r, times[c]) } else { (c, times[r]) };
            let (index, note) = runs[run].nearest(time);
            if let Some(note) = note {
                eprintln!("note: {note}");
            }
            let frame = runs[run].frame(index, args.color, &projection)?;
            if matches!(projection, Projection::Slice(_)) && frame.position.is_empty() {
                return Err(input(
                    "--slice",
                    format!(
                        "{}: {} holds no particle at t = {} s (frame {index}): choose a plane through the particles",
                        runs[run].dir.display(),
                        args.slice.as_deref().unwrap_or_default(),
                        frame.time,
                    ),
                ));
            }
            let time_text = format!("t = {:.3} s", frame.time);
            let caption = if montage { format!("{}, {time_text}", labels[run]) } else { time_text };
            sources.push(run);
            panels.push(Panel { frame, l0: runs[run].l0, caption });
        }
    }

    let window = window.unwrap_or_else(|| default_window(&panels, walls, projection.window_of_box(runs[0].domain)));
    let (range, range_source) = match range {
        Some(range) => (range, "--range"),
        None => (default_range(panels.iter().map(|p| &p.frame)), "fluid min/max"),
    };
    let picture = Picture {
        rows,
        columns,
        panels,
        window,
        quantity: args.color,
        walls,
        range,
        title: args.title.clone(),
        width: args.width,
    };
    let face = Typeface::embedded()?;
    let (canvas, plots) = picture::draw(&picture, &face)?;
    canvas.write_png(&args.output)?;

    let [xmin, xmax, ymin, ymax] = window;
    say!(
        "wrote {} ({} x {} px, {rows} x {columns} panels)",
        args.output.display(),
        canvas.width(),
        canvas.height()
    );
    for (k, (panel, plot)) in picture.panels.iter().zip(&plots).enumerate() {
        say!(
            "panel {} {}: {} frame {} at t = {} s, {} particles; \
             window [{xmin}, {xmax}] x [{ymin}, {ymax}] m at pixels [{}, {}) x [{}, {})",
            k / columns + 1,
            k % columns + 1,
            runs[sources[k]].dir.display(),
            panel.frame.index,
            panel.frame.time,
            panel.frame.position.len(),
            plot.x0,
            plot.x1,
            plot.y0,
            plot.y1
        );
    }
    match &projection {
        Projection::Plane => {}
        Projection::View(view) => say!("{}", view.describe()),
        Projection::Slice(slice) => say!("{}", slice.describe(runs[0].l0)),
    }
    if args.color != Quantity::Kind {
        let (lo, hi) = range;
        say!("{} from {lo} to {hi} {} ({range_source})", args.color.caption(), args.color.unit());
    }
    Ok(())
}

/// A montage column's default label: the directory's last component.
fn dir_label(dir: &Path) -> String {
    dir.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_else(|| dir.display().to_string())
}

/// How the runs are flattened: a 2D run as it is, a 3D run by its `--slice` or `--view` (by
/// default [`DEFAULT_VIEW`]). The runs of a montage have one dimension.
fn projection(runs: &[RunDir], view: Option<View>, slice: Option<Slice>) -> Result<Projection, Error> {
    let first = &runs[0];
    if let Some(other) = runs.iter().find(|r| r.dimension != first.dimension) {
        return Err(input(
            "--grid",
            format!(
                "a montage draws runs of one dimension: {} is {}D, {} is {}D",
                first.dir.display(),
                first.dimension,
                other.dir.display(),
                other.dimension
            ),
        ));
    }
    if first.dimension == 3 {
        return Ok(match slice {
            Some(slice) => Projection::Slice(slice),
            None => Projection::View(view.unwrap_or(DEFAULT_VIEW)),
        });
    }
    let refuse = |key: &str, what: &str| {
        let message = format!("{what} a 3D run; {} is {}D (drawn in its x-y plane without it)", first.dir.display(), first.dimension);
        Err(input(key, message))
    };
    match (view, slice) {
        (Some(_), _) => refuse("--view", "shows"),
        (_, Some(_)) => refuse("--slice", "cuts"),
        (None, None) => Ok(Projection::Plane),
    }
}

/// The bounding box of every panel's particles drawn with a margin (`fallback`, the case's
/// domain, if no panel has any).
fn default_window(panels: &[Panel], walls: Walls, fallback: [f64; 4]) -> [f64; 4] {
    let bounds = panels.iter().filter_map(|p| p.frame.bounds(|kind| walls.draws(kind))).reduce(|a, b| {
        [a[0].min(b[0]), a[1].max(b[1]), a[2].min(b[2]), a[3].max(b[3])]
    });
    let Some([x0, x1, y0, y1]) = bounds else {
        return fallback;
    };
    let l0 = panels.iter().map(|p| p.l0).fold(0.0, f64::max);
    let side = (x1 - x0).max(y1 - y0);
    let margin = WINDOW_MARGIN * side + 0.5 * l0;
    // A single particle (or a line of them) still gets a window of a few spacings.
    let half = |lo: f64, hi: f64| ((hi - lo) / 2.0 + margin).max(2.0 * l0);
    let (cx, cy, hx, hy) = ((x0 + x1) / 2.0, (y0 + y1) / 2.0, half(x0, x1), half(y0, y1));
    [cx - hx, cx + hx, cy - hy, cy + hy]
}

/// The fluid's min and max over `frames`, widened when every value is equal.
fn default_range<'a>(frames: impl Iterator<Item = &'a Frame>) -> (f64, f64) {
    let (lo, hi) = frames
        .filter_map(Frame::fluid_range)
        .reduce(|a, b| (a.0.min(b.0), a.1.max(b.1)))
        .unwrap_or((0.0, 1.0));
    if hi > lo {
        return (lo, hi);
    }
    let pad = if lo == 0.0 { 1.0 } else { 0.01 * lo.abs() };
    (lo - pad, hi + pad)
}
