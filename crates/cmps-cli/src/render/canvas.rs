//! An RGB raster with the few primitives the pictures need (rectangles, anti-aliased discs,
//! text in an embedded font) and its PNG encoding.

use std::path::Path;

use ab_glyph::{Font, FontRef, PxScale, ScaleFont, point};
use cmps_core::Error;
use cmps_core::io::OutputError;

use super::colour::{Rgb, mix};

/// A pixel rectangle, half-open: `x0 <= x < x1`, `y0 <= y < y1` (y down).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Rect {
    pub x0: i64,
    pub y0: i64,
    pub x1: i64,
    pub y1: i64,
}

impl Rect {
    pub fn new(x0: i64, y0: i64, width: i64, height: i64) -> Self {
        Self { x0, y0, x1: x0 + width, y1: y0 + height }
    }

    pub fn width(&self) -> i64 {
        self.x1 - self.x0
    }

    pub fn height(&self) -> i64 {
        self.y1 - self.y0
    }
}

pub struct Canvas {
    width: u32,
    height: u32,
    rgb: Vec<u8>,
}

impl Canvas {
    pub fn new(width: u32, height: u32, background: Rgb) -> Self {
        let rgb = background.repeat(width as usize * height as usize);
        Self { width, height, rgb }
    }

    pub fn width(&self) -> u32 {
        self.width
    }

    pub fn height(&self) -> u32 {
        self.height
    }

    /// Mixes `colour` into pixel (x, y) with opacity `alpha` in [0, 1]; outside pixels are ignored.
    fn blend(&mut self, x: i64, y: i64, colour: Rgb, alpha: f32) {
        if x < 0 || y < 0 || x >= self.width as i64 || y >= self.height as i64 || alpha <= 0.0 {
            return;
        }
        let alpha = alpha.min(1.0);
        let at = 3 * (y as usize * self.width as usize + x as usize);
        for (old, new) in self.rgb[at..at + 3].iter_mut().zip(colour) {
            *old = (*old as f32 + alpha * (new as f32 - *old as f32)).round() as u8;
        }
    }

    pub fn fill_rect(&mut self, rect: Rect, colour: Rgb) {
        for y in rect.y0..rect.y1 {
            for x in rect.x0..rect.x1 {
                self.blend(x, y, colour, 1.0);
            }
        }
    }

    /// A one-pixel outline just outside `rect`.
    pub fn outline_rect(&mut self, rect: Rect, colour: Rgb) {
        let (x0, y0, x1, y1) = (rect.x0 - 1, rect.y0 - 1, rect.x1, rect.y1);
        self.fill_rect(Rect { x0, y0, x1: x1 + 1, y1: y0 + 1 }, colour);
        self.fill_rect(Rect { x0, y0: y1, x1: x1 + 1, y1: y1 + 1 }, colour);
        self.fill_rect(Rect { x0, y0, x1: x0 + 1, y1: y1 + 1 }, colour);
        self.fill_rect(Rect { x0: x1, y0, x1: x1 + 1, y1: y1 + 1 }, colour);
    }

    /// A filled disc of radius `r` px centred at (cx, cy) in continuous pixel coordinates
    /// (pixel (i, j) covers [i, i+1) × [j, j+1)), edge anti-aliased over one pixel, drawn only
    /// inside `clip`.
    pub fn disc(&mut self, cx: f64, cy: f64, r: f64, colour: Rgb, clip: Rect) {
        self.ball(cx, cy, r, colour, colour, clip);
    }

    /// A [`disc`](Self::disc) shaded as a ball: `centre` at the centre, turning into `rim` as
    /// (d/r)² at the distance d from the centre, so that overlapping discs stay apart and a
    /// surface of them shows its particles.
    pub fn ball(&mut self, cx: f64, cy: f64, r: f64, centre: Rgb, rim: Rgb, clip: Rect) {
        let reach = r + 0.5;
        let x0 = ((cx - reach).floor() as i64).max(clip.x0);
        let x1 = ((cx + reach).ceil() as i64).min(clip.x1);
        let y0 = ((cy - reach).floor() as i64).max(clip.y0);
        let y1 = ((cy + reach).ceil() as i64).min(clip.y1);
        for y in y0..y1 {
            for x in x0..x1 {
                let d = ((x as f64 + 0.5 - cx).powi(2) + (y as f64 + 0.5 - cy).powi(2)).sqrt();
                let colour = if rim == centre { centre } else { mix(centre, rim, (d / r).powi(2).min(1.0)) };
                self.blend(x, y, colour, (r + 0.5 - d).clamp(0.0, 1.0) as f32);
            }
        }
    }

    /// Writes the picture as an 8-bit RGB PNG, creating the parent directory if needed.
    pub fn write_png(&self, path: &Path) -> Result<(), Error> {
        let io = |source| Error::Io { path: path.display().to_string(), source };
        if let Some(parent) = path.parent().filter(|p| !p.as_os_str().is_empty()) {
            std::fs::create_dir_all(parent).map_err(io)?;
        }
        let file = std::fs::File::create(path).map_err(io)?;
        let mut encoder = png::Encoder::new(std::io::BufWriter::new(file), self.width, self.height);
        encoder.set_color(png::ColorType::Rgb);
        encoder.set_depth(png::BitDepth::Eight);
        let encoding = |e: png::EncodingError| {
            let message = format!("PNG encoding: {e}");
            Error::Output(OutputError::Invalid { path: path.display().to_string(), message })
        };
        let mut writer = encoder.write_header().map_err(encoding)?;
        writer.write_image_data(&self.rgb).map_err(encoding)?;
        writer.finish().map_err(encoding)
    }
}

