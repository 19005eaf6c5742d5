//! The arena as planar solids with heights: what the physics world, the camera and the
//! trajectory picture all draw from.

use crate::color::Color;
use crate::environment::{file_to_world, file_yaw_to_heading, Environment, ObjectKind};

/// A solid's outline on the floor plane (world coordinates).
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) enum Outline {
    /// A rectangle centred on `center`, `half` extents along its own axes, turned by `yaw`
    /// (whose sine and cosine are kept: ray casts need them millions of times).
    Rect {
        center: (f64, f64),
        half: (f64, f64),
        yaw: f64,
        sin_cos: (f64, f64),
    },
    /// A circle.
    Circle { center: (f64, f64), radius: f64 },
}

impl Outline {
    pub(crate) fn rect(center: (f64, f64), half: (f64, f64), yaw: f64) -> Outline {
        Outline::Rect {
            center,
            half,
            yaw,
            sin_cos: yaw.sin_cos(),
        }
    }
}

/// An upright prism: an outline extruded from `bottom` to `top` metres above the floor.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct Solid {
    pub(crate) outline: Outline,
    pub(crate) bottom: f64,
    pub(crate) top: f64,
    pub(crate) color: Color,
}

/// Where a ray enters and leaves a solid.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct RayHit {
    /// Ray parameter at entry (distance when the direction is a unit vector).
    pub(crate) enter: f64,
    /// Ray parameter at exit.
    pub(crate) exit: f64,
    /// Outward unit normal of the face entered.
    pub(crate) normal: (f64, f64),
}

impl Solid {
    /// Where the ray `origin + t·dir` (t ≥ 0) crosses this solid's outline, if it enters it
    /// ahead of the origin. A ray starting inside reports no hit.
    pub(crate) fn intersect(&self, origin: (f64, f64), dir: (f64, f64)) -> Option<RayHit> {
        self.span(origin, dir).filter(|hit| hit.enter >= 0.0)
    }

    /// Distance along the unit ray to this solid: where it enters, or 0 when the origin is
    /// inside (a sensor pressed into a wall reads 0, not "nothing").
    pub(crate) fn distance(&self, origin: (f64, f64), dir: (f64, f64)) -> Option<f64> {
        self.span(origin, dir).map(|hit| hit.enter.max(0.0))
    }

    /// The stretch of the line `origin + t·dir` inside the outline, if any of it lies at
    /// t ≥ 0 (`enter` is negative when the origin is inside).
    fn span(&self, origin: (f64, f64), dir: (f64, f64)) -> Option<RayHit> {
        match self.outline {
            Outline::Rect {
                center,
                half,
                yaw,
                sin_cos: (s, c),
            } => {
                let (ox, oy) = (origin.0 - center.0, origin.1 - center.1);
                // Into the rectangle's own axes (walls are not turned: skip the rotation).
                let turned = yaw != 0.0;
                let (lo, ld) = if turned {
                    (
                        (c * ox + s * oy, -s * ox + c * oy),
                        (c * dir.0 + s * dir.1, -s * dir.0 + c * dir.1),
                    )
                } else {
                    ((ox, oy), dir)
                };
                let mut enter = f64::NEG_INFINITY;
                let mut exit = f64::INFINITY;
                let mut normal_local = (0.0, 0.0);
                for axis in 0..2 {
                    let (o, d, h) = if axis == 0 {
                        (lo.0, ld.0, half.0)
                    } else {
                        (lo.1, ld.1, half.1)
                    };
                    if d.abs() < 1e-12 {
                        if o.abs() > h {
                            return None;
                        }
                        continue;
                    }
                    let inv = 1.0 / d;
                    let (t0, t1) = ((-h - o) * inv, (h - o) * inv);
                    let (near, far, sign) = if t0 < t1 {
                        (t0, t1, -1.0)
                    } else {
                        (t1, t0, 1.0)
                    };
                    if near > enter {
                        enter = near;
                        normal_local = if axis == 0 { (sign, 0.0) } else { (0.0, sign) };
                    }
                    exit = exit.min(far);
                    if enter > exit || exit < 0.0 {
                        return None;
                    }
                }
                let normal = if turned {
                    (
                        c * normal_local.0 - s * normal_local.1,
                        s * normal_local.0 + c * normal_local.1,
                    )
                } else {
                    normal_local
                };
                Some(RayHit {
                    enter,
                    exit,
                    normal,
                })
            }
            Outline::Circle { center, radius } => {
                let (ox, oy) = (origin.0 - center.0, origin.1 - center.1);
                let a = dir.0 * dir.0 + dir.1 * dir.1;
                let b = ox * dir.0 + oy * dir.1;
                let c = ox * ox + oy * oy - radius * radius;
                let disc = b * b - a * c;
                if disc < 0.0 || a == 0.0 {
                    return None;
                }
                let root = disc.sqrt();
                let enter = (-b - root) / a;
                let exit = (-b + root) / a;
                if exit < 0.0 {
                    return None;
                }
                let hx = ox + enter * dir.0;
                let hy = oy + enter * dir.1;
                let len = (hx * hx + hy * hy).sqrt().max(1e-12);
                Some(RayHit {
                    enter,
                    exit,
                    normal: (hx / len, hy / len),
                })
            }
        }
    }

