"""Training from Python: the Rust trainer with the GIL released."""

from __future__ import annotations

import json
import os
import re
import sys
import time
from pathlib import Path
from typing import Any, Callable, Optional

from slicc import _core
from slicc._overrides import PathLike, override_list, path_or_none

Progress = Callable[[int, int, float, Optional[bool]], None]


class _ProgressLine:
    """A one-line progress display on stderr: episode, mean reward and success of the last 100."""

    def __init__(self) -> None:
        self.rewards: list[float] = []
        self.successes: list[bool] = []
        self.last = 0.0
        self.tty = sys.stderr.isatty()

    def __call__(self, episode: int, total: int, reward: float, success: Optional[bool]) -> None:
        self.rewards = (self.rewards + [reward])[-100:]
        if success is not None:
            self.successes = (self.successes + [success])[-100:]
        now = time.monotonic()
        if episode < total and now - self.last < (0.25 if self.tty else 30.0):
            return
        self.last = now
        line = f"episode {episode}/{total} | reward(100) {sum(self.rewards) / len(self.rewards):.2f}"
        if self.successes:
            line += f" | success(100) {sum(self.successes) / len(self.successes):.2f}"
        end = "\n" if episode == total or not self.tty else ""
        print(("\r" if self.tty else "") + line, end=end, file=sys.stderr, flush=True)


def train(
    config: Optional[PathLike] = None,
    *,
    env: Any = None,
    env_kwargs: Optional[dict] = None,
    learner: Optional[str] = None,
    leader: Optional[str] = None,
    leader_observes: Optional[str] = None,
    reward: Optional[str] = None,
    success_key: str = "success",
    observation_scale: str = "auto",
    observation_scale_steps: int = 1000,
    seed: Optional[int] = None,
    out: Optional[PathLike] = None,
    episodes: Optional[int] = None,
    steps: Optional[int] = None,
    force: bool = False,
    resume: bool = False,
    progress: "bool | Progress" = True,
    **overrides: Any,
) -> Path:
    """Trains a run as ``slicc train`` does and returns its directory.

    ``config`` is a run config (TOML) or None for the paper's SLiCC RP_alpha defaults;
    ``overrides`` set its fields (``learn__hidden=64`` or ``**{"learn.hidden": 64}``);
    ``out`` defaults to ``runs/<config name>-seed<seed>``. ``resume=True`` continues the run
    in ``out`` from its newest checkpoint (``episodes`` may raise its total). ``progress`` is
    True for a progress line on stderr, False for none, or a callable
    ``(episode, episodes, reward, success)``.

    Ctrl-C writes a checkpoint and raises KeyboardInterrupt; ``train(out=..., resume=True)``
    continues exactly where it stopped. The run is a pure function of (config, seed).

    ``env`` trains on a PettingZoo environment instead of the transport task (see
    :func:`train_env`).
    """
    if env is not None or (resume and out is not None and _is_env_run(out)):
        return train_env(
            env,
            env_kwargs=env_kwargs,
            learner=learner,
            leader=leader,
            leader_observes=leader_observes,
            reward=reward,
            success_key=success_key,
            observation_scale=observation_scale,
            observation_scale_steps=observation_scale_steps,
            seed=seed,
            out=out,
            episodes=episodes,
            steps=steps,
            force=force,
            resume=resume,
            progress=progress,
            **overrides,
        )
    for name, value in (("learner", learner), ("steps", steps)):
        if value is not None:
            overrides[name] = value
    for name, value in (("leader", leader), ("leader_observes", leader_observes), ("reward", reward)):
        if value is not None:
            raise ValueError(f"{name}= applies to a PettingZoo environment (env=...); the transport task's leader is P")
    items = override_list(overrides)
    if seed is not None:
        items.append(f"seed={int(seed)}")
    if resume and (config is not None or items or force):
        raise ValueError(
            "resume=True continues the run in `out` as it was configured: "
            "give no config, seed, overrides or force"
        )
    if out is None:
        if resume:
            raise ValueError("resume=True needs the run directory: train(out=DIR, resume=True)")
        resolved = _core.resolve_config(path_or_none(config), items)
        found = re.search(r"^seed\s*=\s*(\d+)", resolved, re.MULTILINE)
        stem = Path(config).stem if config is not None else "slicc"
        out = Path("runs") / f"{stem}-seed{found.group(1) if found else 0}"
    callback: Optional[Progress]
    callback = _ProgressLine() if progress is True else (progress or None)
    return Path(
        _core.train(
            str(out),
            config=None if resume else path_or_none(config),
            overrides=[] if resume else items,
            resume=resume,
            episodes=episodes,
            force=force,
            progress=callback,
        )
    )


def _is_env_run(out: PathLike) -> bool:
    """Whether the run in ``out`` trained on an environment of its own (``[task]``)."""
    try:
        import tomllib
    except ImportError:  # Python < 3.11
        return False
    path = Path(out) / "config.toml"
    if not path.exists():
        return False
    task = tomllib.loads(path.read_text()).get("task", {})
    return task.get("name", "transport") != "transport"


