//! The transport task through a doorway (the paper's future work, "navigating around
//! obstacles"): a wall across the way with one gap, and a goal region beyond it. P sees the
//! gap; each follower still sees only itself. docs/task.md, "Through a doorway", has every
//! equation; in short, with `n` the wall's normal (pointing away from the start), `u` along
//! the wall, `W` where the wall crosses the x axis and `c` the gap's centre:
//!
//! ```text
//! c      = W + u (gap_offset + δ),  δ ~ U(-gap_jitter, gap_jitter) per episode
//! jambs  = c ± u gap_width / 2                          (left: +, right: -)
//! side   = (p - W) · n                                  (< 0: before the wall)
//! Φ(p)   = -(||p - c|| + ||c - g||)  before the wall,   -||p - g||  beyond it
//! r_goal^k = w_progress (Φ(p^k_t) - Φ(p^k_{t-1})) + b_goal [arrived] - b_wall [contact]
//!            - b_drop [dropped]
//! arrived = every robot beyond the wall and ||mean_k p^k - g|| <= goal_radius
//! contact = a robot's disc (robot_radius) or the object's edges within wall_thickness / 2
//!           of a wall segment
//! ```
//! `r_goal` replaces the paper's heading-and-speed term; `r_int` (the drop) and `r_ap` are
//! the paper's, and the reward prototypes combine the terms as in the open task. Arrival and
//! contact end the episode (terminal states, like the drop): a real robot that touches a wall
//! must stop, and an episode that goes on after a contact would teach the policy nothing a
//! deployed robot could use.

use serde::{Deserialize, Serialize};

use super::dynamics::RobotState;
use crate::error::{ConfigError, check};

/// The doorway's geometry and its reward terms (`[env.doorway]`); off by default.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct DoorwayConfig {
    /// Whether the task has the wall (`false`: the paper's open ground).
    pub enabled: bool,
    /// Where the wall's centre line crosses the x axis, ahead of the start (m).
    pub wall_distance: f64,
    /// The wall's tilt from the y axis (rad; 0: square across the robots' start heading).
    pub wall_angle: f64,
    /// The wall's thickness (m).
    pub wall_thickness: f64,
    /// The gap's width (m). The default 0.45 is narrower than the pair side by side (σ plus
    /// two robot radii, 0.71 m) and wider than one robot (0.21 m): the robots must turn their
    /// formation and pass one behind the other.
    pub gap_width: f64,
    /// The gap's centre along the wall from the x axis (m, `+`: to the left of the start).
    pub gap_offset: f64,
    /// Each episode moves the gap along the wall by a uniform draw within `±gap_jitter` (m).
    pub gap_jitter: f64,
    /// The goal region's centre `[x, y]` (m), beyond the wall.
    pub goal: [f64; 2],
    /// The goal region's radius (m): the object's centre must come this close.
    pub goal_radius: f64,
    /// A robot's footprint radius (m; the TurtleBot3 Burger's is 0.105).
    pub robot_radius: f64,
    /// `w_progress`: reward per metre of progress along the path through the gap.
    pub progress_weight: f64,
    /// `b_goal`: each robot's reward on the step the object arrives.
    pub goal_bonus: f64,
    /// `b_wall`: each robot's penalty on the step any robot or the object touches the wall.
    pub wall_penalty: f64,
    /// `b_drop`: each robot's penalty on the step the object drops. Progress pays each robot
    /// for its own way covered, so without it a follower (whose reward has no formation term)
    /// gains by rushing ahead and dropping the object: the greedy policies of the first runs
    /// did, within 50 steps. 0 gives the open task's rule (a drop costs only what follows).
    pub drop_penalty: f64,
    /// A curriculum: over the first this many training episodes the gap narrows linearly
    /// from `curriculum_gap_width` to `gap_width` (0, the default: no curriculum). Greedy
    /// evaluation always uses `gap_width`.
    pub curriculum_episodes: usize,
    /// The gap's width at the first training episode of the curriculum (m).
    pub curriculum_gap_width: f64,
}

impl Default for DoorwayConfig {
    fn default() -> Self {
        Self {
            enabled: false,
            wall_distance: 1.2,
            wall_angle: 0.0,
            wall_thickness: 0.05,
            gap_width: 0.45,
            gap_offset: 0.0,
            gap_jitter: 0.3,
            goal: [2.4, 0.0],
            goal_radius: 0.3,
            robot_radius: 0.105,
            progress_weight: 10.0,
            goal_bonus: 10.0,
            wall_penalty: 10.0,
            drop_penalty: 10.0,
            curriculum_episodes: 0,
            curriculum_gap_width: 1.2,
        }
    }
}

