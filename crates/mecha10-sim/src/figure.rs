//! Pictures for people: an RGB raster with lines, discs, marks and 8×8 bitmap text, its axes
//! with ticks in round numbers, and PNG encoding. The trajectory figure, the contact sheet and
//! the histogram all draw on it.

use crate::error::Result;

pub(crate) type Rgb = [u8; 3];

pub(crate) const BLACK: Rgb = [0x20, 0x20, 0x20];
pub(crate) const GREY: Rgb = [0x70, 0x70, 0x70];
pub(crate) const WHITE: Rgb = [0xFF, 0xFF, 0xFF];
pub(crate) const PAPER: Rgb = [0xF4, 0xF4, 0xF4];

/// Pixels a glyph advances at scale 1.
pub(crate) const GLYPH: i64 = 8;

/// An RGB picture, row by row from the top.
#[derive(Debug, Clone)]
pub(crate) struct Raster {
    pub(crate) width: usize,
    pub(crate) height: usize,
    pub(crate) data: Vec<u8>,
}

impl Raster {
    pub(crate) fn new(width: usize, height: usize, color: Rgb) -> Raster {
        Raster {
            width,
            height,
            data: color.repeat(width * height),
        }
    }

    pub(crate) fn put(&mut self, x: i64, y: i64, color: Rgb) {
        if x >= 0 && y >= 0 && (x as usize) < self.width && (y as usize) < self.height {
            let i = (y as usize * self.width + x as usize) * 3;
            self.data[i..i + 3].copy_from_slice(&color);
        }
    }

    /// The pixel at `(x, y)`, if inside.
    #[cfg(test)]
    pub(crate) fn get(&self, x: i64, y: i64) -> Option<Rgb> {
        (x >= 0 && y >= 0 && (x as usize) < self.width && (y as usize) < self.height).then(|| {
            let i = (y as usize * self.width + x as usize) * 3;
            [self.data[i], self.data[i + 1], self.data[i + 2]]
        })
    }

    /// Fills the pixels from `(x0, y0)` up to, not including, `(x1, y1)`.
    pub(crate) fn rect(&mut self, x0: i64, y0: i64, x1: i64, y1: i64, color: Rgb) {
        for y in y0.max(0)..y1.min(self.height as i64) {
            for x in x0.max(0)..x1.min(self.width as i64) {
                self.put(x, y, color);
            }
        }
    }

    /// The outline of a rectangle, one pixel wide, `(x1, y1)` included.
    pub(crate) fn frame(&mut self, x0: i64, y0: i64, x1: i64, y1: i64, color: Rgb) {
        self.rect(x0, y0, x1 + 1, y0 + 1, color);
        self.rect(x0, y1, x1 + 1, y1 + 1, color);
        self.rect(x0, y0, x0 + 1, y1 + 1, color);
        self.rect(x1, y0, x1 + 1, y1 + 1, color);
    }

    /// A line `thickness` pixels wide between two pixel points.
    pub(crate) fn line(&mut self, a: (f64, f64), b: (f64, f64), thickness: i64, color: Rgb) {
        let steps = (b.0 - a.0).abs().max((b.1 - a.1).abs()).ceil().max(1.0) as i64;
        let r = thickness / 2;
        for s in 0..=steps {
            let t = s as f64 / steps as f64;
            let x = (a.0 + (b.0 - a.0) * t) as i64;
            let y = (a.1 + (b.1 - a.1) * t) as i64;
            for dy in -r..=(thickness - 1 - r) {
                for dx in -r..=(thickness - 1 - r) {
                    self.put(x + dx, y + dy, color);
                }
            }
        }
    }

    /// A disc of `radius` pixels, or a ring two pixels wide when `ring` is set.
    pub(crate) fn disc(&mut self, center: (f64, f64), radius: f64, ring: bool, color: Rgb) {
        let r = radius.ceil() as i64 + 1;
        let (cx, cy) = (center.0 as i64, center.1 as i64);
        for dy in -r..=r {
            for dx in -r..=r {
                let d = ((dx * dx + dy * dy) as f64).sqrt();
                if d <= radius && (!ring || d >= radius - 2.0) {
                    self.put(cx + dx, cy + dy, color);
                }
            }
        }
    }

    /// An ×, `reach` pixels from its centre to each tip, two pixels wide.
    pub(crate) fn cross(&mut self, center: (f64, f64), reach: f64, color: Rgb) {
        let (x, y) = center;
        self.line((x - reach, y - reach), (x + reach, y + reach), 2, color);
        self.line((x - reach, y + reach), (x + reach, y - reach), 2, color);
    }

    /// A tick down from a horizontal axis at row `y`, at column `x`, its `label` centred
    /// under it.
    pub(crate) fn tick_below(&mut self, x: i64, y: i64, label: &str) {
        self.rect(x, y, x + 1, y + 5, BLACK);
        self.text(x - text_width(label, 1) / 2, y + 8, label, 1, BLACK);
    }

