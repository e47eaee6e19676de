//! The learners: targets against hand computation, learning on one-state games whose outcome is
//! known, and bit-for-bit determinism.

use slicc::env::{MatrixGame, MultiAgentEnv, TransportConfig, TransportEnv};
use slicc::learn::{
    Batch, BiDqn, Centralized, FollowerSource, Independent, LearnConfig, Learner, LearnerKind,
    NashDqn, Slicc, Vdn, build,
};
use slicc::nn::Mlp;
use slicc::train::EpisodeRunner;

fn small(batch: usize, target_sync: usize) -> LearnConfig {
    LearnConfig {
        hidden: 4,
        batch_size: batch,
        replay_capacity: 100,
        gamma: 0.9,
        target_sync,
        ..LearnConfig::default()
    }
}

/// `[W1ᵀ | b1 | W2 | b2]` for a 4-unit hidden layer (`W1ᵀ` is input x hidden).
fn set(net: &mut Mlp, w1: &[f32], b1: &[f32], w2: &[f32], b2: &[f32]) {
    let p: Vec<f32> = [w1, b1, w2, b2].concat();
    *net = Mlp::from_params(net.shape(), &p).expect("the network's shape");
}

/// P: `Q^P(o, u, j) = 0.05 j - 0.1 |u - j|` whatever `o` (so column j's maximum is 0.05 j).
fn p_table() -> Vec<f32> {
    (0..81)
        .map(|k| {
            let (u, j) = ((k / 9) as f32, (k % 9) as f32);
            0.05 * j - 0.1 * (u - j).abs()
        })
        .collect()
}

/// I: `Q^I(o, u) = c_u + w_u tanh(o_0)` with `c = (0, 0.1, 0, ...)`, `w = (0, 0, 1, -1, 0, ...)`.
fn set_i(net: &mut Mlp, flip: bool) {
    let mut w1 = vec![0.0; 16];
    w1[0] = 1.0; // h_0 = tanh(o_0)
    let mut w2 = vec![0.0; 36];
    let s = if flip { -1.0 } else { 1.0 };
    w2[2 * 4] = s;
    w2[3 * 4] = -s;
    let mut b2 = vec![0.0; 9];
    b2[1] = 0.1;
    set(net, &w1, &[0.0; 4], &w2, &b2);
}

fn set_p(net: &mut Mlp) {
    set(
        net,
        &[0.0; 32],
        &[0.5, 0.0, 0.0, 0.0],
        &vec![0.0; 81 * 4],
        &p_table(),
    );
}

/// Four transitions whose next observations put I's greedy action at 2, 3, 1 and 2.
fn hand_batch() -> Batch {
    let mut b = Batch::new(4, &[8, 4]);
    let next_x = [2.0, -2.0, 0.0, 2.0];
    for (row, &x) in next_x.iter().enumerate() {
        b.next_obs[1][row * 4] = x;
        b.next_obs[0][row * 8 + 4] = x;
    }
    b.rewards[0] = vec![1.0, 0.5, -0.2, 3.0];
    b.rewards[1] = vec![-1.0, 0.2, 0.3, 4.0];
    b.terminated = vec![false, false, false, true];
    b
}

