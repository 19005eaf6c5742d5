//! A histogram figure: how an evaluation's episodes spread over one metric.

use crate::error::Result;
use crate::figure::{nice_step, text_width, tick_label, ticks, Raster, BLACK, GREY, PAPER, WHITE};

const PLOT_W: i64 = 480;
const PLOT_H: i64 = 240;
const LEFT_PX: i64 = 56;
const TOP_PX: i64 = 44;
const BOTTOM_PX: i64 = 44;
const RIGHT_PX: i64 = 24;
const BAR: [u8; 3] = [0x4C, 0x78, 0xA8];
const MEDIAN: [u8; 3] = [0xD6, 0x27, 0x28];

/// Bins of equal width over `values`: about √n of them, from 1 to 20, their edges on round
/// numbers. Returns the first edge, the width and the counts.
pub fn bins(values: &[f64]) -> (f64, f64, Vec<u64>) {
    let finite: Vec<f64> = values.iter().copied().filter(|v| v.is_finite()).collect();
    let (min, max) = finite
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), &v| {
            (lo.min(v), hi.max(v))
        });
    if finite.is_empty() {
        return (0.0, 1.0, vec![0]);
    }
    let wanted = ((finite.len() as f64).sqrt().ceil()).clamp(1.0, 20.0);
    let span = max - min;
    let width = if span > 0.0 {
        nice_step(span, wanted)
    } else {
        // One value: a bin of a round width around it.
        nice_step(min.abs().max(1.0), 10.0)
    };
    let first = (min / width).floor() * width;
    let count = (((max - first) / width).floor() as usize + 1).max(1);
    let mut counts = vec![0u64; count];
    for v in finite {
        let i = (((v - first) / width).floor() as usize).min(count - 1);
        counts[i] += 1;
    }
    (first, width, counts)
}

/// The histogram of `values` as PNG bytes: bars of [`bins`], axes with round ticks named
/// `metric` and "episodes", the median as a red line, and `title` above.
pub fn histogram_png(title: &str, metric: &str, values: &[f64]) -> Result<Vec<u8>> {
    let (first, width, counts) = bins(values);
    let last = first + width * counts.len() as f64;
    let top_count = counts.iter().copied().max().unwrap_or(0).max(1);
    let y_step = nice_step(top_count as f64, 5.0).max(1.0);
    let y_max = (top_count as f64 / y_step).ceil() * y_step;
    let total_w = (LEFT_PX + PLOT_W + RIGHT_PX).max(LEFT_PX + text_width(title, 2) + 12);
    let mut r = Raster::new(
        total_w as usize,
        (TOP_PX + PLOT_H + BOTTOM_PX) as usize,
        PAPER,
    );
    let (x0, y0) = (LEFT_PX, TOP_PX);
    let (x1, y1) = (LEFT_PX + PLOT_W, TOP_PX + PLOT_H);
    r.rect(x0, y0, x1, y1, WHITE);
    let px = |v: f64| x0 as f64 + (v - first) / (last - first) * PLOT_W as f64;
    let py = |c: f64| y1 as f64 - c / y_max * PLOT_H as f64;
    for y in ticks(0.0, y_max, y_step) {
        let row = py(y) as i64;
        r.rect(x0, row, x1, row + 1, [0xE0, 0xE0, 0xE0]);
        r.tick_left(x0, row, &tick_label(y, y_step));
    }
    for (i, &count) in counts.iter().enumerate() {
        let a = px(first + width * i as f64) as i64;
        let b = px(first + width * (i + 1) as f64) as i64;
        r.rect(a + 1, py(count as f64) as i64, b, y1, BAR);
    }
    let x_step = nice_step(last - first, 6.0);
    for x in ticks(first, last, x_step) {
        r.tick_below(px(x) as i64, y1, &tick_label(x, x_step));
    }
    let mut sorted: Vec<f64> = values.iter().copied().filter(|v| v.is_finite()).collect();
    sorted.sort_by(f64::total_cmp);
    if !sorted.is_empty() {
        let n = sorted.len();
        let median = if n % 2 == 1 {
            sorted[n / 2]
        } else {
            (sorted[n / 2 - 1] + sorted[n / 2]) / 2.0
        };
        let col = px(median) as i64;
        let mut y = y0;
        while y < y1 {
            r.rect(col, y, col + 2, (y + 6).min(y1), MEDIAN);
            y += 10;
        }
        // Named above the plot, beside the count, where no bar hides it.
        let label = format!("median {median:.3}   n = {n}");
        r.text(x1 - text_width(&label, 1), TOP_PX - 14, &label, 1, MEDIAN);
    }
    r.frame(x0 - 1, y0 - 1, x1, y1, BLACK);
    r.text(
        x0 + PLOT_W / 2 - text_width(metric, 1) / 2,
        y1 + 24,
        metric,
        1,
        BLACK,
    );
    r.text(4, TOP_PX - 14, "episodes", 1, BLACK);
    if sorted.is_empty() {
        let none = "n = 0: no episode has this metric";
        r.text(x1 - text_width(none, 1), TOP_PX - 14, none, 1, GREY);
    }
    r.text(LEFT_PX, 8, title, 2, BLACK);
    r.png()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bins_cover_every_value_once_on_round_edges() {
        let values: Vec<f64> = (0..100).map(|i| f64::from(i) * 0.01).collect();
        let (first, width, counts) = bins(&values);
        assert_eq!((first, width), (0.0, 0.1));
        assert_eq!(counts.iter().sum::<u64>(), 100);
        assert!(counts.len() == 10, "{counts:?}");
        let (first, width, counts) = bins(&[3.0, 3.0, 3.0]);
        assert_eq!(counts.iter().sum::<u64>(), 3);
        assert!(first <= 3.0 && 3.0 < first + width * counts.len() as f64);
        assert_eq!(bins(&[]).2, [0]);
    }

    #[test]
    fn the_histogram_draws_a_bar_per_filled_bin() {
        let values = [1.0, 1.0, 1.0, 2.0, 4.0];
        let png = histogram_png("Histogram", "time_to_goal_s", &values).unwrap();
        let decoder = png::Decoder::new(std::io::Cursor::new(png));
        let mut reader = decoder.read_info().unwrap();
        let mut buf = vec![0; reader.output_buffer_size().unwrap()];
        let info = reader.next_frame(&mut buf).unwrap();
        assert_eq!(info.width as i64, LEFT_PX + PLOT_W + RIGHT_PX);
        let bar = |x: i64, y: i64| {
            let i = ((y * i64::from(info.width) + x) * 3) as usize;
            buf[i..i + 3] == BAR
        };
        // Bins of 1 from 1: three in the first, up to the top; none in the third.
        let row = TOP_PX + PLOT_H - 2;
        let col = |v: f64| LEFT_PX + ((v - 1.0) / 4.0 * PLOT_W as f64) as i64 + PLOT_W / 8;
        assert!(bar(col(1.0), row) && bar(col(1.0), TOP_PX + 4));
        assert!(bar(col(2.0), row) && !bar(col(2.0), TOP_PX + PLOT_H / 2));
        assert!(!bar(col(3.0), row));
        assert!(bar(col(4.0), row));
    }
}
