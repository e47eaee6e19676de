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

/// The largest params file read (bytes): the nodes' parameters take a few hundred.
pub const MAX_FILE_BYTES: usize = 1 << 20;

/// The deepest nesting of a params file (`[`/`{` and indentation levels): a node's file
/// needs 3 (`<node>: ros__parameters: {name: value}`). The YAML parser's time grows with the
/// square of the depth (200 KB of `[[[...` took 76 s), so depth is checked before parsing.
pub const MAX_DEPTH: usize = 32;

/// A params file's sections, by their names (`/**`, `slicc_prosocial`, `/robot_p/slicc_prosocial`,
/// patterns with `*` and `**`); a section is read as a node's parameters once it is chosen.
#[derive(Debug, Clone)]
pub struct ParamsFile {
    shown: String,
    sections: BTreeMap<String, serde_norway::Value>,
}

const EXPECTED: &str = "a ROS 2 params file: `<node or /**>: ros__parameters: {name: value}`, parameters: run, role, namespace, partner_topic, robot, scaling, twist, odom_is_task_frame, watchdog, max_jump, lockstep, use_sim_time";

impl ParamsFile {
    /// Reads `path`, refusing a file larger than [`MAX_FILE_BYTES`] before reading it all.
    pub fn load(path: &Path) -> Result<Self, String> {
        use std::io::Read;
        let shown = path.display().to_string();
        let file = std::fs::File::open(path).map_err(|e| format!("{shown}: {e}"))?;
        let mut bytes = Vec::new();
        file.take(MAX_FILE_BYTES as u64 + 1)
            .read_to_end(&mut bytes)
            .map_err(|e| format!("{shown}: {e}"))?;
        if bytes.len() > MAX_FILE_BYTES {
            return Err(format!(
                "{shown}: more than {MAX_FILE_BYTES} bytes: a params file is at most 1 MiB ({EXPECTED})"
            ));
        }
        let text = String::from_utf8(bytes).map_err(|e| format!("{shown}: not UTF-8 text: {e}"))?;
        Self::parse(&text, &shown)
    }

    /// [`ParamsFile::load`] of text; `shown` names the file in errors.
    pub fn parse(text: &str, shown: &str) -> Result<Self, String> {
        if text.len() > MAX_FILE_BYTES {
            return Err(format!(
                "{shown}: {} bytes: a params file is at most {MAX_FILE_BYTES} bytes (1 MiB)",
                text.len()
            ));
        }
        check_depth(text).map_err(|e| format!("{shown}: {e}"))?;
        let sections: BTreeMap<String, serde_norway::Value> =
            serde_norway::from_str(text).map_err(|e| format!("{shown}: {e} ({EXPECTED})"))?;
        Ok(Self {
            shown: shown.to_owned(),
            sections,
        })
    }

    /// The section `key` as a node's parameters.
    fn section(&self, key: &str) -> Result<RobotParams, String> {
        let value = self.sections[key].clone();
        serde_norway::from_value::<Section>(value)
            .map(|s| s.parameters)
            .map_err(|e| format!("{}: section `{key}`: {e} ({EXPECTED})", self.shown))
    }

    /// The parameters for the node `node` in `namespace` (`None`: not known yet, then only
    /// the sections that name no namespace count), with the sections used. The more specific
    /// wins: the full name `/ns/node`, then `node` or `/node` (this node in any namespace),
    /// then a pattern (`/ns/*`, `/**/node`), then `/**`.
    fn for_node(
        &self,
        namespace: Option<&str>,
        node: &str,
    ) -> Result<(RobotParams, Vec<String>), String> {
        let full = namespace.map(|ns| crate::node::topic_in(ns, node));
        let rank = |key: &str| -> Option<u8> {
            if key == "/**" {
                Some(0)
            } else if key == node || key.strip_prefix('/') == Some(node) {
                Some(2)
            } else if full.as_deref() == Some(key) {
                Some(3)
            } else if key.contains('*') && full.as_deref().is_some_and(|f| matches(key, f)) {
                Some(1)
            } else if key.contains('*') && namespace.is_none() && key.starts_with("/**/") {
                // `/**/node`: this node's in any namespace.
                matches(key, &format!("/{node}")).then_some(1)
            } else {
                None
            }
        };
        let mut chosen: Vec<(u8, &String)> = self
            .sections
            .keys()
            .filter_map(|k| rank(k).map(|r| (r, k)))
            .collect();
        chosen.sort();
        let mut params = RobotParams::default();
        for (_, key) in &chosen {
            params = self.section(key)?.over(params);
        }
        Ok((params, chosen.into_iter().map(|(_, k)| k.clone()).collect()))
    }
}

