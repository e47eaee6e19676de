//! `slicc inspect`: one decision of a trained run, laid open.

use std::path::PathBuf;
use std::process::ExitCode;

use clap::Args;
use slicc::learn::Decision;
use slicc::train::run::load_trained;

use crate::CliResult;

/// Show one greedy decision: the Q-values behind it and, for SLiCC, the stage game (eqs. 5-7):
/// P's expected pair, I's best response, P's chosen action and the value gap of eq. 6. With
/// more followers (`env.followers`), each follower's best response and P's payoffs against
/// them (its slice of the joint table).
#[derive(Debug, Args)]
pub struct InspectArgs {
    /// The run directory.
    #[arg(long, value_name = "DIR")]
    run: PathBuf,
    /// Both robots' states: x_P,y_P,theta_P,v_P,x_I,y_I,theta_I,v_I (m, rad, m/s); with k
    /// followers 4 (k + 1) numbers, P's state then each follower's.
    #[arg(long, value_name = "8 NUMBERS", allow_hyphen_values = true)]
    obs: String,
    /// Print JSON instead of tables.
    #[arg(long)]
    json: bool,
}

/// The robots' states from `--obs`, each heading wrapped to `(-π, π]` as the task observes it.
fn parse_obs(text: &str, agents: &[&str]) -> Result<Vec<f32>, String> {
    let parts: Vec<&str> = text.split(',').map(str::trim).collect();
    let want = 4 * agents.len();
    if parts.len() != want {
        return Err(format!(
            "--obs needs {want} comma-separated numbers (x,y,theta,v of {}), got {}",
            agents.join(" then of "),
            parts.len()
        ));
    }
    let mut out = vec![0.0f32; want];
    for (k, p) in parts.iter().enumerate() {
        let name = format!("{}_{}", ["x", "y", "theta", "v"][k % 4], agents[k / 4]);
        let v: f32 = p
            .parse()
            .map_err(|_| format!("--obs: {name} = `{p}` is not a number"))?;
        if !v.is_finite() {
            return Err(format!("--obs: {name} = {p} must be finite"));
        }
        out[k] = if k % 4 == 2 {
            slicc::env::dynamics::wrap_angle(v as f64) as f32
        } else {
            v
        };
    }
    Ok(out)
}

fn table(
    q: &[f32],
    rows: usize,
    cols: usize,
    name: &dyn Fn(usize) -> String,
    mark: (usize, usize),
) -> String {
    let mut s = format!("{:>8}", "P \\ I");
    for c in 0..cols {
        s.push_str(&format!("{:>9}", name(c)));
    }
    s.push('\n');
    for r in 0..rows {
        s.push_str(&format!("{:>8}", name(r)));
        for c in 0..cols {
            let star = if (r, c) == mark { "*" } else { " " };
            s.push_str(&format!("{:>8.3}{star}", q[r * cols + c]));
        }
        s.push('\n');
    }
    s
}

fn vector(q: &[f32], name: &dyn Fn(usize) -> String, mark: usize) -> String {
    q.iter()
        .enumerate()
        .map(|(k, v)| format!("{}{}={v:.3}", if k == mark { "*" } else { "" }, name(k)))
        .collect::<Vec<_>>()
        .join("  ")
}

/// A run of a task of the user's own: `--obs` is every agent's own observation, leader first
/// (P's view when it sees every agent); the decision is printed as JSON.
fn custom_task(
    a: &InspectArgs,
    config: &slicc::train::RunConfig,
    learner: &mut dyn slicc::learn::Learner,
) -> CliResult {
    let recorded = &config.task.agents;
    let follower_sizes: usize = recorded[1..].iter().map(|r| r.observation_size).sum();
    let sees_all = config.task.leader_observes == slicc::env::LeaderObserves::All;
    let own_p = if sees_all {
        recorded[0].observation_size - follower_sizes
    } else {
        recorded[0].observation_size
    };
    let values: Vec<f32> = a
        .obs
        .split(',')
        .map(|v| v.trim().parse::<f32>().ok().filter(|v| v.is_finite()))
        .collect::<Option<_>>()
        .ok_or_else(|| format!("--obs {:?}: every value must be a finite number", a.obs))?;
    let layout: Vec<String> = recorded
        .iter()
        .enumerate()
        .map(|(k, r)| {
            let size = if k == 0 { own_p } else { r.observation_size };
            format!("{} ({}): {size}", r.name, r.role)
        })
        .collect();
    if values.len() != own_p + follower_sizes {
        return Err(format!(
            "--obs has {} values; task {:?} needs {}, each agent's own observation, leader first: {}",
            values.len(),
            config.task.name,
            own_p + follower_sizes,
            layout.join(", ")
        )
        .into());
    }
    let mut obs: Vec<&[f32]> = vec![if sees_all { &values } else { &values[..own_p] }];
    let mut at = own_p;
    for r in &recorded[1..] {
        obs.push(&values[at..at + r.observation_size]);
        at += r.observation_size;
    }
    let decision = learner.explain(&obs)?;
    let roles: Vec<&str> = recorded.iter().map(|r| r.role.as_str()).collect();
    let columns = recorded[1].action_count;
    let most = recorded.iter().map(|r| r.action_count).max().unwrap_or(0);
    let names = (0..most).map(|k| k.to_string()).collect();
    let mut v = decision.to_json_named(&roles, columns, names);
    v["task"] = serde_json::json!(config.task.name);
    v["agent_names"] = serde_json::json!(recorded.iter().map(|r| &r.name).collect::<Vec<_>>());
    if !a.json {
        println!("task {:?}: {}", config.task.name, layout.join(", "));
    }
    println!("{}", serde_json::to_string_pretty(&v)?);
    Ok(ExitCode::SUCCESS)
}

