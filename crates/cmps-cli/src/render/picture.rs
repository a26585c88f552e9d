//! Layout and drawing of a picture: a grid of panels (one frame each, particles as discs), each
//! with a caption, and one colour bar (or, for kinds, a legend) on the right.
//!
//! Fluid is painted over walls and dummies. A flat frame (a 2D run, a slice) paints dummies, then
//! walls, then fluid, as flat discs. A view of a 3D run paints the walls and dummies far to near,
//! then the fluid far to near, as balls: each particle darkened by its depth ([`DEPTH_CUE`]) and
//! towards its rim ([`RIM`]), so the 3D shape reads; its walls are faint by default ([`Walls`]).

use cmps_core::Error;
use cmps_core::model::particles::Kind;

use super::canvas::{Canvas, Rect, Typeface};
use super::colour::{self, Rgb};
use super::frame::{Frame, Quantity};

/// One panel: a frame and how to draw it.
pub struct Panel {
    pub frame: Frame,
    /// Particle spacing l0 [m]: discs of diameter l0 touch on the lattice.
    pub l0: f64,
    /// Written above the panel.
    pub caption: String,
}

/// Everything one PNG shows. Panels are stored row by row.
pub struct Picture {
    pub rows: usize,
    pub columns: usize,
    pub panels: Vec<Panel>,
    /// [xmin, xmax, ymin, ymax] [m], shared by every panel.
    pub window: [f64; 4],
    pub quantity: Quantity,
    pub walls: Walls,
    /// Colour scale [lo, hi] (lo < hi), ignored for [`Quantity::Kind`].
    pub range: (f64, f64),
    pub title: Option<String>,
    /// Image width [px].
    pub width: u32,
}

/// How walls and dummies are drawn (always under the fluid).
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum Walls {
    /// In their kind colours, grey and light grey: the default of 2D runs and slices.
    Solid,
    /// The wall layer alone (no dummies), paled towards white: a backdrop to the fluid, the
    /// default of 3D views (where solid walls and dummies would frame it in a thick grey block).
    Faint,
    /// Not drawn: the fluid alone.
    #[value(name = "none")]
    Hidden,
}

impl Walls {
    /// Whether particles of `kind` are drawn.
    pub fn draws(self, kind: Kind) -> bool {
        match self {
            Walls::Solid => true,
            Walls::Faint => kind != Kind::Dummy,
            Walls::Hidden => kind == Kind::Fluid,
        }
    }
}

/// How far faint walls are mixed towards white: light enough to read as a backdrop, dark enough
/// that the tank's outline shows against the white picture.
const FAINT: f64 = 0.6;

/// How much darker the farthest particle of a view is than the nearest (a fraction of its
/// colour; depths between darken in proportion): enough that the far side of a tank reads as
/// behind the near side, little enough that the colours stay recognisable against the colour bar.
const DEPTH_CUE: f64 = 0.45;

/// How much darker a view's particle is at its rim than at its centre ([`Canvas::ball`]): the
/// discs of a surface stay apart, so its particles and the edges between faces show.
const RIM: f64 = 0.35;

/// Largest image height drawn [px]: a window far taller than wide at a large width would
/// otherwise ask for gigabytes.
const MAX_HEIGHT: i64 = 20_000;
/// Narrowest panel that still shows anything [px].
const MIN_PANEL_WIDTH: i64 = 16;
/// Smallest disc radius [px], so coarse runs at small widths stay visible.
const MIN_RADIUS: f64 = 1.0;
/// Text size [px] at the default width of 1200 px; it scales with the width.
const FONT_AT_1200: f64 = 20.0;
const MIN_FONT: f64 = 11.0;

