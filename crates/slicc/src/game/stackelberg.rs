//! The Stackelberg stage game of paper section IV-C, as pure functions.
//!
//! 1. P's expected pair, eq. 5: `(a^P_e, a^I_e) = argmax_{u^P, u^I} Q^P(o^P, u^P, u^I)`.
//! 2. P's actual action, eq. 6:
//!    `a^P = argmin_{u^P} | Q^P(o^P, u^P, argmax_{u^I} Q^I(o^I, u^I)) - Q^P(o^P, a^P_e, a^I_e) |`.
//! 3. I's actual action, eq. 7: `a^I = argmax_{u^I} Q^I(o^I, u^I)` (I's best response).
//!
//! Ties go to the lowest index (see [`super::payoff`]); NaN is an error.
//!
//! Note: the target `Q^P(a^P_e, a^I_e)` is the maximum of the whole matrix, so eq. 6 always
//! selects P's best reply to `b` within column `b` (the entry nearest the maximum from below).
//! It is kept in the paper's argmin form so the code reads as the equation does.

use super::payoff::{GameError, PayoffMatrix, argmax};

/// Everything the stage game decides at one step, for acting and for inspection.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StackelbergDecision {
    /// `(a^P_e, a^I_e)`, eq. 5.
    pub expected: (usize, usize),
    /// `b = argmax Q^I`, eq. 7: I's best response and its actual action.
    pub best_response: usize,
    /// `a^P`, eq. 6.
    pub leader: usize,
    /// The minimised gap of eq. 6, `|Q^P(a^P, b) - Q^P(a^P_e, a^I_e)|`.
    pub gap: f32,
}

impl StackelbergDecision {
    /// The joint action actually played, `(a^P, a^I)`.
    pub fn joint(&self) -> (usize, usize) {
        (self.leader, self.best_response)
    }
}

/// Eq. 5: the joint action that maximises P's payoff.
pub fn expected_pair(q_p: &PayoffMatrix) -> Result<(usize, usize), GameError> {
    let flat = argmax(q_p.values(), "Q^P")?;
    Ok((flat / q_p.cols(), flat % q_p.cols()))
}

/// Eq. 7 (and the inner argmax of eq. 6): I's best response to its own payoffs.
pub fn best_response(q_i: &[f32]) -> Result<usize, GameError> {
    argmax(q_i, "Q^I")
}

/// Eq. 6: P's action whose payoff against I's best response `b` is closest to `target`
/// (P's expected value `Q^P(a^P_e, a^I_e)`), with the gap attained.
pub fn leader_action(
    q_p: &PayoffMatrix,
    best_response: usize,
    target: f32,
) -> Result<(usize, f32), GameError> {
    let mut best = 0;
    let mut best_gap = f32::INFINITY;
    for u in 0..q_p.rows() {
        let value = q_p.get(u, best_response);
        if value.is_nan() {
            return Err(GameError::NotANumber {
                which: "Q^P",
                index: q_p.cols() * u + best_response,
            });
        }
        let gap = (value - target).abs();
        // Strict `<`: the lowest index wins ties. `u == 0` admits an infinite gap.
        if gap < best_gap || u == 0 {
            best = u;
            best_gap = gap;
        }
    }
    Ok((best, best_gap))
}

/// The whole stage game, eqs. 5-7.
pub fn solve(q_p: &PayoffMatrix, q_i: &[f32]) -> Result<StackelbergDecision, GameError> {
    if q_i.len() != q_p.cols() {
        return Err(GameError::Shape {
            which: "Q^I",
            len: q_i.len(),
            expected: q_p.cols(),
        });
    }
    let b = best_response(q_i)?; // eq. 7
    leader_decision(q_p, b)
}

