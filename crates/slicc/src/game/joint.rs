//! The centralized baseline's decision (paper section V-B, Fig. 4b): one Q-table over joint
//! actions, and the pair `(a^P, a^I)` that maximises it.

use super::payoff::{GameError, PayoffMatrix, argmax};

/// `(a^P, a^I) = argmax_{u^P, u^I} Q(o, u^P, u^I)`, lowest joint index on ties.
pub fn joint_argmax(q: &PayoffMatrix) -> Result<(usize, usize), GameError> {
    let flat = argmax(q.values(), "Q^central")?;
    Ok((flat / q.cols(), flat % q.cols()))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn picks_the_joint_maximum() {
        let q = [0.0, 1.0, 2.0, 9.0, 4.0, 9.0];
        let m = PayoffMatrix::new(&q, 2, 3).unwrap();
        assert_eq!(joint_argmax(&m).unwrap(), (1, 0));
    }
}