/// Draws the picture; returns it and each panel's plot rectangle (the pixels the window maps to).
pub fn draw(picture: &Picture, face: &Typeface) -> Result<(Canvas, Vec<Rect>), Error> {
    let f = (FONT_AT_1200 * picture.width as f64 / 1200.0).max(MIN_FONT);
    let px = |k: f64| (k * f).round() as i64;
    let (margin, gap, caption_h) = (px(1.0), px(0.8), px(1.6));
    let title_h = if picture.title.is_some() { px(2.0) } else { 0 };

    let scale = ColourScale::new(picture, face, f);
    let [xmin, xmax, ymin, ymax] = picture.window;
    let columns = picture.columns as i64;
    let available = picture.width as i64 - 2 * margin - scale.width - (columns - 1) * gap;
    let plot_w = available / columns;
    if plot_w < MIN_PANEL_WIDTH {
        return Err(Error::Case {
            key: "--width".into(),
            message: format!("{} px leaves no room for {columns} panels and the colour bar", picture.width),
        });
    }
    let plot_h = ((plot_w as f64 * (ymax - ymin) / (xmax - xmin)).round() as i64).max(1);
    let top = margin + title_h;
    let rows = picture.rows as i64;
    let grid_bottom = top + rows * (caption_h + plot_h) + (rows - 1) * gap;
    let height = (grid_bottom + margin).max(top + caption_h + scale.min_height + margin);
    if height > MAX_HEIGHT {
        return Err(Error::Case {
            key: "--window".into(),
            message: format!(
                "the picture would be {height} px tall (at most {MAX_HEIGHT}): choose a wider window or a smaller --width"
            ),
        });
    }

    let mut canvas = Canvas::new(picture.width, height as u32, colour::WHITE);
    if let Some(title) = &picture.title {
        face.draw(&mut canvas, title, margin as f64, (margin + px(1.35)) as f64, 1.3 * f, colour::BLACK);
    }
    let mut plots = Vec::with_capacity(picture.panels.len());
    for (k, panel) in picture.panels.iter().enumerate() {
        let (r, c) = ((k / picture.columns) as i64, (k % picture.columns) as i64);
        let plot = Rect::new(
            margin + c * (plot_w + gap),
            top + r * (caption_h + plot_h + gap) + caption_h,
            plot_w,
            plot_h,
        );
        let baseline = (plot.y0 - px(0.45)) as f64;
        // A caption wider than its panel (many narrow columns) is set smaller, not over its
        // neighbour.
        let size = f * (plot_w as f64 / face.width(&panel.caption, f)).min(1.0);
        face.draw(&mut canvas, &panel.caption, plot.x0 as f64, baseline, size, colour::BLACK);
        draw_particles(&mut canvas, picture, panel, plot);
        canvas.outline_rect(plot, colour::FRAME);
        plots.push(plot);
    }
    let bar_x = margin + columns * plot_w + (columns - 1) * gap + margin;
    let bar = Rect { x0: bar_x, y0: top + caption_h, x1: bar_x + scale.bar_w, y1: grid_bottom };
    scale.draw(&mut canvas, face, picture, bar);
    Ok((canvas, plots))
}

/// The particles of one panel as discs, fluid on top (see the module doc), clipped to `plot`.
fn draw_particles(canvas: &mut Canvas, picture: &Picture, panel: &Panel, plot: Rect) {
    let [xmin, xmax, ymin, ymax] = picture.window;
    let (sx, sy) = (plot.width() as f64 / (xmax - xmin), plot.height() as f64 / (ymax - ymin));
    let radius = (0.5 * panel.l0 * sx).max(MIN_RADIUS);
    let frame = &panel.frame;
    // The frame holds a view's particles far to near: one pass per layer keeps that order.
    let sorted = frame.depth.is_some();
    let layer = |kind: Kind| match (kind, sorted) {
        (Kind::Fluid, _) => 2,
        (_, true) | (Kind::Wall, false) => 1,
        (Kind::Dummy, false) => 0,
    };
    for pass in 0..3 {
        for i in (0..frame.position.len()).filter(|&i| layer(frame.kind[i]) == pass && picture.walls.draws(frame.kind[i])) {
            let [x, y] = frame.position[i];
            let cx = plot.x0 as f64 + (x - xmin) * sx;
            let cy = plot.y0 as f64 + (ymax - y) * sy;
            let shade = |darkness| particle_colour(picture, frame.kind[i], frame.value[i], darkness);
            match &frame.depth {
                Some(depth) => {
                    let darkness = DEPTH_CUE * depth[i];
                    canvas.ball(cx, cy, radius, shade(darkness), shade(1.0 - (1.0 - darkness) * (1.0 - RIM)), plot);
                }
                None => canvas.disc(cx, cy, radius, shade(0.0), plot),
            }
        }
    }
}

