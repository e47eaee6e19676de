//! ROS 2's rules for node names, namespaces and topic names (design.ros2.org, "Topic and
//! Service name mapping to DDS"; rcl's `rmw_validate_*`), checked before a name reaches DDS so
//! that a bad one is refused with the rule it breaks, not with ros2_client's enum.

/// What a token (the text between slashes) may hold.
const TOKEN_RULE: &str = "letters, digits and underscores, not starting with a digit";

/// Checks a node's name: one token, e.g. `slicc_prosocial`.
pub fn check_node_name(name: &str) -> Result<(), String> {
    if name.is_empty() {
        return Err("a node name cannot be empty: ROS 2 allows letters, digits and underscores, not starting with a digit (e.g. slicc_prosocial)".into());
    }
    if name.contains('/') {
        return Err(format!(
            "node name `{name}`: a node name holds no `/` (give the namespace with --namespace); ROS 2 allows {TOKEN_RULE}"
        ));
    }
    check_token(name).map_err(|why| format!("node name `{name}`: {why}; ROS 2 allows {TOKEN_RULE}"))
}

/// Checks a namespace: `/`, or `/` followed by tokens joined by `/`, e.g. `/robot_p` or
/// `/locobot_p/mobile_base`.
pub fn check_namespace(ns: &str) -> Result<(), String> {
    let rule =
        format!("ROS 2 allows `/` or `/token/token...`, each token {TOKEN_RULE} (e.g. /robot_p)");
    if ns == "/" {
        return Ok(());
    }
    let Some(rest) = ns.strip_prefix('/') else {
        return Err(format!("namespace `{ns}` must start with `/`: {rule}"));
    };
    check_tokens("namespace", ns, rest, &rule)
}

/// Checks a topic name, absolute (`/slicc/introspective`) or relative (`odom`, resolved in the
/// node's namespace); `~` (the node's private namespace) may open it.
pub fn check_topic(topic: &str) -> Result<(), String> {
    let rule = format!(
        "ROS 2 allows tokens joined by `/` (an optional leading `/` or `~/`), each {TOKEN_RULE}"
    );
    let rest = topic
        .strip_prefix("~/")
        .or_else(|| topic.strip_prefix('/'))
        .unwrap_or(topic);
    if rest.is_empty() {
        return Err(format!("topic `{topic}` names nothing: {rule}"));
    }
    check_tokens("topic", topic, rest, &rule)
}

/// Checks `rest`, the part of the `what` named `name` after its prefix: tokens joined by `/`,
/// none empty, no `/` at the end.
fn check_tokens(what: &str, name: &str, rest: &str, rule: &str) -> Result<(), String> {
    if rest.ends_with('/') {
        return Err(format!("{what} `{name}` must not end with `/`: {rule}"));
    }
    for token in rest.split('/') {
        check_token(token).map_err(|why| format!("{what} `{name}`: {why}; {rule}"))?;
    }
    Ok(())
}

/// One token: non-empty, `[A-Za-z0-9_]`, not opening with a digit.
fn check_token(token: &str) -> Result<(), String> {
    let Some(first) = token.chars().next() else {
        return Err("it has an empty part (`//`)".into());
    };
    if first.is_ascii_digit() {
        return Err(format!(
            "the part `{token}` starts with the digit `{first}`"
        ));
    }
    if let Some(bad) = token
        .chars()
        .find(|c| !(c.is_ascii_alphanumeric() || *c == '_'))
    {
        return Err(format!("the part `{token}` holds `{bad}`"));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn good_names_pass_and_bad_ones_say_the_rule_they_break() {
        for ns in ["/", "/robot_p", "/locobot_p/mobile_base", "/r2"] {
            check_namespace(ns).unwrap();
        }
        let digit = check_namespace("/1robot").unwrap_err();
        assert!(digit.contains("starts with the digit `1`"), "{digit}");
        assert!(digit.contains("letters, digits and underscores"), "{digit}");
        assert!(
            check_namespace("robot")
                .unwrap_err()
                .contains("must start with `/`")
        );
        assert!(check_namespace("/a//b").unwrap_err().contains("empty part"));
        assert!(check_namespace("/a/").unwrap_err().contains("must not end"));
        assert!(check_namespace("/a-b").unwrap_err().contains("holds `-`"));
        check_node_name("slicc_prosocial").unwrap();
        assert!(check_node_name("a/b").unwrap_err().contains("no `/`"));
        assert!(check_node_name("").unwrap_err().contains("cannot be empty"));
        for topic in ["/slicc/introspective", "odom", "~/cmd_vel", "cmd_vel"] {
            check_topic(topic).unwrap();
        }
        assert!(check_topic("/odom?").unwrap_err().contains("holds `?`"));
        assert!(check_topic("/").unwrap_err().contains("names nothing"));
    }
}
