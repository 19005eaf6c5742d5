//! The statistics of an evaluation: a success rate's Wilson score interval, and a median's
//! bootstrap percentile interval on a fixed random stream, so an evaluation's summary is the
//! same every time it is computed from the same episodes.

use mecha10_sim::SplitMix64;
use serde::Serialize;

/// The 97.5th percentile of the standard normal distribution: a two-sided 95 % interval.
const Z95: f64 = 1.959_963_984_540_054;

/// Bootstrap resamples per interval.
const RESAMPLES: usize = 2000;

/// The bootstrap's random stream starts here, always.
const BOOTSTRAP_SEED: u64 = 0x6d65_6368_6131_3021;

/// A proportion and its Wilson score 95 % interval (Wilson 1927), which, unlike the normal
/// approximation, stays inside 0–1 and is honest at 0 and n successes.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub(crate) struct Proportion {
    pub(crate) successes: u64,
    pub(crate) trials: u64,
    pub(crate) rate: f64,
    pub(crate) ci95: [f64; 2],
}

pub(crate) fn wilson(successes: u64, trials: u64) -> Proportion {
    if trials == 0 {
        return Proportion {
            successes,
            trials,
            rate: 0.0,
            ci95: [0.0, 1.0],
        };
    }
    let n = trials as f64;
    let p = successes as f64 / n;
    let z2 = Z95 * Z95;
    let denominator = 1.0 + z2 / n;
    let centre = (p + z2 / (2.0 * n)) / denominator;
    let half = Z95 * (p * (1.0 - p) / n + z2 / (4.0 * n * n)).sqrt() / denominator;
    Proportion {
        successes,
        trials,
        rate: p,
        ci95: [(centre - half).max(0.0), (centre + half).min(1.0)],
    }
}

/// A metric over the episodes: its median with a bootstrap 95 % interval, and its mean,
/// least and greatest value.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub(crate) struct Spread {
    pub(crate) n: usize,
    pub(crate) median: f64,
    pub(crate) ci95: [f64; 2],
    pub(crate) mean: f64,
    pub(crate) min: f64,
    pub(crate) max: f64,
}

/// `values`' [`Spread`]; `None` for no values.
pub(crate) fn spread(values: &[f64]) -> Option<Spread> {
    if values.is_empty() {
        return None;
    }
    let mut sorted = values.to_vec();
    sorted.sort_by(f64::total_cmp);
    let mut random = SplitMix64::new(BOOTSTRAP_SEED);
    let mut medians = Vec::with_capacity(RESAMPLES);
    let mut sample = vec![0.0; values.len()];
    for _ in 0..RESAMPLES {
        for slot in sample.iter_mut() {
            *slot = values[random.below(values.len())];
        }
        sample.sort_by(f64::total_cmp);
        medians.push(median_of_sorted(&sample));
    }
    Some(Spread {
        n: values.len(),
        median: median_of_sorted(&sorted),
        ci95: percentile_interval(medians),
        mean: values.iter().sum::<f64>() / values.len() as f64,
        min: sorted[0],
        max: sorted[sorted.len() - 1],
    })
}

/// B against A over the same seeds: the mean of the differences `b[i] - a[i]` with a paired
/// bootstrap 95 % interval (seeds resampled together), and the share of resamples in which B
/// does better (more when `higher_is_better`, else less; a tie counts half): how likely B is
/// the better of the two, given these seeds.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub(crate) struct Paired {
    pub(crate) n: usize,
    pub(crate) mean_difference: f64,
    pub(crate) ci95: [f64; 2],
    pub(crate) p_b_better: f64,
    pub(crate) higher_is_better: bool,
}

pub(crate) fn paired(a: &[f64], b: &[f64], higher_is_better: bool) -> Paired {
    let differences: Vec<f64> = a.iter().zip(b).map(|(x, y)| y - x).collect();
    let n = differences.len();
    if n == 0 {
        return Paired {
            n,
            mean_difference: 0.0,
            ci95: [0.0, 0.0],
            p_b_better: 0.5,
            higher_is_better,
        };
    }
    let mean = |values: &mut dyn Iterator<Item = f64>| values.sum::<f64>() / n as f64;
    let mut random = SplitMix64::new(BOOTSTRAP_SEED);
    let mut means = Vec::with_capacity(RESAMPLES);
    let mut better = 0.0;
    for _ in 0..RESAMPLES {
        let m = mean(&mut (0..n).map(|_| differences[random.below(n)]));
        better += match (m > 0.0, m < 0.0) {
            (true, _) => f64::from(u8::from(higher_is_better)),
            (_, true) => f64::from(u8::from(!higher_is_better)),
            _ => 0.5,
        };
        means.push(m);
    }
    Paired {
        n,
        mean_difference: mean(&mut differences.iter().copied()),
        ci95: percentile_interval(means),
        p_b_better: better / RESAMPLES as f64,
        higher_is_better,
    }
}

