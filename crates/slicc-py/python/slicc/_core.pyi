"""Type stubs of the Rust extension module ``slicc._core`` (see ``src/*.rs``)."""

import os
from typing import Any, Callable, Optional, Sequence

import numpy as np
import numpy.typing as npt

__version__: str

class ConfigError(ValueError):
    """A config, override or argument that slicc refuses; names the field and the range."""

class SliccError(RuntimeError):
    """A run that could not be created, loaded, trained or written; names the file."""

class TransportEnv:
    """The cooperative-transport task of a run config (kinematic or physics simulator)."""

    def __init__(
        self,
        config: Optional[str | os.PathLike[str]] = None,
        overrides: Sequence[str] = (),
        seed: Optional[int] = None,
    ) -> None: ...
    @property
    def agents(self) -> list[str]: ...
    @property
    def observation_sizes(self) -> list[int]: ...
    @property
    def action_count(self) -> int: ...
    @property
    def action_names(self) -> list[str]: ...
    @property
    def max_steps(self) -> int: ...
    @property
    def config_toml(self) -> str: ...
    def reset(
        self, seed: Optional[int] = None
    ) -> tuple[list[npt.NDArray[np.float32]], dict[str, Any]]: ...
    def step(
        self, actions: Sequence[int]
    ) -> tuple[list[npt.NDArray[np.float32]], list[float], bool, bool, dict[str, Any]]: ...
    def robots(self) -> npt.NDArray[np.float64]: ...

class Policy:
    """A trained run's greedy policy."""

    def __init__(self, run_dir: str | os.PathLike[str]) -> None: ...
    @property
    def learner_name(self) -> str: ...
    @property
    def agents(self) -> list[str]: ...
    @property
    def action_names(self) -> list[str]: ...
    @property
    def episodes(self) -> int: ...
    @property
    def run_dir(self) -> str: ...
    @property
    def config_toml(self) -> str: ...
    @property
    def task_agents(self) -> list[tuple[str, str, int, int]]: ...
    @property
    def leader_sees_all(self) -> bool: ...
    def act(self, obs: Sequence[npt.NDArray[np.float32]]) -> npt.NDArray[np.int64]: ...
    def decide_json(self, obs: Sequence[npt.NDArray[np.float32]]) -> list[str]: ...
    def to_onnx(self, dir: str | os.PathLike[str]) -> list[str]: ...

def native_random_steps(
    steps: int,
    config: Optional[str | os.PathLike[str]] = None,
    overrides: Sequence[str] = (),
    seed: int = 0,
) -> tuple[int, float]: ...
def resolve_config(
    config: Optional[str | os.PathLike[str]] = None, overrides: Sequence[str] = ()
) -> str: ...
def train(
    out: str | os.PathLike[str],
    config: Optional[str | os.PathLike[str]] = None,
    overrides: Sequence[str] = (),
    resume: bool = False,
    episodes: Optional[int] = None,
    force: bool = False,
    progress: Optional[Callable[[int, int, float, bool], Any]] = None,
) -> str: ...
def train_env(
    out: str,
    make: Callable[[int], Any],
    overrides: Sequence[str] = (),
    task_args_json: str = "{}",
    resume: bool = False,
    episodes: Optional[int] = None,
    force: bool = False,
    progress: Optional[Callable[[int, int, float, Optional[bool]], None]] = None,
) -> str: ...
def evaluate_env(run_dir: str, make: Callable[[int], Any], episodes: int) -> str: ...
def task_random_steps(make: Callable[[int], Any], steps: int, seed: int = 0) -> tuple[int, float]: ...
def learners() -> list[tuple[str, bool, bool, str]]: ...
def sweep_runs(sweep: str | os.PathLike[str]) -> list[tuple[int, str, int, str]]: ...
def sweep_run(sweep: str | os.PathLike[str], index: int) -> str: ...
def report(
    runs: Sequence[str | os.PathLike[str]],
    out: str | os.PathLike[str],
    window: int = 100,
    resamples: int = 1000,
) -> str: ...