/// The colour of a particle of `kind` carrying `value`, mixed towards black by the fraction
/// `darkness` (0 in a flat picture); a faint wall is paled after, so it stays light at any depth.
fn particle_colour(picture: &Picture, kind: Kind, value: f64, darkness: f64) -> Rgb {
    let (lo, hi) = picture.range;
    let base = if picture.quantity == Quantity::Kind || kind != Kind::Fluid {
        colour::kind_colour(kind)
    } else if !value.is_finite() {
        colour::NOT_FINITE
    } else {
        colour::viridis((value - lo) / (hi - lo))
    };
    let shaded = colour::mix(base, colour::BLACK, darkness);
    match (picture.walls, kind) {
        (Walls::Faint, Kind::Wall) => colour::mix(shaded, colour::WHITE, FAINT),
        _ => shaded,
    }
}

/// The colour bar with its tick labels and caption, or for kinds a legend; sized before layout.
struct ColourScale {
    f: f64,
    /// Width of the whole column right of the panels, margin included [px].
    width: i64,
    bar_w: i64,
    /// Height the column needs below the caption row [px].
    min_height: i64,
    labels: Vec<(f64, String)>,
}

const KINDS: [(Kind, &str); 3] = [(Kind::Fluid, "fluid"), (Kind::Wall, "wall"), (Kind::Dummy, "dummy")];

/// The kinds in the legend: those drawn.
fn legend_kinds(walls: Walls) -> Vec<(Kind, &'static str)> {
    KINDS.into_iter().filter(|(kind, _)| walls.draws(*kind)).collect()
}

impl ColourScale {
    fn new(picture: &Picture, face: &Typeface, f: f64) -> Self {
        let px = |k: f64| (k * f).round() as i64;
        let caption_w = face.width(picture.quantity.caption(), f).ceil() as i64;
        if picture.quantity == Quantity::Kind {
            let kinds = legend_kinds(picture.walls);
            let names = kinds.iter().map(|(_, n)| face.width(n, f).ceil() as i64).max().unwrap_or(0);
            let legend_w = px(1.5) + names;
            return Self {
                f,
                width: px(1.0) + legend_w.max(caption_w),
                bar_w: px(1.0),
                min_height: px(1.6) * kinds.len() as i64,
                labels: Vec::new(),
            };
        }
        let labels = tick_labels(picture.range);
        let label_w = labels.iter().map(|(_, s)| face.width(s, f).ceil() as i64).max().unwrap_or(0);
        let bar_w = px(1.1);
        let column = bar_w + px(0.35) + px(0.3) + label_w;
        Self { f, width: px(1.0) + column.max(caption_w), bar_w, min_height: px(4.0), labels }
    }

