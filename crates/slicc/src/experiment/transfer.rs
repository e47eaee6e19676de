//! Sim-to-real transfer (paper section V-D): a policy trained on one simulator, evaluated
//! without retraining on others — the kinematic task, the physics simulator with the robot it
//! was trained for (TurtleBot3 Burger), and the physics simulator with a Kobuki or LoCoBot,
//! with and without scaling the state and action spaces. Each target is the trained task
//! with only the simulator, robot and scaling replaced: rewards, thresholds and the greedy
//! evaluation set (the run's evaluation stream) stay the same.

use serde::Serialize;

use super::stats::{mean, wilson_interval};
use crate::env::{RobotProfile, Scaling, Simulator, Simulators, TransportConfig};
use crate::learn::Learner;
use crate::train::eval::{EvalError, EvalReport, TrajectoryStep, evaluate};

/// One environment to evaluate the policy on.
#[derive(Debug, Clone, PartialEq)]
pub struct TransferTarget {
    /// Short name, used in tables and file names (`physics-kobuki-scaled`).
    pub name: String,
    /// The task on this target.
    pub env: TransportConfig,
}

/// The standard targets for a policy trained on `trained`: the kinematic task, then the
/// physics simulator with each built-in robot; the non-training robots unscaled, scaled from
/// the training robot's velocity ranges (`-scaled`, [`Scaling::between`]) and, where it
/// differs from both, fitted to the policy's command ranges (`-fitted`, [`Scaling::fit`]).
/// The training robot is `trained.physics.robot` (the Burger unless the run said otherwise).
pub fn standard_targets(trained: &TransportConfig) -> Vec<TransferTarget> {
    let source = trained.physics.robot.clone();
    let mut targets = vec![TransferTarget {
        name: "kinematic".into(),
        env: TransportConfig {
            simulator: Simulator::Kinematic,
            ..trained.clone()
        },
    }];
    let physics = |robot: &RobotProfile, scaling: Scaling| {
        let mut env = trained.clone();
        env.simulator = Simulator::Physics;
        env.physics.robot = robot.clone();
        env.physics.scaling = scaling;
        env
    };
    targets.push(TransferTarget {
        name: format!("physics-{}", source.name),
        env: physics(&source, trained.physics.scaling),
    });
    for name in RobotProfile::NAMES {
        let robot = RobotProfile::named(name).expect("a built-in name");
        // The training robot (even an edited built-in of the same name) is the row above.
        if robot.name == source.name {
            continue;
        }
        targets.push(TransferTarget {
            name: format!("physics-{name}"),
            env: physics(&robot, Scaling::NONE),
        });
        let scaled = Scaling::between(&source, &robot);
        targets.push(TransferTarget {
            name: format!("physics-{name}-scaled"),
            env: physics(&robot, scaled),
        });
        let fitted = Scaling::fit(trained, &robot);
        if fitted != Scaling::NONE && fitted != scaled {
            targets.push(TransferTarget {
                name: format!("physics-{name}-fitted"),
                env: physics(&robot, fitted),
            });
        }
    }
    targets
}

/// The policy's results on one target.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct TransferRow {
    /// The target's name.
    pub target: String,
    /// `kinematic` or `physics`.
    pub simulator: &'static str,
    /// The simulated robot (`-` on the kinematic task).
    pub robot: String,
    /// `k_v`, the linear-velocity scaling.
    pub scale_linear: f64,
    /// `k_w`, the angular-velocity scaling.
    pub scale_angular: f64,
    /// The target equals the task the policy was trained on.
    pub trained_here: bool,
    /// Lower end of the 95% Wilson interval of the success ratio.
    pub success_low: f64,
    /// Upper end of that interval.
    pub success_high: f64,
    /// The greedy evaluation.
    pub report: EvalReport,
}

/// Evaluates `learner` greedily on `target` for `episodes` episodes from the evaluation stream
/// of `seed`, returning the row and the first episode's trajectory. The robots are as they
/// were after `trained_episodes` (a malfunction in the target's config may have started).
/// `simulators` build the target (its physics targets need `slicc_physics::simulators()`).
pub fn evaluate_target(
    simulators: &Simulators,
    target: &TransferTarget,
    trained: &TransportConfig,
    learner: &mut dyn Learner,
    episodes: usize,
    seed: u64,
    trained_episodes: usize,
) -> Result<(TransferRow, Vec<TrajectoryStep>), EvalError> {
    let (report, trajectory) = evaluate(
        simulators,
        &target.env,
        learner,
        episodes,
        seed,
        trained_episodes,
    )?;
    let (success_low, success_high) = wilson_interval(report.successes, report.episodes);
    let env = &target.env;
    let (robot, scaling) = match env.simulator {
        Simulator::Physics => (env.physics.robot.name.clone(), env.physics.scaling),
        Simulator::Kinematic => ("-".into(), Scaling::NONE),
    };
    let row = TransferRow {
        target: target.name.clone(),
        simulator: env.simulator.name(),
        robot,
        scale_linear: scaling.linear,
        scale_angular: scaling.angular,
        trained_here: env == trained,
        success_low,
        success_high,
        report,
    };
    Ok((row, trajectory))
}