/// The bootstrap's percentile 95 % interval: the 2.5th and 97.5th percentiles of the
/// resampled `statistics`.
fn percentile_interval(mut statistics: Vec<f64>) -> [f64; 2] {
    statistics.sort_by(f64::total_cmp);
    let at = |q: f64| statistics[((statistics.len() - 1) as f64 * q).round() as usize];
    [at(0.025), at(0.975)]
}

fn median_of_sorted(sorted: &[f64]) -> f64 {
    let n = sorted.len();
    if n % 2 == 1 {
        sorted[n / 2]
    } else {
        (sorted[n / 2 - 1] + sorted[n / 2]) / 2.0
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn close(a: f64, b: f64) -> bool {
        (a - b).abs() < 5e-4
    }

    #[test]
    fn wilson_intervals_match_the_textbook() {
        // 0 of 20: the upper bound is z²/(n + z²) = 0.1611.
        let none = wilson(0, 20);
        assert_eq!(none.rate, 0.0);
        assert_eq!(none.ci95[0], 0.0);
        assert!(close(none.ci95[1], 0.1611), "{none:?}");
        // 20 of 20 mirrors it.
        let all = wilson(20, 20);
        assert!(close(all.ci95[0], 1.0 - 0.1611), "{all:?}");
        assert_eq!(all.ci95[1], 1.0);
        // 8 of 10: 0.4902 to 0.9433 (Newcombe 1998, method 3).
        let some = wilson(8, 10);
        assert!(
            close(some.ci95[0], 0.4902) && close(some.ci95[1], 0.9433),
            "{some:?}"
        );
        assert_eq!(wilson(0, 0).ci95, [0.0, 1.0]);
    }

    #[test]
    fn a_spread_is_the_same_every_time_and_its_interval_holds_the_median() {
        let values: Vec<f64> = (0..25).map(|i| f64::from(i * i % 17)).collect();
        let a = spread(&values).unwrap();
        assert_eq!(spread(&values).unwrap(), a);
        let mut sorted = values.clone();
        sorted.sort_by(f64::total_cmp);
        assert_eq!(a.median, sorted[12]);
        assert!(a.ci95[0] <= a.median && a.median <= a.ci95[1], "{a:?}");
        assert!(a.ci95[0] >= a.min && a.ci95[1] <= a.max, "{a:?}");
        assert_eq!((a.min, a.max, a.n), (0.0, 16.0, 25));
        assert_eq!(spread(&[2.0, 4.0]).unwrap().median, 3.0);
        assert_eq!(spread(&[]), None);
        let constant = spread(&[1.5; 9]).unwrap();
        assert_eq!(constant.ci95, [1.5, 1.5]);
    }

    #[test]
    fn a_paired_comparison_says_which_is_better_and_by_how_much() {
        let a = [0.0, 1.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0];
        let b = [1.0, 1.0, 1.0, 0.0, 1.0, 1.0, 1.0, 1.0];
        let more = paired(&a, &b, true);
        assert_eq!(more.mean_difference, 0.625);
        assert!(more.ci95[0] > 0.0 && more.ci95[1] <= 1.0, "{more:?}");
        assert!(more.p_b_better > 0.99, "{more:?}");
        // The same numbers where less is better: B is worse.
        assert!(paired(&a, &b, false).p_b_better < 0.01);
        // No difference at all: a coin toss.
        let same = paired(&a, &a, true);
        assert_eq!((same.mean_difference, same.p_b_better), (0.0, 0.5));
        assert_eq!(paired(&a, &b, true), more, "the same every time");
    }

    #[test]
    fn the_stream_stays_below_its_bound() {
        let mut random = SplitMix64::new(1);
        assert!((0..10_000).all(|_| random.below(7) < 7));
    }
}