#[test]
fn slicc_targets_match_hand_computation() {
    let agents = TransportEnv::new(TransportConfig::default(), 0)
        .unwrap()
        .agents()
        .to_vec();
    let mut l = Slicc::new(&small(4, 0), &agents, 0);
    {
        let mut nets = l.networks_mut();
        set_p(nets[0].1);
        set_i(nets[1].1, false);
    }
    l.compute_targets(&hand_batch()).unwrap();
    let (tp, ti) = l.targets();
    let t2 = 2.0f64.tanh() as f32;
    // Row 0: F^I = 2, max_u Q^P(·, u, 2) = 0.10, max Q^I = tanh 2.
    // Row 1: F^I = 3 → 0.15.  Row 2: o_0 = 0 → Q^I = (0, 0.1, 0, ...), F^I = 1 → 0.05.
    // Row 3: terminal: the rewards alone.
    let want_p = [1.0 + 0.9 * 0.10, 0.5 + 0.9 * 0.15, -0.2 + 0.9 * 0.05, 3.0];
    let want_i = [-1.0 + 0.9 * t2, 0.2 + 0.9 * t2, 0.3 + 0.9 * 0.1, 4.0];
    for r in 0..4 {
        assert!(
            (tp[r] - want_p[r]).abs() < 1e-5,
            "P row {r}: {} vs {}",
            tp[r],
            want_p[r]
        );
        assert!(
            (ti[r] - want_i[r]).abs() < 1e-5,
            "I row {r}: {} vs {}",
            ti[r],
            want_i[r]
        );
    }
}

#[test]
fn follower_source_selects_which_network_predicts_i() {
    let agents = TransportEnv::new(TransportConfig::default(), 0)
        .unwrap()
        .agents()
        .to_vec();
    let run = |source: FollowerSource| {
        let config = LearnConfig {
            follower_source: source,
            ..small(4, 1000)
        };
        let mut l = Slicc::new(&config, &agents, 0);
        {
            let mut nets = l.networks_mut();
            set_p(nets[0].1);
            set_i(nets[1].1, false);
        }
        l.sync_targets();
        // Now change only I's online network: its greedy action at o_0 = 2 becomes 3.
        set_i(l.networks_mut()[1].1, true);
        l.compute_targets(&hand_batch()).unwrap();
        l.targets().0.to_vec()
    };
    let online = run(FollowerSource::Online);
    let target = run(FollowerSource::Target);
    // Row 0 (o_0 = 2): online I now prefers 3 → 0.15; target I still prefers 2 → 0.10.
    assert!((online[0] - (1.0 + 0.9 * 0.15)).abs() < 1e-5, "{online:?}");
    assert!((target[0] - (1.0 + 0.9 * 0.10)).abs() < 1e-5, "{target:?}");
}

#[test]
fn centralized_target_maximises_over_all_joint_actions() {
    let agents = TransportEnv::new(TransportConfig::default(), 0)
        .unwrap()
        .agents()
        .to_vec();
    let mut l = Centralized::new(&small(4, 0), &agents, 0);
    set_p(l.networks_mut()[0].1);
    l.compute_targets(&hand_batch()).unwrap();
    // max over the whole table: column 8, row 8: 0.4. Rewards are agent 0's (r^g).
    let want = [1.0 + 0.9 * 0.4, 0.5 + 0.9 * 0.4, -0.2 + 0.9 * 0.4, 3.0];
    for (g, w) in l.targets().iter().zip(want) {
        assert!((g - w).abs() < 1e-5, "{g} vs {w}");
    }
}

fn matrix_config() -> LearnConfig {
    LearnConfig {
        hidden: 16,
        batch_size: 16,
        replay_capacity: 2000,
        learning_rate: 1e-2,
        target_sync: 0,
        ..LearnConfig::default()
    }
}

/// Trains with uniform exploration (every joint action is tried) and returns the learner.
fn train_on(game: &mut MatrixGame, learner: &mut dyn Learner, episodes: usize) {
    let mut runner = EpisodeRunner::new(game);
    for _ in 0..episodes {
        runner.run(game, learner, 1.0, true, |_, _, _| {}).unwrap();
    }
}

#[rustfmt::skip]
const A: [f64; 9] = [
    1.0, 0.0, 0.2,
    0.3, 0.6, 0.1,
    0.0, 0.5, 0.9,
];

