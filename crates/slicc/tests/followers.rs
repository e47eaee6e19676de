//! One leader and several followers (`env.followers`): the team's start, observations and
//! rewards against docs/task.md, SLiCC's k-follower targets against a brute-force evaluation
//! of eqs. 10-12, its best-reply action against eq. 6, and determinism of every learner that
//! takes followers.

use slicc::env::dynamics::{RobotState, distance};
use slicc::env::{Formation, MultiAgentEnv, RewardPrototype, TransportConfig, TransportEnv};
use slicc::game::{PayoffMatrix, argmax, solve};
use slicc::learn::{Batch, LeaderChoice, LearnConfig, Learner, LearnerKind, Slicc, build};
use slicc::train::EpisodeRunner;

fn team(followers: usize) -> TransportConfig {
    TransportConfig {
        followers,
        ..TransportConfig::default()
    }
}

fn at(x: f64, y: f64) -> RobotState {
    RobotState {
        x,
        y,
        theta: 0.0,
        v: 0.0,
    }
}

#[test]
fn a_team_starts_at_its_places_and_each_robot_observes_as_specified() {
    for k in [2, 3] {
        let config = team(k);
        let places = Formation::of(&config).places().to_vec();
        let mut env = TransportEnv::new(config, 4).unwrap();
        let agents = env.agents().to_vec();
        assert_eq!(agents.len(), k + 1);
        assert_eq!(agents[0].observation_size, 4 * (k + 1));
        assert!(agents[1..].iter().all(|a| a.observation_size == 4));
        assert_eq!(agents[1].name, "I1");
        for _ in 0..20 {
            env.reset(None);
            let robots = env.robots().to_vec();
            let p = robots[0];
            for (j, s) in robots.iter().enumerate().skip(1) {
                // Each coordinate of both jittered by at most 0.05 m.
                assert!(
                    (s.x - p.x - places[j][0]).abs() <= 0.1 + 1e-12,
                    "{robots:?}"
                );
                assert!(
                    (s.y - p.y - places[j][1]).abs() <= 0.1 + 1e-12,
                    "{robots:?}"
                );
            }
            let mut o_p = vec![0.0; 4 * (k + 1)];
            env.observe(0, &mut o_p);
            let all: Vec<f32> = robots
                .iter()
                .flat_map(|s| s.to_array())
                .map(|v| v as f32)
                .collect();
            assert_eq!(o_p, all);
            for (j, s) in robots.iter().enumerate().skip(1) {
                let mut o = [0.0f32; 4];
                env.observe(j, &mut o);
                assert_eq!(o, s.to_array().map(|v| v as f32));
            }
        }
    }
}

#[test]
fn the_formation_term_averages_every_pair_and_the_worst_pair_drops_the_object() {
    let mut config = team(2);
    config.noise = slicc::env::config::NoiseConfig::zero();
    let mut env = TransportEnv::new(config, 0).unwrap();
    // The triangle exactly: every pair 0.5 m apart.
    let h = 0.5 * 3f64.sqrt() / 2.0;
    env.set_robots(&[at(0.0, 0.25), at(0.0, -0.25), at(-h, 0.0)]);
    let mut r = [0.0; 3];
    env.step(&[0, 0, 0], &mut r).unwrap();
    assert!(env.info().terms.interaction.abs() < 1e-12);
    assert!(env.info().distance_error < 1e-12);
    // I_2 0.15 m further back: its two links stretch; the worst is within the drop limit.
    let robots = [at(0.0, 0.25), at(0.0, -0.25), at(-h - 0.15, 0.0)];
    env.set_robots(&robots);
    let s = env.step(&[0, 0, 0], &mut r).unwrap();
    let e = |a: usize, b: usize| (distance(&robots[a], &robots[b]) - 0.5).abs();
    let info = env.info();
    assert!((info.terms.interaction + (e(0, 1) + e(0, 2) + e(1, 2)) / 3.0).abs() < 1e-12);
    assert!((info.distance_error - e(0, 2).max(e(1, 2))).abs() < 1e-12);
    assert!(!s.terminated && info.distance_error > 0.1);
    // 0.25 m back: beyond the 0.2 m that drops the object.
    env.set_robots(&[at(0.0, 0.25), at(0.0, -0.25), at(-h - 0.25, 0.0)]);
    assert!(env.step(&[0, 0, 0], &mut r).unwrap().terminated);
}

