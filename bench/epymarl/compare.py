"""slicc against EPyMARL on MPE Speaker-Listener: training steps/s of IQL and QMIX in each.

Run through bench/epymarl/run.sh, which makes EPyMARL's virtual environment. Each round
trains, one after the other, slicc's independent learner, EPyMARL's IQL, slicc's QMIX and
EPyMARL's QMIX for ``--steps`` environment steps with the settings of ``SETTINGS`` (printed
side by side), then times each library's environment loop alone. The median round is
reported: a slow spell of a shared machine then skews one round, not the result. Everything
runs on one thread (``OMP_NUM_THREADS=1``, ``torch.set_num_threads(1)``), as slicc's trainer
does.
"""

from __future__ import annotations

import argparse
import os
import re
import subprocess
import sys
import tempfile
from pathlib import Path

KEY = "pz-mpe-simple-speaker-listener-v4"
SLICC_ENV = "mpe2.simple_speaker_listener_v4:parallel_env"
EPISODE = 25

# (setting, EPyMARL, slicc): what each run is given. EPyMARL's values are its
# src/config/default.yaml and algs/{iql,qmix}.yaml, except where the row says "set".
SETTINGS = [
    ("episode length", "25 (env_args.time_limit)", "25 (mpe2's max_cycles)"),
    ("agent network", "obs -> 128 ReLU -> 128 ReLU -> actions (use_rnn=False, set; hidden_dim=128, set for QMIX)",
     "obs -> 128 tanh -> actions (learn.hidden=128; slicc has one hidden layer)"),
    ("agent input", "observation + one-hot agent id (obs_agent_id)", "observation"),
    ("parameters shared between agents", "yes (one network, agent id in the input)", "no (a network per agent)"),
    ("minibatch", "32 episodes (800 transitions) once per episode", "32 transitions every step (the same rows per step)"),
    ("replay", "5000 episodes (125 000 transitions)", "125 000 transitions"),
    ("target network", "copied every 200 episodes (5000 steps)", "copied every 5000 updates (5000 steps)"),
    ("optimiser", "Adam, lr 3e-4 (IQL), 5e-4 (QMIX); grad-norm clip 10", "Adam, the same rates; grad-norm clip 10"),
    ("loss", "squared TD error, double Q", "squared TD error (learn.loss=mse), single Q"),
    ("QMIX mixer", "embedding 32, hypernetworks 2 layers of 64", "embedding 32 (learn/qmix.rs)"),
    ("exploration", "epsilon 1 -> 0.05 over 200k (IQL) / 50k (QMIX) steps", "the same, per episode"),
    ("evaluation", "none while timed (test_interval past t_max)", "none (eval.every=0)"),
    ("threads", "1 (OMP_NUM_THREADS, torch.set_num_threads)", "1"),
]

LR = {"iql": 3e-4, "qmix": 5e-4}
EPS_STEPS = {"iql": 200_000, "qmix": 50_000}
STATS = re.compile(r"\[INFO (\d\d):(\d\d):(\d\d)\] my_main Recent Stats \| t_env:\s+(\d+)")


