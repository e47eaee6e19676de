"""The cooperative-transport task as a PettingZoo environment.

The Rust environment (``slicc._core.TransportEnv``) does the work: the paper's kinematic model
(eqs. 1-4) or the physics simulator (``env.simulator="physics"``), the configured reward
prototype (RP_alpha, RP_beta, global) and the success conditions. This module gives it
PettingZoo's parallel API, and an AEC form in the Stackelberg order (P acts first, then I).
"""

from __future__ import annotations

from typing import Any, Optional

import numpy as np
from gymnasium import spaces
from pettingzoo import ParallelEnv
from pettingzoo.utils import conversions

from slicc._core import TransportEnv
from slicc._overrides import PathLike, override_list, path_or_none

#: The PettingZoo agent name of each of the task's robots ("P", "I", "I1".."I3").
AGENT_NAMES = {
    "P": "prosocial",
    "I": "introspective",
    "I1": "introspective_1",
    "I2": "introspective_2",
    "I3": "introspective_3",
}


class TransportParallelEnv(ParallelEnv):
    """Two (or more) robots carrying an object: PettingZoo's parallel API over the Rust task.

    Agents ``prosocial`` (observes every robot: ``x, y, theta, v`` of P then of I, 8 values)
    and ``introspective`` (observes itself: 4 values), each with ``Discrete(9)`` actions
    (``none, v-2, v-1, v+1, v+2, w-2, w-1, w+1, w+2``). With ``env__followers=k`` the
    followers are ``introspective_1`` .. ``introspective_k``.

    ``terminations`` are true when the object is dropped, ``truncations`` at the time limit
    (200 steps). ``infos[agent]`` holds the step ``t``, the ``distance_error``, the reward
    terms ``r_int``, ``r_goal`` and ``r_ap`` (one per robot), and on the last step
    ``outcome``: ``success`` and the paper's three conditions.

    ``reset(seed=s)`` makes the episodes that follow a pure function of ``s``, as in Rust.
    """

    metadata = {"name": "slicc_transport_v0", "render_modes": [], "is_parallelizable": True}

    def __init__(
        self, config: Optional[PathLike] = None, seed: Optional[int] = None, **overrides: Any
    ) -> None:
        super().__init__()
        self._env = TransportEnv(path_or_none(config), override_list(overrides), seed)
        self.possible_agents = [AGENT_NAMES[a] for a in self._env.agents]
        self.agents: list[str] = []
        self.render_mode = None
        sizes = self._env.observation_sizes
        # Built once: observation_space(agent) returns the same object every call.
        self._observation_spaces = {
            a: spaces.Box(-np.inf, np.inf, shape=(n,), dtype=np.float32)
            for a, n in zip(self.possible_agents, sizes)
        }
        self._action_spaces = {
            a: spaces.Discrete(self._env.action_count) for a in self.possible_agents
        }
        self.state_space = spaces.Box(
            -np.inf, np.inf, shape=(4 * len(self.possible_agents),), dtype=np.float32
        )

    @property
    def action_names(self) -> list[str]:
        """The actions' names, by index."""
        return self._env.action_names

    @property
    def config_toml(self) -> str:
        """The resolved run config, as TOML."""
        return self._env.config_toml

    @property
    def max_steps(self) -> int:
        """The time limit in steps."""
        return self._env.max_steps

    def observation_space(self, agent: str) -> spaces.Box:
        return self._observation_spaces[agent]

    def action_space(self, agent: str) -> spaces.Discrete:
        return self._action_spaces[agent]

    def reset(
        self, seed: Optional[int] = None, options: Optional[dict] = None
    ) -> tuple[dict[str, np.ndarray], dict[str, dict]]:
        obs, info = self._env.reset(seed)
        self.agents = list(self.possible_agents)
        return (
            dict(zip(self.agents, obs)),
            {a: dict(info) for a in self.agents},
        )

    def step(self, actions: dict[str, Any]):
        if not self.agents:
            raise RuntimeError("the episode is over: call reset() before step()")
        missing = [a for a in self.agents if a not in actions]
        if missing:
            raise ValueError(f"step needs an action for every agent; missing: {missing}")
        joint = [int(actions[a]) for a in self.agents]
        obs, rewards, terminated, truncated, info = self._env.step(joint)
        agents = self.agents
        if terminated or truncated:
            self.agents = []
        return (
            dict(zip(agents, obs)),
            dict(zip(agents, rewards)),
            {a: terminated for a in agents},
            {a: truncated for a in agents},
            {a: dict(info) for a in agents},
        )

    def state(self) -> np.ndarray:
        """Every robot's ``[x, y, theta, v]`` (P first), as P observes them."""
        return self._env.robots().astype(np.float32).ravel()

    def render(self) -> None:
        """Nothing to render here: ``slicc render`` draws a trajectory CSV."""
        return None

    def close(self) -> None:
        pass


def parallel_env(
    config: Optional[PathLike] = None, seed: Optional[int] = None, **overrides: Any
) -> TransportParallelEnv:
    """The transport task as a PettingZoo ``ParallelEnv``.

    ``config`` is a run config (TOML) or None for the paper's defaults (SLiCC's RP_alpha
    task); ``overrides`` set its fields as ``slicc train --set`` does, a double underscore
    for a dot: ``parallel_env(env__reward="rp_beta")``,
    ``parallel_env(**{"env.simulator": "physics"})``.
    """
    return TransportParallelEnv(config, seed, **overrides)


def aec_env(
    config: Optional[PathLike] = None, seed: Optional[int] = None, **overrides: Any
):
    """The same task in PettingZoo's AEC form, in the Stackelberg order: P acts first, then I,
    who observes only itself (nothing of P's action); the step is taken once both acted."""
    return conversions.parallel_to_aec(parallel_env(config, seed, **overrides))