#[test]
fn slicc_reaches_the_stackelberg_outcome_of_a_matrix_game() {
    // P's favourite cell is (0, 0), but I's payoff depends only on its own action and is
    // highest at 2. The stage game predicts: I plays 2, P plays its best reply to 2, row 2.
    let b = [0.1, 0.2, 1.0];
    let reward_i: Vec<f64> = (0..9).map(|k| b[k % 3]).collect();
    let mut game = MatrixGame::new(3, 3, A.to_vec(), reward_i);
    let mut l = Slicc::new(&matrix_config(), game.agents(), 7);
    let obs = ([1.0f32; 2], [1.0f32; 1]);
    let before = l.decide(&[&obs.0, &obs.1]).unwrap().0;
    train_on(&mut game, &mut l, 1500);
    let (d, q_p, q_i) = l.decide(&[&obs.0, &obs.1]).unwrap();
    assert_eq!(d.expected, (0, 0), "Q^P {q_p:?}");
    assert_eq!(d.best_response, 2, "Q^I {q_i:?}");
    assert_eq!(d.joint(), (2, 2));
    // It learned the payoffs themselves, not just their order.
    for (q, a) in q_p.iter().zip(A) {
        assert!((*q as f64 - a).abs() < 0.1, "Q^P {q_p:?}");
    }
    assert_ne!(
        before.joint(),
        (2, 2),
        "the untrained decision should differ (seed 7)"
    );
    // Greedy play now earns the Stackelberg payoffs.
    let mut r = [0.0; 2];
    game.reset(None);
    let mut a = [0; 2];
    l.act(&[&obs.0, &obs.1], 0.0, &mut a).unwrap();
    game.step(&a, &mut r).unwrap();
    assert_eq!(r, [0.9, 1.0]);
}

#[test]
fn centralized_reaches_the_joint_optimum_of_a_team_game() {
    let mut game = MatrixGame::new(3, 3, A.to_vec(), A.to_vec());
    let mut l = Centralized::new(&matrix_config(), game.agents(), 3);
    train_on(&mut game, &mut l, 1500);
    let (joint, _) = l.decide(&[1.0, 1.0]).unwrap();
    assert_eq!(joint, [0, 0]);
}

#[test]
fn independent_learners_each_find_their_own_best_action() {
    let c = [0.2, 0.9, 0.1];
    let b = [0.5, 0.0, 0.3];
    let reward_p: Vec<f64> = (0..9).map(|k| c[k / 3]).collect();
    let reward_i: Vec<f64> = (0..9).map(|k| b[k % 3]).collect();
    let mut game = MatrixGame::new(3, 3, reward_p, reward_i);
    let mut l = Independent::new(&matrix_config(), game.agents(), 5);
    train_on(&mut game, &mut l, 1000);
    let decisions = l.decide(&[&[1.0, 1.0], &[1.0]]).unwrap();
    assert_eq!((decisions[0].0, decisions[1].0), (1, 0));
}

/// Leader `A = [[2, 4], [1, 3]]`, follower `B = [[1, 0], [0, 1]]`: row 0 dominates for P, so
/// the only Nash equilibrium is (0, 0) with payoffs (2, 1); a leader that commits to row 1 is
/// answered with column 1 and gets 3, the Stackelberg outcome (1, 1).
fn commitment_game() -> MatrixGame {
    MatrixGame::new(2, 2, vec![2.0, 4.0, 1.0, 3.0], vec![1.0, 0.0, 0.0, 1.0])
}