def _recorded_success_key(out: PathLike) -> str:
    """The info key a run reads success from (``task.args.success_key``; ``success`` where
    it recorded none). ``tomllib`` reads it where Python has it (3.11 on); before, the line
    under ``[task.args]`` as the trainer writes it."""
    text = (Path(out) / "config.toml").read_text()
    try:
        import tomllib
    except ImportError:  # Python 3.9 and 3.10
        tomllib = None
    if tomllib is not None:
        key = tomllib.loads(text).get("task", {}).get("args", {}).get("success_key", "success")
        return key if isinstance(key, str) else "success"
    section = re.search(r"^\[task\.args\]\s*$(.*?)(?=^\[|\Z)", text, re.MULTILINE | re.DOTALL)
    found = section and re.search(
        r"""^success_key\s*=\s*("(?:[^"\\]|\\.)*"|'[^']*')""", section.group(1), re.MULTILINE
    )
    if not found:
        return "success"
    value = found.group(1)
    if value.startswith("'"):
        return value[1:-1]  # a literal string: no escapes
    try:
        return json.loads(value)
    except ValueError:  # a TOML escape JSON lacks (\e, \U...): the text between the quotes
        return value[1:-1]


def _recorded_env(out: PathLike) -> tuple[str, dict]:
    """The importable environment name and its keyword arguments a run recorded (its success
    key: :func:`_recorded_success_key`)."""
    import tomllib

    task = tomllib.loads((Path(out) / "config.toml").read_text()).get("task", {})
    args = dict(task.get("args", {}))
    kwargs = dict(args.get("kwargs", {}))
    name = args.get("factory") or task.get("name", "")
    if ":" not in name:
        raise ValueError(
            f"the run in {out} trained on {name!r}, which cannot be imported again: "
            "pass the environment as env=..."
        )
    return name, kwargs


