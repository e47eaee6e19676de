//! `slicc bench`: time each part of a training step at the paper's sizes and compare it with
//! its floor, the multiply-adds it must do at this machine's measured GEMM rate plus Adam's pass
//! over the parameters at the measured memory bandwidth. Both rates are measured in the same
//! run, so the ratios are meaningful on any machine.

use std::hint::black_box;
use std::process::ExitCode;
use std::time::Instant;

use clap::Args;
use slicc::env::{MultiAgentEnv, RewardPrototype, TransportConfig, TransportEnv};
use slicc::learn::{
    Batch, LearnConfig, Learner, LearnerKind, QNetwork, ReplayBuffer, Slicc, Transition,
};
use slicc::nn::matmul::{Strided, matmul};
use slicc::rng::{self, Stream};
use slicc::train::{RunConfig, Trainer};

use crate::CliResult;

/// Benchmark the training step: per component, median time beside its compute floor, and
/// whole-loop environment steps per second for each learner (one thread).
#[derive(Debug, Args)]
pub struct BenchArgs {
    /// Environment steps timed per learner for the whole-loop figure.
    #[arg(long, default_value_t = 3000, value_parser = clap::value_parser!(u64).range(1..))]
    steps: u64,
    /// Timing samples per component (the median is reported).
    #[arg(long, default_value_t = 21, value_parser = clap::value_parser!(u64).range(1..))]
    samples: u64,
    /// Also run the PyTorch peer (bench/peer_pytorch.py via bench/run_peer.sh, which installs
    /// PyTorch into a venv on first use) for the same number of steps, and print the ratio.
    #[arg(long)]
    peer: bool,
    /// Rounds of the two-runs-in-parallel figure (one run alone, then two together) and, with
    /// --peer, of the SLiCC loop against the peer (one after the other); each round's ratio
    /// comes from its pair and the median round is reported (for an even count, the upper of
    /// the two middle ones). On a shared or virtual machine a slow spell then skews one round,
    /// not the result.
    #[arg(long, default_value_t = 3, value_parser = clap::value_parser!(u32).range(1..=99))]
    rounds: u32,
    /// The peer's launcher script (relative to the directory the command runs in).
    #[arg(long, value_name = "FILE", default_value = "bench/run_peer.sh")]
    peer_script: std::path::PathBuf,
}

/// Median seconds per call of `f`, over `samples` samples of enough calls to last ~20 ms.
fn time(samples: usize, mut f: impl FnMut()) -> f64 {
    let start = Instant::now();
    let mut calls = 0u64;
    while start.elapsed().as_secs_f64() < 0.02 {
        f();
        calls += 1;
    }
    let per = calls.max(1);
    let out: Vec<f64> = (0..samples.max(1))
        .map(|_| {
            let t = Instant::now();
            for _ in 0..per {
                f();
            }
            t.elapsed().as_secs_f64() / per as f64
        })
        .collect();
    median_by(out, |&t| t)
}

/// The middle element by `key` (for an even count, the upper of the two middle ones).
fn median_by<T: Copy>(mut items: Vec<T>, key: impl Fn(&T) -> f64) -> T {
    items.sort_by(|a, b| key(a).total_cmp(&key(b)));
    items[items.len() / 2]
}

struct Rates {
    flops: f64,
    bytes_per_s: f64,
}

fn measure_rates(samples: usize, params: usize) -> Rates {
    let (m, n, k) = (64, 1024, 1024);
    let a = vec![0.5f32; m * k];
    let b = vec![0.25f32; k * n];
    let mut c = vec![0.0f32; m * n];
    let t = time(samples, || {
        matmul(
            &mut c,
            false,
            Strided::rows(&a, k),
            Strided::rows(&b, n),
            m,
            n,
            k,
        );
        black_box(&c);
    });
    let flops = 2.0 * (m * n * k) as f64 / t;
    // Adam's memory traffic over arrays of the parameter count: 4 reads, 3 writes per element.
    let mut p = vec![1.0f32; params];
    let g = vec![0.1f32; params];
    let mut mm = vec![0.0f32; params];
    let mut v = vec![0.0f32; params];
    let t = time(samples, || {
        slicc::nn::kernels::stream_probe(&mut p, &g, &mut mm, &mut v);
        black_box((&p, &mm, &v));
    });
    Rates {
        flops,
        bytes_per_s: (7 * 4 * params) as f64 / t,
    }
}

fn row(name: &str, seconds: f64, floor: Option<f64>) {
    match floor {
        Some(f) => println!(
            "{name:<34} {:>10.1} us {:>10.1} us {:>7.2}x",
            seconds * 1e6,
            f * 1e6,
            seconds / f
        ),
        None => println!(
            "{name:<34} {:>10.1} us {:>13} {:>8}",
            seconds * 1e6,
            "-",
            "-"
        ),
    }
}