/// How far each wall segment reaches from its jamb (m): far beyond any episode's travel.
const WALL_REACH: f64 = 50.0;

impl DoorwayConfig {
    /// The gap's width at training episode `episode` (`None`: evaluation, `gap_width`).
    pub fn width_at(&self, episode: Option<usize>) -> f64 {
        match episode {
            Some(e) if e < self.curriculum_episodes => {
                let f = e as f64 / self.curriculum_episodes as f64;
                self.curriculum_gap_width + (self.gap_width - self.curriculum_gap_width) * f
            }
            _ => self.gap_width,
        }
    }

    /// Checks every field (only when `enabled`); the error names the field and its range.
    pub fn validate(
        &self,
        sigma: f64,
        followers: usize,
        position_jitter: f64,
    ) -> Result<(), ConfigError> {
        if !self.enabled {
            return Ok(());
        }
        if followers > 1 {
            return Err(ConfigError::Inconsistent {
                field: "doorway.enabled".into(),
                reason: format!(
                    "is true with followers = {followers}: the doorway is written for the \
                     paper's pair (a team's object is a rigid plate, wider than a narrow gap \
                     whichever way it turns); use followers = 1"
                ),
            });
        }
        let within = |e: ConfigError| e.within("doorway");
        check::within("wall_distance", self.wall_distance, 0.0, 1000.0).map_err(within)?;
        check::within("wall_angle", self.wall_angle, -1.2, 1.2).map_err(within)?;
        check::within("wall_thickness", self.wall_thickness, 0.0, 10.0).map_err(within)?;
        check::within("robot_radius", self.robot_radius, 0.0, 10.0).map_err(within)?;
        check::within("gap_jitter", self.gap_jitter, 0.0, 100.0).map_err(within)?;
        check::within("gap_offset", self.gap_offset, -100.0, 100.0).map_err(within)?;
        check::within("goal_radius", self.goal_radius, 0.0, 100.0).map_err(within)?;
        check::positive("goal_radius", self.goal_radius).map_err(within)?;
        check::within("progress_weight", self.progress_weight, 0.0, 1e6).map_err(within)?;
        check::within("goal_bonus", self.goal_bonus, 0.0, 1e6).map_err(within)?;
        check::within("wall_penalty", self.wall_penalty, 0.0, 1e6).map_err(within)?;
        check::within("drop_penalty", self.drop_penalty, 0.0, 1e6).map_err(within)?;
        check::count(
            "curriculum_episodes",
            self.curriculum_episodes,
            0,
            100_000_000,
        )
        .map_err(within)?;
        let one = 2.0 * self.robot_radius;
        if self.curriculum_episodes > 0 && !(one..=100.0).contains(&self.curriculum_gap_width) {
            return Err(ConfigError::Inconsistent {
                field: "doorway.curriculum_gap_width".into(),
                reason: format!(
                    "is {}: allowed is at least one robot's width (2 robot_radius = {one} m) \
                     up to 100 m",
                    self.curriculum_gap_width
                ),
            });
        }
        let one = 2.0 * self.robot_radius;
        check::within("gap_width", self.gap_width, one, 100.0).map_err(|e| {
            ConfigError::Inconsistent {
                field: "doorway.gap_width".into(),
                reason: format!(
                    "is {}: allowed is at least one robot's width (2 robot_radius = {one} m) \
                     up to 100 m ({e})",
                    self.gap_width
                ),
            }
        })?;
        for (k, v) in self.goal.iter().enumerate() {
            check::within(&format!("goal[{k}]"), *v, -1000.0, 1000.0).map_err(within)?;
        }
        let door = Door::new(self, 0.0);
        let beyond = door.side(self.goal[0], self.goal[1]);
        if beyond < self.goal_radius + self.wall_thickness / 2.0 {
            return Err(ConfigError::Inconsistent {
                field: "doorway.goal".into(),
                reason: format!(
                    "{:?} is {beyond:.3} m beyond the wall, inside or before it: the goal \
                     region (radius {}) must lie wholly beyond the wall",
                    self.goal, self.goal_radius
                ),
            });
        }
        // The start (P at (0, σ/2), I at (0, -σ/2), each coordinate jittered) must be clear
        // of the wall.
        let reach = sigma / 2.0
            + position_jitter * 2f64.sqrt()
            + self.robot_radius
            + self.wall_thickness / 2.0;
        if door.side(0.0, 0.0) > -reach {
            return Err(ConfigError::Inconsistent {
                field: "doorway.wall_distance".into(),
                reason: format!(
                    "is {} m: the robots start at the origin, so the wall must stand more \
                     than {reach:.3} m ahead of them",
                    self.wall_distance
                ),
            });
        }
        Ok(())
    }
}

