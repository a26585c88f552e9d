//! `cmps render`: the pictures of a tiny dam-break run and of a tiny 3D tank, decoded and
//! checked pixel by pixel against the particles' known positions (size, fluid where the fluid
//! projects and nowhere else, views painted far to near and darker farther back, slices in the
//! plane's axes, the colour bar, montage layout), and the exit code and message of every kind of
//! bad input.

use std::path::{Path, PathBuf};
use std::process::Output;
use std::sync::OnceLock;

use cmps_core::io::{FrameData, read_frame, read_times};
use cmps_test_support::cli::{coarse_dam_break, run_case, temp_dir};
use cmps_test_support::cmps;

/// End of the tiny run [s]: three frames (output interval 0.01 s) of a coarse dam break.
const END: f64 = 0.02;

/// End of the tiny 3D run [s]: two frames (t = 0 and the end) of still water in a tank.
const END_3D: f64 = 0.002;
/// Spacing of the tiny 3D run [m] (`particles.spacing` of cases/hydrostatic_3d.toml).
const L0_3D: f64 = 0.02;

/// One run of cases/hydrostatic_3d.toml (1 200 fluid particles), shared by the 3D tests.
fn tiny_run_3d() -> &'static Path {
    static RUN: OnceLock<PathBuf> = OnceLock::new();
    RUN.get_or_init(|| {
        let out = temp_dir("run3d");
        let status = run_case(cmps!(), "hydrostatic_3d.toml", &out).args(["--end", &END_3D.to_string(), "--quiet"]).status().unwrap();
        assert!(status.success(), "the tiny 3D run failed");
        out
    })
}

/// One coarse dam-break run, shared by the tests of this file.
fn tiny_run() -> &'static Path {
    static RUN: OnceLock<PathBuf> = OnceLock::new();
    RUN.get_or_init(|| {
        let out = temp_dir("run");
        let status = coarse_dam_break(cmps!(), &out).args(["--end", &END.to_string(), "--quiet"]).status().unwrap();
        assert!(status.success(), "the tiny run failed");
        out
    })
}

fn render(args: &[&str]) -> Output {
    cmps!().arg("render").args(args).output().unwrap()
}

fn stdout(output: &Output) -> String {
    String::from_utf8_lossy(&output.stdout).into_owned()
}

fn stderr(output: &Output) -> String {
    String::from_utf8_lossy(&output.stderr).into_owned()
}

/// An RGB image decoded with the png crate.
struct Image {
    width: usize,
    height: usize,
    rgb: Vec<u8>,
}

impl Image {
    fn read(path: &Path) -> Self {
        let decoder = png::Decoder::new(std::io::BufReader::new(std::fs::File::open(path).unwrap()));
        let mut reader = decoder.read_info().unwrap();
        let mut rgb = vec![0; reader.output_buffer_size().unwrap()];
        let info = reader.next_frame(&mut rgb).unwrap();
        assert_eq!(info.color_type, png::ColorType::Rgb);
        assert_eq!(info.bit_depth, png::BitDepth::Eight);
        rgb.truncate(info.buffer_size());
        Self { width: info.width as usize, height: info.height as usize, rgb }
    }

    fn at(&self, x: usize, y: usize) -> [u8; 3] {
        let i = 3 * (y * self.width + x);
        [self.rgb[i], self.rgb[i + 1], self.rgb[i + 2]]
    }
}

/// What `cmps render` prints for one panel: the window [m] and the pixels it maps to.
#[derive(Debug)]
struct Panel {
    window: [f64; 4],
    /// [x0, x1) × [y0, y1).
    pixels: [f64; 4],
    time: f64,
}

impl Panel {
    /// The point (x, y) [m] in continuous pixel coordinates.
    fn point(&self, x: f64, y: f64) -> (f64, f64) {
        let [xmin, xmax, ymin, ymax] = self.window;
        let [x0, x1, y0, y1] = self.pixels;
        (x0 + (x - xmin) / (xmax - xmin) * (x1 - x0), y0 + (ymax - y) / (ymax - ymin) * (y1 - y0))
    }

    /// Pixel (column, row) holding the point (x, y) [m].
    fn pixel(&self, x: f64, y: f64) -> (usize, usize) {
        let (px, py) = self.point(x, y);
        (px.floor() as usize, py.floor() as usize)
    }