/// A learner's whole training loop from step 500 on: environment steps per second over
/// `steps` steps and the share of bootstrap rows its cache answered in that window
/// (`learn.bootstrap_cache` set to `cache`).
fn loop_rate(
    kind: LearnerKind,
    steps: usize,
    cache: bool,
) -> Result<(f64, f64), Box<dyn std::error::Error>> {
    let mut config = RunConfig {
        learner: kind,
        episodes: usize::MAX / 2,
        ..RunConfig::default()
    };
    config.learn.bootstrap_cache = cache;
    if kind == LearnerKind::Centralized {
        config.env.reward = RewardPrototype::Global;
    }
    let mut trainer = Trainer::new(config)?;
    // Warm up until updates run every step.
    while trainer.total_steps() < 500 {
        trainer.train_episode()?;
    }
    let (hits0, lookups0) = QNetwork::cache_hits_of(trainer.learner().q_networks());
    let start = Instant::now();
    let first = trainer.total_steps();
    while trainer.total_steps() - first < steps as u64 {
        trainer.train_episode()?;
    }
    let rate = (trainer.total_steps() - first) as f64 / start.elapsed().as_secs_f64();
    let (hits, lookups) = QNetwork::cache_hits_of(trainer.learner().q_networks());
    let cached = (hits - hits0) as f64 / ((lookups - lookups0) as f64).max(1.0);
    Ok((rate, cached))
}

