//! RGB8 frame to the model's NCHW `f32` input.

use crate::config::PreprocessSpec;
use crate::error::{Error, Result};
use crate::manifest::{ChannelOrder, ResizeMode};

/// The gray YOLOv8 pads a letterboxed frame with, before normalisation.
pub const LETTERBOX_GRAY: u8 = 114;

/// A borrowed RGB8 frame: `width * height * 3` bytes, row after row, `r, g, b` per pixel.
#[derive(Debug, Clone, Copy)]
pub struct Frame<'a> {
    rgb: &'a [u8],
    width: u32,
    height: u32,
}

impl<'a> Frame<'a> {
    /// Checks that `rgb` holds exactly `width * height` pixels and neither side is zero.
    pub fn new(rgb: &'a [u8], width: u32, height: u32) -> Result<Frame<'a>> {
        let expected = (width as usize)
            .checked_mul(height as usize)
            .and_then(|n| n.checked_mul(3))
            .unwrap_or(usize::MAX);
        if width == 0 || height == 0 || rgb.len() != expected {
            return Err(Error::Frame {
                width,
                height,
                expected,
                actual: rgb.len(),
            });
        }
        Ok(Frame { rgb, width, height })
    }

    /// Width in pixels.
    pub fn width(&self) -> u32 {
        self.width
    }

    /// Height in pixels.
    pub fn height(&self) -> u32 {
        self.height
    }

    /// The pixels.
    pub fn rgb(&self) -> &'a [u8] {
        self.rgb
    }
}

/// How input pixels map back to frame pixels: `frame = (input - pad) / scale`, per axis.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FrameTransform {
    /// Input pixels per frame pixel, horizontally.
    pub scale_x: f32,
    /// Input pixels per frame pixel, vertically.
    pub scale_y: f32,
    /// Columns of padding left of the frame in the input.
    pub pad_x: f32,
    /// Rows of padding above the frame in the input.
    pub pad_y: f32,
}

impl FrameTransform {
    /// The frame point at input point `(x, y)`.
    pub fn to_frame(&self, x: f32, y: f32) -> (f32, f32) {
        (
            (x - self.pad_x) / self.scale_x,
            (y - self.pad_y) / self.scale_y,
        )
    }
}

/// Turns frames into model input, reusing one buffer.
///
/// The steps: fit the frame to `input_size` (bilinear stretch, or letterbox: keep the aspect
/// ratio, centre, pad with gray 114), scale pixels to `0..1`, then `(x - mean) / std` per
/// channel, planes in the model's channel order (NCHW, batch 1).
#[derive(Debug, Clone)]
pub struct Preprocessor {
    spec: PreprocessSpec,
    tensor: Vec<f32>,
    columns: Vec<Tap>,
    rows: Vec<Tap>,
}

/// One axis of a bilinear sample: two source indices and the weight of the second.
#[derive(Debug, Clone, Copy, Default)]
struct Tap {
    near: usize,
    far: usize,
    weight: f32,
}

impl Preprocessor {
    /// A preprocessor for `spec`; its buffer is allocated once, here.
    pub fn new(spec: PreprocessSpec) -> Preprocessor {
        let [w, h] = spec.input_size;
        Preprocessor {
            spec,
            tensor: vec![0.0; 3 * w as usize * h as usize],
            columns: Vec::new(),
            rows: Vec::new(),
        }
    }

    /// The spec this preprocessor follows.
    pub fn spec(&self) -> &PreprocessSpec {
        &self.spec
    }

    /// The input shape, `[1, 3, height, width]`.
    pub fn shape(&self) -> [usize; 4] {
        let [w, h] = self.spec.input_size;
        [1, 3, h as usize, w as usize]
    }

    /// Fills the buffer from `frame` and returns it with the transform back to frame pixels.
    pub fn run(&mut self, frame: Frame<'_>) -> (&[f32], FrameTransform) {
        let [in_w, in_h] = self.spec.input_size;
        let (region, transform) = match self.spec.resize {
            ResizeMode::Stretch => (
                Region {
                    left: 0,
                    top: 0,
                    width: in_w as usize,
                    height: in_h as usize,
                },
                FrameTransform {
                    scale_x: in_w as f32 / frame.width as f32,
                    scale_y: in_h as f32 / frame.height as f32,
                    pad_x: 0.0,
                    pad_y: 0.0,
                },
            ),
            ResizeMode::Letterbox => letterbox(frame.width, frame.height, in_w, in_h),
        };
        taps(&mut self.columns, frame.width as usize, region.width);
        taps(&mut self.rows, frame.height as usize, region.height);
        let (gain, offset) = self.affine();
        let plane = in_w as usize * in_h as usize;
        let stride = frame.width as usize * 3;
        for (p, out) in self.tensor.chunks_exact_mut(plane).enumerate() {
            let channel = match self.spec.channel_order {
                ChannelOrder::Rgb => p,
                ChannelOrder::Bgr => 2 - p,
            };
            let (a, b) = (gain[p], offset[p]);
            if region.width != in_w as usize || region.height != in_h as usize {
                out.fill(f32::from(LETTERBOX_GRAY) * a + b);
            }
            for (y, row_tap) in self.rows.iter().enumerate() {
                let near = &frame.rgb[row_tap.near * stride..][..stride];
                let far = &frame.rgb[row_tap.far * stride..][..stride];
                let start = (region.top + y) * in_w as usize + region.left;
                let dst = &mut out[start..start + region.width];
                for (d, col) in dst.iter_mut().zip(&self.columns) {
                    let (i, j) = (col.near * 3 + channel, col.far * 3 + channel);
                    let top = lerp(near[i], near[j], col.weight);
                    let bottom = lerp(far[i], far[j], col.weight);
                    let v = top + (bottom - top) * row_tap.weight;
                    *d = v * a + b;
                }
            }
        }
        (&self.tensor, transform)
    }