    /// Whether the world point is inside the outline.
    pub(crate) fn contains(&self, p: (f64, f64)) -> bool {
        match self.outline {
            Outline::Rect {
                center,
                half,
                sin_cos: (s, c),
                ..
            } => {
                let (u, v) = rect_local(center, (s, c), p);
                u.abs() <= half.0 && v.abs() <= half.1
            }
            Outline::Circle { center, radius } => {
                let (dx, dy) = (p.0 - center.0, p.1 - center.1);
                dx * dx + dy * dy <= radius * radius
            }
        }
    }

    /// The gap between this solid and the convex polygon `corners` (in order around it), m:
    /// 0 when they touch or overlap.
    pub(crate) fn distance_to(&self, corners: &[(f64, f64)]) -> f64 {
        match self.outline {
            Outline::Rect {
                center,
                half,
                sin_cos: (s, c),
                ..
            } => {
                let (hx, hy) = half;
                let mine = [(hx, hy), (-hx, hy), (-hx, -hy), (hx, -hy)]
                    .map(|(x, y)| (center.0 + c * x - s * y, center.1 + s * x + c * y));
                polygon_gap(&mine, corners)
            }
            Outline::Circle { center, radius } => {
                if polygon_contains(corners, center) {
                    return 0.0;
                }
                let nearest = edges(corners)
                    .map(|(a, b)| point_segment(center, a, b))
                    .fold(f64::INFINITY, f64::min);
                (nearest - radius).max(0.0)
            }
        }
    }

    /// The distance from the point `p` to this solid's outline, m: 0 inside. Cheap, for a
    /// lower bound before [`Solid::distance_to`].
    pub(crate) fn distance_to_point(&self, p: (f64, f64)) -> f64 {
        match self.outline {
            Outline::Rect {
                center,
                half,
                sin_cos: (s, c),
                ..
            } => {
                let (u, v) = rect_local(center, (s, c), p);
                let (ou, ov) = ((u.abs() - half.0).max(0.0), (v.abs() - half.1).max(0.0));
                ou.hypot(ov)
            }
            Outline::Circle { center, radius } => {
                ((p.0 - center.0).hypot(p.1 - center.1) - radius).max(0.0)
            }
        }
    }
}

/// The world point `p` in the own axes of a rectangle centred on `center` and turned by the
/// angle whose sine and cosine are `(s, c)`.
fn rect_local(center: (f64, f64), (s, c): (f64, f64), p: (f64, f64)) -> (f64, f64) {
    let (dx, dy) = (p.0 - center.0, p.1 - center.1);
    (c * dx + s * dy, -s * dx + c * dy)
}