pub fn run(a: BenchArgs) -> CliResult {
    let (steps, samples) = (a.steps as usize, a.samples as usize);
    let learn = LearnConfig::default();
    let (b, h) = (learn.batch_size, learn.hidden);
    let env_config = TransportConfig::default();
    let mut env = TransportEnv::new(env_config.clone(), 0)?;
    let agents = env.agents().to_vec();
    let n = agents[0].action_count;
    let p_params = slicc::nn::MlpShape {
        input: 8,
        hidden: h,
        output: n * n,
    }
    .parameter_count();
    let i_params = slicc::nn::MlpShape {
        input: 4,
        hidden: h,
        output: n,
    }
    .parameter_count();
    let rates = measure_rates(samples, p_params);
    println!("slicc bench: batch {b}, hidden {h}, one thread");
    println!(
        "measured: GEMM 64x1024x1024 {:.1} GFLOP/s, streaming {:.1} GB/s",
        rates.flops / 1e9,
        rates.bytes_per_s / 1e9
    );
    let floor = |macs: usize, adam_params: usize| {
        2.0 * macs as f64 / rates.flops + (7 * 4 * adam_params) as f64 / rates.bytes_per_s
    };
    println!(
        "\n{:<34} {:>13} {:>13} {:>8}",
        "component", "median", "floor", "ratio"
    );

    // Environment step.
    env.reset(None);
    let mut r = [0.0; 2];
    let mut k = 0usize;
    let t_env = time(samples, || {
        if env
            .step(&[k % 9, (k / 9) % 9], &mut r)
            .map(|s| s.done())
            .unwrap_or(true)
        {
            env.reset(None);
        }
        k += 1;
    });
    row("env step", t_env, None);
    // The same step on the physics simulator (Burger, 1 ms physics steps under the 0.1 s
    // decision step): rapier steps with three bodies and two joints.
    let physics_config = TransportConfig {
        simulator: slicc::env::Simulator::Physics,
        ..env_config.clone()
    };
    let substeps = physics_config.physics.substeps(physics_config.dt);
    let mut physics = slicc::env::build_task(&physics_config, 0)?;
    physics.reset(None);
    let mut k = 0usize;
    let t_physics = time(samples.min(200), || {
        if physics
            .step(&[k % 9, (k / 9) % 9], &mut r)
            .map(|s| s.done())
            .unwrap_or(true)
        {
            physics.reset(None);
        }
        k += 1;
    });
    row(
        &format!("physics env step ({substeps} substeps)"),
        t_physics,
        None,
    );

    // A filled replay buffer and a sampled batch of real transitions.
    let mut replay = ReplayBuffer::new(learn.replay_capacity, [8, 4]);
    let mut op = [0.0f32; 8];
    let mut oi = [0.0f32; 4];
    let mut np = [0.0f32; 8];
    let mut ni = [0.0f32; 4];
    let mut explore = rng::stream(1, Stream::Exploration);
    env.reset(None);
    for _ in 0..5000 {
        env.observe(0, &mut op);
        env.observe(1, &mut oi);
        let actions = [rng::index(&mut explore, n), rng::index(&mut explore, n)];
        let s = env.step(&actions, &mut r)?;
        env.observe(0, &mut np);
        env.observe(1, &mut ni);
        replay.push(&Transition {
            obs: [&op, &oi],
            actions,
            rewards: r,
            next_obs: [&np, &ni],
            terminated: s.terminated,
        });
        if s.done() {
            env.reset(None);
        }
    }
    let mut batch = Batch::new(b, [8, 4]);
    let mut sampler = rng::stream(2, Stream::Replay);
    let t_sample = time(samples, || replay.sample(&mut sampler, &mut batch));
    let t_push = time(samples, || {
        replay.push(&Transition {
            obs: [&op, &oi],
            actions: [1, 2],
            rewards: r,
            next_obs: [&np, &ni],
            terminated: false,
        })
    });
    row("replay insert + sample 64", t_push + t_sample, None);

    // Action selection: two batch-1 forwards and the stage game. The components evaluate
    // every row (no bootstrap cache): the work the floor counts.
    let uncached = LearnConfig {
        bootstrap_cache: false,
        ..learn.clone()
    };
    let mut learner = Slicc::new(&uncached, &agents, 0);
    let t_act = time(samples, || {
        black_box(learner.act([&op, &oi], 0.0).ok());
    });
    let f_act = floor(8 * h + h * n * n + 4 * h + h * n, 0);
    row("SLiCC action (eqs. 5-7)", t_act, Some(f_act));

    // Targets: P's hidden layer + 9 of 81 outputs; I's bootstrap and F^I forwards.
    let t_targets = time(samples, || {
        black_box(learner.compute_targets(&batch).ok());
    });
    let target_macs = b * 8 * h + b * n * h + 2 * (b * 4 * h + b * h * n);
    let f_targets = floor(target_macs, 0);
    row("SLiCC targets (eqs. 10-12)", t_targets, Some(f_targets));

    // Updates: forward, one-hot backward, Adam.
    let mut init = rng::stream(0, Stream::NetworkInit);
    let mut p = QNetwork::new("P", 8, n * n, &learn, &mut init);
    let mut i = QNetwork::new("I", 4, n, &learn, &mut init);
    let mut c = QNetwork::new("C", 8, n * n, &learn, &mut init);
    let cols: Vec<usize> = (0..b).map(|r| (r * 7) % (n * n)).collect();
    let targets = vec![0.1f32; b];
    let update_macs = |input: usize| 2 * b * input * h + 3 * b * h;
    let t_p = time(samples, || {
        black_box(p.fit(&batch.obs[0], b, &cols, &targets).ok());
    });
    let f_p = floor(update_macs(8), p_params);
    row("P update (8-1024-81)", t_p, Some(f_p));
    let cols_i: Vec<usize> = cols.iter().map(|c| c % n).collect();
    let t_i = time(samples, || {
        black_box(i.fit(&batch.obs[1], b, &cols_i, &targets).ok());
    });
    let f_i = floor(update_macs(4), i_params);
    row("I update (4-1024-9)", t_i, Some(f_i));

    // The full SLiCC training step (env step, replay, action, targets, both updates) as the sum
    // of its parts, against the sum of their floors.
    let step = t_env + t_push + t_sample + t_act + t_targets + t_p + t_i;
    let step_floor = f_act + f_targets + f_p + f_i;
    row("full SLiCC step (sum of its parts)", step, Some(step_floor));
    let t_c = time(samples, || {
        black_box(c.fit(&batch.obs[0], b, &cols, &targets).ok());
    });
    row("centralized update (8-1024-81)", t_c, Some(f_p));

    println!(
        "\n{:<34} {:>13} {:>13} {:>11}",
        "whole training loop (one thread)", "env steps/s", "no cache", "rows cached"
    );
    let (mut slicc_rate, mut slicc_uncached) = (0.0, 0.0);
    for kind in [
        LearnerKind::Slicc,
        LearnerKind::Centralized,
        LearnerKind::Independent,
    ] {
        let (rate, cached) = loop_rate(kind, steps, true)?;
        let (uncached, _) = loop_rate(kind, steps, false)?;
        if kind == LearnerKind::Slicc {
            (slicc_rate, slicc_uncached) = (rate, uncached);
        }
        println!(
            "{:<34} {:>13.0} {:>13.0} {:>10.0}%",
            kind.name(),
            rate,
            uncached,
            100.0 * cached
        );
    }
    // The loop's time per step also carries episode bookkeeping and colder caches. Without
    // the cache it does the work the floor counts; with it, less.
    println!(
        "{:<34} {:>10.1} us {:>10.1} us {:>7.2}x   (1 / steps/s, against the step's floor)",
        "slicc, one loop step, no cache",
        1e6 / slicc_uncached,
        step_floor * 1e6,
        1.0 / slicc_uncached / step_floor
    );
    println!(
        "{:<34} {:>10.1} us {:>13} {:>8}   (with the cache: fewer bootstrap rows evaluated)",
        "slicc, one loop step",
        1e6 / slicc_rate,
        "-",
        "-"
    );
    // Two seeds at once, one per core: the second core is for a second run. Each round times
    // one run alone and then two together, and the median round's ratio is reported, so a slow
    // spell of a shared machine skews one round, not the result.
    let mut rounds = Vec::new();
    for _ in 0..a.rounds {
        let (one, _) = loop_rate(LearnerKind::Slicc, steps, true)?;
        let rates: Vec<Result<f64, String>> = std::thread::scope(|s| {
            let handles: Vec<_> = (0..2)
                .map(|_| {
                    s.spawn(|| {
                        loop_rate(LearnerKind::Slicc, steps, true)
                            .map(|r| r.0)
                            .map_err(|e| e.to_string())
                    })
                })
                .collect();
            handles
                .into_iter()
                .map(|h| h.join().expect("bench thread"))
                .collect()
        });
        let together = rates.into_iter().sum::<Result<f64, String>>()?;
        rounds.push((together / one, together));
    }
    let shown: Vec<String> = rounds.iter().map(|r| format!("{:.2}x", r.0)).collect();
    let (ratio, together) = median_by(rounds, |r| r.0);
    println!(
        "{:<34} {:>13.0}   ({:.2}x one run; rounds {})",
        "slicc, two runs in parallel (sum)",
        together,
        ratio,
        shown.join(" ")
    );
    if let Some(kb) = std::fs::read_to_string("/proc/self/status")
        .ok()
        .and_then(|s| {
            s.lines().find(|l| l.starts_with("VmHWM:")).and_then(|l| {
                l.split_whitespace()
                    .nth(1)
                    .and_then(|v| v.parse::<f64>().ok())
            })
        })
    {
        println!(
            "peak RSS of this benchmark process (everything above): {:.1} MB",
            kb / 1024.0
        );
    }
    if a.peer {
        println!("\nPyTorch peer ({}):", a.peer_script.display());
        // The peer recomputes every bootstrap row, as a DQN usually does; each round also
        // times slicc without its cache, the same work as the peer's.
        println!(
            "{:<24} {:>8} {:>10} {:>8} {:>8} {:>10}",
            "round (slicc, then peer)", "slicc", "no cache", "pytorch", "ratio", "no cache"
        );
        let mut rounds = Vec::new();
        for r in 1..=a.rounds {
            let (ours, _) = loop_rate(LearnerKind::Slicc, steps, true)?;
            let (plain, _) = loop_rate(LearnerKind::Slicc, steps, false)?;
            let (theirs, versions) = peer_rate(&a.peer_script, steps)?;
            if r == 1 {
                for l in &versions {
                    println!("  {l}");
                }
            }
            let round = (ours / theirs, plain / theirs, ours, plain, theirs);
            print_round(&format!("round {r}"), round);
            rounds.push(round);
        }
        let plain_ratios: Vec<f64> = rounds.iter().map(|r| r.1).collect();
        let plain_median = median_by(plain_ratios, |&r| r);
        let median = median_by(rounds, |r| r.0);
        print_round("median round", median);
        println!(
            "{:<24} {:>7.2}x (without the cache: {:.2}x, the median of its rounds)",
            "slicc / pytorch", median.0, plain_median
        );
    }
    Ok(ExitCode::SUCCESS)
}