    /// Whether pixel (x, y) lies inside the panel's plot.
    fn contains(&self, x: usize, y: usize) -> bool {
        let [x0, x1, y0, y1] = self.pixels;
        (x as f64) >= x0 && (x as f64) < x1 && (y as f64) >= y0 && (y as f64) < y1
    }
}

/// The numbers in `text`, in order.
fn numbers(text: &str) -> Vec<f64> {
    text.split(|c: char| !(c.is_ascii_digit() || c == '.' || c == '-' || c == 'e'))
        .filter_map(|s| s.parse().ok())
        .collect()
}

/// The `panel ...` lines of the output, in order (row by row).
fn panels(stdout: &str) -> Vec<Panel> {
    stdout
        .lines()
        .filter(|l| l.starts_with("panel "))
        .map(|line| {
            let (head, tail) = line.split_once("window").expect("a window in the panel line");
            let time = numbers(head.split_once("at t =").unwrap().1)[0];
            let n = numbers(tail);
            assert_eq!(n.len(), 8, "window and pixels in `{line}`");
            Panel { window: [n[0], n[1], n[2], n[3]], pixels: [n[4], n[5], n[6], n[7]], time }
        })
        .collect()
}

fn last_frame(dir: &Path) -> FrameData {
    let file = dir.join("particles.vtkhdf");
    let times = read_times(&file).unwrap();
    read_frame(&file, times.len() - 1).unwrap()
}

/// The colours `render` uses (render/colour.rs).
const FLUID: [u8; 3] = [31, 119, 180];
const WALL: [u8; 3] = [128, 128, 128];
const DUMMY: [u8; 3] = [200, 200, 200];
const VIRIDIS_LOW: [u8; 3] = [68, 1, 84];
const VIRIDIS_HIGH: [u8; 3] = [253, 231, 37];
/// Pixels a disc may reach beyond its particle's centre: radius l0/2 (at least 1 px) plus the
/// one-pixel anti-aliased edge.
fn reach_px(l0: f64, panel: &Panel) -> f64 {
    let scale = (panel.pixels[1] - panel.pixels[0]) / (panel.window[1] - panel.window[0]);
    (0.5 * l0 * scale).max(1.0) + 1.5
}
/// Spacing of the tiny run [m].
const L0: f64 = 0.01;
/// Fraction of wall particles whose centre pixel must show the wall colour: a few may lie
/// under a fluid disc (fluid is drawn on top).
const WALL_VISIBLE: f64 = 0.9;

#[test]
fn kind_picture_has_fluid_where_the_fluid_is_and_nowhere_else() {
    let dir = tiny_run();
    let png = temp_dir("kind").join("kind.png");
    let end = END.to_string();
    let args = [dir.to_str().unwrap(), "--time", &end, "--color", "kind", "--width", "800", "-o", png.to_str().unwrap()];
    let output = render(&args);
    assert!(output.status.success(), "{}", stderr(&output));
    let image = Image::read(&png);
    assert_eq!(image.width, 800);
    let panels = panels(&stdout(&output));
    assert_eq!(panels.len(), 1);
    let panel = &panels[0];
    assert!(stdout(&output).contains(&format!("x {} px", image.height)), "height printed");

    let frame = last_frame(dir);
    assert!((panel.time - frame.time).abs() < 1e-12, "the last frame is drawn: {} vs {}", panel.time, frame.time);
    let (mut walls, mut walls_seen) = (0, 0);
    let mut bbox = [usize::MAX, 0, usize::MAX, 0];
    for (p, kind) in frame.position.iter().zip(&frame.kind) {
        let (x, y) = panel.pixel(p[0], p[1]);
        match kind {
            0 => {
                assert_eq!(image.at(x, y), FLUID, "fluid particle at ({}, {}) m, pixel ({x}, {y})", p[0], p[1]);
                bbox = [bbox[0].min(x), bbox[1].max(x), bbox[2].min(y), bbox[3].max(y)];
            }
            1 => {
                walls += 1;
                walls_seen += usize::from(image.at(x, y) == WALL);
            }
            _ => {}
        }
    }
    assert!(
        walls_seen as f64 >= WALL_VISIBLE * walls as f64,
        "{walls_seen} of {walls} wall centres show the wall colour"
    );

    let reach = reach_px(L0, panel).ceil() as usize;
    let (x0, x1) = (bbox[0].saturating_sub(reach), bbox[1] + reach);
    let (y0, y1) = (bbox[2].saturating_sub(reach), bbox[3] + reach);
    let mut fluid_pixels = 0;
    for y in 0..image.height {
        for x in 0..image.width {
            if image.at(x, y) == FLUID {
                fluid_pixels += 1;
                // The legend swatch is right of the panel; every other fluid pixel is a particle.
                if (x as f64) < panel.pixels[1] {
                    let inside = x >= x0 && x <= x1 && y >= y0 && y <= y1;
                    assert!(inside, "fluid colour at ({x}, {y}), outside the fluid's box");
                }
            }
        }
    }
    assert!(fluid_pixels > 0);
}