fn edges(polygon: &[(f64, f64)]) -> impl Iterator<Item = ((f64, f64), (f64, f64))> + '_ {
    (0..polygon.len()).map(|i| (polygon[i], polygon[(i + 1) % polygon.len()]))
}

fn point_segment(p: (f64, f64), a: (f64, f64), b: (f64, f64)) -> f64 {
    let (dx, dy) = (b.0 - a.0, b.1 - a.1);
    let len2 = dx * dx + dy * dy;
    let t = if len2 > 0.0 {
        (((p.0 - a.0) * dx + (p.1 - a.1) * dy) / len2).clamp(0.0, 1.0)
    } else {
        0.0
    };
    (p.0 - a.0 - t * dx).hypot(p.1 - a.1 - t * dy)
}

/// Whether `p` is inside the convex polygon (either winding).
fn polygon_contains(polygon: &[(f64, f64)], p: (f64, f64)) -> bool {
    let mut sign = 0.0;
    for (a, b) in edges(polygon) {
        let cross = (b.0 - a.0) * (p.1 - a.1) - (b.1 - a.1) * (p.0 - a.0);
        if cross != 0.0 {
            if sign != 0.0 && cross.signum() != sign {
                return false;
            }
            sign = cross.signum();
        }
    }
    true
}

/// The gap between two convex polygons: 0 if some edge's normal does not separate them
/// (separating axes), else the nearest vertex-to-edge distance either way.
fn polygon_gap(a: &[(f64, f64)], b: &[(f64, f64)]) -> f64 {
    let separated = edges(a).chain(edges(b)).any(|(p, q)| {
        let axis = (q.1 - p.1, p.0 - q.0);
        let project = |poly: &[(f64, f64)]| {
            poly.iter()
                .map(|v| v.0 * axis.0 + v.1 * axis.1)
                .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), x| {
                    (lo.min(x), hi.max(x))
                })
        };
        let ((a0, a1), (b0, b1)) = (project(a), project(b));
        a1 < b0 || b1 < a0
    });
    if !separated {
        return 0.0;
    }
    let one_way = |from: &[(f64, f64)], to: &[(f64, f64)]| {
        from.iter()
            .flat_map(|&v| edges(to).map(move |(p, q)| point_segment(v, p, q)))
            .fold(f64::INFINITY, f64::min)
    };
    one_way(a, b).min(one_way(b, a))
}