/// Text in Hack Regular (MIT / Bitstream Vera licence), the font that `epaint_default_fonts`
/// embeds: no system font is needed.
pub struct Typeface {
    font: FontRef<'static>,
}

impl Typeface {
    pub fn embedded() -> Result<Self, Error> {
        let font = FontRef::try_from_slice(epaint_default_fonts::HACK_REGULAR).map_err(|e| {
            Error::Output(OutputError::Invalid { path: "embedded font Hack-Regular".into(), message: e.to_string() })
        })?;
        Ok(Self { font })
    }

    /// Width of `text` at `size` px (the font's em height).
    pub fn width(&self, text: &str, size: f64) -> f64 {
        let font = self.font.as_scaled(PxScale::from(size as f32));
        let mut width = 0.0;
        let mut previous = None;
        for c in text.chars() {
            let id = font.glyph_id(c);
            if let Some(p) = previous {
                width += font.kern(p, id);
            }
            width += font.h_advance(id);
            previous = Some(id);
        }
        width as f64
    }

    /// Height of capitals and digits above the baseline at `size` px, for centring text vertically.
    pub fn cap_height(&self, size: f64) -> f64 {
        0.73 * size
    }

    /// Draws `text` starting at `x`, with its baseline at `baseline`.
    pub fn draw(&self, canvas: &mut Canvas, text: &str, x: f64, baseline: f64, size: f64, colour: Rgb) {
        let scale = PxScale::from(size as f32);
        let font = self.font.as_scaled(scale);
        let mut caret = x as f32;
        let mut previous = None;
        for c in text.chars() {
            let id = font.glyph_id(c);
            if let Some(p) = previous {
                caret += font.kern(p, id);
            }
            let glyph = id.with_scale_and_position(scale, point(caret, baseline as f32));
            caret += font.h_advance(id);
            previous = Some(id);
            if let Some(outlined) = self.font.outline_glyph(glyph) {
                let bounds = outlined.px_bounds();
                outlined.draw(|gx, gy, coverage| {
                    canvas.blend(bounds.min.x as i64 + gx as i64, bounds.min.y as i64 + gy as i64, colour, coverage);
                });
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn pixel(canvas: &Canvas, x: usize, y: usize) -> Rgb {
        let at = 3 * (y * canvas.width as usize + x);
        [canvas.rgb[at], canvas.rgb[at + 1], canvas.rgb[at + 2]]
    }

    #[test]
    fn disc_fills_centre_and_respects_clip() {
        let mut canvas = Canvas::new(20, 20, [255; 3]);
        let clip = Rect::new(0, 0, 10, 20);
        canvas.disc(10.0, 10.0, 4.0, [0, 0, 0], clip);
        assert_eq!(pixel(&canvas, 9, 10), [0, 0, 0]);
        assert_eq!(pixel(&canvas, 10, 10), [255; 3], "right of the clip rectangle");
        assert_eq!(pixel(&canvas, 9, 2), [255; 3], "outside the radius");
    }

    #[test]
    fn ball_turns_from_centre_to_rim_colour_as_the_squared_radius() {
        let mut canvas = Canvas::new(41, 41, [255; 3]);
        let (centre, rim) = ([200, 100, 0], [0, 0, 0]);
        // Centred on pixel (20, 20), radius 16 px: pixel (20 + k, 20) is k px from the centre.
        canvas.ball(20.5, 20.5, 16.0, centre, rim, Rect::new(0, 0, 41, 41));
        assert_eq!(pixel(&canvas, 20, 20), centre);
        for k in [4usize, 8, 12] {
            let t = (k as f64 / 16.0).powi(2);
            let expected = [(200.0 * (1.0 - t)).round() as u8, (100.0 * (1.0 - t)).round() as u8, 0];
            assert_eq!(pixel(&canvas, 20 + k, 20), expected, "{k} px from the centre");
        }
    }

    #[test]
    fn text_draws_ink_inside_its_measured_box() {
        let face = Typeface::embedded().unwrap();
        let mut canvas = Canvas::new(200, 40, [255; 3]);
        let width = face.width("t = 0.420 s", 20.0);
        assert!(width > 60.0 && width < 200.0, "{width}");
        face.draw(&mut canvas, "t = 0.420 s", 5.0, 30.0, 20.0, [0, 0, 0]);
        let ink: Vec<(usize, usize)> = (0..40)
            .flat_map(|y| (0..200).map(move |x| (x, y)))
            .filter(|&(x, y)| pixel(&canvas, x, y)[0] < 128)
            .collect();
        assert!(!ink.is_empty());
        assert!(ink.iter().all(|&(x, y)| x >= 4 && (x as f64) <= 6.0 + width && y <= 31), "ink outside the box");
    }
}