    fn draw(&self, canvas: &mut Canvas, face: &Typeface, picture: &Picture, bar: Rect) {
        let f = self.f;
        let px = |k: f64| (k * f).round() as i64;
        let caption_baseline = (bar.y0 - px(0.45)) as f64;
        face.draw(canvas, picture.quantity.caption(), bar.x0 as f64, caption_baseline, f, colour::BLACK);
        if picture.quantity == Quantity::Kind {
            for (k, (kind, name)) in legend_kinds(picture.walls).iter().enumerate() {
                let y = bar.y0 + px(0.3) + k as i64 * px(1.6);
                let swatch = Rect::new(bar.x0, y, px(1.0), px(1.0));
                canvas.fill_rect(swatch, particle_colour(picture, *kind, 0.0, 0.0));
                canvas.outline_rect(swatch, colour::FRAME);
                let baseline = (y as f64 + 0.5 * px(1.0) as f64 + 0.5 * face.cap_height(f)).round();
                face.draw(canvas, name, (bar.x0 + px(1.5)) as f64, baseline, f, colour::BLACK);
            }
            return;
        }
        let h = bar.height();
        for y in bar.y0..bar.y1 {
            let s = (bar.y1 - 1 - y) as f64 / (h - 1).max(1) as f64;
            canvas.fill_rect(Rect { y0: y, y1: y + 1, ..bar }, colour::viridis(s));
        }
        canvas.outline_rect(bar, colour::FRAME);
        let cap = face.cap_height(f);
        for (y, baseline, text) in placed_labels(&self.labels, picture.range, bar, cap) {
            canvas.fill_rect(Rect { x0: bar.x1, y0: y, x1: bar.x1 + px(0.35), y1: y + 1 }, colour::FRAME);
            face.draw(canvas, text, (bar.x1 + px(0.65)) as f64, baseline, f, colour::BLACK);
        }
    }
}

/// Where the colour bar's labels go: (the tick's row, the label's baseline, the text). Each label
/// is centred on its tick but kept within the bar's height (clear of the caption above). The two
/// ends always show; a round tick whose label would come closer than LABEL_SEPARATION cap heights
/// to a label already placed is left out, tick mark and all.
fn placed_labels(labels: &[(f64, String)], (lo, hi): (f64, f64), bar: Rect, cap: f64) -> Vec<(i64, f64, &str)> {
    let h = bar.height();
    let place = |k: usize| {
        let (value, text) = &labels[k];
        let y = ((bar.y1 as f64 - (value - lo) / (hi - lo) * h as f64).round() as i64).clamp(bar.y0, bar.y1 - 1);
        let baseline = (y as f64 + 0.5 * cap).round().clamp((bar.y0 as f64 + cap).ceil(), bar.y1 as f64);
        (y, baseline, text.as_str())
    };
    let Some(last) = labels.len().checked_sub(1) else { return Vec::new() };
    let mut placed = vec![place(0), place(last)];
    for label in (1..last).map(place) {
        if placed.iter().all(|p| (p.1 - label.1).abs() >= LABEL_SEPARATION * cap) {
            placed.push(label);
        }
    }
    placed
}

/// Baselines of two labels on the colour bar are at least this many cap heights apart: a label
/// is one cap height tall, and the rest is the white space that keeps them apart.
const LABEL_SEPARATION: f64 = 1.4;

/// Tick labels for the colour bar, bottom to top: the exact ends of the range, and the round
/// values (1, 2 or 5 × 10^k apart, about five of them) between, except those crowding an end.
pub fn tick_labels((lo, hi): (f64, f64)) -> Vec<(f64, String)> {
    let step = nice_step((hi - lo) / 5.0);
    let magnitude = lo.abs().max(hi.abs());
    let scientific = !(1e-3..1e6).contains(&magnitude) || step < 1e-4;
    let decimals = (-step.log10().floor()).max(0.0) as usize;
    let format = |v: f64, decimals: usize| {
        if scientific {
            format!("{v:.2e}")
        } else {
            // Avoid "-0".
            let v = if v.abs() < 0.5 * step * 1e-6 { 0.0 } else { v };
            format!("{v:.decimals$}")
        }
    };
    // The ends show one digit more than the ticks, and at least three significant ones, unless
    // they are round values themselves or negligible against a tick step (a speed's minimum of
    // 2e-5 m/s on a bar in steps of 0.5 is written 0.00, not 0.0000216).
    let end = |v: f64| {
        if ((v / step).round() - v / step).abs() < ROUND_END {
            return format(v, decimals);
        }
        if v.abs() < NEGLIGIBLE_END * step {
            return format(0.0, decimals + 1);
        }
        let significant = if v == 0.0 { 0.0 } else { 2.0 - v.abs().log10().floor() };
        format(v, (decimals + 1).max(significant.max(0.0) as usize))
    };
    // Round ticks closer than this to an end would overprint its label.
    let crowd = 0.3 * step;
    let mut labels = vec![(lo, end(lo))];
    let mut k = (lo / step).ceil();
    while k * step < hi - crowd {
        if k * step > lo + crowd {
            labels.push((k * step, format(k * step, decimals)));
        }
        k += 1.0;
    }
    labels.push((hi, end(hi)));
    labels
}

