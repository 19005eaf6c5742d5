//! Batch results: distance, collisions, arena coverage and the path, gathered step by step
//! by a [`Recorder`] and summed up in a [`Report`].

use serde::{Deserialize, Serialize};

use crate::world::{Pose2, World};

/// The summary of a batch run, as `mecha10 sim run --headless` writes it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Report {
    /// Simulated seconds run.
    pub sim_seconds: f64,
    /// Wall-clock seconds the run took (measured by the caller).
    pub wall_seconds: f64,
    /// `sim_seconds / wall_seconds` (0 when `wall_seconds` is 0).
    pub real_time_factor: f64,
    /// Physics steps taken.
    pub ticks: u64,
    /// Physics steps per simulated second.
    pub physics_hz: f64,
    /// Collisions: starts of contact with a wall or object.
    pub collisions: u64,
    /// Path length driven, m.
    pub distance_m: f64,
    /// Where the robot started.
    pub start_pose: Pose2,
    /// Where it ended.
    pub final_pose: Pose2,
    /// Whether it ended touching a wall or an object.
    pub final_in_contact: bool,
    /// Fraction of the arena's free grid cells (those whose centre no object covers) the
    /// footprint has covered, 0–1.
    pub coverage: f64,
    /// Side of a coverage cell, m.
    pub coverage_cell_m: f64,
    /// The world's noise seed.
    pub seed: u64,
    /// A hash of the trajectory: 16 hex digits of FNV-1a (64 bit) over the exact bits of the
    /// pose (x, y, heading) at the start and after every physics step. Two runs with the same
    /// hash drove the same path, bit for bit; one differing bit changes it.
    #[serde(default)]
    pub trajectory_hash: String,
    /// The least gap between the footprint and any wall or object over the run, m: 0 once it
    /// touched one.
    #[serde(default)]
    pub min_clearance_m: f64,
    /// Only with goals in the environment: whether the robot's centre entered a goal with no
    /// collision before it.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub success: Option<bool>,
    /// Only once a goal was reached: the index of the first one entered (in the
    /// environment's `goals`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub goal: Option<usize>,
    /// Only once a goal was reached: simulated seconds until then.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub time_to_goal_s: Option<f64>,
}

/// Default side of a coverage cell, m.
pub const DEFAULT_COVERAGE_CELL: f64 = 0.25;

/// Gathers distance, coverage and the path of a run; call [`Recorder::record`] after every
/// [`World::step`].
#[derive(Debug, Clone)]
pub struct Recorder {
    cell: f64,
    origin: (f64, f64),
    columns: usize,
    rows: usize,
    visited: Vec<bool>,
    /// Cells whose centre no object covers: those coverage counts.
    free: Vec<bool>,
    free_count: usize,
    visited_count: usize,
    min_clearance: f64,
    /// Where each collision began (the robot's centre).
    collision_points: Vec<(f64, f64)>,
    collisions_seen: u64,
    distance: f64,
    start: Pose2,
    last: Pose2,
    last_marked: Option<Pose2>,
    path: Vec<(f64, f64)>,
    hash: Fnv1a,
    goals: Vec<crate::environment::Goal>,
    /// The first goal entered: its index, the simulated time and the collisions by then.
    reached: Option<(usize, f64, u64)>,
}

/// FNV-1a, 64 bit: a hash with no dependency and no state beyond one word, enough to tell
/// two trajectories apart (it is not meant to resist a forger).
#[derive(Debug, Clone, Copy)]
struct Fnv1a(u64);

impl Fnv1a {
    const OFFSET: u64 = 0xcbf2_9ce4_8422_2325;
    const PRIME: u64 = 0x0000_0100_0000_01b3;

    fn pose(&mut self, pose: &Pose2) {
        for value in [pose.x, pose.y, pose.theta] {
            for byte in value.to_bits().to_le_bytes() {
                self.0 = (self.0 ^ u64::from(byte)).wrapping_mul(Self::PRIME);
            }
        }
    }
}