    /// Per plane, `x * gain + offset` takes a 0..255 pixel to its normalised value.
    fn affine(&self) -> ([f32; 3], [f32; 3]) {
        let mut gain = [0.0; 3];
        let mut offset = [0.0; 3];
        for p in 0..3 {
            gain[p] = 1.0 / (255.0 * self.spec.std[p]);
            offset[p] = -self.spec.mean[p] / self.spec.std[p];
        }
        (gain, offset)
    }
}

fn lerp(a: u8, b: u8, t: f32) -> f32 {
    let a = f32::from(a);
    a + (f32::from(b) - a) * t
}

/// Where the resized frame sits in the input.
#[derive(Debug, Clone, Copy)]
struct Region {
    left: usize,
    top: usize,
    width: usize,
    height: usize,
}

/// YOLOv8's letterbox: the largest scale that fits, the frame rounded to whole pixels and
/// centred, the odd pixel of padding going right and below.
fn letterbox(w: u32, h: u32, in_w: u32, in_h: u32) -> (Region, FrameTransform) {
    let scale = (f64::from(in_w) / f64::from(w)).min(f64::from(in_h) / f64::from(h));
    let width = ((f64::from(w) * scale).round() as usize).clamp(1, in_w as usize);
    let height = ((f64::from(h) * scale).round() as usize).clamp(1, in_h as usize);
    let left = ((in_w as usize - width) as f64 / 2.0 - 0.1)
        .round()
        .max(0.0) as usize;
    let top = ((in_h as usize - height) as f64 / 2.0 - 0.1)
        .round()
        .max(0.0) as usize;
    (
        Region {
            left,
            top,
            width,
            height,
        },
        FrameTransform {
            scale_x: scale as f32,
            scale_y: scale as f32,
            pad_x: left as f32,
            pad_y: top as f32,
        },
    )
}

