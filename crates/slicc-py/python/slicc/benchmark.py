"""The standard cooperative benchmarks: ``python -m slicc.benchmark``.

Trains every learner that takes a task's shape on MPE Speaker-Listener and Spread (``mpe2``;
Spread is ``simple_spread_v4`` from mpe2 1.2, the same task as ``v3`` with options added),
Level-Based Foraging (``lbforaging``) and EPyMARL's repeated matrix games, with EPyMARL's
protocol (Papoudakis et al., 2021: greedy evaluation of 100 episodes every 50k steps, 5 seeds),
and reports as EPyMARL does (maximum and average return with 95% intervals) and as rliable
does (Agarwal et al., 2021: IQM and optimality gap with stratified-bootstrap intervals,
performance profiles, probability of improvement).

The grid is a sweep (``DIR/grid.toml``): each cell is one run, finished cells are skipped,
stopped ones resume from their checkpoint, and the same grid runs unchanged

- here: ``python -m slicc.benchmark run DIR --jobs 2``;
- on a Slurm array: ``python -m slicc.benchmark run DIR --index $SLURM_ARRAY_TASK_ID``;
- on Ray: ``python -m slicc.ray_sweep DIR/grid.toml``.

``python -m slicc.benchmark report DIR`` writes the report from whatever has finished.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Optional, Sequence

from slicc._overrides import toml_value as _toml

#: EPyMARL's protocol (Papoudakis et al., 2021, and its code's gymma.yaml).
PROTOCOL = {"steps": 2_050_000, "eval_every": 50_000, "eval_episodes": 100, "seeds": 5}


@dataclass(frozen=True)
class Task:
    """A benchmark task: how to build it, who leads, and what its returns mean."""

    #: The family marl-eval groups tasks by (``mpe``, ``lbf``, ``matrix``).
    family: str
    #: ``package.module:factory`` of a PettingZoo environment, or ``builtin:<name>``.
    env: str
    kwargs: dict = field(default_factory=dict)
    #: The agent that leads (P); None: the first.
    leader: Optional[str] = None
    agents: int = 2
    episode_length: int = 25
    #: Returns in EPyMARL's paper's units: ``scale * ours + shift`` (ours: the sum of the
    #: agents' returns in the environment as installed).
    paper_units: tuple[float, float] = (1.0, 0.0)
    #: Where the conversion comes from.
    units_note: str = ""
    #: The best return the task allows, where it is known (the top of normalised scores).
    best: Optional[float] = None
    #: A uniformly random policy's expected return, where it is known in closed form.
    random: Optional[float] = None


_CLIMBING = [11, -30, 0, -30, 7, 6, 0, 0, 5]
_PENALTY = [-100, 0, 10, 0, 2, 0, 10, 0, -100]

TASKS: dict[str, Task] = {
    "matrix-climbing": Task(
        family="matrix",
        env="builtin:matrix",
        kwargs={"game": "climbing", "episode_length": 25},
        units_note="the same: both agents are paid the payoff and their sum is the team's",
        best=2 * 11 * 25,
        random=2 * 25 * sum(_CLIMBING) / 9,
    ),
    "matrix-penalty-100": Task(
        family="matrix",
        env="builtin:matrix",
        kwargs={"game": "penalty", "penalty": -100, "episode_length": 25},
        units_note="the same: both agents are paid the payoff and their sum is the team's",
        best=2 * 10 * 25,
        random=2 * 25 * sum(_PENALTY) / 9,
    ),
    "mpe-speaker-listener": Task(
        family="mpe",
        env="mpe2.simple_speaker_listener_v4:parallel_env",
        kwargs={"max_cycles": 25, "continuous_actions": False},
        leader="speaker_0",
        paper_units=(2.0, 0.0),
        units_note="EPyMARL's MPE fork pays each agent the sum of both agents' -d^2 and EPyMARL "
        "sums the agents again: 2 x (the sum of mpe2's returns)",
    ),
    "lbf-8x8-2p-2f-coop": Task(
        family="lbf",
        env="slicc.wrappers:lbf",
        kwargs={"key": "Foraging-8x8-2p-2f-coop-v3", "max_episode_steps": 50},
        episode_length=50,
        units_note="the same: EPyMARL sums the players' rewards, which sum to 1 when all food is loaded",
        best=1.0,
    ),
    "lbf-10x10-2p-3f": Task(
        family="lbf",
        env="slicc.wrappers:lbf",
        kwargs={"key": "Foraging-10x10-2p-3f-v3", "max_episode_steps": 50},
        episode_length=50,
        units_note="the same (not a task of EPyMARL's paper)",
        best=1.0,
    ),
    "mpe-spread-3": Task(
        family="mpe",
        env="mpe2.simple_spread_v4:parallel_env",
        kwargs={"N": 3, "local_ratio": 0.5, "max_cycles": 25, "continuous_actions": False},
        leader="agent_0",
        agents=3,
        paper_units=(6.0, -225.0),
        units_note="the fork pays each of 3 agents -D - (collisions + 1) (an agent always "
        "collides with itself), shared and summed again; mpe2 pays 0.5(-D) + 0.5(-collisions): "
        "6 x (the sum of mpe2's returns) - 9 x 25",
    ),
}

#: The learners the benchmark compares (those that take a task's shape run on it).
LEARNERS = ["slicc", "centralized", "independent", "vdn", "qmix", "nash-dqn", "bi-dqn"]

#: The learners' shared settings for the benchmark (EPyMARL's scale: 64 hidden units, Adam at
#: 5e-4, γ = 0.99, gradients clipped at 10, ε annealed to 0.05 over 50k steps). The same for
#: every learner: differences are the learners', not their tuning. The target networks sync
#: every 2000 updates (slicc's default): EPyMARL's "every 200 episodes" counts episodes, from
#: batches of 32 episodes, while slicc updates every step; at 200 updates QMIX diverged on
#: Speaker-Listener (docs/results/benchmarks).
PROFILE = {
    "learn.gamma": 0.99,
    "learn.hidden": 64,
    "learn.batch_size": 32,
    "learn.replay_capacity": 100_000,
    "learn.learning_rate": 5e-4,
    "learn.grad_clip": 10.0,
    "learn.target_sync": 2000,
    "learn.policy_average": 0.0,
    "learn.scale_inputs": True,
    "explore.epsilon_start": 1.0,
    "explore.epsilon_min": 0.05,
}
EPSILON_STEPS = 50_000


def takes(learner: str, task: Task) -> bool:
    """Whether ``learner`` takes ``task``'s shape (the pair's learners take one follower)."""
    from slicc import _core

    teams = {name: t for name, t, _team, *_ in _core.learners()}
    if learner not in teams:
        raise ValueError(f"learner {learner!r}: the learners are {sorted(teams)}")
    return task.agents == 2 or teams[learner]


def cell_config(task_name: str, learner: str, steps: int, eval_every: int, eval_episodes: int) -> str:
    """The run config (TOML) of one cell of the grid, without its seed."""
    from slicc import _core

    task = TASKS[task_name]
    team = {name for name, _t, learns_team, *_ in _core.learners() if learns_team}
    episodes = math.ceil(EPSILON_STEPS / task.episode_length)
    lines = [
        f"# slicc benchmark: {learner} on {task_name} ({task.env})",
        f"learner = {_toml(learner)}",
        "episodes = 1000000000  # the step budget ends the run",
        f"steps = {int(steps)}",
    ]
    sections: dict[str, dict[str, Any]] = {}
    for key, value in PROFILE.items():
        section, name = key.split(".")
        sections.setdefault(section, {})[name] = value
    sections["explore"]["epsilon_decay"] = round(0.05 ** (1.0 / episodes), 6)
    sections["eval"] = {"every": 0, "every_steps": int(eval_every), "episodes": int(eval_episodes)}
    # A checkpoint holds the replay buffer: one kept, every 1000 episodes (and at the end).
    sections["output"] = {"tensorboard": False, "checkpoint_every": 1000, "keep_checkpoints": 1}
    for section, values in sections.items():
        lines.append(f"\n[{section}]")
        lines += [f"{k} = {_toml(v)}" for k, v in values.items()]
    lines.append("\n[task]")
    reward = "team" if learner in team else "own"
    if task.env.startswith("builtin:"):
        lines.append(f"name = {_toml(task.env.split(':', 1)[1])}")
        lines.append(f"reward = {_toml(reward)}")
        lines.append("[task.args]")
        lines += [f"{k} = {_toml(v)}" for k, v in task.kwargs.items()]
    else:
        lines.append(f"name = {_toml(task.env)}")
        lines.append(f"reward = {_toml(reward)}")
        if task.leader:
            lines.append(f"leader = {_toml(task.leader)}")
        lines.append("[task.args]")
        lines.append(f"factory = {_toml(task.env)}")
        lines.append('success_key = "success"')
        lines.append(f"kwargs = {_toml(task.kwargs)}")
    return "\n".join(lines) + "\n"


def plan(
    out: "str | os.PathLike[str]",
    tasks: Sequence[str] = tuple(TASKS),
    learners: Sequence[str] = tuple(LEARNERS),
    seeds: int = PROTOCOL["seeds"],
    steps: int = PROTOCOL["steps"],
    eval_every: int = PROTOCOL["eval_every"],
    eval_episodes: int = PROTOCOL["eval_episodes"],
) -> Path:
    """Writes the grid (``DIR/grid.toml``, a sweep, and a config per task and learner under
    ``DIR/configs``) and returns the sweep's path. Planning again with the same settings
    changes nothing; other settings are refused while runs of the old ones exist."""
    out = Path(out)
    # One spelling per learner: `nash_dqn` (as configs wrote it before) is `nash-dqn`.
    learners = [name.strip().replace("_", "-") for name in learners]
    # Everything is checked before anything is written: a refused plan leaves no half grid.
    for t in tasks:
        if t not in TASKS:
            raise ValueError(f"task {t!r}: the tasks are {list(TASKS)}")
    if not tasks or not learners:
        raise ValueError("--tasks and --learners each need one name or more")
    for learner in learners:
        takes(learner, TASKS[tasks[0]])  # refuses a name that is not a learner
    for option, value, least in [
        ("--seeds", seeds, 1),
        ("--steps", steps, 1),
        ("--eval-every", eval_every, 1),
        ("--eval-episodes", eval_episodes, 1),
    ]:
        if not isinstance(value, int) or isinstance(value, bool) or value < least:
            raise ValueError(f"{option} {value!r}: give a whole number, {least} or more (a run needs a step budget and evaluations)")
    if out.exists() and not out.is_dir():
        raise ValueError(f"{out} is a file: the benchmark writes a directory (give another DIR)")
    configs = out / "configs"
    configs.mkdir(parents=True, exist_ok=True)
    names = []
    for t in tasks:
        for learner in learners:
            if not takes(learner, TASKS[t]):
                continue
            name = f"{t}__{learner}"
            text = cell_config(t, learner, steps, eval_every, eval_episodes)
            path = configs / f"{name}.toml"
            if path.exists() and path.read_text() != text and (out / "runs" / name).exists():
                raise ValueError(
                    f"{path} was planned with other settings and has runs in {out / 'runs' / name}: "
                    "plan into another directory, or remove those runs"
                )
            _write(path, text)
            names.append(name)
    # Absolute paths: the grid runs from any directory, and on any node that sees this one
    # at the same path (Slurm, Ray). Planning again after a move rewrites them.
    grid = out / "grid.toml"
    root = out.resolve()
    listed = ",\n".join(f"    {_toml(str(root / 'configs' / (n + '.toml')))}" for n in names)
    _write(
        grid,
        "# The benchmark grid (python -m slicc.benchmark plan): a sweep of tasks x learners x seeds.\n"
        f"out = {_toml(str(root / 'runs'))}\nconfigs = [\n{listed},\n]\nseeds = {list(range(seeds))}\n",
    )
    _write(
        out / "benchmark.json",
        json.dumps(
            {
                "tasks": {t: TASKS[t].__dict__ for t in tasks},
                "learners": list(learners),
                "seeds": seeds,
                "steps": steps,
                "eval_every": eval_every,
                "eval_episodes": eval_episodes,
                "protocol": PROTOCOL,
                "versions": _versions(),
            },
            indent=2,
            default=list,
        )
        + "\n",
    )
    return grid


def _versions() -> dict[str, Optional[str]]:
    """The packages a run's numbers depend on, as installed."""
    from importlib import metadata

    found: dict[str, Optional[str]] = {}
    for package in ("slicc", "pettingzoo", "gymnasium", "mpe2", "lbforaging", "numpy"):
        try:
            found[package] = metadata.version(package)
        except metadata.PackageNotFoundError:
            found[package] = None
    return found


