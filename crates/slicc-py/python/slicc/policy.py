"""A trained run's policy in numpy: greedy actions, Stackelberg decisions, ONNX export."""

from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Any, Union

import numpy as np

from slicc import _core
from slicc._overrides import PathLike

# Decision fields that are names, not numbers: kept as they are, once per batch.
_NAMES = ("learner", "action_names", "agents")


class Policy:
    """The greedy policy of a run directory, as ``slicc eval`` and ``slicc inspect`` use it.

    Observations are numpy arrays in the task's units (m, rad, m/s): P's ``(x, y, theta, v)``
    of every robot (8 values for the pair), each follower's own 4. One observation per agent
    gives one answer; 2-D arrays (a batch of observations, one per row) give one per row.
    """

    def __init__(self, run_dir: PathLike) -> None:
        self._policy = _core.Policy(os.fspath(run_dir))

    @property
    def learner(self) -> str:
        """The learner's name (``slicc``, ``centralized``, ``independent``, ...)."""
        return self._policy.learner_name

    @property
    def agents(self) -> list[str]:
        """The task's agents, P's first (``["P", "I"]``)."""
        return self._policy.agents

    @property
    def action_names(self) -> list[str]:
        return self._policy.action_names

    @property
    def episodes(self) -> int:
        """Training episodes behind the weights."""
        return self._policy.episodes

    @property
    def run_dir(self) -> Path:
        return Path(self._policy.run_dir)

    @property
    def config_toml(self) -> str:
        return self._policy.config_toml

    def _batch(self, obs: tuple[Any, ...]) -> tuple[list[np.ndarray], bool]:
        arrays = [np.asarray(o, dtype=np.float32) for o in obs]
        single = all(a.ndim == 1 for a in arrays)
        if not single and not all(a.ndim == 2 for a in arrays):
            raise ValueError(
                "give every agent's observation as a 1-D array (one observation) or every one "
                f"as a 2-D array (a batch, one per row); got shapes {[a.shape for a in arrays]}"
            )
        rows = [np.ascontiguousarray(a.reshape(1, -1) if single else a) for a in arrays]
        return rows, single

    def act(self, obs_p: Any, obs_i: Any, *followers: Any) -> np.ndarray:
        """The greedy joint action ``[a_P, a_I]`` (int64), or one row per observation."""
        rows, single = self._batch((obs_p, obs_i, *followers))
        actions = self._policy.act(rows)
        return actions[0] if single else actions

    def decide(self, obs_p: Any, obs_i: Any, *followers: Any) -> dict[str, Any]:
        """The decision behind the greedy action, the fields of ``slicc inspect --json``.

        For SLiCC: ``q_p`` (Q^P, 9x9: rows P's action, columns I's), ``q_i`` (Q^I, 9),
        ``best_response`` (b, eq. 7), ``expected_pair`` (eq. 5), ``leader_action`` (eq. 6),
        ``gap`` and ``joint_action``; other learners have their own tables. With a batch,
        every numeric field gets a leading batch dimension.
        """
        rows, single = self._batch((obs_p, obs_i, *followers))
        decisions = [json.loads(text) for text in self._policy.decide_json(rows)]
        if single:
            return {
                k: v if k in _NAMES or np.isscalar(v) else np.asarray(v)
                for k, v in decisions[0].items()
            }
        first = decisions[0]
        return {
            k: first[k] if k in _NAMES else np.stack([np.asarray(d[k]) for d in decisions])
            for k in first
        }

    def to_onnx(self, directory: PathLike) -> list[Path]:
        """Writes each network as an ONNX model ``{network}.onnx`` into ``directory``
        (as ``slicc export --onnx``); returns the files."""
        return [Path(p) for p in self._policy.to_onnx(os.fspath(directory))]

    def __repr__(self) -> str:
        return f"Policy({str(self.run_dir)!r}, learner={self.learner!r}, episodes={self.episodes})"


def load_run(run_dir: Union[str, "os.PathLike[str]"]) -> Policy:
    """The trained policy of a run directory (its config.toml and weights.safetensors)."""
    return Policy(run_dir)