pub fn run(a: InspectArgs) -> CliResult {
    let (config, mut learner) = load_trained(&a.run)?;
    if !config.task.is_transport() {
        return custom_task(&a, &config, learner.as_mut());
    }
    let agents = slicc::env::task::agent_names(config.env.followers);
    let wrapped = parse_obs(&a.obs, agents)?;
    let actions = config.env.actions;
    let n = actions.count();
    let name = |k: usize| actions.name(k);
    // o^P is every robot's state; each follower observes its own.
    let mut obs: Vec<&[f32]> = vec![&wrapped];
    obs.extend(wrapped[4..].chunks(4));
    let decision = learner.explain(&obs)?;
    if a.json {
        let v = decision.to_json(agents, &actions);
        println!("{}", serde_json::to_string_pretty(&v)?);
        return Ok(ExitCode::SUCCESS);
    }
    if config.env.followers > 1 {
        team(&decision, agents, &name, n);
        return Ok(ExitCode::SUCCESS);
    }
    println!(
        "o^P = ({})   o^I = ({})",
        wrapped
            .iter()
            .map(|v| format!("{v}"))
            .collect::<Vec<_>>()
            .join(", "),
        wrapped[4..]
            .iter()
            .map(|v| format!("{v}"))
            .collect::<Vec<_>>()
            .join(", ")
    );
    // Each learner's tables and reasoning; then the joint action played, with why.
    let joint_tables = |q_p: &[f32], q_i: &[f32], joint: (usize, usize)| {
        println!("\nQ^P(o^P, a^P, a^I)  (rows: P's action, columns: I's; * = played)");
        print!("{}", table(q_p, n, n, &name, joint));
        println!("\nQ^I(o^I, a^P, a^I)");
        print!("{}", table(q_i, n, n, &name, joint));
    };
    let own_vectors = |q_p: &[f32], q_i: &[f32], joint: (usize, usize)| {
        println!("\nQ^P(o^P, a^P)  {}", vector(q_p, &name, joint.0));
        println!("Q^I(o^I, a^I)  {}", vector(q_i, &name, joint.1));
    };
    let joint = decision.joint();
    let why = match &decision {
        Decision::Slicc {
            q_p,
            q_i,
            decision: d,
            ..
        } => {
            let q_i = &q_i[0];
            println!(
                "\nQ^P(o^P, a^P, a^I)  (rows: P's action, columns: I's; * = expected pair, eq. 5)"
            );
            print!("{}", table(q_p, n, n, &name, d.expected));
            println!(
                "\nQ^I(o^I, a^I)  (* = best response, eq. 7)\n  {}",
                vector(q_i, &name, d.best_response)
            );
            println!(
                "\neq. 5  P's expected pair   (a^P_e, a^I_e) = ({}, {}), Q^P = {:.4}",
                name(d.expected.0),
                name(d.expected.1),
                q_p[d.expected.0 * n + d.expected.1]
            );
            println!(
                "eq. 7  I's best response    a^I = {}",
                name(d.best_response)
            );
            println!(
                "eq. 6  P's action           a^P = {}  (Q^P(a^P, a^I) = {:.4}, gap {:.4})",
                name(d.leader),
                q_p[d.leader * n + d.best_response],
                d.gap
            );
            String::new()
        }
        Decision::Centralized { q, joint } => {
            println!("\nQ(o^P, a^P, a^I)  (rows: P's action, columns: I's; * = joint argmax)");
            print!("{}", table(q, n, n, &name, (joint[0], joint[1])));
            String::new()
        }
        Decision::Independent { q, joint } => {
            own_vectors(&q[0], &q[1], (joint[0], joint[1]));
            String::new()
        }
        Decision::Nash {
            q_p,
            q_i,
            row,
            col,
            joint,
        } => {
            joint_tables(q_p, q_i, *joint);
            let mix = |p: &[f64]| {
                p.iter()
                    .enumerate()
                    .filter(|(_, v)| **v > 0.0)
                    .map(|(k, v)| format!("{} {v:.3}", name(k)))
                    .collect::<Vec<_>>()
                    .join(", ")
            };
            println!(
                "\nNash equilibrium: P plays {}; I plays {}",
                mix(row),
                mix(col)
            );
            "  (each robot's most probable action)".to_owned()
        }
        Decision::BiLevel {
            q_p,
            q_i,
            responses,
            joint,
        } => {
            joint_tables(q_p, q_i, *joint);
            let br: Vec<String> = responses
                .iter()
                .enumerate()
                .map(|(u, r)| format!("{} -> {}", name(u), name(*r)))
                .collect();
            println!(
                "\nI's best response to each of P's actions: {}",
                br.join(", ")
            );
            "  (P's action whose response pays it most)".to_owned()
        }
        Decision::Vdn { q_p, q_i, joint } => {
            own_vectors(q_p, q_i, *joint);
            format!("  (Q_tot = Q^P + Q^I = {:.4})", q_p[joint.0] + q_i[joint.1])
        }
        Decision::Scripted { joint } => {
            println!(
                "scripted: (a^P, a^I) = ({}, {})",
                name(joint[0]),
                name(joint[1])
            );
            return Ok(ExitCode::SUCCESS);
        }
    };
    println!(
        "played: (a^P, a^I) = ({}, {}){why}",
        name(joint[0]),
        name(joint[1])
    );
    Ok(ExitCode::SUCCESS)
}

