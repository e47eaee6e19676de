//! A robot's malfunction, the scenario of paper section IV-B ("Time-Varying Agent-Specific
//! Preferences"): after a number of healthy episodes, some of one robot's actions do what
//! other actions do, e.g. its left and right turns are swapped (crossed motor wires). The
//! learner still records the action it chose, so it has to learn that the action changed.
//!
//! ```toml
//! [env.malfunction]
//! robot = "introspective"     # or "prosocial"
//! after_episode = 1500        # healthy for episodes 1..=1500, broken from 1501 on
//! remap = { "w+1" = "w-1", "w-1" = "w+1", "w+2" = "w-2", "w-2" = "w+2" }
//! ```
//! An empty `remap` (the default) is no malfunction.

use std::collections::BTreeMap;

use serde::{Deserialize, Serialize};

use super::actions::ActionSet;
use super::task::{INTROSPECTIVE, PROSOCIAL};
use crate::error::ConfigError;

/// Which robot fails.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Robot {
    /// P, the robot that observes both.
    Prosocial,
    /// I, the robot that observes only itself.
    #[default]
    Introspective,
}

impl Robot {
    /// Its name in configs and reports: `introspective` or `prosocial`.
    pub fn name(self) -> &'static str {
        match self {
            Robot::Prosocial => "prosocial",
            Robot::Introspective => "introspective",
        }
    }

    /// The robot's index in joint actions and observations.
    pub fn index(self) -> usize {
        match self {
            Robot::Prosocial => PROSOCIAL,
            Robot::Introspective => INTROSPECTIVE,
        }
    }
}

/// The malfunction of one robot, from an episode on.
#[derive(Debug, Clone, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct MalfunctionConfig {
    /// The robot that fails.
    pub robot: Robot,
    /// Episodes before the failure: episodes `1..=after_episode` are healthy (0: broken from
    /// the start).
    pub after_episode: usize,
    /// Action name (as `slicc inspect` prints them: `none`, `v-2` ... `w+2`) to the action it
    /// now performs. Unnamed actions work as before; empty means no malfunction.
    pub remap: BTreeMap<String, String>,
}

impl MalfunctionConfig {
    /// The example of paper section IV-B made concrete: robot `robot`'s turns are mirrored
    /// (every `w+k` turns as `w-k` and back), which keeps the task feasible but undoes what
    /// the robot learned about steering.
    pub fn swapped_turns(robot: Robot, after_episode: usize, actions: &ActionSet) -> Self {
        let mut remap = BTreeMap::new();
        for k in 1..=actions.angular_levels {
            remap.insert(format!("w+{k}"), format!("w-{k}"));
            remap.insert(format!("w-{k}"), format!("w+{k}"));
        }
        Self {
            robot,
            after_episode,
            remap,
        }
    }

    /// Whether there is a malfunction at all.
    pub fn is_none(&self) -> bool {
        self.remap.is_empty()
    }

    /// Whether the robot is broken for the episode after `completed` training episodes (and
    /// for a greedy evaluation taken then).
    pub fn active_after(&self, completed: usize) -> bool {
        !self.is_none() && completed >= self.after_episode
    }

    /// The performed action of each chosen action of `actions` (the identity where `remap` is
    /// silent), or an error naming the unknown name and the allowed ones.
    pub fn table(&self, actions: &ActionSet) -> Result<Vec<usize>, ConfigError> {
        let names: Vec<String> = (0..actions.count()).map(|i| actions.name(i)).collect();
        let allowed = format!("an action's name: {}", names.join(", "));
        let find = |field: &str, name: &str| {
            names
                .iter()
                .position(|n| n == name)
                .ok_or_else(|| ConfigError::out_of_range(field, format!("\"{name}\""), &allowed))
        };
        let mut table: Vec<usize> = (0..actions.count()).collect();
        for (from, to) in &self.remap {
            let i = find("remap", from)?;
            table[i] = find(&format!("remap.\"{from}\""), to)?;
        }
        Ok(table)
    }

    /// Checks the action names against `actions` (nothing to check without a malfunction).
    pub fn validate(&self, actions: &ActionSet) -> Result<(), ConfigError> {
        if self.is_none() {
            return Ok(());
        }
        self.table(actions).map(|_| ())
    }
}

/// A malfunction as an environment applies it: the robot, the table of performed actions and
/// whether it is on now. Applying it allocates nothing.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Malfunction {
    robot: usize,
    table: Vec<usize>,
    active: bool,
}

impl Malfunction {
    /// The malfunction of `config`, off until [`Malfunction::set_active`] (a validated config
    /// cannot fail here; an invalid one gives the error `validate` would).
    pub fn new(config: &MalfunctionConfig, actions: &ActionSet) -> Result<Self, ConfigError> {
        Ok(Self {
            robot: config.robot.index(),
            table: if config.is_none() {
                Vec::new()
            } else {
                config.table(actions)?
            },
            active: false,
        })
    }

    /// Switches it on or off (no effect when there is no malfunction).
    pub fn set_active(&mut self, on: bool) {
        self.active = on && !self.table.is_empty();
    }

    /// Whether it is on.
    pub fn is_active(&self) -> bool {
        self.active
    }

    /// The action robot `robot` performs when its learner chose `action`. Out-of-range actions
    /// pass through, so the decoder reports them.
    pub fn performed(&self, robot: usize, action: usize) -> usize {
        if self.active && robot == self.robot {
            self.table.get(action).copied().unwrap_or(action)
        } else {
            action
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn swapped_turns_mirror_every_turn_and_leave_the_rest() {
        let set = ActionSet::default();
        let c = MalfunctionConfig::swapped_turns(Robot::Introspective, 10, &set);
        // none, v-2, v-1, v+1, v+2, w-2, w-1, w+1, w+2
        assert_eq!(c.table(&set).unwrap(), vec![0, 1, 2, 3, 4, 8, 7, 6, 5]);
        let mut m = Malfunction::new(&c, &set).unwrap();
        assert_eq!(m.performed(INTROSPECTIVE, 5), 5, "off until switched on");
        m.set_active(c.active_after(10));
        assert_eq!(m.performed(INTROSPECTIVE, 5), 8);
        assert_eq!(m.performed(PROSOCIAL, 5), 5, "the other robot is healthy");
        assert_eq!(
            m.performed(INTROSPECTIVE, 9),
            9,
            "out of range passes through"
        );
        assert!(!c.active_after(9), "episodes 1..=10 are healthy");
    }

    #[test]
    fn no_remap_is_no_malfunction() {
        let set = ActionSet::default();
        let c = MalfunctionConfig::default();
        assert!(c.is_none() && !c.active_after(1_000_000));
        let mut m = Malfunction::new(&c, &set).unwrap();
        m.set_active(true);
        assert!(!m.is_active());
        assert_eq!(m.performed(INTROSPECTIVE, 7), 7);
    }

    #[test]
    fn an_unknown_action_name_is_named_with_the_allowed_ones() {
        let set = ActionSet::default();
        let mut c = MalfunctionConfig::default();
        c.remap.insert("w+3".into(), "none".into());
        let e = c.validate(&set).unwrap_err().to_string();
        assert!(e.contains("\"w+3\"") && e.contains("none, v-2, v-1"), "{e}");
        let mut c = MalfunctionConfig::default();
        c.remap.insert("v+1".into(), "left".into());
        let e = c.validate(&set).unwrap_err().to_string();
        assert!(e.contains("remap.\"v+1\"") && e.contains("\"left\""), "{e}");
    }
}
