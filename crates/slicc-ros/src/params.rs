//! A policy node's parameters from a ROS 2 params file (`--params FILE`), merged under the
//! command line's: the command line wins, then the node's own section, then `/**`.
//!
//! ```yaml
//! /**:
//!   ros__parameters:
//!     run: runs/slicc-rp-alpha
//!     robot: kobuki
//!     twist: true
//! slicc_prosocial:            # or /robot_p/slicc_prosocial
//!   ros__parameters:
//!     role: prosocial
//!     namespace: /robot_p
//! ```

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use serde::Deserialize;

/// Every parameter a policy node takes; `None` where not given.
#[derive(Debug, Clone, Default, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RobotParams {
    /// The trained SLiCC run directory.
    pub run: Option<PathBuf>,
    /// `prosocial` or `introspective`.
    pub role: Option<String>,
    /// The robot's namespace.
    pub namespace: Option<String>,
    /// The introspective robot's message topic.
    pub partner_topic: Option<String>,
    /// The robot profile (`burger`, `kobuki`, `locobot`).
    pub robot: Option<String>,
    /// `none`, `between` or `fit`.
    pub scaling: Option<String>,
    /// `cmd_vel` as `geometry_msgs/Twist`.
    pub twist: Option<bool>,
    /// The odometry frame is the task frame.
    pub odom_is_task_frame: Option<bool>,
    /// The watchdog limit (s).
    pub watchdog: Option<f64>,
    /// The largest odometry jump accepted (m).
    pub max_jump: Option<f64>,
    /// Decide once per simulator step.
    pub lockstep: Option<bool>,
    /// Time from `/clock` (the simulator's) instead of the wall clock.
    pub use_sim_time: Option<bool>,
}

impl RobotParams {
    /// `self`, with what it lacks taken from `under`.
    pub fn over(self, under: RobotParams) -> RobotParams {
        RobotParams {
            run: self.run.or(under.run),
            role: self.role.or(under.role),
            namespace: self.namespace.or(under.namespace),
            partner_topic: self.partner_topic.or(under.partner_topic),
            robot: self.robot.or(under.robot),
            scaling: self.scaling.or(under.scaling),
            twist: self.twist.or(under.twist),
            odom_is_task_frame: self.odom_is_task_frame.or(under.odom_is_task_frame),
            watchdog: self.watchdog.or(under.watchdog),
            max_jump: self.max_jump.or(under.max_jump),
            lockstep: self.lockstep.or(under.lockstep),
            use_sim_time: self.use_sim_time.or(under.use_sim_time),
        }
    }
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct Section {
    #[serde(rename = "ros__parameters")]
    parameters: RobotParams,
}

/// The parameters in `path` for the node named `node` (e.g. `slicc_prosocial`) in
/// `namespace`: its section (`node` or `namespace/node`) over the `/**` section.
pub fn load(path: &Path, node: &str, namespace: Option<&str>) -> Result<RobotParams, String> {
    let text = std::fs::read_to_string(path).map_err(|e| format!("{}: {e}", path.display()))?;
    parse(&text, &path.display().to_string(), node, namespace)
}

/// [`load`] of text; `shown` names the file in errors.
pub fn parse(
    text: &str,
    shown: &str,
    node: &str,
    namespace: Option<&str>,
) -> Result<RobotParams, String> {
    let sections: BTreeMap<String, Section> = serde_norway::from_str(text).map_err(|e| {
        format!(
            "{shown}: {e} (a ROS 2 params file: `<node or /**>: ros__parameters: {{name: value}}`, parameters: run, role, namespace, partner_topic, robot, scaling, twist, odom_is_task_frame, watchdog, max_jump, lockstep, use_sim_time)"
        )
    })?;
    let mut names = vec![node.to_owned(), format!("/{node}")];
    if let Some(ns) = namespace {
        names.push(format!("{}/{node}", ns.trim_end_matches('/')));
    }
    let own = sections
        .iter()
        .filter(|(k, _)| names.contains(k))
        .map(|(_, s)| s.parameters.clone())
        .fold(RobotParams::default(), RobotParams::over);
    let all = sections
        .get("/**")
        .map(|s| s.parameters.clone())
        .unwrap_or_default();
    Ok(own.over(all))
}

#[cfg(test)]
mod tests {
    use super::*;

    const FILE: &str = "
/**:
  ros__parameters:
    run: runs/a
    robot: kobuki
    watchdog: 0.4
/robot_p/slicc_prosocial:
  ros__parameters:
    role: prosocial
    watchdog: 0.3
";

    #[test]
    fn the_nodes_section_is_taken_over_the_wildcard() {
        let p = parse(FILE, "f.yaml", "slicc_prosocial", Some("/robot_p")).unwrap();
        assert_eq!(p.run.as_deref(), Some(Path::new("runs/a")));
        assert_eq!(p.role.as_deref(), Some("prosocial"));
        assert_eq!(p.watchdog, Some(0.3));
        assert_eq!(p.robot.as_deref(), Some("kobuki"));
        let other = parse(FILE, "f.yaml", "slicc_introspective", Some("/robot_i")).unwrap();
        assert_eq!((other.role, other.watchdog), (None, Some(0.4)));
        // The command line wins.
        let cli = RobotParams {
            watchdog: Some(0.2),
            ..RobotParams::default()
        };
        assert_eq!(cli.over(p).watchdog, Some(0.2));
    }

    #[test]
    fn an_unknown_parameter_is_named_with_the_file() {
        let e = parse(
            "/**:\n  ros__parameters:\n    watchdgo: 1.0\n",
            "robot.yaml",
            "n",
            None,
        )
        .unwrap_err();
        assert!(e.contains("robot.yaml") && e.contains("watchdgo"), "{e}");
    }
}