/// A new path point is kept once the robot has moved this far from the last one, m.
const PATH_SPACING: f64 = 0.02;

impl Recorder {
    /// A recorder with the default 0.25 m coverage grid, starting at the world's current pose.
    pub fn new(world: &World) -> Recorder {
        Recorder::with_cell_size(world, DEFAULT_COVERAGE_CELL)
    }

    /// A recorder with coverage cells `cell` metres on a side.
    pub fn with_cell_size(world: &World, cell: f64) -> Recorder {
        let cell = if cell.is_finite() && cell > 0.0 {
            cell
        } else {
            DEFAULT_COVERAGE_CELL
        };
        let (hx, hy) = world.environment().half_extents();
        let columns = ((2.0 * hx / cell).round() as usize).max(1);
        let rows = ((2.0 * hy / cell).round() as usize).max(1);
        let start = world.pose();
        let objects = world.solids().get(4..).unwrap_or_default();
        let free: Vec<bool> = (0..columns * rows)
            .map(|i| {
                let centre = (
                    -hx + ((i % columns) as f64 + 0.5) * cell,
                    -hy + ((i / columns) as f64 + 0.5) * cell,
                );
                !objects.iter().any(|o| o.contains(centre))
            })
            .collect();
        let mut recorder = Recorder {
            cell,
            origin: (-hx, -hy),
            columns,
            rows,
            visited: vec![false; columns * rows],
            free_count: free.iter().filter(|f| **f).count(),
            free,
            visited_count: 0,
            min_clearance: f64::INFINITY,
            collision_points: Vec::new(),
            collisions_seen: world.collisions(),
            distance: 0.0,
            start,
            last: start,
            last_marked: None,
            path: vec![(start.x, start.y)],
            hash: Fnv1a(Fnv1a::OFFSET),
            goals: world.environment().goals.clone(),
            reached: None,
        };
        recorder.check_goals(world);
        recorder.check_clearance(world);
        recorder.hash.pose(&start);
        recorder.mark(world);
        recorder
    }

    /// Takes in the world after a step.
    pub fn record(&mut self, world: &World) {
        let pose = world.pose();
        self.hash.pose(&pose);
        self.check_goals(world);
        self.check_clearance(world);
        if world.collisions() > self.collisions_seen {
            self.collisions_seen = world.collisions();
            self.collision_points.push((pose.x, pose.y));
        }
        self.distance += pose.distance_to(&self.last);
        self.last = pose;
        if let Some(&(x, y)) = self.path.last() {
            if (pose.x - x).hypot(pose.y - y) >= PATH_SPACING {
                self.path.push((pose.x, pose.y));
            }
        }
        let moved = self.last_marked.is_none_or(|m| {
            m.distance_to(&pose) > self.cell / 4.0 || (m.theta - pose.theta).abs() > 0.2
        });
        if moved {
            self.mark(world);
        }
    }

    /// Notes the first goal the robot's centre is in, if it is in one now.
    fn check_goals(&mut self, world: &World) {
        if self.reached.is_some() {
            return;
        }
        let pose = world.pose();
        if let Some(index) = self.goals.iter().position(|g| g.contains(pose.x, pose.y)) {
            self.reached = Some((index, world.time(), world.collisions()));
        }
    }

    /// Lowers the least clearance to the footprint's gap to the nearest solid now.
    fn check_clearance(&mut self, world: &World) {
        if self.min_clearance == 0.0 {
            return;
        }
        let pose = world.pose();
        let (length, width) = world.model().footprint();
        let (l, w) = (length / 2.0, width / 2.0);
        // No point of the footprint is farther than this from its centre: a solid whose
        // distance from the centre, less this, is no nearer than the least gap so far cannot
        // lower it, and most solids are skipped on most steps.
        let reach = l.hypot(w);
        let corners = [(l, w), (-l, w), (-l, -w), (l, -w)].map(|(f, s)| pose.transform(f, s));
        for solid in world.solids() {
            if solid.distance_to_point((pose.x, pose.y)) - reach >= self.min_clearance {
                continue;
            }
            self.min_clearance = self.min_clearance.min(solid.distance_to(&corners));
        }
        if world.in_contact() {
            self.min_clearance = 0.0;
        }
    }