/// One row of the peer table: `(ratio, ratio without the cache, slicc, slicc without the
/// cache, pytorch)`.
fn print_round(name: &str, (ratio, plain_ratio, ours, plain, theirs): (f64, f64, f64, f64, f64)) {
    println!(
        "{name:<24} {ours:>8.0} {plain:>10.0} {theirs:>8.0} {ratio:>7.2}x {plain_ratio:>9.2}x"
    );
}

/// The peer's environment steps per second for `steps` steps, and its version lines.
fn peer_rate(
    script: &std::path::Path,
    steps: usize,
) -> Result<(f64, Vec<String>), Box<dyn std::error::Error>> {
    let out = std::process::Command::new(script)
        .args(["--steps", &steps.to_string()])
        .output()
        .map_err(|e| format!("{}: {e}", script.display()))?;
    let text = String::from_utf8_lossy(&out.stdout);
    let peer = text
        .lines()
        .find_map(|l| l.strip_prefix("steps_per_second: "))
        .and_then(|v| v.trim().parse::<f64>().ok());
    let Some(p) = peer else {
        return Err(format!(
            "{}: the peer printed no steps_per_second line (exit status {}):\n{text}\n{}",
            script.display(),
            out.status,
            String::from_utf8_lossy(&out.stderr)
        )
        .into());
    };
    let versions = text
        .lines()
        .filter(|l| l.starts_with("torch"))
        .map(str::to_owned)
        .collect();
    Ok((p, versions))
}
