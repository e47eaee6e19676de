//! `slicc bench`: prints `slicc::bench`, each part of a training step at the default sizes
//! beside its floor and the whole loop's speed per learner, and runs the PyTorch peer.

use std::path::Path;
use std::process::ExitCode;

use clap::Args;
use slicc::bench::{self, Component, Rates};
use slicc::env::{AgentSpec, MultiAgentEnv, TransportConfig, TransportEnv};
use slicc::learn::{LearnConfig, LearnerKind};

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
    /// Time each network kernel alone instead (hot caches, µs per call and ns per 16-wide
    /// vector of work; what docs/performance.md reads to find each kernel's bound).
    #[arg(long, conflicts_with = "peer")]
    kernels: bool,
    /// What a team costs instead: for 1, 2 and 3 followers, each learner that takes
    /// followers (SLiCC also with the defaults) with the followers study's settings: training
    /// steps per second, the step time against the one-follower team's, the parameters and
    /// the memory its training holds. `--steps` steps each (k = 3 with the defaults is slow:
    /// about 100 steps/s).
    #[arg(long, conflicts_with_all = ["peer", "kernels"])]
    followers: bool,
    /// The peer's launcher script [default: bench/run_peer.sh of this checkout, found from the
    /// current directory, then from where the binary was built].
    #[arg(long, value_name = "FILE")]
    peer_script: Option<std::path::PathBuf>,
}

/// Which kernel path runs, and which this CPU has: `kernels avx2 (this CPU: avx2, portable;
/// SLICC_KERNELS chooses)`.
fn kernels_line() -> String {
    use slicc::nn::kernel_path::{ENV_VAR, KernelPath, selected};
    let have: Vec<&str> = KernelPath::available()
        .into_iter()
        .map(KernelPath::name)
        .collect();
    format!(
        "kernels {} (this CPU: {}; {ENV_VAR} chooses)",
        selected(),
        have.join(", ")
    )
}

/// `slicc bench --followers`.
fn team_costs(steps: usize) -> CliResult {
    println!(
        "slicc bench --followers: {steps} training steps each after warm-up, one thread; \
         study = sparse_adam, best_reply, no policy average"
    );
    println!(
        "\n{:<14} {:>2} {:<9} {:>12} {:>11} {:>8} {:>12} {:>10}",
        "learner", "k", "settings", "env steps/s", "step", "vs k=1", "parameters", "memory"
    );
    // SLiCC with the defaults, then every learner that takes a team with the study's.
    let teams = LearnerKind::ALL
        .into_iter()
        .filter(|k| k.supports_followers());
    let cases = std::iter::once((LearnerKind::Slicc, false)).chain(teams.map(|k| (k, true)));
    for (kind, study) in cases {
        let mut first = None;
        for k in 1..=slicc::env::MAX_FOLLOWERS {
            let c = bench::team_cost(kind, k, study, steps)?;
            let step = 1.0 / c.steps_per_s;
            let base = *first.get_or_insert(step);
            println!(
                "{:<14} {:>2} {:<9} {:>12.0} {:>8.1} us {:>7.2}x {:>12} {:>7.0} MB",
                kind.name(),
                k,
                if study { "study" } else { "defaults" },
                c.steps_per_s,
                step * 1e6,
                step / base,
                c.parameters,
                c.memory_bytes as f64 / 1e6
            );
        }
    }
    Ok(ExitCode::SUCCESS)
}

fn row(c: &Component) {
    let name = &c.name;
    match c.floor {
        Some(f) => println!(
            "{name:<34} {:>10.1} us {:>10.1} us {:>7.2}x",
            c.seconds * 1e6,
            f * 1e6,
            c.seconds / f
        ),
        None => println!(
            "{name:<34} {:>10.1} us {:>13} {:>8}",
            c.seconds * 1e6,
            "-",
            "-"
        ),
    }
}

/// The peer's launcher: `--peer-script`, else bench/run_peer.sh in the current directory or
/// in the checkout the binary was built from. Checked before any benchmark runs.
fn peer_script(given: Option<&std::path::Path>) -> Result<std::path::PathBuf, String> {
    if let Some(p) = given {
        return if p.is_file() {
            Ok(p.to_owned())
        } else {
            Err(format!("--peer-script {}: no such file", p.display()))
        };
    }
    let here = std::path::PathBuf::from("bench/run_peer.sh");
    let built = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../bench/run_peer.sh");
    [here, built]
        .into_iter()
        .find(|p| p.is_file())
        .ok_or_else(|| {
            "--peer needs bench/run_peer.sh of a slicc checkout: run from the repository's root, \
             or pass --peer-script PATH"
                .to_owned()
        })
}

pub fn run(a: BenchArgs) -> CliResult {
    let peer = if a.peer {
        Some(peer_script(a.peer_script.as_deref())?)
    } else {
        None
    };
    let (steps, samples) = (a.steps as usize, a.samples as usize);
    let learn = LearnConfig::default();
    let env_config = TransportConfig::default();
    let agents = TransportEnv::new(env_config.clone(), 0)?.agents().to_vec();
    let p_shape = slicc::nn::MlpShape {
        input: agents[0].observation_size,
        hidden: learn.hidden,
        output: agents[0].action_count * agents[1].action_count,
    };
    if a.followers {
        return team_costs(steps);
    }
    if a.kernels {
        print_kernels(&learn, &agents);
        return Ok(ExitCode::SUCCESS);
    }
    let step = print_components(&learn, &env_config, p_shape, samples)?;
    print_loops(steps, &step)?;
    print_parallel(steps, a.rounds as usize)?;
    print_peak_rss();
    if let Some(script) = &peer {
        print_peer(script, steps, a.rounds)?;
    }
    Ok(ExitCode::SUCCESS)
}