/// Whether the ROS name pattern `pattern` matches the full name `name`: `*` is one token,
/// `**` any number of them.
fn matches(pattern: &str, name: &str) -> bool {
    fn go(p: &[&str], n: &[&str]) -> bool {
        match (p.first(), n.first()) {
            (None, None) => true,
            (Some(&"**"), _) => go(&p[1..], n) || (!n.is_empty() && go(p, &n[1..])),
            (Some(a), Some(b)) => (*a == "*" || a == b) && go(&p[1..], &n[1..]),
            _ => false,
        }
    }
    let p: Vec<&str> = pattern.trim_start_matches('/').split('/').collect();
    let n: Vec<&str> = name.trim_start_matches('/').split('/').collect();
    go(&p, &n)
}

/// Refuses text nested deeper than [`MAX_DEPTH`]: flow brackets (`[`, `{`) outside quotes and
/// comments, plus the block indentation's levels.
pub(crate) fn check_depth(text: &str) -> Result<(), String> {
    let mut flow = 0usize;
    for (number, line) in text.lines().enumerate() {
        let indent = line.len() - line.trim_start_matches([' ', '\t']).len();
        let (mut quote, mut escaped, mut previous) = (None, false, ' ');
        let mut deepest = flow;
        for c in line.chars() {
            match quote {
                Some('"') if escaped => escaped = false,
                Some('"') if c == '\\' => escaped = true,
                Some(q) if c == q => quote = None,
                Some(_) => {}
                None => match c {
                    '#' if previous.is_whitespace() => break,
                    '"' | '\'' => quote = Some(c),
                    '[' | '{' => {
                        flow += 1;
                        deepest = deepest.max(flow);
                    }
                    ']' | '}' => flow = flow.saturating_sub(1),
                    _ => {}
                },
            }
            previous = c;
        }
        // Indentation levels: at most one per column (a level takes one space or more).
        if deepest > MAX_DEPTH || indent > 4 * MAX_DEPTH {
            return Err(format!(
                "line {}: nested more than {MAX_DEPTH} deep (or indented over {} columns): a params file nests 3 deep, `<node>: ros__parameters: {{name: value}}`",
                number + 1,
                4 * MAX_DEPTH
            ));
        }
    }
    Ok(())
}

/// The policy node's two roles' default node names.
const NODE_NAMES: [&str; 2] = ["slicc_prosocial", "slicc_introspective"];

/// A node's full name and its parameters, as [`resolve`] found them.
#[derive(Debug, Clone, PartialEq)]
pub struct Resolved {
    /// The node's name (`slicc_prosocial`, or `-r __node:=`'s).
    pub node: String,
    /// Its namespace.
    pub namespace: String,
    /// Its parameters: the command line's over its params file's (`namespace` set).
    pub params: RobotParams,
    /// What the user should hear: sections of the file that match no node.
    pub warnings: Vec<String>,
}

/// The default namespace of a role's robot.
pub fn default_namespace(role: Option<&str>) -> Option<&'static str> {
    match role {
        Some("prosocial") => Some("/robot_p"),
        Some("introspective") => Some("/robot_i"),
        _ => None,
    }
}

