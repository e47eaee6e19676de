"""Training from Python: the Rust trainer with the GIL released."""

from __future__ import annotations

import re
import sys
import time
from pathlib import Path
from typing import Any, Callable, Optional

from slicc import _core
from slicc._overrides import PathLike, override_list, path_or_none

Progress = Callable[[int, int, float, bool], None]


class _ProgressLine:
    """A one-line progress display on stderr: episode, mean reward and success of the last 100."""

    def __init__(self) -> None:
        self.rewards: list[float] = []
        self.successes: list[bool] = []
        self.last = 0.0
        self.tty = sys.stderr.isatty()

    def __call__(self, episode: int, total: int, reward: float, success: bool) -> None:
        self.rewards = (self.rewards + [reward])[-100:]
        self.successes = (self.successes + [success])[-100:]
        now = time.monotonic()
        if episode < total and now - self.last < (0.25 if self.tty else 30.0):
            return
        self.last = now
        line = (
            f"episode {episode}/{total} | reward(100) {sum(self.rewards) / len(self.rewards):.2f}"
            f" | success(100) {sum(self.successes) / len(self.successes):.2f}"
        )
        end = "\n" if episode == total or not self.tty else ""
        print(("\r" if self.tty else "") + line, end=end, file=sys.stderr, flush=True)


def train(
    config: Optional[PathLike] = None,
    *,
    seed: Optional[int] = None,
    out: Optional[PathLike] = None,
    episodes: Optional[int] = None,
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
    """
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