def epymarl_train(args: argparse.Namespace, alg: str, seed: int) -> float:
    """EPyMARL's training steps/s: t_env between its first and last "Recent Stats" lines over
    the seconds between their time stamps (start-up, imports and the first test excluded)."""
    log = max(args.steps // 10, 1000)
    cmd = [
        args.epymarl_python, "src/main.py", f"--config={alg}", "--env-config=gymma", "with",
        f"env_args.time_limit={EPISODE}", f"env_args.key={KEY}", f"t_max={args.steps}",
        f"seed={seed}", "use_cuda=False", "use_rnn=False", "hidden_dim=128",
        "batch_size=32", "buffer_size=5000", f"lr={LR[alg]}", "target_update_interval_or_tau=200",
        f"test_interval={10 * args.steps}", "test_nepisode=1", f"log_interval={log}",
        f"runner_log_interval={log}", f"learner_log_interval={log}", "save_model=False",
        "use_tensorboard=False",
    ]
    env = dict(os.environ, OMP_NUM_THREADS="1", MKL_NUM_THREADS="1",
               PYTHONPATH=os.pathsep.join([args.stub, os.environ.get("PYTHONPATH", "")]))
    # torch.set_num_threads(1) in EPyMARL's process, through sitecustomize on the path.
    env["PYTHONPATH"] = os.pathsep.join([str(Path(args.stub) / "one_thread"), env["PYTHONPATH"]])
    out = subprocess.run(cmd, cwd=args.epymarl, env=env, capture_output=True, text=True)
    text = out.stdout + out.stderr
    points = [(int(h) * 3600 + int(m) * 60 + int(s), int(t)) for h, m, s, t in STATS.findall(text)]
    if out.returncode != 0 or len(points) < 2:
        raise SystemExit(f"EPyMARL {alg} failed (exit {out.returncode}):\n{text[-3000:]}")
    (t0, s0), (t1, s1) = points[0], points[-1]
    seconds = (t1 - t0) % 86400
    if seconds <= 0:
        raise SystemExit(f"EPyMARL {alg}: too few steps to time ({s1 - s0} steps in under a second): raise --steps")
    return (s1 - s0) / seconds


def slicc_train(args: argparse.Namespace, learner: str, seed: int) -> float:
    """slicc's training steps/s: every step of the run over its wall seconds (timing.csv)."""
    import slicc

    alg = "iql" if learner == "independent" else "qmix"
    episodes = EPS_STEPS[alg] / EPISODE
    with tempfile.TemporaryDirectory() as tmp:
        run = slicc.train_env(
            SLICC_ENV, learner=learner, seed=seed, out=Path(tmp) / learner, steps=args.steps,
            progress=False,
            **{
                "learn.hidden": 128, "learn.batch_size": 32, "learn.replay_capacity": 125_000,
                "learn.learning_rate": LR[alg], "learn.grad_clip": 10.0, "learn.gamma": 0.99,
                "learn.target_sync": 5000, "learn.loss": "mse", "learn.policy_average": 0.0,
                "learn.bootstrap_cache": False, "explore.epsilon_start": 1.0,
                "explore.epsilon_min": 0.05, "explore.epsilon_decay": round(0.05 ** (1 / episodes), 6),
                "eval.every": 0, "output.tensorboard": False, "output.checkpoint_every": 0,
            },
        )
        rows = (Path(run) / "timing.csv").read_text().split("\n")[1:]
        last = [r for r in rows if r][-1].split(",")
        lengths = (Path(run) / "metrics.csv").read_text().split("\n")
        header = lengths[0].split(",")
        col = header.index("length")
        steps = sum(int(r.split(",")[col]) for r in lengths[1:] if r)
        return steps / float(last[1])


def epymarl_env(args: argparse.Namespace) -> float:
    """EPyMARL's environment loop alone: what its episode runner calls each step (get_state,
    get_avail_actions, get_obs, step) with random actions, through its gymma wrapper."""
    code = f"""
import sys, time, random
sys.path.insert(0, "src")
from envs import REGISTRY
env = REGISTRY["gymma"](key="{KEY}", time_limit={EPISODE}, pretrained_wrapper=None, seed=0,
                        common_reward=True, reward_scalarisation="sum")
info = env.get_env_info()
rng = random.Random(0)
env.reset()
start = time.perf_counter()
for _ in range({args.steps}):
    env.get_state(); avail = env.get_avail_actions(); env.get_obs()
    acts = [rng.choice([a for a, ok in enumerate(av) if ok]) for av in avail]
    _, _, done, trunc, _ = env.step(acts)
    if done or trunc:
        env.reset()
print({args.steps} / (time.perf_counter() - start))
"""
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([args.stub, os.environ.get("PYTHONPATH", "")]))
    out = subprocess.run([args.epymarl_python, "-c", code], cwd=args.epymarl, env=env,
                         capture_output=True, text=True)
    if out.returncode != 0:
        raise SystemExit(f"EPyMARL's environment loop failed:\n{out.stderr[-3000:]}")
    return float(out.stdout.strip().splitlines()[-1])