/// The node's full name and parameters: `given` (the command line's) over `file`'s sections
/// for the node. Its name is `node` (`-r __node:=`) or `slicc_<role>`; the role comes from
/// `given`, else from the file (the one role whose sections say so). Its namespace comes from
/// `given`, else from the file's sections that name no namespace (`/**`, `slicc_<role>`), else
/// the role's default (`/robot_p`, `/robot_i`); only then is its own section (`/ns/node`)
/// chosen, so a section is used whatever gave the namespace. A section that names this
/// node in another namespace, or no slicc-ros node, is warned about: its parameters are
/// not used.
pub fn resolve(
    given: &RobotParams,
    node: Option<&str>,
    file: Option<&ParamsFile>,
) -> Result<Resolved, String> {
    let Some(file) = file else {
        let role = given.role.as_deref();
        let node = node.map_or_else(
            || format!("slicc_{}", role.unwrap_or("robot")),
            str::to_owned,
        );
        let namespace = given
            .namespace
            .clone()
            .or_else(|| default_namespace(role).map(str::to_owned))
            .unwrap_or_else(|| "/".into());
        let mut params = given.clone();
        params.namespace = Some(namespace.clone());
        return Ok(Resolved {
            node,
            namespace,
            params,
            warnings: Vec::new(),
        });
    };
    // The node as role `role` would be: its name, namespace, parameters and sections.
    let as_role = |role: Option<&str>| -> Result<(Resolved, Vec<String>), String> {
        let name = node.map_or_else(
            || format!("slicc_{}", role.unwrap_or("robot")),
            str::to_owned,
        );
        let namespace = match &given.namespace {
            Some(ns) => ns.clone(),
            None => {
                let (unnamespaced, _) = file.for_node(None, &name)?;
                let default = default_namespace(unnamespaced.role.as_deref().or(role));
                unnamespaced
                    .namespace
                    .or(default.map(str::to_owned))
                    .unwrap_or_else(|| "/".into())
            }
        };
        let (own, used) = file.for_node(Some(&namespace), &name)?;
        let mut params = given.clone().over(own);
        if params
            .namespace
            .as_deref()
            .is_some_and(|ns| !same_namespace(ns, &namespace))
        {
            // A section chosen by its namespace moves the node elsewhere: no section fits.
            return Err(format!(
                "{}: the node {} takes namespace = `{}` from section `{}`: a section named with a namespace is that namespace's node; give the namespace with --namespace or in `/**`",
                file.shown,
                crate::node::topic_in(&namespace, &name),
                params.namespace.as_deref().unwrap_or_default(),
                used.last().map_or("", String::as_str),
            ));
        }
        params.namespace = Some(namespace.clone());
        Ok((
            Resolved {
                node: name,
                namespace,
                params,
                warnings: Vec::new(),
            },
            used,
        ))
    };
    let role = match &given.role {
        Some(r) => Some(r.clone()),
        None => {
            // The one role whose node's sections name that role.
            let found: Vec<&str> = ["prosocial", "introspective"]
                .into_iter()
                .filter(|r| {
                    as_role(Some(r)).is_ok_and(|(res, _)| res.params.role.as_deref() == Some(*r))
                })
                .collect();
            (found.len() == 1).then(|| found[0].to_owned())
        }
    };
    let (mut resolved, used) = as_role(role.as_deref())?;
    let full = crate::node::topic_in(&resolved.namespace, &resolved.node);
    for key in file.sections.keys() {
        if used.contains(key) || key.contains('*') {
            continue;
        }
        let (ns, name) = key.rsplit_once('/').unwrap_or(("", key));
        if name == resolved.node {
            resolved.warnings.push(format!(
                "{}: section `{key}` is not used: this node is {full} (namespace {}); its parameters are ignored (name the section `{full}`, or give its namespace with --namespace)",
                file.shown,
                if ns.is_empty() { "/" } else { ns },
            ));
        } else if !NODE_NAMES.contains(&name) {
            resolved.warnings.push(format!(
                "{}: section `{key}` matches no slicc-ros node (this one is {full}, the pair's are {}): its parameters are ignored",
                file.shown,
                NODE_NAMES.join(" and "),
            ));
        }
    }
    Ok(resolved)
}