/// The solids of an environment: four walls first, then the objects in file order.
pub(crate) fn solids(env: &Environment) -> Vec<Solid> {
    let (hx, hy) = env.half_extents();
    let t = env.dimensions.wall_thickness;
    let h = env.dimensions.arena_height;
    let wall = |center: (f64, f64), half: (f64, f64)| Solid {
        outline: Outline::rect(center, half, 0.0),
        bottom: 0.0,
        top: h,
        color: env.appearance.wall_color,
    };
    let mut out = vec![
        wall((hx + t / 2.0, 0.0), (t / 2.0, hy + t)),
        wall((-hx - t / 2.0, 0.0), (t / 2.0, hy + t)),
        wall((0.0, hy + t / 2.0), (hx + t, t / 2.0)),
        wall((0.0, -hy - t / 2.0), (hx + t, t / 2.0)),
    ];
    for object in &env.objects {
        let center = file_to_world(object.position);
        let [sx, sy, sz] = object.scale;
        let bottom = (object.position[1] - sy / 2.0).max(0.0);
        let top = object.position[1] + sy / 2.0;
        let outline = match object.kind {
            ObjectKind::Box => Outline::rect(
                center,
                (sx / 2.0, sz / 2.0),
                file_yaw_to_heading(object.rotation),
            ),
            ObjectKind::Cylinder => Outline::Circle {
                center,
                radius: sx.max(sz) / 2.0,
            },
        };
        out.push(Solid {
            outline,
            bottom,
            top,
            color: object.properties.color,
        });
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn solid(outline: Outline) -> Solid {
        Solid {
            outline,
            bottom: 0.0,
            top: 1.0,
            color: Color::rgb(0, 0, 0),
        }
    }

    #[test]
    fn ray_enters_a_turned_box_through_the_facing_side() {
        let b = solid(Outline::rect(
            (3.0, 0.0),
            (0.5, 1.0),
            std::f64::consts::FRAC_PI_2,
        ));
        // Turned a quarter, its long side lies along x: the near face is at x = 2.
        let hit = b.intersect((0.0, 0.0), (1.0, 0.0)).unwrap();
        assert!((hit.enter - 2.0).abs() < 1e-9, "{hit:?}");
        assert!((hit.exit - 4.0).abs() < 1e-9);
        assert!((hit.normal.0 + 1.0).abs() < 1e-9 && hit.normal.1.abs() < 1e-9);
        assert!(b.intersect((0.0, 0.0), (-1.0, 0.0)).is_none());
        assert!(b.contains((3.9, 0.4)) && !b.contains((3.0, 0.6)));
    }

    #[test]
    fn the_gap_to_a_footprint_is_the_nearest_distance_and_0_on_overlap() {
        let square = |x: f64, y: f64| {
            [
                (x + 0.5, y + 0.5),
                (x - 0.5, y + 0.5),
                (x - 0.5, y - 0.5),
                (x + 0.5, y - 0.5),
            ]
        };
        let b = solid(Outline::rect((0.0, 0.0), (1.0, 1.0), 0.0));
        assert!((b.distance_to(&square(3.0, 0.0)) - 1.5).abs() < 1e-9);
        // Corner to corner, diagonally.
        assert!((b.distance_to(&square(2.5, 2.5)) - 2f64.sqrt()).abs() < 1e-9);
        assert_eq!(b.distance_to(&square(1.2, 0.0)), 0.0);
        assert_eq!(b.distance_to(&square(0.0, 0.0)), 0.0, "inside");
        // Turned an eighth, its corner reaches sqrt(2) along x.
        let turned = solid(Outline::rect(
            (0.0, 0.0),
            (1.0, 1.0),
            std::f64::consts::FRAC_PI_4,
        ));
        assert!((turned.distance_to(&square(3.0, 0.0)) - (2.5 - 2f64.sqrt())).abs() < 1e-9);
        let c = solid(Outline::Circle {
            center: (0.0, 0.0),
            radius: 1.0,
        });
        assert!((c.distance_to(&square(0.0, 3.0)) - 1.5).abs() < 1e-9);
        assert_eq!(c.distance_to(&square(0.0, 1.2)), 0.0);
        assert_eq!(c.distance_to(&square(0.0, 0.0)), 0.0, "around the centre");
        assert!((b.distance_to_point((3.0, 2.0)) - 5f64.sqrt()).abs() < 1e-9);
        assert_eq!(b.distance_to_point((0.5, -0.5)), 0.0);
        assert!((turned.distance_to_point((3.0, 0.0)) - (3.0 - 2f64.sqrt())).abs() < 1e-9);
        assert!((c.distance_to_point((0.0, -3.0)) - 2.0).abs() < 1e-9);
    }

    #[test]
    fn ray_meets_a_circle_at_its_near_edge() {
        let c = solid(Outline::Circle {
            center: (0.0, 5.0),
            radius: 1.0,
        });
        let hit = c.intersect((0.0, 0.0), (0.0, 2.0)).unwrap();
        assert!(
            (hit.enter - 2.0).abs() < 1e-9,
            "parameter scales with |dir|"
        );
        assert!((hit.normal.1 + 1.0).abs() < 1e-9);
        assert!(c.intersect((2.0, 0.0), (0.0, 1.0)).is_none());
    }
}