def _write(path: Path, text: str) -> None:
    """Written whole or not at all."""
    partial = path.with_name(f".{path.name}.partial-{os.getpid()}")
    partial.write_text(text)
    os.replace(partial, path)


def cells(out: "str | os.PathLike[str]") -> list[tuple[int, str, int, Path]]:
    """The grid's runs: ``(index, config name, seed, run directory)``."""
    from slicc import _core

    return [(i, n, s, Path(p)) for i, n, s, p in _core.sweep_runs(str(Path(out) / "grid.toml"))]


def run_cell(out: "str | os.PathLike[str]", index: int) -> str:
    """Runs (or resumes, or skips) cell ``index`` of the grid in ``out``; says what it did."""
    from slicc import _core

    return _core.sweep_run(str(Path(out) / "grid.toml"), index)


def _follow_parent(parent: int) -> None:
    """A worker's initializer: stop when the process that started the pool is gone (killed
    with SIGKILL or SIGTERM, its workers would wait for cells forever). SIGTERM lets a cell
    in progress stop as a run does (it resumes next time)."""
    import signal
    import threading

    def watch() -> None:
        while os.getppid() == parent:
            time.sleep(1.0)
        os.kill(os.getpid(), signal.SIGTERM)

    threading.Thread(target=watch, daemon=True, name="slicc-follow-parent").start()