/// The rows as a Markdown table.
pub fn markdown(rows: &[TransferRow]) -> String {
    let mut s = String::from(
        "| target | robot | k_v | k_w | success ratio [95% CI] | episode reward ± 95% CI | \
         length | dropped | (1) formation | (2) target |\n\
         |---|---|---|---|---|---|---|---|---|---|\n",
    );
    for r in rows {
        let e = &r.report;
        s.push_str(&format!(
            "| {}{} | {} | {:.3} | {:.3} | {:.2} [{:.2}, {:.2}] | {:.1} ± {:.1} | {:.1} | {} | {} | {} |\n",
            r.target,
            if r.trained_here { " (trained)" } else { "" },
            r.robot,
            r.scale_linear,
            r.scale_angular,
            e.success_ratio,
            r.success_low,
            r.success_high,
            e.reward_mean,
            e.reward_ci95,
            e.length_mean,
            e.dropped,
            e.failed_formation,
            e.failed_target,
        ));
    }
    s
}

/// Several runs' rows (one `(name, rows)` per run) as a Markdown table per target, matched by
/// target name in the first run's order (targets missing from a run are left out of its
/// means): mean success ratio and reward over the runs, each run's success ratio, and the
/// episodes that dropped the object.
pub fn summary_markdown(runs: &[(String, Vec<TransferRow>)]) -> String {
    let mut s = String::from(
        "| target | runs | mean success ratio | per run | mean episode reward | dropped |\n\
         |---|---|---|---|---|---|\n",
    );
    let Some((_, first)) = runs.first() else {
        return s;
    };
    for row in first {
        let rows: Vec<&TransferRow> = runs
            .iter()
            .filter_map(|(_, r)| r.iter().find(|x| x.target == row.target))
            .collect();
        let success = mean(
            &rows
                .iter()
                .map(|r| r.report.success_ratio)
                .collect::<Vec<_>>(),
        );
        let reward = mean(
            &rows
                .iter()
                .map(|r| r.report.reward_mean)
                .collect::<Vec<_>>(),
        );
        let per_run: Vec<String> = rows
            .iter()
            .map(|r| format!("{:.2}", r.report.success_ratio))
            .collect();
        let dropped: usize = rows.iter().map(|r| r.report.dropped).sum();
        let episodes: usize = rows.iter().map(|r| r.report.episodes).sum();
        s.push_str(&format!(
            "| {} | {} | {:.3} | {} | {:.1} | {} of {} |\n",
            row.target,
            rows.len(),
            success,
            per_run.join(" "),
            reward,
            dropped,
            episodes
        ));
    }
    s
}

/// The rows as CSV (one header line).
pub fn csv(rows: &[TransferRow]) -> String {
    let mut s = String::from(
        "target,simulator,robot,scale_linear,scale_angular,trained_here,episodes,successes,\
         success_ratio,success_low,success_high,reward_mean,reward_ci95,reward_std,length_mean,\
         dropped,failed_formation,failed_target,failed_length\n",
    );
    for r in rows {
        let e = &r.report;
        s.push_str(&format!(
            "{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{}\n",
            r.target,
            r.simulator,
            r.robot,
            r.scale_linear,
            r.scale_angular,
            r.trained_here,
            e.episodes,
            e.successes,
            e.success_ratio,
            r.success_low,
            r.success_high,
            e.reward_mean,
            e.reward_ci95,
            e.reward_std,
            e.length_mean,
            e.dropped,
            e.failed_formation,
            e.failed_target,
            e.failed_length,
        ));
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn standard_targets_cover_every_robot_scaled_and_not() {
        let trained = TransportConfig::default();
        let t = standard_targets(&trained);
        let names: Vec<&str> = t.iter().map(|t| t.name.as_str()).collect();
        assert_eq!(
            names,
            [
                "kinematic",
                "physics-burger",
                "physics-kobuki",
                "physics-kobuki-scaled",
                "physics-locobot",
                "physics-locobot-scaled",
                "physics-locobot-fitted"
            ]
        );
        assert_eq!(t[0].env, trained);
        let scaled = &t[3].env.physics.scaling;
        assert!((scaled.linear - 0.70 / 0.22).abs() < 1e-12);
        assert_eq!(t[2].env.physics.scaling, Scaling::NONE);
        // Only the simulator, robot and scaling change: the task is the same.
        for target in &t {
            assert_eq!(target.env.reward, trained.reward);
            assert_eq!(target.env.episode, trained.episode);
            assert_eq!(target.env.target, trained.target);
        }
    }
}