def slicc_env(args: argparse.Namespace) -> dict:
    """mpe2's own step from a Python loop, and driven from Rust as slicc's trainer drives it."""
    from slicc import bench

    return bench.measure_env(SLICC_ENV, {}, args.steps, repeats=1)


def epymarl_commit(path: str) -> str:
    try:
        out = subprocess.run(["git", "-C", path, "rev-parse", "HEAD"], capture_output=True, text=True)
        if out.returncode == 0:
            return out.stdout.strip()
    except OSError:
        pass
    return "unknown (not a git checkout)"


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--epymarl", required=True, help="an EPyMARL checkout (has src/main.py)")
    p.add_argument("--epymarl-python", required=True, help="the Python of EPyMARL's virtual environment")
    p.add_argument("--stub", required=True, help="the folder with the empty smaclite module")
    p.add_argument("--steps", type=int, default=30_000, help="environment steps per training run")
    p.add_argument("--rounds", type=int, default=3, help="rounds; the median is reported")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--out", help="also write the report (markdown) here")
    args = p.parse_args()
    if args.steps < 4 * EPISODE or args.rounds < 1:
        p.error("--steps must be at least 100 and --rounds at least 1")
    one = Path(args.stub) / "one_thread"
    one.mkdir(parents=True, exist_ok=True)
    (one / "sitecustomize.py").write_text("import torch\ntorch.set_num_threads(1)\n")

    rounds = []
    for r in range(args.rounds):
        row = {
            "slicc independent": slicc_train(args, "independent", args.seed + r),
            "EPyMARL IQL": epymarl_train(args, "iql", args.seed + r),
            "slicc QMIX": slicc_train(args, "qmix", args.seed + r),
            "EPyMARL QMIX": epymarl_train(args, "qmix", args.seed + r),
            "EPyMARL env loop": epymarl_env(args),
        }
        env = slicc_env(args)
        row["mpe2 env alone"] = env["env alone"]
        row["slicc env from Rust"] = env["from rust"]
        rounds.append(row)
        print(f"round {r + 1}: " + ", ".join(f"{k} {v:,.0f}" for k, v in row.items()), file=sys.stderr, flush=True)

    def median(key: str) -> float:
        xs = sorted(row[key] for row in rounds)
        return xs[len(xs) // 2]

    lines = [
        f"slicc against EPyMARL {epymarl_commit(args.epymarl)} on MPE Speaker-Listener, "
        f"{args.steps} steps per run, {args.rounds} rounds (median), one thread",
        "",
        "| setting | EPyMARL | slicc |",
        "|---|---|---|",
        *[f"| {a} | {b} | {c} |" for a, b, c in SETTINGS],
        "",
        "| env steps/s | " + " | ".join(f"round {i + 1}" for i in range(len(rounds))) + " | median |",
        "|---|" + "---|" * (len(rounds) + 1),
    ]
    for key in rounds[0]:
        lines.append(f"| {key} | " + " | ".join(f"{row[key]:,.0f}" for row in rounds) + f" | {median(key):,.0f} |")
    iql = [row["slicc independent"] / row["EPyMARL IQL"] for row in rounds]
    qmix = [row["slicc QMIX"] / row["EPyMARL QMIX"] for row in rounds]
    lines += [
        "",
        f"slicc / EPyMARL, training: independent / IQL {sorted(iql)[len(iql) // 2]:.1f}x "
        f"(rounds {', '.join(f'{x:.1f}x' for x in iql)}), QMIX {sorted(qmix)[len(qmix) // 2]:.1f}x "
        f"(rounds {', '.join(f'{x:.1f}x' for x in qmix)})",
    ]
    text = "\n".join(lines)
    print(text)
    if args.out:
        tmp = Path(args.out).with_suffix(".tmp")
        tmp.write_text(text + "\n")
        tmp.replace(args.out)


if __name__ == "__main__":
    main()