#[test]
fn pressure_picture_has_a_colour_bar_and_prints_its_range() {
    let dir = tiny_run();
    let png = temp_dir("pressure").join("p.png");
    let output = render(&[dir.to_str().unwrap(), "--time", "0.01", "-o", png.to_str().unwrap()]);
    assert!(output.status.success(), "{}", stderr(&output));
    let out = stdout(&output);
    assert!(out.contains("pressure [Pa] from "), "{out}");
    let image = Image::read(&png);
    assert_eq!(image.width, 1200, "default width");
    let panel = &panels(&out)[0];
    assert!((panel.time - 0.01).abs() < 0.005, "frame nearest 0.01 s: {}", panel.time);
    // The bar: a column right of the panel that runs from the map's low end at the bottom of the
    // panel's height to its high end at the top.
    let (top, bottom) = (panel.pixels[2] as usize, panel.pixels[3] as usize - 1);
    let bar = (panel.pixels[1] as usize..image.width)
        .find(|&x| image.at(x, bottom) == VIRIDIS_LOW && image.at(x, top) == VIRIDIS_HIGH);
    assert!(bar.is_some(), "no colour bar column right of the panel");
    // Fluid pixels carry the map's colours, not the kind colour.
    let frame = last_frame(dir);
    let p = frame.position[frame.kind.iter().position(|&k| k == 0).unwrap()];
    let (x, y) = panel.pixel(p[0], p[1]);
    assert_ne!(image.at(x, y), FLUID);
}

#[test]
fn montage_has_one_panel_per_run_and_time_and_transposes() {
    let dir = tiny_run().to_str().unwrap().to_string();
    let out = temp_dir("montage");
    let grid = format!("{dir},{dir}");
    let (a, b) = (out.join("a.png"), out.join("b.png"));
    let common = ["--grid", &grid, "--times", "0,0.01,0.02", "--labels", "MPS,CMPS"];
    let common = [&common[..], &["--width", "900", "--color", "speed"]].concat();
    let rows_are_times = render(&[&common[..], &["-o", a.to_str().unwrap()]].concat());
    assert!(rows_are_times.status.success(), "{}", stderr(&rows_are_times));
    let rows_are_runs = render(&[&common[..], &["--transpose", "-o", b.to_str().unwrap()]].concat());
    assert!(rows_are_runs.status.success(), "{}", stderr(&rows_are_runs));

    for (output, png, rows, columns) in [(&rows_are_times, &a, 3, 2), (&rows_are_runs, &b, 2, 3)] {
        let out = stdout(output);
        assert!(out.contains(&format!("{rows} x {columns} panels")), "{out}");
        let panels = panels(&out);
        assert_eq!(panels.len(), rows * columns);
        let image = Image::read(png);
        assert_eq!(image.width, 900);
        let size = |p: &Panel| (p.pixels[1] - p.pixels[0], p.pixels[3] - p.pixels[2]);
        assert!(panels.iter().all(|p| size(p) == size(&panels[0])), "panels of one size");
        assert!(panels.iter().all(|p| p.window == panels[0].window), "one shared window");
        for (k, p) in panels.iter().enumerate() {
            let (r, c) = (k / columns, k % columns);
            assert!(p.pixels[1] <= image.width as f64 && p.pixels[3] <= image.height as f64, "panel inside the image");
            if c > 0 {
                assert!(p.pixels[0] >= panels[k - 1].pixels[1], "columns do not overlap");
            }
            if r > 0 {
                assert!(p.pixels[2] >= panels[k - columns].pixels[3], "rows do not overlap");
            }
        }
    }
    assert!(Image::read(&a).height > Image::read(&b).height, "three rows are taller than two");
}