/// A team's decision (more than one follower): each follower's payoffs and best response,
/// P's slice of its joint table against them, and the joint action played. P's and the
/// centralized learner's whole tables have 9^(k+1) values, too many to print; `--json` has
/// them as one flat list (index `game::team::joint_index`).
fn team(decision: &Decision, agents: &[&str], name: &dyn Fn(usize) -> String, n: usize) {
    let joint = decision.joint();
    let names = |a: &[usize]| a.iter().map(|&k| name(k)).collect::<Vec<_>>().join(", ");
    let tuple = agents.join(", a^");
    match decision {
        Decision::Slicc {
            q_p,
            q_i,
            decision: d,
            expected,
            responses,
        } => {
            let columns = q_p.len() / n;
            // Q^P(o^P, u, b_1, .., b_k) for every u: the column eq. 6 searches.
            let slice = decision.leader_slice(n).expect("a SLiCC decision");
            for (j, q) in q_i.iter().enumerate() {
                println!(
                    "Q^{}(o^{0}, a)  (* = best response, eq. 7)\n  {}",
                    agents[j + 1],
                    vector(q, name, responses[j])
                );
            }
            println!(
                "\nQ^P(o^P, a^P, b_1..b_k)  (P's slice against the best responses; * = played, eq. 6)\n  {}",
                vector(&slice, name, d.leader)
            );
            println!(
                "\neq. 5  P's expected joint action (a^{tuple}) = ({}), Q^P = {:.4}",
                names(expected),
                q_p[d.expected.0 * columns + d.expected.1]
            );
            println!(
                "eq. 7  the followers' best responses   ({})",
                names(responses)
            );
            println!(
                "eq. 6  P's action  a^P = {}  (Q^P = {:.4}, gap {:.4})",
                name(d.leader),
                slice[d.leader],
                d.gap
            );
        }
        Decision::Centralized { q, .. } => {
            let best = slicc::game::team::joint_index(&joint, &vec![n; joint.len()]);
            println!("Q(o^P, a^{tuple}): joint argmax {:.4}", q[best]);
        }
        Decision::Independent { q, .. } => {
            for (k, q) in q.iter().enumerate() {
                println!("Q^{}(o^{0}, a)  {}", agents[k], vector(q, name, joint[k]));
            }
        }
        _ => {}
    }
    println!("played: (a^{tuple}) = ({})", names(&joint));
}