def _run_cell_quietly(args: tuple[str, int]) -> tuple[int, str, float]:
    start = time.monotonic()
    try:
        what = run_cell(*args)
    except Exception as e:  # noqa: BLE001 - reported, the other cells go on
        what = f"failed: {e}"
    return args[1], what, time.monotonic() - start


def run(out: "str | os.PathLike[str]", jobs: int = 1, index: Optional[int] = None) -> list[int]:
    """Runs the grid's cells (one, with ``index``) on ``jobs`` processes; returns the failed
    indices. Each cell is a pure function of (config, seed): ``jobs`` changes no number."""
    out = Path(out).resolve()
    listed = cells(out)
    if index is not None:
        if not 0 <= index < len(listed):
            raise ValueError(f"--index {index} is out of range: the grid has {len(listed)} cells, indices 0 to {len(listed) - 1}")
        what = run_cell(out, index)
        print(f"cell {index} ({listed[index][1]}, seed {listed[index][2]}): {what}", flush=True)
        return []
    failed = []
    todo = [(str(out), i) for i, *_ in listed]
    if jobs <= 1:
        results = map(_run_cell_quietly, todo)
    else:
        import concurrent.futures as cf
        import multiprocessing as mp

        pool = cf.ProcessPoolExecutor(
            max_workers=jobs, mp_context=mp.get_context("spawn"), initializer=_follow_parent, initargs=(os.getpid(),)
        )
        results = (f.result() for f in cf.as_completed([pool.submit(_run_cell_quietly, t) for t in todo]))
    for k, (i, what, seconds) in enumerate(results, 1):
        _, name, seed, _ = listed[i]
        print(f"[{k}/{len(listed)}] cell {i} ({name}, seed {seed}): {what} ({seconds:.0f} s)", flush=True)
        if what.startswith("failed"):
            failed.append(i)
    return failed