#[test]
fn time_outside_the_frames_draws_the_nearest_and_says_so() {
    let dir = tiny_run();
    let png = temp_dir("late").join("late.png");
    let output = render(&[dir.to_str().unwrap(), "--time", "99", "-o", png.to_str().unwrap()]);
    assert!(output.status.success(), "{}", stderr(&output));
    assert!(stderr(&output).contains("outside its frames"), "{}", stderr(&output));
    assert!((panels(&stdout(&output))[0].time - last_frame(dir).time).abs() < 1e-12);
}

#[test]
fn bad_inputs_exit_2_with_a_message() {
    let dir = tiny_run().to_str().unwrap().to_string();
    let scratch = temp_dir("bad");
    let empty = scratch.join("empty");
    std::fs::create_dir_all(&empty).unwrap();
    let png = scratch.join("x.png");
    let png = png.to_str().unwrap();
    let missing = scratch.join("missing");
    let cases: Vec<(Vec<&str>, &str)> = vec![
        (vec![missing.to_str().unwrap(), "--time", "0", "-o", png], "no such directory"),
        (vec![empty.to_str().unwrap(), "--time", "0", "-o", png], "not found"),
        (vec![&dir, "--time", "0", "--window", "0,1,2", "-o", png], "--window"),
        (vec![&dir, "--time", "0", "--window", "1,0,0,1", "-o", png], "xmin < xmax"),
        (vec![&dir, "--time", "0", "--window", "a,b,c,d", "-o", png], "--window"),
        (vec![&dir, "--time", "0", "--range", "5,1", "-o", png], "--range"),
        (vec![&dir, "--time", "0", "--width", "10", "-o", png], "--width"),
        (vec![&dir, "-o", png], "--time"),
        (vec![&dir, "--time", "nan", "-o", png], "--time"),
        (vec!["--grid", &dir, "--times", "0", "--labels", "A,B", "-o", png], "--labels"),
        (vec!["--time", "0", "-o", png], "DIR"),
        (vec![&dir, "--time", "0", "--color", "vorticity", "-o", png], "vorticity"),
    ];
    for (args, expected) in cases {
        let output = render(&args);
        let (command, message) = (args.join(" "), stderr(&output));
        assert_eq!(output.status.code(), Some(2), "exit code of `cmps render {command}`: {message}");
        assert!(message.contains(expected), "`cmps render {command}` says `{message}`, not naming `{expected}`");
        assert!(!message.contains("panicked"), "{message}");
    }
    assert!(!Path::new(png).exists(), "no picture is written on bad input");
}

/// A fluid pixel of a view: blue well above red. Fluid coloured by kind is [31, 119, 180]
/// darkened by depth and towards the rim (every channel scaled alike); walls are grey, the
/// background white, text black, so none of them passes.
fn bluish(rgb: [u8; 3]) -> bool {
    rgb[2] as i32 >= rgb[0] as i32 + BLUISH_MARGIN
}
/// Blue above red in the darkest fluid a view draws, the farthest particle's rim ([31, 119, 180]
/// times (1 − 0.45)(1 − 0.35) ≈ 0.36: [11, 43, 64]), is 53; grey walls and white have 0.
const BLUISH_MARGIN: i32 = 30;