/// Why a part of the benchmark could not run.
type BenchFailure = Box<dyn std::error::Error>;

/// `--kernels`: each network kernel alone.
fn print_kernels(learn: &LearnConfig, agents: &[AgentSpec]) {
    let obs = (agents[0].observation_size, agents[1].observation_size);
    let actions = (agents[0].action_count, agents[1].action_count);
    println!(
        "slicc bench --kernels: batch {}, hidden {}, one thread, hot caches, {}",
        learn.batch_size,
        learn.hidden,
        kernels_line()
    );
    let times = bench::time_kernels(learn.batch_size, learn.hidden, obs, actions, 41, 200);
    for k in times {
        println!(
            "{:<44} {:>8.1} us {:>6.2} ns/{}",
            k.name, k.micros, k.ns_per_vector, k.unit
        );
    }
}

/// The header, the measured rates and each part of the step beside its floor.
fn print_components(
    learn: &LearnConfig,
    env_config: &TransportConfig,
    p_shape: slicc::nn::MlpShape,
    samples: usize,
) -> Result<bench::StepTimes, BenchFailure> {
    let rates = Rates::measure(samples, p_shape.parameter_count());
    let (m, n, k) = Rates::GEMM_SHAPE;
    println!(
        "slicc bench: batch {}, hidden {}, one thread, {}",
        learn.batch_size,
        learn.hidden,
        kernels_line()
    );
    println!(
        "measured: GEMM {m}x{n}x{k} {:.1} GFLOP/s, streaming {:.1} GB/s",
        rates.flops / 1e9,
        rates.bytes_per_s / 1e9
    );
    println!(
        "\n{:<34} {:>13} {:>13} {:>8}",
        "component", "median", "floor", "ratio"
    );
    let step = bench::time_step(
        &slicc_physics::simulators(),
        learn,
        env_config,
        &rates,
        samples,
    )?;
    step.components.iter().for_each(row);
    Ok(step)
}

/// Every learner's whole training loop, with and without the bootstrap cache, and SLiCC's
/// loop step against the step's floor.
fn print_loops(steps: usize, step: &bench::StepTimes) -> Result<(), BenchFailure> {
    println!(
        "\n{:<34} {:>13} {:>13} {:>11}",
        "whole training loop (one thread)", "env steps/s", "no cache", "rows cached"
    );
    let (mut slicc_rate, mut slicc_uncached) = (0.0, 0.0);
    for kind in LearnerKind::ALL {
        let cached = bench::loop_rate(kind, steps, true)?;
        let uncached = bench::loop_rate(kind, steps, false)?.steps_per_s;
        if kind == LearnerKind::Slicc {
            (slicc_rate, slicc_uncached) = (cached.steps_per_s, uncached);
        }
        println!(
            "{:<34} {:>13.0} {:>13.0} {:>10.0}%",
            kind.name(),
            cached.steps_per_s,
            uncached,
            100.0 * cached.cached
        );
    }
    // The loop's time per step also carries episode bookkeeping and colder caches. Without
    // the cache it does the work the floor counts; with it, less.
    println!(
        "{:<34} {:>10.1} us {:>10.1} us {:>7.2}x   (1 / steps/s, against the step's floor)",
        "slicc, one loop step, no cache",
        1e6 / slicc_uncached,
        step.step_floor * 1e6,
        1.0 / slicc_uncached / step.step_floor
    );
    println!(
        "{:<34} {:>10.1} us {:>13} {:>8}   (with the cache: fewer bootstrap rows evaluated)",
        "slicc, one loop step",
        1e6 / slicc_rate,
        "-",
        "-"
    );
    Ok(())
}

/// Two runs at once, one per core, against one alone.
fn print_parallel(steps: usize, rounds: usize) -> Result<(), BenchFailure> {
    // Two seeds at once, one per core: the second core is for a second run.
    let rounds = bench::parallel_rounds(steps, rounds)?;
    let shown: Vec<String> = rounds.iter().map(|r| format!("{:.2}x", r.ratio)).collect();
    let median = bench::median_by(rounds, |r| r.ratio);
    println!(
        "{:<34} {:>13.0}   ({:.2}x one run; rounds {})",
        "slicc, two runs in parallel (sum)",
        median.together,
        median.ratio,
        shown.join(" ")
    );
    Ok(())
}

/// The benchmark process's peak resident memory, where Linux tells it.
fn print_peak_rss() {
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
}

/// `--peer`: SLiCC's loop against the PyTorch peer, one after the other, each round.
fn print_peer(script: &Path, steps: usize, round_count: u32) -> Result<(), BenchFailure> {
    println!("\nPyTorch peer ({}):", script.display());
    // The peer recomputes every bootstrap row, as a DQN usually does; each round also
    // times slicc without its cache, the same work as the peer's.
    println!(
        "{:<24} {:>8} {:>10} {:>8} {:>8} {:>10}",
        "round (slicc, then peer)", "slicc", "no cache", "pytorch", "ratio", "no cache"
    );
    let mut rounds = Vec::new();
    for r in 1..=round_count {
        let ours = bench::loop_rate(LearnerKind::Slicc, steps, true)?.steps_per_s;
        let plain = bench::loop_rate(LearnerKind::Slicc, steps, false)?.steps_per_s;
        let (theirs, versions) = peer_rate(script, steps)?;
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
    let plain_median = bench::median_by(plain_ratios, |&r| r);
    let median = bench::median_by(rounds, |r| r.0);
    print_round("median round", median);
    println!(
        "{:<24} {:>7.2}x (without the cache: {:.2}x, the median of its rounds)",
        "slicc / pytorch", median.0, plain_median
    );
    Ok(())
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
