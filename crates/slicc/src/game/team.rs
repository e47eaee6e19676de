//! The stage game with one leader and `k` followers (issue "one leader, several followers";
//! docs/learning.md, "More than one follower"). P's network outputs a payoff for every joint
//! action `(u^P, u^1, .., u^k)`, at the flat index
//!
//! ```text
//! index(u^P, u^1, .., u^k) = ((u^P n_1 + u^1) n_2 + u^2) .. n_k + u^k
//! ```
//! (P most significant; for one follower the paper's `n_I u^P + u^I`). The followers' part of
//! the index, `c(u^1, .., u^k)`, is one column of an `n_P x (n_1 .. n_k)` matrix, so the
//! k-follower game is the bimatrix game of [`super::stackelberg`] on that matrix:
//!
//! ```text
//! b_j       = argmax_u Q^I_j(o^I_j, u)                                  eq. 7, per follower
//! a_e       = argmax_{u^P, u^1..u^k} Q^P(o^P, u^P, u^1, .., u^k)         eq. 5
//! a^P       = argmin_{u^P} | Q^P(o^P, u^P, b_1, .., b_k) - Q^P(o^P, a_e) |   eq. 6
//! ```
//! Each follower decides from its own observation only, so the best responses are
//! independent of one another and of P.

use super::payoff::{GameError, PayoffMatrix};
use super::stackelberg::{StackelbergDecision, best_response, leader_decision};

/// The index of the joint action `actions` in the mixed radix `counts` (first entry most
/// significant): `((a_0 n_1 + a_1) n_2 + a_2) ..`.
pub fn joint_index(actions: &[usize], counts: &[usize]) -> usize {
    let mut index = 0;
    for (&a, &n) in actions.iter().zip(counts) {
        index = index * n + a;
    }
    index
}

/// The inverse of [`joint_index`]: the actions of `index`, written into `out`.
pub fn split_index(mut index: usize, counts: &[usize], out: &mut [usize]) {
    for (a, &n) in out.iter_mut().zip(counts).rev() {
        *a = index % n;
        index /= n;
    }
}

/// The whole k-follower stage game: each follower's best response to its own payoffs
/// (written into `responses`), and P's decision on the `n_P x Π n_j` matrix `q_p`, in which
/// the followers' joint action is one column (`best_response` is the column of the
/// followers' best responses, `expected.1` the column of eq. 5's followers; split them with
/// [`split_index`]).
pub fn solve(
    q_p: &PayoffMatrix,
    q_followers: &[&[f32]],
    responses: &mut [usize],
) -> Result<StackelbergDecision, GameError> {
    let mut counts_product = 1;
    for (b, q) in responses.iter_mut().zip(q_followers) {
        *b = best_response(q)?; // eq. 7, follower by follower
        counts_product *= q.len();
    }
    if counts_product != q_p.cols() {
        return Err(GameError::Shape {
            which: "Q^P",
            len: q_p.values().len(),
            expected: q_p.rows() * counts_product,
        });
    }
    let mut column = 0;
    for (&b, q) in responses.iter().zip(q_followers) {
        column = column * q.len() + b;
    }
    leader_decision(q_p, column) // eqs. 5-6 against the followers' column
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn joint_index_is_the_papers_layout_for_one_follower() {
        assert_eq!(joint_index(&[4, 7], &[9, 9]), 9 * 4 + 7);
        assert_eq!(joint_index(&[2, 3, 1], &[9, 9, 9]), (2 * 9 + 3) * 9 + 1);
        let mut out = [0; 3];
        split_index((2 * 9 + 3) * 9 + 1, &[9, 9, 9], &mut out);
        assert_eq!(out, [2, 3, 1]);
        for index in 0..4 * 3 * 2 {
            split_index(index, &[4, 3, 2], &mut out);
            assert_eq!(joint_index(&out, &[4, 3, 2]), index);
        }
    }

    #[test]
    fn two_followers_by_hand() {
        // P has 2 actions, each follower 2: Q^P is 2 x 4, columns (u^1, u^2) = 00, 01, 10, 11.
        // P's favourite is (1, 0, 0) = 9. Follower 1 prefers 1, follower 2 prefers 0: column 2.
        // Against column 2, P's payoffs are [3, 6]: closest to 9 is P's action 1.
        #[rustfmt::skip]
        let q_p = [
            1.0, 2.0, 3.0, 0.0,
            9.0, 5.0, 6.0, 4.0,
        ];
        let m = PayoffMatrix::new(&q_p, 2, 4).unwrap();
        let mut b = [0; 2];
        let d = solve(&m, &[&[0.1, 0.8], &[0.5, 0.2]], &mut b).unwrap();
        assert_eq!(b, [1, 0]);
        assert_eq!(d.best_response, 2);
        assert_eq!(d.expected, (1, 0));
        assert_eq!(d.leader, 1);
        assert_eq!(d.gap, 3.0);
    }

    #[test]
    fn one_follower_is_the_bimatrix_game() {
        let mut state = 7u32;
        let mut next = || {
            state = state.wrapping_mul(1664525).wrapping_add(1013904223);
            (state >> 8) as f32 / (1u32 << 24) as f32
        };
        for _ in 0..100 {
            let q_p: Vec<f32> = (0..81).map(|_| next()).collect();
            let q_i: Vec<f32> = (0..9).map(|_| next()).collect();
            let m = PayoffMatrix::new(&q_p, 9, 9).unwrap();
            let mut b = [0];
            let team = solve(&m, &[&q_i], &mut b).unwrap();
            assert_eq!(team, super::super::stackelberg::solve(&m, &q_i).unwrap());
            assert_eq!(b[0], team.best_response);
        }
    }

    #[test]
    fn a_shape_mismatch_and_nan_are_errors() {
        let q_p = [0.0; 8];
        let m = PayoffMatrix::new(&q_p, 2, 4).unwrap();
        let mut b = [0; 2];
        assert!(matches!(
            solve(&m, &[&[0.0, 1.0], &[0.0, 1.0, 2.0]], &mut b),
            Err(GameError::Shape { .. })
        ));
        assert!(matches!(
            solve(&m, &[&[0.0, f32::NAN], &[0.0, 1.0]], &mut b),
            Err(GameError::NotANumber { which: "Q^I", .. })
        ));
    }
}