/// Asserts that the fluid pixels of `panel` are the discs of the fluid particles drawn at the
/// picture coordinates `placed` [m]: every particle's centre pixel in the plot passes
/// `is_fluid`, and every pixel of the plot that passes it lies within a disc's reach of a
/// particle's centre.
fn fluid_lies_where_it_projects(image: &Image, panel: &Panel, placed: &[[f64; 2]], l0: f64, is_fluid: impl Fn([u8; 3]) -> bool, what: &str) {
    assert!(!placed.is_empty(), "{what}: no fluid particle to check");
    let reach = reach_px(l0, panel);
    let mut allowed = vec![false; image.width * image.height];
    for p in placed {
        let (px, py) = panel.point(p[0], p[1]);
        let (x, y) = (px.floor() as i64, py.floor() as i64);
        if x >= 0 && y >= 0 && panel.contains(x as usize, y as usize) {
            let rgb = image.at(x as usize, y as usize);
            assert!(is_fluid(rgb), "{what}: fluid particle at ({}, {}) m shows {rgb:?} at pixel ({x}, {y})", p[0], p[1]);
        }
        let r = reach.ceil() as i64;
        for dy in -r..=r {
            for dx in -r..=r {
                let (qx, qy) = (x + dx, y + dy);
                let d = ((qx as f64 + 0.5 - px).powi(2) + (qy as f64 + 0.5 - py).powi(2)).sqrt();
                if qx >= 0 && qy >= 0 && (qx as usize) < image.width && (qy as usize) < image.height && d <= reach {
                    allowed[qy as usize * image.width + qx as usize] = true;
                }
            }
        }
    }
    for y in 0..image.height {
        for x in (0..image.width).filter(|&x| panel.contains(x, y)) {
            if is_fluid(image.at(x, y)) {
                assert!(allowed[y * image.width + x], "{what}: fluid colour {:?} at pixel ({x}, {y}), beyond every fluid disc", image.at(x, y));
            }
        }
    }
}

/// Renders `args` (plus the output) and returns the one panel and the image.
fn render_one(args: &[&str], name: &str) -> (Panel, Image, String) {
    let png = temp_dir(name).join("picture.png");
    let output = render(&[args, &["-o", png.to_str().unwrap()]].concat());
    assert!(output.status.success(), "cmps render {}: {}", args.join(" "), stderr(&output));
    let out = stdout(&output);
    let mut panels = panels(&out);
    assert_eq!(panels.len(), 1, "{out}");
    (panels.remove(0), Image::read(&png), out)
}

/// The fluid particles' positions in a frame.
fn fluid_positions(frame: &FrameData) -> Vec<[f64; 3]> {
    frame.position.iter().zip(&frame.kind).filter(|(_, k)| **k == 0).map(|(p, _)| *p).collect()
}

/// Where a 3D point is drawn: its picture coordinates [m].
type Picture = fn([f64; 3]) -> [f64; 2];

/// The picture coordinates of a view from (azimuth, elevation) in degrees, as the README defines
/// them: right = (cos φ, sin φ, 0), up = (−sin θ sin φ, sin θ cos φ, cos θ).
fn view_coordinates(azimuth: f64, elevation: f64, p: [f64; 3]) -> [f64; 2] {
    let (sp, cp) = azimuth.to_radians().sin_cos();
    let (st, ct) = elevation.to_radians().sin_cos();
    [cp * p[0] + sp * p[1], -st * sp * p[0] + st * cp * p[1] + ct * p[2]]
}

#[test]
fn a_3d_view_shows_the_fluid_where_it_projects() {
    let dir = tiny_run_3d();
    let frame = last_frame(dir);
    let fluid = fluid_positions(&frame);
    let end = END_3D.to_string();
    // The named views, with their axes written out, and the default view (no --view) by formula.
    // A window in a view is in the picture's coordinates: here x from 0.05 to 0.15 m and z from
    // 0.1 to 0.35 m of the front view, which cuts the water's left, right and bottom off.
    let window = ["--window", "0.05,0.15,0.1,0.35"];
    let views: [(Option<&str>, &[&str], Picture); 6] = [
        (Some("0,0"), &[], |p| [p[0], p[2]]),
        (Some("0,0"), &window, |p| [p[0], p[2]]),
        (Some("90,0"), &[], |p| [p[1], p[2]]),
        (Some("0,90"), &[], |p| [p[0], p[1]]),
        (Some("-120,-40"), &[], |p| view_coordinates(-120.0, -40.0, p)),
        (None, &[], |p| view_coordinates(30.0, 20.0, p)),
    ];
    for (view, extra, project) in views {
        let mut args = vec![dir.to_str().unwrap(), "--time", &end, "--color", "kind", "--width", "600"];
        if let Some(view) = view {
            args.extend(["--view", view]);
        }
        args.extend(extra);
        let (panel, image, out) = render_one(&args, "view");
        if !extra.is_empty() {
            assert_eq!(panel.window, [0.05, 0.15, 0.1, 0.35], "the window asked for");
        }
        let expected = format!("view from azimuth {}", view.unwrap_or("30,20").split(',').next().unwrap());
        assert!(out.contains(&expected), "{out}");
        let placed: Vec<[f64; 2]> = fluid.iter().map(|&p| project(p)).collect();
        fluid_lies_where_it_projects(&image, &panel, &placed, L0_3D, bluish, &format!("view {view:?}"));
    }
}