#[test]
fn each_follower_earns_its_own_goal_and_preference_and_the_team_reward_counts_all() {
    for proto in [RewardPrototype::RpAlpha, RewardPrototype::Global] {
        let config = TransportConfig {
            reward: proto,
            ..team(3)
        };
        let mut env = TransportEnv::new(config, 2).unwrap();
        env.reset(None);
        let mut r = [0.0; 4];
        // P faster (a preference penalty), I_1 turns, I_2 slower, I_3 nothing.
        env.step(&[4, 7, 1, 0], &mut r).unwrap();
        let t = env.info().terms;
        assert_eq!(t.preference[..4], [-0.02, 0.05, -0.02, 0.05]);
        match proto {
            RewardPrototype::RpAlpha => {
                assert_eq!(r[0], t.goal[0] + t.interaction + t.preference[0]);
                for (j, &r_j) in r.iter().enumerate().skip(1) {
                    assert_eq!(r_j, t.goal[j] + t.preference[j], "follower {j}");
                }
            }
            _ => {
                let g =
                    t.interaction + t.goal.iter().sum::<f64>() + t.preference.iter().sum::<f64>();
                assert!(r.iter().all(|&x| (x - g).abs() < 1e-12), "{r:?} vs {g}");
            }
        }
    }
}

fn small() -> LearnConfig {
    LearnConfig {
        hidden: 16,
        batch_size: 8,
        replay_capacity: 200,
        target_sync: 1000,
        ..LearnConfig::default()
    }
}

/// A minibatch of `rows` made-up transitions for a team of `agents`' sizes.
fn made_up_batch(agents: &[slicc::env::AgentSpec], rows: usize) -> Batch {
    let sizes: Vec<usize> = agents.iter().map(|a| a.observation_size).collect();
    let mut b = Batch::new(rows, &sizes);
    let mut x = 0.37f32;
    let mut next = || {
        x = (x * 7.13 + 0.29).fract();
        2.0 * x - 1.0
    };
    for k in 0..agents.len() {
        for v in b.obs[k].iter_mut().chain(b.next_obs[k].iter_mut()) {
            *v = next();
        }
        for r in 0..rows {
            b.actions[k][r] = ((next() + 1.0) * 4.4) as usize % 9;
            b.rewards[k][r] = next();
        }
    }
    b.terminated = (0..rows).map(|r| r % 3 == 2).collect();
    b
}

#[test]
fn slicc_targets_with_two_followers_are_eqs_10_to_12_evaluated_in_full() {
    let agents = slicc::env::task::agent_specs(&team(2));
    let config = small();
    let mut l = Slicc::new(&config, &agents, 3);
    let batch = made_up_batch(&agents, 6);
    l.compute_targets(&batch).unwrap();
    // Before any update the target networks are the online ones: evaluate them in full.
    let gamma = config.gamma as f32;
    let nets = l.q_networks().to_vec();
    for row in 0..batch.len {
        let next = |k: usize| {
            let d = agents[k].observation_size;
            batch.next_obs[k][row * d..(row + 1) * d].to_vec()
        };
        let done = batch.terminated[row];
        let mut followers = Vec::new();
        for (j, net) in nets.iter().enumerate().skip(1) {
            let q = net.clone().q_values(&next(j)).to_vec();
            let f = argmax(&q, "Q^I").unwrap(); // eq. 12
            let max = q[f];
            let want = batch.rewards[j][row] + if done { 0.0 } else { gamma * max }; // eq. 11
            let got = l.follower_targets()[j - 1][row];
            assert!(
                (got - want).abs() < 1e-5,
                "ℓ^I_{j} row {row}: {got} vs {want}"
            );
            followers.push(f);
        }
        let q_p = nets[0].clone().q_values(&next(0)).to_vec();
        assert_eq!(q_p.len(), 729);
        let column = followers[0] * 9 + followers[1];
        let best = (0..9)
            .map(|u| q_p[81 * u + column])
            .fold(f32::MIN, f32::max);
        let want = batch.rewards[0][row] + if done { 0.0 } else { gamma * best }; // eq. 10
        let got = l.targets().0[row];
        assert!((got - want).abs() < 1e-5, "ℓ^P row {row}: {got} vs {want}");
    }
}