def train_env(
    env: Any,
    *,
    env_kwargs: Optional[dict] = None,
    learner: Optional[str] = None,
    leader: Optional[str] = None,
    leader_observes: Optional[str] = None,
    reward: Optional[str] = None,
    success_key: str = "success",
    observation_scale: str = "auto",
    observation_scale_steps: int = 1000,
    seed: Optional[int] = None,
    out: Optional[PathLike] = None,
    episodes: Optional[int] = None,
    steps: Optional[int] = None,
    force: bool = False,
    resume: bool = False,
    progress: "bool | Progress" = True,
    **overrides: Any,
) -> Path:
    """Trains a learner on a PettingZoo environment with the Rust trainer; returns the run.

    ``env`` is a ``ParallelEnv`` or AEC env, a zero-argument factory, or an importable name
    ``"package.module:factory"`` (called with ``env_kwargs``). A factory or name is recorded
    in the run's config.toml (``task.args.factory``, ``task.args.kwargs``), so
    ``train(out=..., resume=True)`` and :func:`evaluate` rebuild it; an instance or a lambda
    must be given again. ``leader`` names the agent that leads (P; the first by default),
    ``leader_observes`` is ``"all"`` (P sees its own observation then each follower's),
    ``"own"``, ``"state"`` (the environment's ``state()``) or ``"auto"`` (the default: the
    state for the centralized learner where the environment has one, else all); ``reward="team"`` pays every agent the sum (for ``centralized`` and ``vdn``,
    which it defaults to). ``steps`` stops at the end of the episode that reaches that many
    environment steps. Each episode is reset with a seed from (seed, episode), so a resume
    is exact. The GIL is held only while the environment steps.

    ``observation_scale`` says where each observed value's typical magnitude (used with
    ``learn__scale_inputs=True``) comes from: ``"auto"`` takes the ``Box`` bound where it is
    finite and, where it is not and the networks scale their inputs, the value's root mean
    square over ``observation_scale_steps`` steps of random actions before training, seeded
    by the run's seed and then frozen; ``"bounds"`` puts 1 where the bound is infinite. The
    run's config.toml records the scales (``task.agents``) and how each agent's were found
    (``task.args.observation_scale``), and every environment of the run gets them.
    """
    from slicc import tasks

    if observation_scale not in ("auto", "bounds"):
        raise ValueError(f"observation_scale={observation_scale!r}: allowed are 'auto' and 'bounds'")
    if (
        isinstance(observation_scale_steps, bool)
        or not isinstance(observation_scale_steps, int)
        or not 1 <= observation_scale_steps <= 10_000_000
    ):
        raise ValueError(
            f"observation_scale_steps={observation_scale_steps!r}: allowed is a whole number from 1 to 10000000"
        )
    if resume:
        if out is None:
            raise ValueError("resume=True needs the run directory: train(out=DIR, resume=True)")
        # The run's own success key, whether or not the environment is given again.
        success_key = _recorded_success_key(out)
        if env is None:
            name, kwargs = _recorded_env(out)
            env, env_kwargs = name, kwargs
        factory, _ = tasks.resolve(env, env_kwargs)
        make = tasks.make_adapter_factory(factory, success_key)
        callback = _ProgressLine() if progress is True else (progress or None)
        return Path(_core.train_env(str(out), make, resume=True, episodes=episodes, progress=callback))
    factory, name = tasks.resolve(env, env_kwargs)
    probe = tasks.Adapter(factory(), success_key=success_key)
    task_name = name or f"python:{tasks.describe(probe.env)}"
    if learner is not None:
        overrides["learner"] = learner
    kind = str(overrides.get("learner", "slicc"))
    if reward is None:
        team = {name for name, _teams, learns_team, *_ in _core.learners() if learns_team}
        reward = "team" if kind in team else "own"
    items = override_list(overrides)
    items += [
        f"task.name={_toml_string(task_name)}",
        f"task.reward={_toml_string(reward)}",
    ]
    if leader is not None:
        if leader not in probe.names:
            raise ValueError(f"leader={leader!r}: the environment's agents are {probe.names}")
        items.append(f"task.leader={_toml_string(leader)}")
    if leader_observes is not None:
        items.append(f"task.leader_observes={_toml_string(leader_observes)}")
    if seed is not None:
        items.append(f"seed={int(seed)}")
    if steps is not None:
        items.append(f"steps={int(steps)}")
        if episodes is None:
            episodes = 1 << 40  # the step budget ends the run
    # The environment's state is read only for a learner that trains on it (QMIX) or whose
    # P observes it (the centralized learner, by default, where the task has a state).
    lines = {line[0]: line for line in _core.learners()}
    trains_on_state, observes_state = lines[kind][4:6] if kind in lines else (False, False)
    observes = leader_observes if leader_observes is not None else "auto"
    with_state = trains_on_state or (
        probe.state_spec() is not None
        and (observes == "state" or (observes == "auto" and observes_state))
    )
    if observation_scale == "auto" and probe.unbounded(with_state):
        # Measured only where the networks use it, seeded by the run's seed.
        resolved = _core.resolve_config(None, items)
        if re.search(r"^scale_inputs\s*=\s*true", resolved, re.MULTILINE):
            found = re.search(r"^seed\s*=\s*(\d+)", resolved, re.MULTILINE)
            seed_found = int(found.group(1)) if found else 0
            probe.estimate_unbounded(observation_scale_steps, seed_found, with_state)
    args: dict = {"success_key": success_key, "observation_scale": probe.scaled_by}
    if "estimate" in " ".join(probe.scaled_by):
        # The trainer hands these to every environment of the run (slicc-py's task.rs).
        args["observation_scales"] = probe.scales
        args["observation_scale_steps"] = observation_scale_steps
    if with_state and probe.state_scaled_by is not None:
        args["state_scale_from"] = probe.state_scaled_by
        if "estimate" in probe.state_scaled_by:
            args["state_scale"] = probe.state_scale
            args["observation_scale_steps"] = observation_scale_steps
    if name is not None:
        args["factory"] = name
        args["kwargs"] = dict(env_kwargs or {})
    if out is None:
        stem = task_name.split(":")[-1].replace(".", "-")
        found = seed if seed is not None else 0
        out = Path("runs") / f"{stem}-{kind}-seed{found}"
    make = tasks.make_adapter_factory(factory, success_key)
    callback = _ProgressLine() if progress is True else (progress or None)
    return Path(
        _core.train_env(
            str(out),
            make,
            overrides=items,
            task_args_json=json.dumps(args),
            episodes=episodes,
            force=force,
            progress=callback,
        )
    )


def _toml_string(value: str) -> str:
    return json.dumps(str(value))


def evaluate(
    run: PathLike,
    episodes: int = 100,
    *,
    env: Any = None,
    env_kwargs: Optional[dict] = None,
) -> dict:
    """Greedy evaluation (ε = 0, the policy weights) of a run trained on a PettingZoo
    environment: ``episodes`` episodes on the evaluation stream's seeds. Returns the team's
    mean return with its 95% interval (``reward_mean``, ``reward_ci95``), each agent's
    (``agent_returns``: ``(mean, ci95)`` per agent, the leader first), and ``success_ratio``
    where the environment reports success (``has_success``). The environment is rebuilt
    from the run's record unless given."""
    from slicc import tasks

    if isinstance(episodes, bool) or not isinstance(episodes, int) or not 1 <= episodes <= 10_000_000:
        raise ValueError(f"episodes={episodes!r}: allowed is a whole number from 1 to 10000000")
    success_key = _recorded_success_key(run)
    if env is None:
        env, env_kwargs = _recorded_env(run)
    factory, _ = tasks.resolve(env, env_kwargs)
    make = tasks.make_adapter_factory(factory, success_key)
    report = json.loads(_core.evaluate_env(os.fspath(run), make, int(episodes)))
    report["agent_returns"] = [tuple(r) for r in report["agent_returns"]]
    return report