#[test]
fn nash_dqn_reaches_the_nash_equilibrium_of_a_general_sum_game() {
    let mut game = commitment_game();
    let mut l = NashDqn::new(&matrix_config(), game.agents(), 4);
    train_on(&mut game, &mut l, 800);
    let (e, q_p, q_i) = l.decide(&[&[1.0, 1.0], &[1.0]]).unwrap();
    assert_eq!(e.pure, Some((0, 0)), "Q^P {q_p:?} Q^I {q_i:?}");
    // Both tables are learnt, each over the joint action.
    for (q, a) in q_p.iter().zip([2.0, 4.0, 1.0, 3.0]) {
        assert!((q - a).abs() < 0.15, "Q^P {q_p:?}");
    }
    for (q, b) in q_i.iter().zip([1.0, 0.0, 0.0, 1.0]) {
        assert!((q - b).abs() < 0.15, "Q^I {q_i:?}");
    }
    // Its targets bootstrap from the equilibrium's values at the next observation (here the
    // same state; no target network in this config): ℓ^k = r^k + γ v^k, the reward alone on
    // a terminal row.
    let mut batch = Batch::new(4, &[2, 1]);
    batch.len = 4;
    batch.rewards = vec![vec![2.0, 4.0, 1.0, 3.0], vec![1.0, 0.0, 0.0, 1.0]];
    batch.terminated = vec![false, true, false, false];
    batch.next_obs = vec![vec![1.0; 8], vec![1.0; 4]];
    l.compute_targets(&batch).unwrap();
    let gamma = matrix_config().gamma as f32;
    let (v_p, v_i) = (e.value_p as f32, e.value_i as f32);
    assert_eq!(
        l.targets().0[..4],
        [2.0 + gamma * v_p, 4.0, 1.0 + gamma * v_p, 3.0 + gamma * v_p]
    );
    assert_eq!(
        l.targets().1[..4],
        [1.0 + gamma * v_i, 0.0, gamma * v_i, 1.0 + gamma * v_i]
    );
}

#[test]
fn bi_dqn_reaches_the_stackelberg_outcome_where_it_differs_from_nash() {
    let mut game = commitment_game();
    let mut l = BiDqn::new(&matrix_config(), game.agents(), 4);
    train_on(&mut game, &mut l, 800);
    let (joint, responses, q_p, q_i) = l.decide(&[&[1.0, 1.0], &[1.0]]).unwrap();
    assert_eq!(responses, [0, 1], "Q^I {q_i:?}");
    assert_eq!(joint, (1, 1), "Q^P {q_p:?}");
}

#[test]
fn vdn_finds_the_optimum_of_a_team_game_that_its_sum_represents() {
    // r^g = c[a^P] + b[a^I]: the sum of one term per robot, which VDN represents exactly.
    let (c, b) = ([0.2, 0.9, 0.1], [0.5, 0.0, 0.7]);
    let team: Vec<f64> = (0..9).map(|k| c[k / 3] + b[k % 3]).collect();
    let mut game = MatrixGame::new(3, 3, team.clone(), team);
    let mut l = Vdn::new(&matrix_config(), game.agents(), 6);
    train_on(&mut game, &mut l, 1000);
    let joint = l.explain(&[&[1.0, 1.0], &[1.0]]).unwrap().joint;
    assert_eq!(joint, [1, 2]);
}

fn transport_run(kind: LearnerKind, seed: u64) -> Vec<Vec<f32>> {
    let config = LearnConfig {
        hidden: 32,
        batch_size: 16,
        replay_capacity: 500,
        target_sync: 50,
        ..LearnConfig::default()
    };
    transport_run_with(kind, seed, &config).0
}

/// 15 short episodes of the transport task: the online weights and the learner's bootstrap
/// cache `(hits, lookups)`.
fn transport_run_with(
    kind: LearnerKind,
    seed: u64,
    config: &LearnConfig,
) -> (Vec<Vec<f32>>, (u64, u64)) {
    let agents = transport_env(kind, seed).agents().to_vec();
    let mut l = build(kind, config, &agents, seed);
    train_episodes(l.as_mut(), kind, seed, 15);
    (
        weights(l.as_ref()),
        slicc::learn::QNetwork::cache_hits_of(l.q_networks()),
    )
}

/// The transport task with 20-step episodes (the global reward for the centralized learner).
fn transport_env(kind: LearnerKind, seed: u64) -> TransportEnv {
    let mut env_config = TransportConfig::default();
    env_config.episode.max_steps = 20;
    if kind.learns_team_reward() {
        env_config.reward = slicc::env::RewardPrototype::Global;
    }
    TransportEnv::new(env_config, seed).unwrap()
}

