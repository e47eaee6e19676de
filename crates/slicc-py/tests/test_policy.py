"""Trained policies from Python: decisions equal to `slicc inspect --json`, batches, ONNX."""

from __future__ import annotations

import json
import subprocess

import numpy as np
import onnxruntime as ort
import pytest

import slicc

# Two observations of both robots (x, y, theta, v of P then of I): the start, and a turn.
STATES = np.array(
    [
        [0.0, 0.25, 0.0, 0.0, 0.0, -0.25, 0.0, 0.0],
        [0.3, 0.2, 0.4, 0.1, 0.28, -0.31, -0.2, 0.05],
    ],
    dtype=np.float32,
)


def inspect_json(cli, run, state):
    obs = ",".join(repr(float(v)) for v in state)
    out = subprocess.run(
        [cli, "inspect", "--run", str(run), "--obs", obs, "--json"],
        check=True,
        capture_output=True,
        text=True,
    ).stdout
    return json.loads(out)


def test_decide_is_what_slicc_inspect_prints(cli, small_run):
    policy = slicc.load_run(small_run)
    assert policy.learner == "slicc" and policy.episodes == 20
    for state in STATES:
        d = policy.decide(state, state[4:])
        j = inspect_json(cli, small_run, state)
        assert d.keys() == j.keys()
        assert d["q_p"].shape == (9, 9) and d["q_i"].shape == (9,)
        np.testing.assert_array_equal(d["q_p"], np.array(j["q_p"]))
        np.testing.assert_array_equal(d["q_i"], np.array(j["q_i"]))
        for key in ("best_response", "leader_action", "gap"):
            assert d[key] == j[key]
        assert list(d["expected_pair"]) == j["expected_pair"]
        assert list(d["joint_action"]) == j["joint_action"]
        # Eq. 7: I's best response is the argmax of its own Q-values; eq. 6: P's action is
        # the best row against it.
        assert d["best_response"] == int(np.argmax(d["q_i"]))
        assert d["leader_action"] == int(np.argmax(d["q_p"][:, d["best_response"]]))


def test_a_batch_gives_each_rows_answer(small_run):
    policy = slicc.load_run(small_run)
    rng = np.random.default_rng(0)
    batch = (STATES[[0, 1, 0, 1]] + rng.normal(0, 0.05, (4, 8))).astype(np.float32)
    actions = policy.act(batch, batch[:, 4:])
    decisions = policy.decide(batch, batch[:, 4:])
    assert actions.shape == (4, 2) and actions.dtype == np.int64
    assert decisions["q_p"].shape == (4, 9, 9)
    for r in range(4):
        np.testing.assert_array_equal(actions[r], policy.act(batch[r], batch[r, 4:]))
        np.testing.assert_array_equal(decisions["joint_action"][r], actions[r])
        one = policy.decide(batch[r], batch[r, 4:])
        np.testing.assert_array_equal(decisions["q_p"][r], one["q_p"])


def test_bad_observations_are_refused_with_the_shape_expected(small_run):
    policy = slicc.load_run(small_run)
    with pytest.raises(slicc.ConfigError, match=r"expected \(1, 4\)"):
        policy.act(STATES[0], STATES[0])
    with pytest.raises(slicc.ConfigError, match="not finite"):
        policy.act(np.full(8, np.nan), np.zeros(4))
    with pytest.raises(slicc.SliccError, match="config.toml"):
        slicc.load_run(small_run / "no-such-run")


def test_onnx_models_compute_what_inspect_prints(cli, small_run, tmp_path):
    # Both ways of exporting: the CLI and policy.to_onnx.
    subprocess.run(
        [cli, "export", "--run", str(small_run), "--onnx", str(tmp_path / "cli")], check=True
    )
    files = slicc.load_run(small_run).to_onnx(tmp_path / "py")
    assert sorted(f.name for f in files) == ["I.onnx", "P.onnx"]
    for directory in (tmp_path / "cli", tmp_path / "py"):
        p = ort.InferenceSession(str(directory / "P.onnx"))
        i = ort.InferenceSession(str(directory / "I.onnx"))
        assert [x.name for x in p.get_inputs()] == ["obs_p"]
        assert [x.name for x in p.get_outputs()] == ["q_p"]
        meta = p.get_modelmeta().custom_metadata_map
        assert meta["output_layout"] == "9 * a_P + a_I"
        assert meta["action_names"].split(",")[3] == "v+1"
        # A dynamic batch: both states in one run.
        q_p = p.run(None, {"obs_p": STATES})[0]
        q_i = i.run(None, {"obs_i": STATES[:, 4:]})[0]
        assert q_p.shape == (2, 81) and q_i.shape == (2, 9)
        for r, state in enumerate(STATES):
            j = inspect_json(cli, small_run, state)
            np.testing.assert_allclose(q_p[r].reshape(9, 9), j["q_p"], atol=1e-5)
            np.testing.assert_allclose(q_i[r], j["q_i"], atol=1e-5)