    /// Marks the cells under the footprint, sampled at half a cell or finer.
    fn mark(&mut self, world: &World) {
        let pose = world.pose();
        self.last_marked = Some(pose);
        let (length, width) = world.model().footprint();
        let steps = |extent: f64| ((extent / (self.cell / 2.0)).ceil() as usize).max(1);
        let (nl, nw) = (steps(length), steps(width));
        let (s, c) = pose.theta.sin_cos();
        for i in 0..=nl {
            for j in 0..=nw {
                let forward = -length / 2.0 + length * i as f64 / nl as f64;
                let left = -width / 2.0 + width * j as f64 / nw as f64;
                let x = pose.x + c * forward - s * left;
                let y = pose.y + s * forward + c * left;
                let cx = ((x - self.origin.0) / self.cell).floor();
                let cy = ((y - self.origin.1) / self.cell).floor();
                if cx < 0.0 || cy < 0.0 || cx >= self.columns as f64 || cy >= self.rows as f64 {
                    continue;
                }
                let index = cy as usize * self.columns + cx as usize;
                if !self.visited[index] {
                    self.visited[index] = true;
                    self.visited_count += usize::from(self.free[index]);
                }
            }
        }
    }

    /// Path length so far, m.
    pub fn distance_m(&self) -> f64 {
        self.distance
    }

    /// Fraction of the arena's free cells covered so far.
    pub fn coverage(&self) -> f64 {
        self.visited_count as f64 / self.free_count.max(1) as f64
    }

    /// The arena's free cells: those whose centre no object covers.
    pub fn free_cells(&self) -> usize {
        self.free_count
    }

    /// The least gap between the footprint and a wall or object so far, m.
    pub fn min_clearance_m(&self) -> f64 {
        self.min_clearance
    }

    /// Where each collision so far began: the robot's centre then.
    pub fn collision_points(&self) -> &[(f64, f64)] {
        &self.collision_points
    }

    /// The path: world points at least 2 cm apart, from the start pose on.
    pub fn path(&self) -> &[(f64, f64)] {
        &self.path
    }

    /// The trajectory's hash so far, as [`Report::trajectory_hash`] gives it.
    pub fn trajectory_hash(&self) -> String {
        format!("{:016x}", self.hash.0)
    }

    /// Where the run started.
    pub fn start_pose(&self) -> Pose2 {
        self.start
    }

    /// The summary, given the wall-clock seconds the caller measured.
    pub fn report(&self, world: &World, wall_seconds: f64) -> Report {
        let sim_seconds = world.time();
        Report {
            sim_seconds,
            wall_seconds,
            real_time_factor: if wall_seconds > 0.0 {
                sim_seconds / wall_seconds
            } else {
                0.0
            },
            ticks: world.tick(),
            physics_hz: world.config().physics_hz,
            collisions: world.collisions(),
            distance_m: self.distance,
            start_pose: self.start,
            final_pose: world.pose(),
            final_in_contact: world.in_contact(),
            coverage: self.coverage(),
            coverage_cell_m: self.cell,
            seed: world.config().seed,
            trajectory_hash: self.trajectory_hash(),
            min_clearance_m: self.min_clearance,
            success: (!self.goals.is_empty()).then(|| {
                self.reached
                    .is_some_and(|(_, _, collisions)| collisions == 0)
            }),
            goal: self.reached.map(|(index, _, _)| index),
            time_to_goal_s: self.reached.map(|(_, time, _)| time),
        }
    }
}

#[cfg(test)]
mod tests;
