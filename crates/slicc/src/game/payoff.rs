//! Payoff matrices and the argmax every rule of the game is built from.
//!
//! Tie-breaking: among equal values the **lowest index** wins (row-major for matrices, i.e. the
//! lowest joint index `n_I * a^P + a^I`). NaN anywhere is an error, never a silent pick: a NaN
//! Q-value means the network diverged, and choosing an action from it would hide that.

use thiserror::Error;

/// Why a game could not be solved.
#[derive(Debug, Clone, PartialEq, Eq, Error)]
pub enum GameError {
    /// A payoff is NaN.
    #[error(
        "{which} has a NaN (or, for a Nash solve, infinite) payoff at index {index}: the Q-network has diverged"
    )]
    NotANumber {
        /// Which payoff table (`"Q^P"`, `"Q^I"`).
        which: &'static str,
        /// Flat index of the first NaN.
        index: usize,
    },
    /// A game needs at least one action per player.
    #[error("{which} is empty: a game needs at least one action per player")]
    Empty {
        /// Which payoff table.
        which: &'static str,
    },
    /// The Lemke-Howson path did not end (it always does in exact arithmetic; rounding could
    /// make it wander or stall).
    #[error("the Lemke-Howson path found no Nash equilibrium (stopped after {pivots} pivots)")]
    NoEquilibrium {
        /// Pivots tried.
        pivots: usize,
    },
    /// A matrix's values do not fill its shape, or two tables disagree on an action count.
    #[error("{which} has {len} values, expected {expected}")]
    Shape {
        /// Which payoff table.
        which: &'static str,
        /// Values given.
        len: usize,
        /// Values expected.
        expected: usize,
    },
}

/// A row-major `rows x cols` view: row = the leader's (P's) action, column = the follower's (I's).
/// Entry `(u^P, u^I)` sits at flat index `cols * u^P + u^I`: the paper's 9x9 layout `9 a^P + a^I`.
#[derive(Debug, Clone, Copy)]
pub struct PayoffMatrix<'a> {
    values: &'a [f32],
    rows: usize,
    cols: usize,
}

impl<'a> PayoffMatrix<'a> {
    /// Views `values` as a `rows x cols` matrix.
    pub fn new(values: &'a [f32], rows: usize, cols: usize) -> Result<Self, GameError> {
        if rows == 0 || cols == 0 {
            return Err(GameError::Empty { which: "Q^P" });
        }
        if values.len() != rows * cols {
            return Err(GameError::Shape {
                which: "Q^P",
                len: values.len(),
                expected: rows * cols,
            });
        }
        Ok(Self { values, rows, cols })
    }

    /// Number of leader actions.
    pub fn rows(&self) -> usize {
        self.rows
    }

    /// Number of follower actions.
    pub fn cols(&self) -> usize {
        self.cols
    }

    /// `Q(u^P, u^I)`.
    pub fn get(&self, row: usize, col: usize) -> f32 {
        self.values[self.cols * row + col]
    }

    /// All values, row-major.
    pub fn values(&self) -> &'a [f32] {
        self.values
    }
}

/// Index of the largest value, lowest index on ties; NaN or empty input is an error.
pub fn argmax(values: &[f32], which: &'static str) -> Result<usize, GameError> {
    let mut best = 0;
    let mut best_value = f32::NEG_INFINITY;
    if values.is_empty() {
        return Err(GameError::Empty { which });
    }
    for (index, &v) in values.iter().enumerate() {
        if v.is_nan() {
            return Err(GameError::NotANumber { which, index });
        }
        // Strict `>` keeps the first of equal values; `index == 0` admits a row of -inf.
        if v > best_value || index == 0 {
            best = index;
            best_value = v;
        }
    }
    Ok(best)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn argmax_prefers_the_lowest_index_on_ties() {
        assert_eq!(argmax(&[1.0, 3.0, 3.0, 2.0], "q").unwrap(), 1);
        assert_eq!(argmax(&[f32::NEG_INFINITY; 3], "q").unwrap(), 0);
        assert_eq!(argmax(&[-1.0], "q").unwrap(), 0);
    }

    #[test]
    fn argmax_rejects_nan_and_empty() {
        assert_eq!(
            argmax(&[1.0, f32::NAN, 5.0], "Q^I"),
            Err(GameError::NotANumber {
                which: "Q^I",
                index: 1
            })
        );
        assert_eq!(argmax(&[], "Q^I"), Err(GameError::Empty { which: "Q^I" }));
    }

    #[test]
    fn matrix_checks_its_shape() {
        assert!(PayoffMatrix::new(&[0.0; 6], 2, 3).is_ok());
        assert!(matches!(
            PayoffMatrix::new(&[0.0; 5], 2, 3),
            Err(GameError::Shape { .. })
        ));
        assert!(matches!(
            PayoffMatrix::new(&[], 0, 3),
            Err(GameError::Empty { .. })
        ));
    }
}