/// One episode's doorway: the wall with its gap where this episode's draw put it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Door {
    /// `W`, where the wall's centre line crosses the x axis.
    origin: [f64; 2],
    /// `n`, the wall's unit normal, pointing away from the start.
    normal: [f64; 2],
    /// `u`, the unit vector along the wall (to the left of `n`).
    along: [f64; 2],
    /// `c`, the gap's centre.
    centre: [f64; 2],
    half_width: f64,
    half_thickness: f64,
    goal: [f64; 2],
    goal_radius: f64,
    robot_radius: f64,
}

fn dot(a: [f64; 2], b: [f64; 2]) -> f64 {
    a[0] * b[0] + a[1] * b[1]
}

fn sub(a: [f64; 2], b: [f64; 2]) -> [f64; 2] {
    [a[0] - b[0], a[1] - b[1]]
}

fn norm(a: [f64; 2]) -> f64 {
    a[0].hypot(a[1])
}

/// The distance from `p` to the segment `a`-`b`.
fn point_segment(p: [f64; 2], a: [f64; 2], b: [f64; 2]) -> f64 {
    let ab = sub(b, a);
    let len2 = dot(ab, ab);
    let t = if len2 > 0.0 {
        (dot(sub(p, a), ab) / len2).clamp(0.0, 1.0)
    } else {
        0.0
    };
    norm(sub(p, [a[0] + t * ab[0], a[1] + t * ab[1]]))
}

/// Whether the segments `a`-`b` and `c`-`d` cross (touching counts).
fn segments_cross(a: [f64; 2], b: [f64; 2], c: [f64; 2], d: [f64; 2]) -> bool {
    let cross = |o: [f64; 2], p: [f64; 2], q: [f64; 2]| {
        let (u, v) = (sub(p, o), sub(q, o));
        u[0] * v[1] - u[1] * v[0]
    };
    let (d1, d2) = (cross(c, d, a), cross(c, d, b));
    let (d3, d4) = (cross(a, b, c), cross(a, b, d));
    (d1 * d2 <= 0.0) && (d3 * d4 <= 0.0) && !(d1 == 0.0 && d2 == 0.0 && d3 == 0.0 && d4 == 0.0)
}

/// The distance between the segments `a`-`b` and `c`-`d` (0 where they cross).
fn segment_segment(a: [f64; 2], b: [f64; 2], c: [f64; 2], d: [f64; 2]) -> f64 {
    if segments_cross(a, b, c, d) {
        return 0.0;
    }
    point_segment(a, c, d)
        .min(point_segment(b, c, d))
        .min(point_segment(c, a, b))
        .min(point_segment(d, a, b))
}

impl Door {
    /// The doorway of `config` with the gap moved by `shift` along the wall.
    pub fn new(config: &DoorwayConfig, shift: f64) -> Self {
        Self::with_width(config, shift, config.gap_width)
    }

    /// [`Door::new`] with a gap of `width` (a curriculum's).
    pub fn with_width(config: &DoorwayConfig, shift: f64, width: f64) -> Self {
        let (s, c) = config.wall_angle.sin_cos();
        let normal = [c, s];
        let along = [-s, c];
        let origin = [config.wall_distance, 0.0];
        let offset = config.gap_offset + shift;
        Self {
            origin,
            normal,
            along,
            centre: [origin[0] + along[0] * offset, origin[1] + along[1] * offset],
            half_width: width / 2.0,
            half_thickness: config.wall_thickness / 2.0,
            goal: config.goal,
            goal_radius: config.goal_radius,
            robot_radius: config.robot_radius,
        }
    }

    /// The gap's centre `c`.
    pub fn centre(&self) -> [f64; 2] {
        self.centre
    }

    /// The goal region's centre `g` and radius.
    pub fn goal(&self) -> ([f64; 2], f64) {
        (self.goal, self.goal_radius)
    }

    /// The wall's unit normal `n` (pointing away from the start).
    pub fn normal(&self) -> [f64; 2] {
        self.normal
    }

