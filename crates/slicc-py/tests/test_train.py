"""Training from Python: deterministic, interruptible with Ctrl-C, resumable bit for bit."""

from __future__ import annotations

import os
import signal

import pytest

import slicc
from conftest import SMALL


def test_the_same_config_and_seed_train_the_same_run(tmp_path):
    a = slicc.train(out=tmp_path / "a", episodes=6, seed=3, progress=False, **SMALL)
    b = slicc.train(out=tmp_path / "b", episodes=6, seed=3, progress=False, **SMALL)
    c = slicc.train(out=tmp_path / "c", episodes=6, seed=4, progress=False, **SMALL)
    metrics = lambda run: (run / "metrics.csv").read_text()  # noqa: E731
    assert metrics(a) == metrics(b)
    assert metrics(a) != metrics(c)
    assert (a / "weights.safetensors").read_bytes() == (b / "weights.safetensors").read_bytes()


def test_ctrl_c_checkpoints_and_resume_continues_exactly(tmp_path, ctrl_c):
    seen = []

    def interrupt_at_third(episode, total, reward, success):
        seen.append(episode)
        if episode == 3:
            os.kill(os.getpid(), signal.SIGINT)  # what Ctrl-C does

    with pytest.raises(KeyboardInterrupt):
        slicc.train(
            out=tmp_path / "cut", episodes=6, seed=3, progress=interrupt_at_third, **SMALL
        )
    assert seen == [1, 2, 3]
    assert list((tmp_path / "cut" / "checkpoints").iterdir())
    slicc.train(out=tmp_path / "cut", resume=True, progress=False)
    whole = slicc.train(out=tmp_path / "whole", episodes=6, seed=3, progress=False, **SMALL)
    assert (tmp_path / "cut" / "metrics.csv").read_text() == (whole / "metrics.csv").read_text()


def test_train_refuses_bad_input_before_it_starts(tmp_path):
    with pytest.raises(slicc.ConfigError, match="learn.hidden"):
        slicc.train(out=tmp_path / "x", learn__hidden=0, progress=False)
    with pytest.raises(ValueError, match="resume"):
        slicc.train(out=tmp_path / "x", resume=True, seed=1)
    slicc.train(out=tmp_path / "y", episodes=1, progress=False, **SMALL)
    with pytest.raises(slicc.SliccError, match="force"):
        slicc.train(out=tmp_path / "y", episodes=1, progress=False, **SMALL)
