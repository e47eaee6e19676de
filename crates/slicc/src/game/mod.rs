//! The per-step game of paper section IV-C: each decision step is a bimatrix game between P's
//! payoff matrix `Q^P(o^P, ·, ·)` and I's payoff vector `Q^I(o^I, ·)`.

pub mod joint;
pub mod payoff;
pub mod stackelberg;

pub use joint::joint_argmax;
pub use payoff::{GameError, PayoffMatrix, argmax};
pub use stackelberg::{StackelbergDecision, best_response, expected_pair, leader_action, solve};
