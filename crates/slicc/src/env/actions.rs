//! The discrete action set `A^type` (paper section V-B): "nothing", linear-velocity increments
//! `a^v`, or an angular velocity `a^w` for this step. Never both in one action.

use serde::{Deserialize, Serialize};

use crate::error::{ConfigError, check};

/// What one action does to the unicycle of eqs. 1-4.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Increment {
    /// `a^v`: added to the linear velocity (m/s), eq. 4.
    pub linear: f64,
    /// `a^w`: angular velocity for this step (rad/s), eq. 3.
    pub angular: f64,
}

/// The action set: index 0 does nothing, then `linear_levels` negative and positive multiples
/// of `dv` (most negative first), then the same for `dw`. The paper's 9 actions are
/// `linear_levels = angular_levels = 2`:
/// `{0, -2dv, -dv, +dv, +2dv, -2dw, -dw, +dw, +2dw}`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ActionSet {
    /// `Δa^v`, the linear-velocity increment step (m/s).
    pub dv: f64,
    /// `Δa^θ`, the angular-velocity step (rad/s).
    pub dw: f64,
    /// Multiples of `dv` per sign (2 in the paper).
    pub linear_levels: usize,
    /// Multiples of `dw` per sign (2 in the paper).
    pub angular_levels: usize,
}

impl Default for ActionSet {
    fn default() -> Self {
        Self {
            dv: 0.02,
            dw: 0.2,
            linear_levels: 2,
            angular_levels: 2,
        }
    }
}

impl ActionSet {
    /// Number of actions (9 in the paper).
    pub fn count(&self) -> usize {
        1 + 2 * self.linear_levels + 2 * self.angular_levels
    }

    /// The increment of action `index`, or `None` past the end.
    pub fn decode(&self, index: usize) -> Option<Increment> {
        let lin = 2 * self.linear_levels;
        let ang = 2 * self.angular_levels;
        if index == 0 {
            Some(Increment::default())
        } else if index <= lin {
            Some(Increment {
                linear: self.dv * signed_level(index - 1, self.linear_levels),
                angular: 0.0,
            })
        } else if index <= lin + ang {
            Some(Increment {
                linear: 0.0,
                angular: self.dw * signed_level(index - 1 - lin, self.angular_levels),
            })
        } else {
            None
        }
    }

    /// A short human name, e.g. `"v-2"` or `"w+1"`, for tables and logs.
    pub fn name(&self, index: usize) -> String {
        let lin = 2 * self.linear_levels;
        if index == 0 {
            "none".to_owned()
        } else if index <= lin {
            format!("v{:+}", signed_level(index - 1, self.linear_levels))
        } else if index < self.count() {
            format!("w{:+}", signed_level(index - 1 - lin, self.angular_levels))
        } else {
            format!("#{index}")
        }
    }

    /// Checks ranges; `parent` is the dotted path of this block in the config.
    pub fn validate(&self) -> Result<(), ConfigError> {
        check::positive("dv", self.dv)?;
        check::positive("dw", self.dw)?;
        if self.linear_levels + self.angular_levels == 0 {
            return Err(ConfigError::out_of_range(
                "linear_levels + angular_levels",
                0,
                "at least 1 (an action set needs more than `nothing`)",
            ));
        }
        Ok(())
    }
}

/// Maps slot `i` of `2 * levels` to `-levels, ..., -1, +1, ..., +levels`.
fn signed_level(i: usize, levels: usize) -> f64 {
    let l = levels as f64;
    let i = i as f64;
    if i < l { i - l } else { i - l + 1.0 }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn paper_action_set_matches_a_type() {
        let a = ActionSet::default();
        assert_eq!(a.count(), 9);
        let expected = [
            (0.0, 0.0),
            (-0.04, 0.0),
            (-0.02, 0.0),
            (0.02, 0.0),
            (0.04, 0.0),
            (0.0, -0.4),
            (0.0, -0.2),
            (0.0, 0.2),
            (0.0, 0.4),
        ];
        for (i, (v, w)) in expected.iter().enumerate() {
            let inc = a.decode(i).unwrap();
            assert!((inc.linear - v).abs() < 1e-12, "action {i}");
            assert!((inc.angular - w).abs() < 1e-12, "action {i}");
        }
        assert_eq!(a.decode(9), None);
        assert_eq!(a.name(1), "v-2");
        assert_eq!(a.name(8), "w+2");
    }

    #[test]
    fn empty_action_set_is_rejected() {
        let a = ActionSet {
            linear_levels: 0,
            angular_levels: 0,
            ..ActionSet::default()
        };
        assert!(a.validate().unwrap_err().to_string().contains("at least 1"));
    }
}