/// Whether two namespaces are one (`/robot_p` and `/robot_p/`).
fn same_namespace(a: &str, b: &str) -> bool {
    let norm = |s: &str| format!("/{}", s.trim_matches('/'));
    norm(a) == norm(b)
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

    fn file(text: &str) -> ParamsFile {
        ParamsFile::parse(text, "p.yaml").unwrap()
    }

    fn role(r: &str) -> RobotParams {
        RobotParams {
            role: Some(r.into()),
            ..RobotParams::default()
        }
    }

    #[test]
    fn the_nodes_section_is_taken_over_the_wildcard() {
        let f = file(FILE);
        let p = resolve(&role("prosocial"), None, Some(&f)).unwrap();
        assert_eq!(p.params.run.as_deref(), Some(Path::new("runs/a")));
        assert_eq!(p.params.watchdog, Some(0.3));
        assert_eq!(p.params.robot.as_deref(), Some("kobuki"));
        assert!(p.warnings.is_empty(), "{:?}", p.warnings);
        let other = resolve(&role("introspective"), None, Some(&f)).unwrap();
        assert_eq!(other.params.watchdog, Some(0.4));
        // The command line wins.
        let cli = RobotParams {
            watchdog: Some(0.2),
            ..role("prosocial")
        };
        let p = resolve(&cli, None, Some(&f)).unwrap();
        assert_eq!(p.params.watchdog, Some(0.2));
    }

    #[test]
    fn a_nodes_section_is_found_whatever_gave_its_namespace() {
        // The issue's file: the role from `/**`, the namespace the role's default.
        let f = file(
            "/robot_i/slicc_introspective: {ros__parameters: {watchdog: -1}}\n\
             /**: {ros__parameters: {run: runs/a, role: introspective}}\n",
        );
        let r = resolve(&RobotParams::default(), None, Some(&f)).unwrap();
        assert_eq!(r.params.role.as_deref(), Some("introspective"));
        assert_eq!(
            (r.namespace.as_str(), r.node.as_str()),
            ("/robot_i", "slicc_introspective")
        );
        assert_eq!(r.params.watchdog, Some(-1.0), "the node's own watchdog");
        // The namespace from `/**`.
        let f = file(
            "/**: {ros__parameters: {namespace: /pair/i, role: introspective}}\n\
             /pair/i/slicc_introspective: {ros__parameters: {max_jump: 0.1}}\n",
        );
        let r = resolve(&RobotParams::default(), None, Some(&f)).unwrap();
        assert_eq!(
            (r.namespace.as_str(), r.params.max_jump),
            ("/pair/i", Some(0.1))
        );
        // From the node's section that names no namespace, and a pattern.
        let f = file(
            "slicc_prosocial: {ros__parameters: {namespace: /p, role: prosocial}}\n\
             /p/*: {ros__parameters: {watchdog: 0.25}}\n",
        );
        let r = resolve(&RobotParams::default(), None, Some(&f)).unwrap();
        assert_eq!(
            (r.namespace.as_str(), r.params.watchdog),
            ("/p", Some(0.25))
        );
        // `-r __node:=` names the section.
        let f = file("/robot_p/left: {ros__parameters: {watchdog: 0.2}}\n");
        let r = resolve(&role("prosocial"), Some("left"), Some(&f)).unwrap();
        assert_eq!(r.params.watchdog, Some(0.2));
    }

    #[test]
    fn a_section_that_matches_no_node_is_warned_about() {
        let f = file(
            "/robot_x/slicc_introspective: {ros__parameters: {watchdog: 0.1}}\n\
             /robot_i/slicc_introspectve: {ros__parameters: {watchdog: 0.1}}\n\
             /robot_p/slicc_prosocial: {ros__parameters: {watchdog: 0.3}}\n",
        );
        let r = resolve(&role("introspective"), None, Some(&f)).unwrap();
        assert_eq!(r.params.watchdog, None);
        assert_eq!(r.warnings.len(), 2, "{:?}", r.warnings);
        assert!(
            r.warnings[0].contains("p.yaml")
                && r.warnings[0].contains("/robot_i/slicc_introspectve")
                && r.warnings[0].contains("matches no slicc-ros node"),
            "{}",
            r.warnings[0]
        );
        assert!(
            r.warnings[1].contains("`/robot_x/slicc_introspective` is not used")
                && r.warnings[1].contains("/robot_i/slicc_introspective"),
            "{}",
            r.warnings[1]
        );
        // A section chosen by its namespace may not move the node elsewhere.
        let f = file("/robot_i/slicc_introspective: {ros__parameters: {namespace: /x}}\n");
        let e = resolve(&role("introspective"), None, Some(&f)).unwrap_err();
        assert!(
            e.contains("p.yaml") && e.contains("namespace = `/x`"),
            "{e}"
        );
    }

    #[test]
    fn patterns_match_ros_names() {
        assert!(matches("/**", "/a/b/n"));
        assert!(matches("/**/n", "/n") && matches("/**/n", "/a/b/n"));
        assert!(matches("/a/*", "/a/n") && !matches("/a/*", "/a/b/n"));
        assert!(!matches("/b/*", "/a/n"));
    }

    #[test]
    fn an_unknown_parameter_is_named_with_the_file() {
        let f = file("/**:\n  ros__parameters:\n    watchdgo: 1.0\n");
        let e = resolve(&role("prosocial"), None, Some(&f)).unwrap_err();
        assert!(e.contains("p.yaml") && e.contains("watchdgo"), "{e}");
    }

    #[test]
    fn a_deep_or_large_file_is_refused_before_parsing() {
        // The issue's 200 KB of `[[[...`: 76 s to refuse before (quadratic in depth).
        let deep = format!("run: {}{}\n", "[".repeat(100_000), "]".repeat(100_000));
        let e = ParamsFile::parse(&deep, "deep.yaml").unwrap_err();
        assert!(
            e.contains("deep.yaml") && e.contains("more than 32 deep"),
            "{e}"
        );
        let indented: String = (0..200)
            .map(|k| format!("{}a{k}:\n", " ".repeat(k)))
            .collect();
        let e = ParamsFile::parse(&indented, "deep.yaml").unwrap_err();
        assert!(e.contains("line 130"), "{e}");
        // Brackets in quotes and comments are not nesting.
        let quoted = format!(
            "/**: {{ros__parameters: {{run: \"{}\"}}}} # {}\n",
            "[".repeat(50),
            "{".repeat(50)
        );
        assert!(ParamsFile::parse(&quoted, "q.yaml").is_ok());
        let big = format!("# {}\n", "x".repeat(MAX_FILE_BYTES));
        let e = ParamsFile::parse(&big, "big.yaml").unwrap_err();
        assert!(
            e.contains("big.yaml") && e.contains("at most 1048576 bytes"),
            "{e}"
        );
    }
}