def _grid_settings(args: argparse.Namespace) -> dict[str, Any]:
    """The grid's settings: those ``args.dir``'s benchmark.json recorded (the protocol's if it
    has none), with the options ``args`` gives changed."""
    out = args.dir
    settings: dict[str, Any] = {
        "tasks": list(TASKS),
        "learners": list(LEARNERS),
        "seeds": PROTOCOL["seeds"],
        "steps": PROTOCOL["steps"],
        "eval_every": PROTOCOL["eval_every"],
        "eval_episodes": PROTOCOL["eval_episodes"],
    }
    recorded = Path(out) / "benchmark.json"
    if recorded.exists():
        saved = json.loads(recorded.read_text())
        settings.update({k: saved[k] for k in settings if k in saved})
        settings["tasks"] = list(saved.get("tasks", settings["tasks"]))
    for key in settings:
        given = getattr(args, key, None)
        if given is not None:
            settings[key] = list(given) if isinstance(given, list) else given
    return settings


def main(argv: Optional[Sequence[str]] = None) -> int:
    parser = argparse.ArgumentParser(
        prog="python -m slicc.benchmark",
        description=__doc__.split("\n\n")[0] + " See docs/benchmarks.md.",
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    sub = parser.add_subparsers(dest="command", required=True)

    # The grid's options default to None, so that `run DIR` on a planned grid keeps its
    # settings (benchmark.json) and changes only the ones given.
    def grid_options(p: argparse.ArgumentParser) -> None:
        p.add_argument("--tasks", nargs="+", metavar="TASK", help=f"of {', '.join(TASKS)} (all)")
        p.add_argument("--learners", nargs="+", metavar="NAME", help=f"of {', '.join(LEARNERS)} (all)")
        p.add_argument("--seeds", type=int, help=f"seeds 0..N-1 ({PROTOCOL['seeds']})")
        p.add_argument("--steps", type=int, help=f"environment steps per run ({PROTOCOL['steps']})")
        p.add_argument("--eval-every", type=int, help=f"steps between greedy evaluations ({PROTOCOL['eval_every']})")
        p.add_argument("--eval-episodes", type=int, help=f"episodes per evaluation ({PROTOCOL['eval_episodes']})")

    p = sub.add_parser("plan", help="write the grid (DIR/grid.toml) without running it")
    p.add_argument("dir", type=Path)
    grid_options(p)
    p = sub.add_parser("run", help="plan (DIR's grid, with the options given changed) and run its cells, then report")
    p.add_argument("dir", type=Path)
    grid_options(p)
    p.add_argument("--jobs", type=int, default=os.cpu_count() or 1, help="cells at once, one process each (all cores)")
    p.add_argument("--index", type=int, help="run only this cell (a Slurm array task: $SLURM_ARRAY_TASK_ID)")
    p = sub.add_parser("list", help="the grid's cells: index, config, seed, run directory, state")
    p.add_argument("dir", type=Path)
    p = sub.add_parser("report", help="write DIR/report from the finished cells")
    p.add_argument("dir", type=Path)
    p.add_argument("--resamples", type=int, default=2000, help="bootstrap resamples (2000)")
    p = sub.add_parser("speed", help="per task: env steps/s alone, through slicc, and training steps/s")
    p.add_argument("dir", type=Path, nargs="?", help="a benchmark directory whose runs' timing to read")
    p.add_argument("--tasks", nargs="+", default=list(TASKS), metavar="TASK")
    p.add_argument("--steps", type=int, default=20000, help="random steps per measurement (20000)")
    args = parser.parse_args(argv)
    if args.command in ("report", "list") and not (args.dir / "benchmark.json").is_file():
        print(f"error: {args.dir} is not a benchmark directory (it has no benchmark.json): make one with `plan {args.dir}` or `run {args.dir}`", file=sys.stderr)
        return 2
    if args.command == "speed":
        unknown = [t for t in args.tasks if t not in TASKS]
        if unknown or args.steps < 1:
            what = f"task {unknown[0]!r}: the tasks are {list(TASKS)}" if unknown else f"--steps {args.steps}: give 1 or more"
            print(f"error: {what}", file=sys.stderr)
            return 2
    try:
        return _main(args)
    except (ValueError, OSError) as e:
        # A refused input is one line, as the `slicc` command prints it, not a traceback.
        print(f"error: {e}", file=sys.stderr)
        return 2


def _main(args: argparse.Namespace) -> int:
    if args.command in ("plan", "run"):
        # Planning is idempotent, so `run` plans too: the grid is always the settings'.
        grid = plan(args.dir, **_grid_settings(args))
        print(f"grid: {grid} ({len(cells(args.dir))} cells)")
    if args.command == "run":
        failed = run(args.dir, args.jobs, args.index)
        if failed:
            print(f"{len(failed)} cells failed (indices {failed}): run the same command again to resume them", file=sys.stderr)
            return 1
        if args.index is None:
            from slicc import benchmark_report

            print(f"report: {benchmark_report.write(args.dir)}")
    elif args.command == "list":
        from slicc import _core

        for i, name, seed, path in cells(args.dir):
            state = "not started"
            if (path / "config.toml").exists():
                state = "complete" if _core.run_complete(str(path)) else "started"
            print(f"{i:>4}  {name:<40} seed {seed:<3} {state:<12} {path}")
    elif args.command == "report":
        from slicc import benchmark_report

        print(f"report: {benchmark_report.write(args.dir, resamples=args.resamples)}")
    elif args.command == "speed":
        from slicc import benchmark_report

        print(benchmark_report.speed_table(args.tasks, args.steps, args.dir))
    return 0


if __name__ == "__main__":
    sys.exit(main())
