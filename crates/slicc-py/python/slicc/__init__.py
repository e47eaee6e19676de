"""slicc: Stackelberg Learning in Cooperative Control, from Python.

Two robots carry an object together: the prosocial robot P sees both robots, the
introspective robot I only itself, and every step is a Stackelberg game between their learned
Q-networks (Koh et al., "Cooperative Control of Mobile Robots with Stackelberg Learning").
The environment, the learners and the trainer are the Rust crate ``slicc``; this package
exposes them to Python:

- :func:`parallel_env` / :func:`aec_env`: the transport task as a PettingZoo environment;
- :func:`load_run`: a trained run's policy (``act``, ``decide``, ``to_onnx``);
- :func:`train`: the Rust trainer, with the GIL released (Ctrl-C checkpoints), on the
  transport task or any PettingZoo environment (``env=``); :func:`evaluate` for the latter;
- ``python -m slicc.ray_sweep SWEEP.toml``: a sweep's runs as Ray tasks;
- ``python -m slicc.bench``: steps per second of the environment from Python.
"""

from slicc._core import ConfigError, SliccError, TransportEnv, __version__
from slicc.env import AGENT_NAMES, TransportParallelEnv, aec_env, parallel_env
from slicc.policy import Policy, load_run
from slicc.training import evaluate, train, train_env

__all__ = [
    "AGENT_NAMES",
    "ConfigError",
    "Policy",
    "SliccError",
    "TransportEnv",
    "TransportParallelEnv",
    "__version__",
    "aec_env",
    "evaluate",
    "load_run",
    "parallel_env",
    "train",
    "train_env",
]