/// An end of the range smaller than this many tick steps is written with the ticks' digits
/// plus one.
const NEGLIGIBLE_END: f64 = 0.01;

/// How close (in steps) an end of the range must be to a multiple of the tick step to be written
/// like a tick.
const ROUND_END: f64 = 1e-9;

/// The 1-, 2- or 5 × 10^k value nearest `raw`.
fn nice_step(raw: f64) -> f64 {
    let power = 10f64.powf(raw.log10().floor());
    let mantissa = raw / power;
    let nice = if mantissa < 1.5 {
        1.0
    } else if mantissa < 3.0 {
        2.0
    } else if mantissa < 7.0 {
        5.0
    } else {
        10.0
    };
    nice * power
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ticks_are_round_between_exact_ends() {
        let labels: Vec<String> = tick_labels((0.0, 2873.4)).into_iter().map(|(_, s)| s).collect();
        assert_eq!(labels, ["0", "500", "1000", "1500", "2000", "2500", "2873.4"]);
        let labels: Vec<String> = tick_labels((-0.2, 1.0)).into_iter().map(|(_, s)| s).collect();
        assert_eq!(labels, ["-0.2", "0.0", "0.2", "0.4", "0.6", "0.8", "1.0"]);
        let labels: Vec<String> = tick_labels((-0.25, 1.0)).into_iter().map(|(_, s)| s).collect();
        assert_eq!(labels, ["-0.250", "0.0", "0.2", "0.4", "0.6", "0.8", "1.0"]);
        let labels: Vec<String> = tick_labels((0.0342, 3.833)).into_iter().map(|(_, s)| s).collect();
        assert_eq!(labels, ["0.0342", "1", "2", "3", "3.83"]);
        let labels: Vec<String> = tick_labels((2.157e-5, 2.354)).into_iter().map(|(_, s)| s).collect();
        assert_eq!(labels, ["0.00", "0.5", "1.0", "1.5", "2.0", "2.35"]);
        let labels: Vec<String> = tick_labels((-2.157e-5, 2.354)).into_iter().map(|(_, s)| s).collect();
        assert_eq!(labels[0], "0.00", "no minus sign on a negligible end");
    }

    #[test]
    fn bar_labels_never_overlap_and_keep_both_ends() {
        let cap = 0.73 * 14.0;
        for range in [(0.0, 2873.4), (2.157e-5, 2.354), (-0.25, 1.0), (0.0342, 3.833)] {
            let labels = tick_labels(range);
            for height in (56..600).step_by(7) {
                let bar = Rect::new(0, 40, 15, height);
                let placed = placed_labels(&labels, range, bar, cap);
                let texts: Vec<&str> = placed.iter().map(|(_, _, t)| *t).collect();
                assert!(texts.contains(&labels[0].1.as_str()) && texts.contains(&labels.last().unwrap().1.as_str()), "{texts:?}");
                for (i, a) in placed.iter().enumerate() {
                    assert!(a.1 - cap >= bar.y0 as f64 && a.1 <= bar.y1 as f64, "label {} outside the bar", a.2);
                    for b in &placed[i + 1..] {
                        assert!((a.1 - b.1).abs() >= LABEL_SEPARATION * cap, "{} and {} overlap at height {height}", a.2, b.2);
                    }
                }
                if height >= 500 {
                    assert_eq!(placed.len(), labels.len(), "a tall bar shows every label");
                }
            }
        }
    }

    #[test]
    fn ticks_switch_to_scientific_for_large_values() {
        let labels = tick_labels((0.0, 3.0e6));
        assert!(labels.iter().all(|(_, s)| s.contains('e')), "{labels:?}");
    }
}