    /// A tick left from a vertical axis at column `x`, at row `y`, its `label` beside it,
    /// flush right.
    pub(crate) fn tick_left(&mut self, x: i64, y: i64, label: &str) {
        self.rect(x - 5, y, x, y + 1, BLACK);
        self.text(x - 8 - text_width(label, 1), y - 4, label, 1, BLACK);
    }

    /// `text` in the 8×8 font, each pixel `scale` pixels square, its top left at `(x, y)`;
    /// characters outside ASCII show as `?`.
    pub(crate) fn text(&mut self, x: i64, y: i64, text: &str, scale: i64, color: Rgb) {
        for (n, ch) in text.chars().enumerate() {
            let code = if ch.is_ascii() {
                ch as usize
            } else {
                '?' as usize
            };
            let glyph = font8x8::legacy::BASIC_LEGACY[code];
            let left = x + n as i64 * GLYPH * scale;
            for (row, bits) in glyph.iter().enumerate() {
                for col in 0..8 {
                    if bits & (1 << col) != 0 {
                        let (px, py) = (left + col * scale, y + row as i64 * scale);
                        self.rect(px, py, px + scale, py + scale, color);
                    }
                }
            }
        }
    }

    pub(crate) fn png(&self) -> Result<Vec<u8>> {
        encode_rgb(self.width as u32, self.height as u32, &self.data)
    }
}

/// Pixels `text` spans at `scale`.
pub(crate) fn text_width(text: &str, scale: i64) -> i64 {
    text.chars().count() as i64 * GLYPH * scale
}

/// A tick spacing for `span` in round numbers (1, 2 or 5 times a power of ten) that gives
/// about `ticks` ticks.
pub(crate) fn nice_step(span: f64, ticks: f64) -> f64 {
    if !(span.is_finite() && span > 0.0) {
        return 1.0;
    }
    let raw = span / ticks.max(1.0);
    let power = 10f64.powf(raw.log10().floor());
    let mantissa = raw / power;
    let nice = if mantissa <= 1.0 {
        1.0
    } else if mantissa <= 2.0 {
        2.0
    } else if mantissa <= 5.0 {
        5.0
    } else {
        10.0
    };
    nice * power
}

/// A tick's label: as few decimals as `step` needs, and `-` for minus (the font has no −).
pub(crate) fn tick_label(value: f64, step: f64) -> String {
    let decimals = if step >= 1.0 {
        0
    } else {
        (-step.log10().floor()) as usize
    };
    let text = format!("{value:.decimals$}");
    // "-0" is 0.
    if text
        .trim_start_matches('-')
        .chars()
        .all(|c| c == '0' || c == '.')
    {
        text.trim_start_matches('-').to_owned()
    } else {
        text
    }
}

/// The multiples of `step` from `min` to `max`.
pub(crate) fn ticks(min: f64, max: f64, step: f64) -> Vec<f64> {
    let first = (min / step - 1e-9).ceil() as i64;
    let last = (max / step + 1e-9).floor() as i64;
    (first..=last).map(|k| k as f64 * step).collect()
}

fn encode_rgb(width: u32, height: u32, data: &[u8]) -> Result<Vec<u8>> {
    let mut out = Vec::new();
    {
        let mut encoder = png::Encoder::new(&mut out, width, height);
        encoder.set_color(png::ColorType::Rgb);
        encoder.set_depth(png::BitDepth::Eight);
        let mut writer = encoder.write_header()?;
        writer.write_image_data(data)?;
        writer.finish()?;
    }
    Ok(out)
}

/// A camera frame as PNG bytes, for snapshots and debugging.
pub fn image_to_png(image: &mecha10_core::messages::Image) -> Result<Vec<u8>> {
    encode_rgb(image.width, image.height, &image.data)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ticks_fall_on_round_numbers() {
        assert_eq!(nice_step(10.0, 8.0), 2.0);
        assert_eq!(nice_step(10.0, 10.0), 1.0);
        assert_eq!(nice_step(0.37, 5.0), 0.1);
        assert_eq!(nice_step(300.0, 6.0), 50.0);
        assert_eq!(ticks(-5.2, 5.2, 2.0), [-4.0, -2.0, 0.0, 2.0, 4.0]);
        assert_eq!(tick_label(-4.0, 2.0), "-4");
        assert_eq!(tick_label(0.30000000000000004, 0.1), "0.3");
        assert_eq!(tick_label(-0.0, 0.5), "0.0");
    }

    #[test]
    fn text_draws_the_glyphs_where_asked() {
        let mut r = Raster::new(40, 10, WHITE);
        r.text(1, 1, "1", 1, BLACK);
        let inked = (0..10)
            .flat_map(|y| (0..40).map(move |x| (x, y)))
            .filter(|&(x, y)| r.get(x, y) == Some(BLACK))
            .collect::<Vec<_>>();
        assert!(!inked.is_empty());
        assert!(inked
            .iter()
            .all(|&(x, y)| (1..9).contains(&x) && (1..9).contains(&y)));
        assert_eq!(text_width("abc", 2), 48);
    }
}