#[test]
fn a_3d_view_paints_far_to_near() {
    let dir = tiny_run_3d();
    let frame = last_frame(dir);
    let end = END_3D.to_string();
    let fluid: Vec<usize> = (0..frame.len()).filter(|&i| frame.kind[i] == 0).collect();
    let z = |i: usize| frame.position[i][2];
    let (bottom, top) = fluid.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), &i| (lo.min(z(i)), hi.max(z(i))));
    // From above only the top layer of water shows, from below only the bottom layer. Pressure
    // rises with depth, so the top layer is the low end of viridis (blue above green) and the
    // bottom layer the high end (green above blue): channel orders that darkening keeps.
    for (view, layer_z, blue_over_green) in [("0,90", top, true), ("0,-90", bottom, false)] {
        let args = [dir.to_str().unwrap(), "--time", &end, "--view", view, "--width", "600"];
        let (panel, image, out) = render_one(&args, "depth");
        let range = numbers(out.lines().find(|l| l.starts_with("pressure [Pa] from")).unwrap());
        let layer: Vec<usize> = fluid.iter().copied().filter(|&i| (z(i) - layer_z).abs() < 0.5 * L0_3D).collect();
        assert!(layer.len() >= 50, "{} particles in the layer at z = {layer_z}", layer.len());
        for &i in &layer {
            let s = (frame.pressure[i] - range[0]) / (range[1] - range[0]);
            assert!(if blue_over_green { s < 0.35 } else { s > 0.65 }, "particle {i}: pressure {} at s = {s}", frame.pressure[i]);
            let [x, y] = view_coordinates(0.0, if blue_over_green { 90.0 } else { -90.0 }, frame.position[i]);
            let (px, py) = panel.pixel(x, y);
            let rgb = image.at(px, py);
            assert_eq!(rgb[2] > rgb[1], blue_over_green, "view {view}: particle {i} at z = {} shows {rgb:?}", z(i));
        }
    }
}

#[test]
fn a_3d_view_is_darker_farther_back() {
    let dir = tiny_run_3d();
    let frame = last_frame(dir);
    let end = END_3D.to_string();
    let args = [dir.to_str().unwrap(), "--time", &end, "--color", "kind", "--width", "600"];
    let (panel, image, _) = render_one(&args, "shade");
    // The water's surface seen from the default view, 30° round from the front and 20° above:
    // its nearest and farthest particles (towards the viewer e = (cos θ sin φ, −cos θ cos φ, sin θ)).
    let (st, ct) = 20f64.to_radians().sin_cos();
    let (sp, cp) = 30f64.to_radians().sin_cos();
    let e = [ct * sp, -ct * cp, st];
    let top = frame.position.iter().zip(&frame.kind).filter(|(_, k)| **k == 0).map(|(p, _)| p[2]).fold(f64::NEG_INFINITY, f64::max);
    let surface: Vec<[f64; 3]> = fluid_positions(&frame).into_iter().filter(|p| (p[2] - top).abs() < 0.5 * L0_3D).collect();
    let toward = |p: &[f64; 3]| p[0] * e[0] + p[1] * e[1] + p[2] * e[2];
    let nearest = surface.iter().max_by(|a, b| toward(a).total_cmp(&toward(b))).unwrap();
    let farthest = surface.iter().min_by(|a, b| toward(a).total_cmp(&toward(b))).unwrap();
    let shade = |p: &[f64; 3]| {
        let [x, y] = view_coordinates(30.0, 20.0, *p);
        let (px, py) = panel.pixel(x, y);
        image.at(px, py)
    };
    let (near, far) = (shade(nearest), shade(farthest));
    assert!(near.iter().zip(&far).all(|(n, f)| n > f), "nearest surface particle {near:?}, farthest {far:?}");
    // Darkened, not recoloured: every channel is the fluid colour's times one factor.
    for rgb in [near, far] {
        let factor = rgb[2] as f64 / FLUID[2] as f64;
        let off = (0..3).map(|k| (rgb[k] as f64 - factor * FLUID[k] as f64).abs()).fold(0.0, f64::max);
        assert!(off <= SHADE_LEVELS, "{rgb:?} is not a shade of {FLUID:?} ({off} levels off)");
    }
}
/// A shaded pixel is rounded to whole levels three times (the centre's colour, the rim's, their
/// mix), half a level each: 1.5 levels, and half a level of margin.
const SHADE_LEVELS: f64 = 2.0;