#[test]
fn the_best_reply_is_the_action_of_eq_6() {
    for k in [1, 2] {
        let agents = slicc::env::task::agent_specs(&team(k));
        let mut paper = Slicc::new(&small(), &agents, 11);
        let best_reply = LearnConfig {
            leader_choice: LeaderChoice::BestReply,
            ..small()
        };
        let mut column = Slicc::new(&best_reply, &agents, 11);
        let batch = made_up_batch(&agents, 50);
        for row in 0..batch.len {
            let obs: Vec<Vec<f32>> = agents
                .iter()
                .enumerate()
                .map(|(j, a)| {
                    let d = a.observation_size;
                    batch.obs[j][row * d..(row + 1) * d].to_vec()
                })
                .collect();
            let views: Vec<&[f32]> = obs.iter().map(Vec::as_slice).collect();
            let (mut a, mut b) = (vec![0; k + 1], vec![0; k + 1]);
            paper.act(&views, 0.0, &mut a).unwrap();
            column.act(&views, 0.0, &mut b).unwrap();
            assert_eq!(a, b, "k = {k}, row {row}");
            // And the paper's action is the stage game's: for one follower, game::solve.
            if k == 1 {
                let (d, q_p, q_i) = paper.decide(&views).unwrap();
                let m = PayoffMatrix::new(&q_p, 9, 9).unwrap();
                assert_eq!(solve(&m, &q_i[0]).unwrap(), d);
                assert_eq!(vec![d.leader, d.best_response], a);
            }
        }
    }
}

/// Five 30-step episodes of `kind` with `followers` followers: the weights and each
/// network's output count.
fn team_run(
    kind: LearnerKind,
    followers: usize,
    config: &LearnConfig,
) -> (Vec<Vec<f32>>, Vec<usize>) {
    let mut env_config = team(followers);
    env_config.episode.max_steps = 30;
    if kind.learns_team_reward() {
        env_config.reward = RewardPrototype::Global;
    }
    let mut env = TransportEnv::new(env_config, 5).unwrap();
    let mut l = build(kind, config, env.agents(), 5);
    let mut runner = EpisodeRunner::new(&env);
    for e in 0..5 {
        runner
            .run(&mut env, l.as_mut(), 0.9f64.powi(e), true, |_, _, _| {})
            .unwrap();
    }
    let nets = l.networks();
    (
        nets.iter().map(|(_, n)| n.params().to_vec()).collect(),
        nets.iter().map(|(_, n)| n.shape().output).collect(),
    )
}

#[test]
fn team_training_is_deterministic_and_the_tables_grow_as_9_to_the_k_plus_1() {
    let sparse = LearnConfig {
        optimizer: slicc::learn::Optimizer::SparseAdam,
        leader_choice: LeaderChoice::BestReply,
        ..small()
    };
    let expected = [
        (LearnerKind::Slicc, vec![729, 9, 9]),
        (LearnerKind::Centralized, vec![729]),
        (LearnerKind::Independent, vec![9, 9, 9]),
        (LearnerKind::Vdn, vec![9, 9, 9]),
    ];
    for (kind, outputs) in expected {
        for config in [small(), sparse.clone()] {
            let (a, shape) = team_run(kind, 2, &config);
            assert_eq!(shape, outputs, "{kind:?}");
            assert_eq!(
                a,
                team_run(kind, 2, &config).0,
                "{kind:?}: same seed, same weights"
            );
        }
    }
}

#[test]
fn vdn_with_two_followers_sums_three_values_in_its_target() {
    let agents = slicc::env::task::agent_specs(&team(2));
    let config = small();
    let mut l = slicc::learn::Vdn::new(&config, &agents, 3);
    let batch = made_up_batch(&agents, 6);
    l.compute_targets(&batch).unwrap();
    // ℓ = r^g + γ Σ_k max_u Q^k(o^k', u), the target networks being the online ones here.
    let gamma = config.gamma as f32;
    let nets = l.q_networks().to_vec();
    assert_eq!(nets.len(), 3);
    for row in 0..batch.len {
        let mut total = 0.0f32;
        for (k, net) in nets.iter().enumerate() {
            let d = agents[k].observation_size;
            let q = net
                .clone()
                .q_values(&batch.next_obs[k][row * d..(row + 1) * d])
                .to_vec();
            total += q.iter().copied().fold(f32::MIN, f32::max);
        }
        let done = batch.terminated[row];
        let want = batch.rewards[0][row] + if done { 0.0 } else { gamma * total };
        let got = l.targets()[row];
        assert!((got - want).abs() < 1e-5, "row {row}: {got} vs {want}");
    }
    // One update moves every network and reports a loss for each.
    let stats = l.update(&batch).unwrap();
    assert!(
        stats.losses[..3]
            .iter()
            .all(|x| x.is_some_and(f32::is_finite))
    );
    assert!(stats.losses[3].is_none());
}
