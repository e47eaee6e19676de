//! `slicc inspect`: one decision of a trained run, laid open.

use std::path::PathBuf;
use std::process::ExitCode;

use clap::Args;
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

/// The robots' states from `--obs`, each heading wrapped to `(-π, π]` as the task observes it,
/// then, through a doorway (`doorway`), the gap's jambs in P's frame.
fn parse_obs(text: &str, agents: &[&str], doorway: bool) -> Result<Vec<f32>, String> {
    let parts: Vec<&str> = text.split(',').map(str::trim).collect();
    let robots = 4 * agents.len();
    let jambs = if doorway {
        slicc::env::doorway::OBSERVED
    } else {
        0
    };
    let want = robots + jambs;
    if parts.len() != want {
        let gap = if doorway {
            ", then the gap's jambs in P's frame (x_left,y_left,x_right,y_right)"
        } else {
            ""
        };
        return Err(format!(
            "--obs needs {want} comma-separated numbers (x,y,theta,v of {}{gap}), got {}",
            agents.join(" then of "),
            parts.len()
        ));
    }
    let mut out = vec![0.0f32; want];
    for (k, p) in parts.iter().enumerate() {
        let name = if k < robots {
            format!("{}_{}", ["x", "y", "theta", "v"][k % 4], agents[k / 4])
        } else {
            ["x_left", "y_left", "x_right", "y_right"][k - robots].to_owned()
        };
        let v: f32 = p
            .parse()
            .map_err(|_| format!("--obs: {name} = `{p}` is not a number"))?;
        if !v.is_finite() {
            return Err(format!("--obs: {name} = {p} must be finite"));
        }
        out[k] = if k < robots && k % 4 == 2 {
            slicc::env::dynamics::wrap_angle(v as f64) as f32
        } else {
            v
        };
    }
    Ok(out)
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
    let sees_all = config.task.leader_observes.definite() == slicc::env::LeaderObserves::All;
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
            if k == 0 && config.task.leader_observes == slicc::env::LeaderObserves::State {
                // task.leader_observes = "state": P's view is the task's global state.
                return format!("{} ({}): the task's state, {size}", r.name, r.role);
            }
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
    let most = recorded.iter().map(|r| r.action_count).max().unwrap_or(0);
    let names = (0..most).map(|k| k.to_string()).collect();
    let mut v = decision.to_json_named(&roles, names);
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
    let wrapped = parse_obs(&a.obs, agents, config.env.doorway.enabled)?;
    let actions = config.env.actions;
    let name = |k: usize| actions.name(k);
    // o^P is every robot's state (and the gap, through a doorway); each follower observes
    // its own, and with env.grip_sense its link to P, computed from the states as the task
    // computes it.
    let robots: Vec<slicc::env::RobotState> = wrapped[..4 * agents.len()]
        .chunks(4)
        .map(|s| slicc::env::RobotState {
            x: s[0] as f64,
            y: s[1] as f64,
            theta: s[2] as f64,
            v: s[3] as f64,
        })
        .collect();
    let formation = slicc::env::Formation::of(&config.env);
    let senses = slicc::env::task::Senses {
        door: None,
        grip: config.env.grip_sense.then_some(&formation),
    };
    let specs = slicc::env::task::agent_specs(&config.env);
    let followers: Vec<Vec<f32>> = (1..agents.len())
        .map(|k| {
            let mut o = vec![0.0; specs[k].observation_size];
            slicc::env::task::observe(&robots, senses, k, &mut o);
            o
        })
        .collect();
    let mut obs: Vec<&[f32]> = vec![&wrapped];
    obs.extend(followers.iter().map(Vec::as_slice));
    let decision = learner.explain(&obs)?;
    if a.json {
        let v = decision.to_json(agents, &actions);
        println!("{}", serde_json::to_string_pretty(&v)?);
        return Ok(ExitCode::SUCCESS);
    }
    let numbers = |o: &[f32]| o.iter().map(f32::to_string).collect::<Vec<_>>().join(", ");
    let seen: Vec<String> = agents
        .iter()
        .zip(&obs)
        .map(|(agent, o)| format!("o^{agent} = ({})", numbers(o)))
        .collect();
    println!("{}", seen.join("   "));
    println!("{}: {}", config.learner, config.learner.summary());
    print!("{}", decision.to_text(agents, &name));
    Ok(ExitCode::SUCCESS)
}