#[test]
fn a_slice_draws_the_layer_in_the_planes_axes() {
    let dir = tiny_run_3d();
    let frame = last_frame(dir);
    let end = END_3D.to_string();
    let fluid = fluid_positions(&frame);
    // Planes through the first, the middle and the last layer of the water along each axis: a
    // layer off by one from either end would hold walls or nothing, and show.
    let layers = |axis: usize| {
        let (lo, hi) = fluid.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), p| (lo.min(p[axis]), hi.max(p[axis])));
        let nearest = |target: f64| fluid.iter().map(|p| p[axis]).min_by(|a, b| (a - target).abs().total_cmp(&(b - target).abs())).unwrap();
        [lo, nearest(0.5 * (lo + hi)), hi]
    };
    let planes = [(0, "x", [1, 2]), (1, "y", [0, 2]), (2, "z", [0, 1])];
    for (axis, name, plane, value) in planes.into_iter().flat_map(|(a, n, p)| layers(a).map(|v| (a, n, p, v))) {
        let slice = format!("{name}={value}");
        let args = [dir.to_str().unwrap(), "--time", &end, "--slice", &slice, "--color", "kind", "--width", "600"];
        let (panel, image, out) = render_one(&args, "slice");
        let held: Vec<usize> = (0..frame.len()).filter(|&i| (frame.position[i][axis] - value).abs() < 0.5 * L0_3D).collect();
        assert!(out.contains(&format!(", {} particles;", held.len())), "{} particles in the layer: {out}", held.len());
        let at = |i: usize| [frame.position[i][plane[0]], frame.position[i][plane[1]]];
        let placed: Vec<[f64; 2]> = held.iter().copied().filter(|&i| frame.kind[i] == 0).map(at).collect();
        // A slice is a flat picture: fluid in the exact kind colour, no shading.
        fluid_lies_where_it_projects(&image, &panel, &placed, L0_3D, |rgb| rgb == FLUID, &format!("slice {slice}"));
        let walls: Vec<usize> = held.iter().copied().filter(|&i| frame.kind[i] == 1).collect();
        let seen = walls.iter().filter(|&&i| {
            let [x, y] = at(i);
            let (px, py) = panel.pixel(x, y);
            image.at(px, py) == WALL
        });
        assert!(seen.count() as f64 >= WALL_VISIBLE * walls.len() as f64, "slice {slice}: the walls of the layer show");
        assert!(!walls.is_empty(), "slice {slice} cuts the tank's walls");
    }
}

#[test]
fn a_3d_montage_shares_one_view() {
    let dir = tiny_run_3d().to_str().unwrap().to_string();
    let grid = format!("{dir},{dir}");
    let png = temp_dir("montage3d").join("m.png");
    for projection in [["--view", "-30,25"], ["--slice", "y=0.11"]] {
        let output = render(&[&["--grid", &grid, "--times", "0,0.002", "--width", "700"][..], &projection, &["-o", png.to_str().unwrap()]].concat());
        assert!(output.status.success(), "{}", stderr(&output));
        let out = stdout(&output);
        let panels = panels(&out);
        assert!(out.contains("2 x 2 panels") && panels.len() == 4, "{out}");
        assert!(panels.iter().all(|p| p.window == panels[0].window && p.pixels[1] - p.pixels[0] == panels[0].pixels[1] - panels[0].pixels[0]));
        assert!(out.contains(if projection[0] == "--view" { "view from azimuth -30 deg, elevation 25 deg" } else { "slice y = 0.11 m" }), "{out}");
        assert_eq!(Image::read(&png).width, 700);
    }
}

