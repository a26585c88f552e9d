//! `cmps render`: the pictures of a tiny dam-break run, decoded and checked pixel by pixel
//! (size, fluid where the fluid is and nowhere else, the colour bar, montage layout), and the
//! exit code and message of every kind of bad input.

use std::path::{Path, PathBuf};
use std::process::Output;
use std::sync::OnceLock;

use cmps_core::io::{FrameData, read_frame, read_times};
use cmps_test_support::cli::{coarse_dam_break, run_case, temp_dir};
use cmps_test_support::cmps;

/// End of the tiny run [s]: three frames (output interval 0.01 s) of a coarse dam break.
const END: f64 = 0.02;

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
    /// Pixel (column, row) holding the point (x, y) [m].
    fn pixel(&self, x: f64, y: f64) -> (usize, usize) {
        let [xmin, xmax, ymin, ymax] = self.window;
        let [x0, x1, y0, y1] = self.pixels;
        let px = x0 + (x - xmin) / (xmax - xmin) * (x1 - x0);
        let py = y0 + (ymax - y) / (ymax - ymin) * (y1 - y0);
        (px.floor() as usize, py.floor() as usize)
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

#[test]
fn a_3d_run_is_refused() {
    let out = temp_dir("3d");
    let status = run_case(cmps!(), "hydrostatic_3d.toml", &out).args(["--end", "0.002", "--quiet"]).status().unwrap();
    assert!(status.success());
    let png = out.join("x.png");
    let output = render(&[out.to_str().unwrap(), "--time", "0", "-o", png.to_str().unwrap()]);
    assert_eq!(output.status.code(), Some(2));
    assert!(stderr(&output).contains("2D runs only"), "{}", stderr(&output));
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
