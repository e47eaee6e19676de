//! The team's formation: one prosocial robot P and `k` introspective followers `I_1..I_k`
//! holding the object, each follower at its place, an offset from P. The paper's task is
//! `k = 1`, a pair `σ` apart; with more followers the object is a rigid plate gripped at
//! `k + 1` points, and every pair of grips keeps its distance (docs/task.md, "More than one
//! follower").
//!
//! ```text
//! e_ab   = | ||p_a - p_b|| - σ_ab |         σ_ab = ||o_a - o_b||, o_P = 0
//! e_j    = Σ_{a < j} e_aj                    follower j's error: its links to P and to I_1..I_{j-1}
//! r_int  = -(Σ_j e_j) / |pairs|              P's formation term over all followers: the mean
//!        = -mean_{a < b} e_ab                pair error (k(k+1)/2 pairs)
//! error  = max_{a < b} e_ab                  what the drop (termination) and success (1) test
//! ```
//! With `k = 1` these are the paper's `r_int = -| ||p^P - p^I|| - σ |` and its distance error.
//! The mean, not the sum: P's formation term keeps the pair task's scale whatever k, so a
//! larger team does not make ending the episode (dropping the object, after which no reward
//! is negative) more attractive to P than holding it.

use super::config::TransportConfig;
use super::dynamics::{RobotState, distance};

/// The most robots a team has: P and up to three followers (P's table then has 9^4 = 6561
/// outputs with the default nine actions).
pub const MAX_ROBOTS: usize = 4;

/// The most introspective followers.
pub const MAX_FOLLOWERS: usize = MAX_ROBOTS - 1;

/// The formation's places and the distances each pair of robots keeps.
#[derive(Debug, Clone, PartialEq)]
pub struct Formation {
    /// Each robot's offset `(x, y)` from P at the start (heading 0), P's own `(0, 0)` first.
    places: Vec<[f64; 2]>,
    /// `(a, b, σ_ab)` for every pair `a < b`, in the order `(0,1), (0,2), (1,2), (0,3), ...`
    /// (follower by follower, each with the robots before it).
    pairs: Vec<(usize, usize, f64)>,
}

impl Formation {
    /// The formation `config` asks for: its `formation` offsets, or the default shape for
    /// `followers` ([`default_offsets`]). Call on a validated config.
    pub fn of(config: &TransportConfig) -> Self {
        let offsets = if config.formation.is_empty() {
            default_offsets(config.followers, config.sigma)
        } else {
            config.formation.clone()
        };
        let mut places = vec![[0.0, 0.0]];
        places.extend(offsets);
        let mut pairs = Vec::new();
        for b in 1..places.len() {
            for a in 0..b {
                let [xa, ya] = places[a];
                let [xb, yb] = places[b];
                pairs.push((a, b, (xa - xb).hypot(ya - yb)));
            }
        }
        Self { places, pairs }
    }

    /// Robots in the team, `k + 1`.
    pub fn robots(&self) -> usize {
        self.places.len()
    }

    /// Each robot's offset from P at the start, P's `(0, 0)` first.
    pub fn places(&self) -> &[[f64; 2]] {
        &self.places
    }

    /// `(a, b, σ_ab)` for every pair of robots.
    pub fn pairs(&self) -> &[(usize, usize, f64)] {
        &self.pairs
    }

    /// `r_int = -mean_{a<b} | ||p_a - p_b|| - σ_ab |` (for `k = 1`, `-| ||p^P - p^I|| - σ |`).
    pub fn interaction(&self, robots: &[RobotState]) -> f64 {
        let mut sum = 0.0;
        for &(a, b, sigma) in &self.pairs {
            sum += pair_error(&robots[a], &robots[b], sigma);
        }
        -sum / self.pairs.len() as f64
    }

    /// The largest pair error, `max_{a<b} | ||p_a - p_b|| - σ_ab |`: the object drops when it
    /// exceeds `episode.break_distance` (for `k = 1`, `| ||p^P - p^I|| - σ |`).
    pub fn distance_error(&self, robots: &[RobotState]) -> f64 {
        let mut worst: f64 = 0.0;
        for &(a, b, sigma) in &self.pairs {
            worst = worst.max(pair_error(&robots[a], &robots[b], sigma));
        }
        worst
    }
}