#[test]
fn walls_none_draws_the_fluid_alone() {
    let dir = tiny_run();
    let end = END.to_string();
    let (panel, image, _) = render_one(&[dir.to_str().unwrap(), "--time", &end, "--color", "kind", "--walls", "none"], "nowalls");
    let grey = (0..image.height).flat_map(|y| (0..image.width).map(move |x| (x, y))).filter(|&(x, y)| panel.contains(x, y));
    assert_eq!(grey.filter(|&(x, y)| [WALL, DUMMY].contains(&image.at(x, y))).count(), 0, "a wall or dummy pixel with --walls none");
    let frame = last_frame(dir);
    let fluid: Vec<[f64; 2]> = fluid_positions(&frame).iter().map(|p| [p[0], p[1]]).collect();
    fluid_lies_where_it_projects(&image, &panel, &fluid, L0, |rgb| rgb == FLUID, "--walls none");
}

#[test]
fn bad_3d_options_exit_2_naming_the_option() {
    let dir3 = tiny_run_3d().to_str().unwrap().to_string();
    let dir2 = tiny_run().to_str().unwrap().to_string();
    let scratch = temp_dir("bad3d");
    let png = scratch.join("x.png");
    let png = png.to_str().unwrap();
    let grid = format!("{dir2},{dir3}");
    let cases: Vec<(Vec<&str>, &[&str])> = vec![
        (vec![&dir3, "--time", "0", "--slice", "w=0.1", "-o", png], &["--slice", "not x, y or z"]),
        (vec![&dir3, "--time", "0", "--slice", "y=abc", "-o", png], &["--slice", "not a number"]),
        (vec![&dir3, "--time", "0", "--slice", "y0.1", "-o", png], &["--slice", "AXIS=VALUE"]),
        (vec![&dir3, "--time", "0", "--slice", "y=5", "-o", png], &["--slice", "holds no particle"]),
        (vec![&dir2, "--time", "0", "--slice", "y=0.1", "-o", png], &["--slice", "3D run"]),
        (vec![&dir3, "--time", "0", "--view", "30", "-o", png], &["--view"]),
        (vec![&dir3, "--time", "0", "--view", "0,95", "-o", png], &["--view", "elevation"]),
        (vec![&dir3, "--time", "0", "--view", "a,b", "-o", png], &["--view"]),
        (vec![&dir2, "--time", "0", "--view", "30,20", "-o", png], &["--view", "3D run"]),
        (vec![&dir3, "--time", "0", "--view", "0,0", "--slice", "y=0.1", "-o", png], &["--view", "--slice"]),
        (vec![&dir3, "--time", "0", "--walls", "glass", "-o", png], &["--walls", "glass"]),
        (vec!["--grid", &grid, "--times", "0", "-o", png], &["--grid", "one dimension"]),
    ];
    for (args, expected) in cases {
        let output = render(&args);
        let (command, message) = (args.join(" "), stderr(&output));
        assert_eq!(output.status.code(), Some(2), "exit code of `cmps render {command}`: {message}");
        for e in expected {
            assert!(message.contains(e), "`cmps render {command}` says `{message}`, not naming `{e}`");
        }
        assert!(!message.contains("panicked"), "{message}");
    }
    assert!(!Path::new(png).exists(), "no picture is written on bad input");
}

/// `cmps render … | head -1`: the reader closes the pipe before the summary lines are printed.
/// The picture is written, and the command ends with success and no panic.
#[test]
fn a_closed_standard_output_ends_quietly() {
    let dir = tiny_run();
    let png = dir.join("closed_stdout.png");
    let mut child = cmps!()
        .arg("render")
        .args([dir.to_str().unwrap(), "--time", "0.01", "-o", png.to_str().unwrap()])
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    drop(child.stdout.take());
    let output = child.wait_with_output().unwrap();
    assert!(output.status.success(), "exit {:?}: {}", output.status.code(), stderr(&output));
    assert!(!stderr(&output).contains("panicked"), "{}", stderr(&output));
    assert!(Image::read(&png).width > 0);
}