/// `episodes` episodes of [`transport_env`] with environment seed `env_seed`.
fn train_episodes(l: &mut dyn Learner, kind: LearnerKind, env_seed: u64, episodes: i32) {
    let mut env = transport_env(kind, env_seed);
    let mut runner = EpisodeRunner::new(&env);
    for e in 0..episodes {
        runner
            .run(&mut env, l, 0.99f64.powi(e), true, |_, _, _| {})
            .unwrap();
    }
}

fn weights(l: &dyn Learner) -> Vec<Vec<f32>> {
    l.networks()
        .iter()
        .map(|(_, n)| n.params().to_vec())
        .collect()
}

/// A learning config small enough for tests whose values go stale both ways: a 120-transition
/// buffer that 300 steps overwrite, the target synced every 40 updates; 100 hidden units
/// (a whole 64-wide block and a tail in the kernels).
fn stale_config() -> LearnConfig {
    LearnConfig {
        hidden: 100,
        batch_size: 16,
        replay_capacity: 120,
        target_sync: 40,
        ..LearnConfig::default()
    }
}

#[test]
fn remembered_bootstrap_values_give_the_same_weights_as_recomputed_ones() {
    let config = stale_config();
    let bits = |w: &Vec<Vec<f32>>| -> Vec<u32> { w.concat().iter().map(|x| x.to_bits()).collect() };
    for (kind, follower_source) in [
        (LearnerKind::Slicc, FollowerSource::Online),
        (LearnerKind::Slicc, FollowerSource::Target),
        (LearnerKind::Centralized, FollowerSource::Online),
        (LearnerKind::Independent, FollowerSource::Online),
        (LearnerKind::Vdn, FollowerSource::Online),
    ] {
        let on = LearnConfig {
            follower_source,
            ..config.clone()
        };
        let off = LearnConfig {
            bootstrap_cache: false,
            ..on.clone()
        };
        let (cached, (hits, lookups)) = transport_run_with(kind, 5, &on);
        let (recomputed, (no_hits, _)) = transport_run_with(kind, 5, &off);
        assert_eq!(
            bits(&cached),
            bits(&recomputed),
            "{kind:?} {follower_source:?}"
        );
        assert!(
            hits > lookups / 10 && hits < lookups,
            "{kind:?}: {hits} hits of {lookups}"
        );
        assert_eq!(no_hits, 0);
    }
}

#[test]
fn a_policy_average_leaves_training_as_it_was_and_is_what_the_learner_saves() {
    let bits = |w: Vec<Vec<f32>>| -> Vec<u32> { w.concat().iter().map(|x| x.to_bits()).collect() };
    let online = |l: &mut dyn Learner| -> Vec<u32> {
        bits(
            l.networks_mut()
                .iter()
                .map(|(_, n)| n.params().to_vec())
                .collect(),
        )
    };
    for kind in LearnerKind::ALL {
        let plain = LearnConfig {
            policy_average: 0.0,
            ..stale_config()
        };
        let averaged = LearnConfig {
            policy_average: 0.01,
            ..plain.clone()
        };
        let agents = transport_env(kind, 3).agents().to_vec();
        let mut a = build(kind, &plain, &agents, 3);
        let mut b = build(kind, &averaged, &agents, 3);
        train_episodes(a.as_mut(), kind, 3, 15);
        train_episodes(b.as_mut(), kind, 3, 15);
        // Training acts with the online networks: the same trajectory, the same weights.
        assert!(online(a.as_mut()) == online(b.as_mut()), "{kind:?}");
        assert!(bits(weights(a.as_ref())) == online(a.as_mut()), "{kind:?}");
        // What is saved and evaluated is the average, which lags the online weights.
        assert!(bits(weights(b.as_ref())) != online(b.as_mut()), "{kind:?}");
    }
}

