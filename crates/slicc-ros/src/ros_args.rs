//! ROS 2's own arguments after `--ros-args`, as `ros2 run` users and launch files write them:
//! remappings `-r from:=to` (topics, and `__ns`, `__node`), parameters `-p name:=value`, and
//! `--params-file FILE`. Anything else is refused with what is supported.

use std::path::PathBuf;

use crate::params::RobotParams;

/// What `--ros-args ...` said.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct RosArgs {
    /// Topic remappings, `from` to `to`, in the order given.
    pub remaps: Vec<(String, String)>,
    /// `-r __ns:=/ns`: the node's namespace.
    pub namespace: Option<String>,
    /// `-r __node:=name`: the node's name (its section in a params file).
    pub node: Option<String>,
    /// `-p name:=value`, as parameters.
    pub params: RobotParams,
    /// `--params-file FILE`.
    pub params_file: Option<PathBuf>,
}

/// Splits the command line: the program's own arguments, and the ROS arguments, those after
/// each `--ros-args` up to a `--` (after which the program's own go on).
pub fn split(args: impl IntoIterator<Item = String>) -> (Vec<String>, Vec<String>) {
    let (mut own, mut ros) = (Vec::new(), Vec::new());
    let mut in_ros = false;
    for a in args {
        match a.as_str() {
            "--ros-args" => in_ros = true,
            "--" if in_ros => in_ros = false,
            _ if in_ros => ros.push(a),
            _ => own.push(a),
        }
    }
    (own, ros)
}

fn pair<'a>(flag: &str, text: &'a str) -> Result<(&'a str, &'a str), String> {
    text.split_once(":=")
        .filter(|(a, b)| !a.is_empty() && !b.is_empty())
        .ok_or_else(|| format!("--ros-args {flag} `{text}`: expected NAME:=VALUE"))
}

/// Parses the ROS arguments [`split`] found.
pub fn parse(args: &[String]) -> Result<RosArgs, String> {
    let mut out = RosArgs::default();
    let mut it = args.iter();
    while let Some(flag) = it.next() {
        let mut value = || {
            it.next()
                .ok_or_else(|| format!("--ros-args {flag}: a value must follow"))
        };
        match flag.as_str() {
            "-r" | "--remap" => {
                let text = value()?;
                let (from, to) = pair(flag, text)?;
                match from {
                    "__ns" => out.namespace = Some(to.to_owned()),
                    "__node" | "__name" => out.node = Some(to.to_owned()),
                    _ if from.starts_with("__") => {
                        return Err(format!(
                            "--ros-args {flag} `{text}`: supported are topic remappings, __ns and __node"
                        ));
                    }
                    _ => out.remaps.push((from.to_owned(), to.to_owned())),
                }
            }
            "-p" | "--param" => {
                let text = value()?;
                let (name, v) = pair(flag, text)?;
                // A YAML value, as ROS reads it (nested no deeper than a params file); the
                // last of a name wins.
                crate::params::check_depth(v)
                    .map_err(|e| format!("--ros-args -p `{name}`: {e}"))?;
                let one: RobotParams = serde_norway::from_str(&format!("{name}: {v}"))
                    .map_err(|e| format!("--ros-args -p `{text}`: {e}"))?;
                out.params = one.over(std::mem::take(&mut out.params));
            }
            "--params-file" => out.params_file = Some(PathBuf::from(value()?)),
            other => {
                return Err(format!(
                    "--ros-args {other}: supported are -r/--remap FROM:=TO, -p/--param NAME:=VALUE and --params-file FILE"
                ));
            }
        }
    }
    Ok(out)
}

/// The full name of topic `name` of a node in `namespace`, after `remaps`: a relative name
/// lives under the namespace, and a remapping matches a topic by its relative or full name.
pub fn resolve(remaps: &[(String, String)], namespace: &str, name: &str) -> String {
    let full = |n: &str| {
        if n.starts_with('/') {
            n.to_owned()
        } else {
            crate::node::topic_in(namespace, n)
        }
    };
    let topic = full(name);
    remaps
        .iter()
        .find(|(from, _)| full(from) == topic)
        .map_or(topic, |(_, to)| full(to))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn strings(s: &str) -> Vec<String> {
        s.split_whitespace().map(str::to_owned).collect()
    }

    #[test]
    fn ros_arguments_are_split_off_and_read() {
        let (own, ros) = split(strings(
            "slicc-ros robot --role prosocial --ros-args -r __ns:=/robot_p -r odom:=wheel/odom -p watchdog:=0.4 -p twist:=true --params-file p.yaml -- --lockstep",
        ));
        assert_eq!(own, strings("slicc-ros robot --role prosocial --lockstep"));
        let args = parse(&ros).unwrap();
        assert_eq!(args.namespace.as_deref(), Some("/robot_p"));
        assert_eq!(
            args.remaps,
            vec![("odom".to_owned(), "wheel/odom".to_owned())]
        );
        assert_eq!(args.params.watchdog, Some(0.4));
        let twice = parse(&strings("-p watchdog:=0.4 -p watchdog:=0.3")).unwrap();
        assert_eq!(twice.params.watchdog, Some(0.3), "the last wins");
        assert_eq!(args.params.twist, Some(true));
        assert_eq!(args.params_file, Some(PathBuf::from("p.yaml")));
    }

    #[test]
    fn remappings_match_relative_and_full_names() {
        let remaps = vec![
            ("odom".to_owned(), "wheel/odom".to_owned()),
            ("/slicc/introspective".to_owned(), "/pair/i".to_owned()),
        ];
        assert_eq!(resolve(&remaps, "/robot_p", "odom"), "/robot_p/wheel/odom");
        assert_eq!(resolve(&remaps, "/robot_p", "cmd_vel"), "/robot_p/cmd_vel");
        assert_eq!(resolve(&remaps, "/", "/slicc/introspective"), "/pair/i");
        let full = vec![("/robot_p/odom".to_owned(), "/odom".to_owned())];
        assert_eq!(resolve(&full, "/robot_p/", "odom"), "/odom");
    }

    #[test]
    fn bad_ros_arguments_say_what_is_supported() {
        let e = parse(&strings("--log-level debug")).unwrap_err();
        assert!(e.contains("--log-level") && e.contains("-r/--remap"), "{e}");
        let e = parse(&strings("-p watchdgo:=1")).unwrap_err();
        assert!(e.contains("watchdgo") && e.contains("`watchdog`"), "{e}");
        let e = parse(&strings("-r odom")).unwrap_err();
        assert!(e.contains("NAME:=VALUE"), "{e}");
        let deep = format!("-p run:={}", "[".repeat(1000));
        let e = parse(&strings(&deep)).unwrap_err();
        assert!(
            e.contains("`run`") && e.contains("more than 32 deep"),
            "{e}"
        );
        assert!(
            parse(&strings("-p"))
                .unwrap_err()
                .contains("a value must follow")
        );
    }
}
