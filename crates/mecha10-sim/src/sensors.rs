//! Sensor timing and noise: when a reading falls due, and reproducible Gaussian noise.

/// Noise streams, one per sensor, so that sensors do not share random numbers.
pub(crate) const STREAM_LIDAR: u64 = 1;
pub(crate) const STREAM_OBSTACLE: u64 = 2;
pub(crate) const STREAM_IMU: u64 = 3;

/// A fixed output rate on the physics clock.
#[derive(Debug, Clone, Copy)]
pub(crate) enum Rate {
    /// Never due.
    Never,
    /// Due every `n`th step: the rate divides the physics rate (the common case, and no
    /// floating point per step).
    Every(u64),
    /// Due when `tick · per_step` crosses a whole number.
    Fraction(f64),
}

impl Rate {
    /// `hz` outputs per simulated second on a clock of `physics_hz` steps per second. A rate
    /// above the physics rate is due every step.
    pub(crate) fn new(hz: f64, physics_hz: f64) -> Rate {
        if !(hz.is_finite() && hz > 0.0) {
            return Rate::Never;
        }
        let per_step = (hz / physics_hz).min(1.0);
        let period = 1.0 / per_step;
        if (period - period.round()).abs() < 1e-9 {
            Rate::Every(period.round() as u64)
        } else {
            Rate::Fraction(per_step)
        }
    }

    /// Whether an output falls due at step `tick` (1-based: the first step is tick 1).
    pub(crate) fn due(self, tick: u64) -> bool {
        match self {
            Rate::Never => false,
            _ if tick == 0 => false,
            Rate::Every(n) => tick % n == 0,
            Rate::Fraction(per_step) => {
                // The small bias keeps near-exact ratios from missing a tick to rounding.
                let now = (tick as f64 * per_step + 1e-9).floor();
                let before = ((tick - 1) as f64 * per_step + 1e-9).floor();
                now > before
            }
        }
    }
}

/// SplitMix64: a fast, well-mixed 64-bit hash.
fn splitmix(mut z: u64) -> u64 {
    z = z.wrapping_add(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// A standard normal sample that depends only on its arguments, so a reading's noise is the
/// same however often, and in whatever order, sensors are read.
pub(crate) fn gaussian(seed: u64, tick: u64, stream: u64, index: u64) -> f64 {
    gaussian_pair(seed, tick, stream, index)[0]
}

/// Two independent standard normal samples (Box–Muller gives them in pairs), for the
/// sensors that need many.
pub(crate) fn gaussian_pair(seed: u64, tick: u64, stream: u64, index: u64) -> [f64; 2] {
    let h = splitmix(splitmix(splitmix(seed ^ stream.rotate_left(56)) ^ tick) ^ index);
    let h2 = splitmix(h);
    // Two uniforms, the first in (0, 1] so that its logarithm is finite.
    let u1 = ((h >> 11) as f64 + 1.0) / (1u64 << 53) as f64;
    let u2 = (h2 >> 11) as f64 / (1u64 << 53) as f64;
    let r = (-2.0 * u1.ln()).sqrt();
    let (s, c) = (std::f64::consts::TAU * u2).sin_cos();
    [r * c, r * s]
}

/// First ray angle and angle between rays, rad, for a lidar sweeping `fov_deg` with `rays`
/// rays. A full circle spaces rays `360° / rays` apart starting behind the robot (`-π`), as
/// ROS drivers do; a partial sweep puts the first and last rays on its edges.
pub(crate) fn lidar_angles(fov_deg: f64, rays: u32) -> (f64, f64) {
    let fov = fov_deg.to_radians();
    if rays <= 1 {
        return (0.0, 0.0);
    }
    if fov_deg >= 360.0 - 1e-9 {
        (
            -std::f64::consts::PI,
            std::f64::consts::TAU / f64::from(rays),
        )
    } else {
        (-fov / 2.0, fov / f64::from(rays - 1))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ten_hertz_on_a_hundred_hertz_clock_is_every_tenth_step() {
        let rate = Rate::new(10.0, 100.0);
        let due: Vec<u64> = (0..=40).filter(|&t| rate.due(t)).collect();
        assert_eq!(due, [10, 20, 30, 40]);
        let odd = Rate::new(30.0, 100.0);
        assert_eq!((1..=100).filter(|&t| odd.due(t)).count(), 30);
        assert!(!Rate::new(0.0, 100.0).due(10));
        assert_eq!(
            (1..=10).filter(|&t| Rate::new(500.0, 100.0).due(t)).count(),
            10
        );
    }

    #[test]
    fn noise_is_reproducible_and_roughly_standard() {
        assert_eq!(gaussian(7, 3, 1, 9), gaussian(7, 3, 1, 9));
        assert_ne!(gaussian(7, 3, 1, 9), gaussian(8, 3, 1, 9));
        let n = 20_000;
        let samples: Vec<f64> = (0..n).map(|i| gaussian(1, i, STREAM_LIDAR, 0)).collect();
        let mean = samples.iter().sum::<f64>() / n as f64;
        let var = samples.iter().map(|s| (s - mean).powi(2)).sum::<f64>() / n as f64;
        assert!(mean.abs() < 0.03, "{mean}");
        assert!((var - 1.0).abs() < 0.05, "{var}");
    }

    #[test]
    fn full_circle_lidar_starts_behind_and_steps_evenly() {
        let (min, inc) = lidar_angles(360.0, 360);
        assert!((min + std::f64::consts::PI).abs() < 1e-12);
        assert!((inc - 1f64.to_radians()).abs() < 1e-12);
        let (min, inc) = lidar_angles(90.0, 3);
        assert!(
            (min + 45f64.to_radians()).abs() < 1e-12 && (inc - 45f64.to_radians()).abs() < 1e-12
        );
    }
}