    /// The two jambs, left (`c + u w/2`) then right (`c - u w/2`).
    pub fn jambs(&self) -> [[f64; 2]; 2] {
        let (c, u, h) = (self.centre, self.along, self.half_width);
        [
            [c[0] + u[0] * h, c[1] + u[1] * h],
            [c[0] - u[0] * h, c[1] - u[1] * h],
        ]
    }

    /// The wall's two segments, each from a jamb outward (their centre lines; the wall is
    /// `wall_thickness` thick about them).
    pub fn segments(&self) -> [[[f64; 2]; 2]; 2] {
        let [left, right] = self.jambs();
        let u = self.along;
        [
            [
                left,
                [left[0] + u[0] * WALL_REACH, left[1] + u[1] * WALL_REACH],
            ],
            [
                right,
                [right[0] - u[0] * WALL_REACH, right[1] - u[1] * WALL_REACH],
            ],
        ]
    }

    /// `(p - W) · n`: how far beyond the wall's centre line `(x, y)` is (negative before it).
    pub fn side(&self, x: f64, y: f64) -> f64 {
        dot(sub([x, y], self.origin), self.normal)
    }

    /// `Φ(p)`, minus the length of the way to the goal through the gap's centre (straight to
    /// the goal once beyond the wall).
    pub fn potential(&self, s: &RobotState) -> f64 {
        let p = [s.x, s.y];
        if self.side(s.x, s.y) < 0.0 {
            -(norm(sub(p, self.centre)) + norm(sub(self.centre, self.goal)))
        } else {
            -norm(sub(p, self.goal))
        }
    }

    /// Whether any robot's disc, or the object (the segments between the robots `pairs`
    /// name), touches the wall.
    pub fn contact(&self, robots: &[RobotState], pairs: &[(usize, usize, f64)]) -> bool {
        let segments = self.segments();
        let robot_reach = self.robot_radius + self.half_thickness;
        let at = |s: &RobotState| [s.x, s.y];
        for s in robots {
            for [a, b] in segments {
                if point_segment(at(s), a, b) < robot_reach {
                    return true;
                }
            }
        }
        for &(i, j, _) in pairs {
            for [a, b] in segments {
                if segment_segment(at(&robots[i]), at(&robots[j]), a, b) < self.half_thickness {
                    return true;
                }
            }
        }
        false
    }

    /// Whether the object has arrived: every robot beyond the wall and the robots' mean
    /// position within `goal_radius` of the goal.
    pub fn arrived(&self, robots: &[RobotState]) -> bool {
        let n = robots.len() as f64;
        let beyond = robots
            .iter()
            .all(|s| self.side(s.x, s.y) > self.half_thickness);
        let mean = [
            robots.iter().map(|s| s.x).sum::<f64>() / n,
            robots.iter().map(|s| s.y).sum::<f64>() / n,
        ];
        beyond && norm(sub(mean, self.goal)) <= self.goal_radius
    }

    /// What P observes of the doorway: the left and the right jamb in P's own frame (x
    /// ahead, y to its left), as a range sensor on P would measure them, `[x_l, y_l, x_r,
    /// y_r]`.
    pub fn observe(&self, p: &RobotState, out: &mut [f32]) {
        let (s, c) = p.theta.sin_cos();
        for (chunk, jamb) in out.chunks_exact_mut(2).zip(self.jambs()) {
            let (dx, dy) = (jamb[0] - p.x, jamb[1] - p.y);
            chunk[0] = (dx * c + dy * s) as f32;
            chunk[1] = (-dx * s + dy * c) as f32;
        }
    }
}

/// Values P observes of the doorway (two jambs, `x` and `y` each).
pub const OBSERVED: usize = 4;

#[cfg(test)]
mod tests {
    use super::*;

    fn on() -> DoorwayConfig {
        DoorwayConfig {
            enabled: true,
            ..DoorwayConfig::default()
        }
    }

    fn at(x: f64, y: f64) -> RobotState {
        RobotState {
            x,
            y,
            theta: 0.0,
            v: 0.0,
        }
    }

    #[test]
    fn the_default_door_is_valid_and_its_geometry_is_where_the_docs_put_it() {
        let c = on();
        c.validate(0.5, 1, 0.05).unwrap();
        let d = Door::new(&c, 0.1);
        assert_eq!(d.centre(), [1.2, 0.1]);
        let [l, r] = d.jambs();
        assert!((l[1] - 0.325).abs() < 1e-12 && (r[1] + 0.125).abs() < 1e-12);
        assert!((d.side(1.0, 5.0) + 0.2).abs() < 1e-12);
        // Φ before the wall: via the gap's centre; beyond it: straight.
        let before = d.potential(&at(0.0, 0.1));
        assert!(
            (before + (1.2 + 1.2f64.hypot(0.1))).abs() < 1e-12,
            "{before}"
        );
        assert!((d.potential(&at(2.4, 1.0)) + 1.0).abs() < 1e-12);
    }