/// `| ||p_a - p_b|| - σ_ab |`.
pub fn pair_error(a: &RobotState, b: &RobotState, sigma: f64) -> f64 {
    (distance(a, b) - sigma).abs()
}

/// The default places of `followers` followers, as offsets `(x, y)` from P (metres, P
/// heading along `+x` at the start): one follower `σ` to P's right, as in the paper; two
/// make an equilateral triangle of side `σ` with P, the second behind the pair's middle;
/// three make a square of side `σ`, the two further ones behind P and the first follower.
/// Every robot then has P's start heading, and the team drives forwards in formation.
pub fn default_offsets(followers: usize, sigma: f64) -> Vec<[f64; 2]> {
    let s = sigma;
    let all: [[f64; 2]; MAX_FOLLOWERS] = match followers {
        2 => [[0.0, -s], [-s * 3f64.sqrt() / 2.0, -s / 2.0], [0.0, 0.0]],
        3 => [[0.0, -s], [-s, 0.0], [-s, -s]],
        _ => [[0.0, -s], [0.0, 0.0], [0.0, 0.0]],
    };
    all[..followers.clamp(1, MAX_FOLLOWERS)].to_vec()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn at(x: f64, y: f64) -> RobotState {
        RobotState {
            x,
            y,
            theta: 0.0,
            v: 0.0,
        }
    }

    #[test]
    fn one_follower_is_the_papers_pair() {
        let f = Formation::of(&TransportConfig::default());
        assert_eq!(f.robots(), 2);
        assert_eq!(f.pairs(), &[(0, 1, 0.5)]);
        let (p, i) = (at(0.0, 0.3), at(0.0, -0.3));
        let paper = -(distance(&p, &i) - 0.5).abs();
        assert_eq!(f.interaction(&[p, i]).to_bits(), paper.to_bits());
        assert_eq!(f.distance_error(&[p, i]).to_bits(), (-paper).to_bits());
        // r_int is minus the distance error: 0.6 apart is 0.1 off; 0.5 apart is in place.
        assert!((f.interaction(&[p, i]) + 0.1).abs() < 1e-12);
        let i = at(0.3, -0.1); // distance 0.5
        assert!(f.interaction(&[p, i]).abs() < 1e-12);
    }

    #[test]
    fn default_shapes_are_a_triangle_and_a_square() {
        let config = |k| TransportConfig {
            followers: k,
            ..TransportConfig::default()
        };
        let tri = Formation::of(&config(2));
        assert_eq!(tri.pairs().len(), 3);
        for &(_, _, s) in tri.pairs() {
            assert!((s - 0.5).abs() < 1e-12, "triangle side {s}");
        }
        let square = Formation::of(&config(3));
        let mut sides: Vec<f64> = square.pairs().iter().map(|p| p.2).collect();
        sides.sort_by(f64::total_cmp);
        let diagonal = 0.5 * 2f64.sqrt();
        for (s, want) in sides.iter().zip([0.5, 0.5, 0.5, 0.5, diagonal, diagonal]) {
            assert!((s - want).abs() < 1e-12, "{sides:?}");
        }
    }

    #[test]
    fn errors_average_for_the_reward_and_take_the_worst_for_the_drop() {
        // A triangle: P and I_1 0.1 too far apart, I_2 in place relative to both is impossible
        // to arrange exactly, so place it and compute each pair error by hand.
        let f = Formation::of(&TransportConfig {
            followers: 2,
            ..TransportConfig::default()
        });
        let robots = [at(0.0, 0.25), at(0.0, -0.35), at(-0.5, 0.0)];
        let e01 = (0.6f64 - 0.5).abs();
        let e02 = ((0.5f64).hypot(0.25) - 0.5).abs();
        let e12 = ((0.5f64).hypot(0.35) - 0.5).abs();
        assert!((f.interaction(&robots) + (e01 + e02 + e12) / 3.0).abs() < 1e-12);
        assert!((f.distance_error(&robots) - e01.max(e02).max(e12)).abs() < 1e-12);
    }
}
