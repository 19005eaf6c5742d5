//! What a seed varies beyond the sensors' noise, where an environment asks for it in its
//! `randomize` section: the spawn point, among the environment's `spawn_points`, the start
//! pose jittered around it, and objects' positions and headings within the bounds it gives. `mecha10 sim eval` runs one episode per
//! seed; `sim run --seed S` builds the same world as episode S.

use serde::{Deserialize, Serialize};

use crate::environment::Environment;

/// An environment's `randomize` section.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Randomize {
    /// Start at a spawn point the seed picks, among all of `spawn_points`, instead of the
    /// simulation's `spawn_point`.
    #[serde(default)]
    pub spawn_point: bool,
    /// How far the seed moves and turns the start pose away from the spawn point.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub spawn_jitter: Option<SpawnJitter>,
    /// Objects the seed moves, each within its bounds.
    #[serde(default)]
    pub objects: Vec<ObjectBounds>,
}

/// `randomize.spawn_jitter`: the start pose, uniformly within these of the spawn point.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SpawnJitter {
    /// Up to this far along each of x and z, either way, m.
    #[serde(default)]
    pub position: f64,
    /// Up to this many degrees of heading, either way.
    #[serde(default)]
    pub yaw: f64,
}

/// Where the seed may put one object.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ObjectBounds {
    /// The object's index in `objects`, from 0.
    pub object: usize,
    /// `[min, max]` of its centre's file x, m; omitted, x stays.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub x: Option<[f64; 2]>,
    /// `[min, max]` of its centre's file z, m; omitted, z stays.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub z: Option<[f64; 2]>,
    /// `[min, max]` of its yaw, degrees; omitted, the yaw stays.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub yaw: Option<[f64; 2]>,
}

/// SplitMix64 (Steele, Lea and Flood 2014): a small, fast, fixed random stream, the same on
/// every machine.
#[derive(Debug, Clone)]
pub struct SplitMix64(u64);

impl SplitMix64 {
    /// The stream that starts at `seed`.
    pub fn new(seed: u64) -> SplitMix64 {
        SplitMix64(seed)
    }

    /// The next 64 random bits.
    pub fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^ (z >> 31)
    }

    /// A number below `n` (> 0), by Lemire's multiply-shift (biased by at most n / 2^64).
    pub fn below(&mut self, n: usize) -> usize {
        ((u128::from(self.next_u64()) * n as u128) >> 64) as usize
    }

    /// A number in `[min, max]`.
    pub fn between(&mut self, [min, max]: [f64; 2]) -> f64 {
        let unit = (self.next_u64() >> 11) as f64 / (1u64 << 53) as f64;
        min + (max - min) * unit
    }
}

/// Kept apart from the other streams of a seed (the sensors' noise, the wanders').
const STREAM: u64 = 0x7261_6e64_6f6d_697a;

impl Environment {
    /// This environment as seed `seed` varies it, and the spawn point it picks (`None`: the
    /// simulation's own). Without a `randomize` section, this environment as it is.
    pub fn randomized(&self, seed: u64) -> (Environment, Option<usize>) {
        let Some(randomize) = &self.randomize else {
            return (self.clone(), None);
        };
        let mut random = SplitMix64::new(seed ^ STREAM);
        let spawn = randomize
            .spawn_point
            .then(|| random.below(self.spawn_points.len().max(1)));
        let mut env = self.clone();
        for bounds in &randomize.objects {
            let Some(object) = env.objects.get_mut(bounds.object) else {
                continue;
            };
            if let Some(x) = bounds.x {
                object.position[0] = random.between(x);
            }
            if let Some(z) = bounds.z {
                object.position[2] = random.between(z);
            }
            if let Some(yaw) = bounds.yaw {
                object.rotation[1] = random.between(yaw);
            }
        }
        // After the objects, so that adding a jitter leaves their places for each seed as
        // they were. Every spawn point moves: the one the world starts at is either the
        // seed's pick or the simulation's `spawn_point`.
        if let Some(jitter) = randomize.spawn_jitter {
            let (d, a) = (jitter.position, jitter.yaw);
            for spawn in &mut env.spawn_points {
                if d > 0.0 {
                    spawn.position[0] += random.between([-d, d]);
                    spawn.position[2] += random.between([-d, d]);
                }
                if a > 0.0 {
                    spawn.rotation[1] += random.between([-a, a]);
                }
            }
        }
        (env, spawn)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn arena() -> Environment {
        let mut env = Environment::builtin("basic_arena").unwrap();
        env.objects = serde_json::from_value(serde_json::json!([
            {"type": "box", "position": [2.0, 0.5, 0.0]},
            {"type": "box", "position": [-2.0, 0.5, 0.0]}
        ]))
        .unwrap();
        env.randomize = Some(Randomize {
            spawn_point: true,
            spawn_jitter: None,
            objects: vec![ObjectBounds {
                object: 1,
                x: Some([-3.0, -1.0]),
                z: None,
                yaw: Some([0.0, 90.0]),
            }],
        });
        env
    }

    #[test]
    fn a_seed_moves_what_the_section_names_within_its_bounds_and_only_that() {
        let env = arena();
        let mut spawns = std::collections::BTreeSet::new();
        for seed in 0..50 {
            let (moved, spawn) = env.randomized(seed);
            assert_eq!(moved.objects[0], env.objects[0], "not named: it stays");
            let o = &moved.objects[1];
            assert!((-3.0..=-1.0).contains(&o.position[0]), "{o:?}");
            assert_eq!(o.position[2], 0.0);
            assert!((0.0..=90.0).contains(&o.rotation[1]), "{o:?}");
            spawns.insert(spawn.expect("a spawn point"));
            assert_eq!(env.randomized(seed), (moved, spawn), "the same every time");
        }
        assert_eq!(
            spawns.len(),
            env.spawn_points.len(),
            "every spawn point comes up"
        );
        let mut plain = env.clone();
        plain.randomize = None;
        assert_eq!(plain.randomized(7), (plain.clone(), None));
    }

    #[test]
    fn a_jitter_moves_the_start_within_its_reach_and_leaves_the_objects_as_they_were() {
        let env = arena();
        let mut jittered = env.clone();
        let jitter = SpawnJitter {
            position: 0.3,
            yaw: 20.0,
        };
        if let Some(r) = jittered.randomize.as_mut() {
            r.spawn_jitter = Some(jitter);
        }
        let mut moved_any = false;
        for seed in 0..50 {
            let (plain, spawn) = env.randomized(seed);
            let (with, spawn_j) = jittered.randomized(seed);
            assert_eq!(
                (plain.objects.clone(), spawn),
                (with.objects.clone(), spawn_j)
            );
            for (a, b) in plain.spawn_points.iter().zip(&with.spawn_points) {
                assert!((a.position[0] - b.position[0]).abs() <= 0.3);
                assert!((a.position[2] - b.position[2]).abs() <= 0.3);
                assert!((a.rotation[1] - b.rotation[1]).abs() <= 20.0);
                moved_any |= a != b;
            }
        }
        assert!(moved_any);
        let mut plain = env.clone();
        plain.randomize = None;
        assert_eq!(plain.randomized(7), (plain.clone(), None));
    }
}