    #[test]
    fn contact_is_a_robot_or_the_object_at_the_wall() {
        let c = on();
        let d = Door::new(&c, 0.0);
        let pair = [(0, 1, 0.5)];
        // Side by side in front of the gap, clear of the wall.
        assert!(!d.contact(&[at(0.5, 0.25), at(0.5, -0.25)], &pair));
        // Side by side at the wall: the robots' discs touch it (the gap is 0.45 m).
        assert!(d.contact(&[at(1.2, 0.25), at(1.2, -0.25)], &pair));
        // One behind the other through the gap's centre: clear.
        assert!(!d.contact(&[at(1.45, 0.0), at(0.95, 0.0)], &pair));
        // The robots clear of the wall on either side but the object across it.
        assert!(d.contact(&[at(1.45, 0.6), at(0.95, 0.6)], &pair));
        // A robot 0.2 m from the wall's face is clear; 0.1 m is not (radius 0.105 + 0.025).
        assert!(!d.contact(&[at(1.0, 1.0), at(0.5, 1.0)], &pair));
        assert!(d.contact(&[at(1.1, 1.0), at(0.6, 1.0)], &pair));
    }

    #[test]
    fn arrival_needs_every_robot_beyond_and_the_object_in_the_goal() {
        let d = Door::new(&on(), 0.0);
        assert!(d.arrived(&[at(2.5, 0.0), at(2.3, 0.1)]));
        // The object's centre 0.4 m from the goal's: not yet.
        assert!(!d.arrived(&[at(3.0, 0.0), at(2.6, 0.0)]));
        // A big goal region that reaches back to the wall: every robot must be beyond it.
        let wide = Door::new(
            &DoorwayConfig {
                goal_radius: 1.5,
                ..on()
            },
            0.0,
        );
        assert!(wide.arrived(&[at(2.0, 0.0), at(1.5, 0.0)]));
        assert!(!wide.arrived(&[at(1.5, 0.0), at(1.0, 0.0)]));
    }

    #[test]
    fn p_sees_the_jambs_in_its_own_frame() {
        let d = Door::new(&on(), 0.0);
        let p = RobotState {
            x: 1.2,
            y: -1.0,
            theta: std::f64::consts::FRAC_PI_2, // facing +y: ahead is +y, left is -x
            v: 0.0,
        };
        let mut o = [0.0f32; 4];
        d.observe(&p, &mut o);
        // Left jamb (1.2, 0.225): 1.225 ahead, 0 to the side; right (1.2, -0.225): 0.775.
        let want = [1.225, 0.0, 0.775, 0.0];
        for (a, b) in o.iter().zip(want) {
            assert!((a - b).abs() < 1e-6, "{o:?}");
        }
    }

    #[test]
    fn the_curriculum_narrows_the_gap_and_evaluation_sees_the_configured_one() {
        let c = DoorwayConfig {
            curriculum_episodes: 100,
            curriculum_gap_width: 1.25,
            ..on()
        };
        assert_eq!(c.width_at(Some(0)), 1.25);
        assert!((c.width_at(Some(50)) - 0.85).abs() < 1e-12);
        assert_eq!(c.width_at(Some(100)), 0.45);
        assert_eq!(c.width_at(None), 0.45);
        let [l, r] = Door::with_width(&c, 0.0, 1.25).jambs();
        assert!((l[1] - r[1] - 1.25).abs() < 1e-12);
    }

    #[test]
    fn bad_geometry_is_named() {
        let mut c = on();
        c.goal = [1.0, 0.0];
        let e = c.validate(0.5, 1, 0.05).unwrap_err().to_string();
        assert!(
            e.contains("doorway.goal") && e.contains("beyond the wall"),
            "{e}"
        );
        let mut c = on();
        c.gap_width = 0.1;
        let e = c.validate(0.5, 1, 0.05).unwrap_err().to_string();
        assert!(e.contains("doorway.gap_width") && e.contains("0.21"), "{e}");
        let mut c = on();
        c.wall_distance = 0.2;
        let e = c.validate(0.5, 1, 0.05).unwrap_err().to_string();
        assert!(e.contains("doorway.wall_distance"), "{e}");
    }
}