/// Bilinear taps from `src` samples to `dst`, pixel centres aligned (OpenCV's `INTER_LINEAR`).
fn taps(out: &mut Vec<Tap>, src: usize, dst: usize) {
    out.clear();
    let ratio = src as f32 / dst as f32;
    out.extend((0..dst).map(|x| {
        let s = ((x as f32 + 0.5) * ratio - 0.5).clamp(0.0, (src - 1) as f32);
        let near = s.floor() as usize;
        Tap {
            near,
            far: (near + 1).min(src - 1),
            weight: s - near as f32,
        }
    }));
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::manifest::Task;

    fn spec(size: [u32; 2], resize: ResizeMode, order: ChannelOrder) -> PreprocessSpec {
        PreprocessSpec {
            input_size: size,
            mean: [0.0; 3],
            std: [1.0; 3],
            channel_order: order,
            resize,
        }
    }

    fn close(actual: &[f32], expected: &[f32]) {
        assert_eq!(actual.len(), expected.len());
        for (i, (a, e)) in actual.iter().zip(expected).enumerate() {
            assert!((a - e).abs() < 1e-6, "at {i}: {a} != {e}\n{actual:?}");
        }
    }

    #[test]
    fn same_size_is_a_copy_into_planes() {
        // 2x1 frame: red-ish and blue-ish pixels.
        let rgb = [255, 0, 51, 0, 255, 102];
        let frame = Frame::new(&rgb, 2, 1).unwrap();
        let mut pre = Preprocessor::new(spec([2, 1], ResizeMode::Stretch, ChannelOrder::Rgb));
        let (tensor, transform) = pre.run(frame);
        close(tensor, &[1.0, 0.0, 0.0, 1.0, 0.2, 0.4]);
        assert_eq!(transform.to_frame(1.0, 0.5), (1.0, 0.5));
        let mut pre = Preprocessor::new(spec([2, 1], ResizeMode::Stretch, ChannelOrder::Bgr));
        close(pre.run(frame).0, &[0.2, 0.4, 0.0, 1.0, 1.0, 0.0]);
    }

    #[test]
    fn mean_and_std_apply_per_plane_in_model_order() {
        let rgb = [51, 102, 255];
        let frame = Frame::new(&rgb, 1, 1).unwrap();
        let mut s = spec([1, 1], ResizeMode::Stretch, ChannelOrder::Bgr);
        s.mean = [0.5, 0.25, 0.0];
        s.std = [0.5, 0.25, 2.0];
        // Planes B, G, R: (1.0-0.5)/0.5, (0.4-0.25)/0.25, (0.2-0)/2.
        close(Preprocessor::new(s).run(frame).0, &[1.0, 0.6, 0.1]);
    }

    #[test]
    fn stretch_interpolates_between_pixel_centres() {
        // 2x1 gray 0 and 200 stretched to 4x1: centres at source x = -0.25, 0.25, 0.75, 1.25,
        // clamped to 0, 0.25, 0.75, 1: values 0, 50, 150, 200.
        let rgb = [0, 0, 0, 200, 200, 200];
        let frame = Frame::new(&rgb, 2, 1).unwrap();
        let mut pre = Preprocessor::new(spec([4, 1], ResizeMode::Stretch, ChannelOrder::Rgb));
        let (tensor, transform) = pre.run(frame);
        let row = [0.0, 50.0, 150.0, 200.0].map(|v| v / 255.0);
        close(&tensor[..4], &row);
        close(&tensor[8..], &row);
        assert_eq!(transform.scale_x, 2.0);
        // Shrinking 4x1 to 2x1 samples at 0.5 and 2.5.
        let rgb = [0, 0, 0, 100, 100, 100, 200, 200, 200, 250, 250, 250];
        let frame = Frame::new(&rgb, 4, 1).unwrap();
        let mut pre = Preprocessor::new(spec([2, 1], ResizeMode::Stretch, ChannelOrder::Rgb));
        close(&pre.run(frame).0[..2], &[50.0 / 255.0, 225.0 / 255.0]);
    }

    #[test]
    fn letterbox_centres_and_pads_with_gray() {
        // A 2x1 white frame into 4x4: scale 2, 4x2 of white, one row of gray above and below.
        let rgb = [255; 6];
        let frame = Frame::new(&rgb, 2, 1).unwrap();
        let mut pre = Preprocessor::new(spec([4, 4], ResizeMode::Letterbox, ChannelOrder::Rgb));
        let (tensor, transform) = pre.run(frame);
        let g = 114.0 / 255.0;
        let plane = [g, g, g, g, 1., 1., 1., 1., 1., 1., 1., 1., g, g, g, g];
        close(&tensor[..16], &plane);
        close(&tensor[32..], &plane);
        assert_eq!(
            transform,
            FrameTransform {
                scale_x: 2.0,
                scale_y: 2.0,
                pad_x: 0.0,
                pad_y: 1.0
            }
        );
        assert_eq!(transform.to_frame(4.0, 3.0), (2.0, 1.0));
    }

    #[test]
    fn letterbox_pads_are_normalised_like_pixels() {
        let rgb = [0; 3];
        let frame = Frame::new(&rgb, 1, 1).unwrap();
        let mut s = spec([1, 3], ResizeMode::Letterbox, ChannelOrder::Rgb);
        s.mean = [114.0 / 255.0; 3];
        let mut pre = Preprocessor::new(s);
        let (tensor, _) = pre.run(frame);
        // Padding normalises to 0; the black pixel to -114/255.
        close(&tensor[..3], &[0.0, -114.0 / 255.0, 0.0]);
    }

    #[test]
    fn letterbox_puts_the_odd_pad_pixel_below() {
        // 3x1 into 3x4: scale 1, 3 rows of padding: 1 above (round(1.5 - 0.1)), 2 below.
        let (region, transform) = letterbox(3, 1, 3, 4);
        assert_eq!((region.top, region.height, region.left), (1, 1, 0));
        assert_eq!(transform.pad_y, 1.0);
    }

    #[test]
    fn the_buffer_is_reused_across_frames_of_other_sizes() {
        let mut pre = Preprocessor::new(PreprocessSpec::new(
            [4, 4],
            &Default::default(),
            Task::Detection,
        ));
        let big = [10u8; 8 * 2 * 3];
        let small = [20u8; 3];
        let first = pre.run(Frame::new(&big, 8, 2).unwrap()).0.as_ptr();
        let second = pre.run(Frame::new(&small, 1, 1).unwrap()).0;
        assert_eq!(first, second.as_ptr());
        assert!(second.iter().all(|v| (v - 20.0 / 255.0).abs() < 1e-6));
    }

    #[test]
    fn a_frame_of_the_wrong_length_is_refused() {
        let error = Frame::new(&[0; 5], 1, 2).unwrap_err();
        assert_eq!(
            error.to_string(),
            "frame of 1x2 needs 6 bytes of RGB8, got 5"
        );
        assert!(Frame::new(&[], 0, 0).is_err());
    }
}