/// Eqs. 5 and 6 against the follower's best response `b` (a column of `q_p`; with several
/// followers, their joint action's column: `game::team`).
pub fn leader_decision(q_p: &PayoffMatrix, b: usize) -> Result<StackelbergDecision, GameError> {
    let expected = expected_pair(q_p)?; // eq. 5
    let target = q_p.get(expected.0, expected.1);
    let (leader, gap) = leader_action(q_p, b, target)?; // eq. 6
    Ok(StackelbergDecision {
        expected,
        best_response: b,
        leader,
        gap,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn follower_deviates_from_the_expected_pair() {
        // P (rows) x I (cols), 3x3. P's favourite is (2, 0) = 9. I prefers column 1.
        // Against column 1, P's payoffs are [4, 8.5, 1]: closest to 9 is row 1.
        #[rustfmt::skip]
        let q_p = [
            1.0, 4.0, 0.0,
            2.0, 8.5, 3.0,
            9.0, 1.0, 5.0,
        ];
        let q_i = [0.2, 0.7, 0.1];
        let m = PayoffMatrix::new(&q_p, 3, 3).unwrap();
        let d = solve(&m, &q_i).unwrap();
        assert_eq!(d.expected, (2, 0));
        assert_eq!(d.best_response, 1);
        assert_ne!(d.best_response, d.expected.1);
        assert_eq!(d.leader, 1);
        assert!((d.gap - 0.5).abs() < 1e-6);
        assert_eq!(d.joint(), (1, 1));
    }

    #[test]
    fn eq6_picks_the_leaders_best_reply_to_the_follower() {
        // The target Q^P(a^P_e, a^I_e) is the maximum of the whole matrix, so every entry lies
        // at or below it and eq. 6's closest entry in column b is the column's maximum.
        // Check that on pseudo-random 9x9 games against an exhaustive search.
        let mut state = 12345u32;
        let mut next = || {
            state = state.wrapping_mul(1664525).wrapping_add(1013904223);
            (state >> 8) as f32 / (1u32 << 24) as f32 - 0.5
        };
        for _ in 0..200 {
            let q_p: Vec<f32> = (0..81).map(|_| next()).collect();
            let q_i: Vec<f32> = (0..9).map(|_| next()).collect();
            let m = PayoffMatrix::new(&q_p, 9, 9).unwrap();
            let d = solve(&m, &q_i).unwrap();
            let column: Vec<f32> = (0..9).map(|u| m.get(u, d.best_response)).collect();
            assert_eq!(d.leader, argmax(&column, "col").unwrap());
            let max = q_p.iter().cloned().fold(f32::MIN, f32::max);
            assert_eq!(m.get(d.expected.0, d.expected.1), max);
            assert_eq!(d.gap, max - column[d.leader]);
        }
    }

    #[test]
    fn ties_go_to_the_lowest_index() {
        // Two maxima of Q^P at (0, 1) and (1, 0): expected pair (0, 1).
        // Q^I ties between 0 and 2: b = 0. Column 0 of Q^P is [3, 3]: both gaps 0: leader 0.
        let q_p = [3.0, 3.0, 3.0, 1.0];
        let m = PayoffMatrix::new(&q_p, 2, 2).unwrap();
        let d = solve(&m, &[2.0, 1.0]).unwrap();
        assert_eq!(d.expected, (0, 0));
        let q_p = [1.0, 7.0, 7.0, 1.0];
        let m = PayoffMatrix::new(&q_p, 2, 2).unwrap();
        assert_eq!(expected_pair(&m).unwrap(), (0, 1));
        let d = solve(&m, &[0.5, 0.5]).unwrap();
        assert_eq!(d.best_response, 0);
        assert_eq!(d.leader, 1);
        assert_eq!(leader_action(&m, 0, 4.0).unwrap(), (0, 3.0));
    }

    #[test]
    fn nan_is_an_error_never_a_pick() {
        let q_p = [1.0, 2.0, f32::NAN, 0.0];
        let m = PayoffMatrix::new(&q_p, 2, 2).unwrap();
        assert_eq!(
            solve(&m, &[1.0, 0.0]),
            Err(GameError::NotANumber {
                which: "Q^P",
                index: 2
            })
        );
        let ok = [1.0, 2.0, 3.0, 0.0];
        let m = PayoffMatrix::new(&ok, 2, 2).unwrap();
        assert!(matches!(
            solve(&m, &[f32::NAN, 0.0]),
            Err(GameError::NotANumber { which: "Q^I", .. })
        ));
    }

    #[test]
    fn sizes_are_not_hard_wired() {
        // 4 leader actions x 2 follower actions.
        let q_p = [0.0, 1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0];
        let m = PayoffMatrix::new(&q_p, 4, 2).unwrap();
        let d = solve(&m, &[1.0, 0.0]).unwrap();
        assert_eq!(d.expected, (3, 1));
        assert_eq!(d.best_response, 0);
        assert_eq!(d.leader, 3); // column 0 is [0, 2, 4, 6]; closest to 7 is 6
        assert!(matches!(
            solve(&m, &[1.0, 0.0, 2.0]),
            Err(GameError::Shape { .. })
        ));
    }
}