#[test]
fn seeded_runs_give_bit_identical_weights() {
    for kind in LearnerKind::ALL {
        let a = transport_run(kind, 11);
        let b = transport_run(kind, 11);
        let bits =
            |w: &Vec<Vec<f32>>| -> Vec<u32> { w.concat().iter().map(|x| x.to_bits()).collect() };
        assert_eq!(bits(&a), bits(&b), "{kind:?}");
        assert_ne!(bits(&a), bits(&transport_run(kind, 12)), "{kind:?}");
    }
}

#[test]
fn a_checkpoint_loaded_into_a_warm_learner_continues_as_in_a_fresh_one() {
    // The warm learner's caches hold values of its own transitions and targets when the
    // checkpoint replaces both; none may be taken for the loaded ones.
    use slicc::checkpoint::{StateReader, StateWriter};
    let config = stale_config();
    for kind in LearnerKind::ALL {
        let agents = transport_env(kind, 0).agents().to_vec();
        let mut source = build(kind, &config, &agents, 5);
        train_episodes(source.as_mut(), kind, 5, 6);
        let mut w = StateWriter::new();
        source.save_state(&mut w);
        let state = StateReader::from_bytes(&w.to_bytes(), "checkpoint").unwrap();
        let mut warm = build(kind, &config, &agents, 9);
        train_episodes(warm.as_mut(), kind, 9, 6);
        // Nash-DQN's and Bi-DQN's targets solve a game over two networks' whole tables, so
        // they keep no per-network cache.
        let caches = !matches!(kind, LearnerKind::NashDqn | LearnerKind::BiDqn);
        assert_eq!(
            slicc::learn::QNetwork::cache_hits_of(warm.q_networks()).0 > 0,
            caches,
            "{kind:?}: the warm cache is used"
        );
        let mut fresh = build(kind, &config, &agents, 9);
        for l in [&mut warm, &mut fresh] {
            l.load_state(&state).unwrap();
            train_episodes(l.as_mut(), kind, 77, 6);
        }
        let bits = |l: &dyn Learner| -> Vec<u32> {
            weights(l).concat().iter().map(|x| x.to_bits()).collect()
        };
        assert_eq!(bits(warm.as_ref()), bits(fresh.as_ref()), "{kind:?}");
    }
}

/// The default learner must keep learning what it learns now. SLiCC RP_alpha with the default
/// settings and 256 hidden units (for CI's time), 1000 episodes on seeds 0, 1 and 2, then 100
/// greedy episodes each: measured here, greedy episode rewards of -21.9, -28.7 and -18.4 (mean
/// -23.0; success 0.06, 0.02, 0.47), where the settings before docs/learning.md's study reach
/// -38.7 on seed 0 and never succeed. The bar sits between the two.
#[test]
fn the_default_slicc_learns_the_transport_task() {
    // The seeds train on threads of their own (each run is a pure function of its seed, so
    // the numbers are those of one thread): CI's two cores take two at once.
    let rewards: Vec<f64> = std::thread::scope(|s| {
        let runs: Vec<_> = (0..3)
            .map(|seed| {
                s.spawn(move || {
                    let mut config = slicc::train::RunConfig {
                        seed,
                        episodes: 1000,
                        ..slicc::train::RunConfig::default()
                    };
                    config.learn.hidden = 256;
                    let mut trainer = slicc::train::Trainer::new(config).unwrap();
                    while !trainer.is_done() {
                        trainer.train_episode().unwrap();
                    }
                    trainer.evaluate(100).unwrap().reward_mean
                })
            })
            .collect();
        runs.into_iter().map(|r| r.join().unwrap()).collect()
    });
    let mean = rewards.iter().sum::<f64>() / rewards.len() as f64;
    assert!(
        mean > -32.0,
        "mean greedy episode reward {mean:.2} over seeds 0-2 ({rewards:?}): the default learner stopped learning"
    );
}
