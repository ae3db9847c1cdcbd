"""The single-agent team (issue 41): no human, the AI agent controls every action dimension.

``TeamEnv(env)`` and ``TeamPbrlSAC("HalfCheetah-v5")`` on real MuJoCo envs: the same PbRL code
path as a team's, through the Python API, checkpoints, the zoo CLI and a grid spec; the human
settings are refused by name before anything is built.
"""

import json
import subprocess
import sys
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest
import yaml
from conftest import TINY_GRID_PARAMS
from stable_baselines3.common.callbacks import BaseCallback

from sb3_teampref import TeamEnv, TeamPbrlSAC
from sb3_teampref.algorithms.checkpoint import TeamCheckpointCallback, latest_checkpoint, load_checkpoint
from sb3_teampref.common.team import HUMAN_SOURCE_NONE, ActionSplit
from sb3_teampref.envs.registry import make_env
from sb3_teampref.experiments.cell import CELL_FILES
from sb3_teampref.experiments.runner import run_experiment
from sb3_teampref.experiments.spec import ExperimentSpecError, load_spec

CLI = str(Path(sys.executable).parent / "sb3-teampref")
#: Sessions at steps 150, 250, 350 (100 seed + 50 pre-training steps), 4 queries each.
SCHEDULE = dict(
    learning_starts=100,
    unsupervised_steps=50,
    feedback_freq=100,
    queries_per_session=4,
    max_labels=12,
    segment_length=10,
    reset_critic_updates=5,
    reward_epochs=5,
    batch_size=32,
    buffer_size=2000,
)
#: The human settings a single-agent team refuses, with the value its error names.
HUMAN_ONLY = [
    ({"access_budget": 0.1}, "access_budget=0.1"),
    ({"access_budget": 0.0}, "access_budget=0.0"),
    ({"human_policies": "flexible"}, "human_policies='flexible'"),
    ({"human_after_budget": "bc"}, "human_after_budget='bc'"),
]


# ---------------------------------------------------------------------- the env
def test_action_split_has_an_empty_human_part_only_when_asked():
    with pytest.raises(ValueError, match="Both agents need at least one action dimension"):
        ActionSplit.build((), (0, 1, 2), 3)
    with pytest.raises(ValueError, match=r"no human_dims, got human_dims=\[0\]"):
        ActionSplit.build((0,), (1, 2), 3, no_human=True)
    split = ActionSplit.build((), (0, 1, 2), 3, no_human=True)
    assert not split.has_human and ActionSplit.build((0,), (1, 2), 3).has_human
    action = np.array([[0.1, -0.2, 0.3]], dtype=np.float32)
    np.testing.assert_array_equal(split.merge(action, np.zeros((1, 0), np.float32)), action)
    agent, human = split.split(action)
    np.testing.assert_array_equal(agent, action)
    assert human.shape == (1, 0)


def test_a_single_agent_team_env_steps_exactly_as_its_base_env():
    base, team = gym.make("Hopper-v5"), TeamEnv(gym.make("Hopper-v5"))
    assert team.action_space == base.action_space and team.human_action_space.shape == (0,)
    assert team.action_split == ActionSplit((), (0, 1, 2), 3)
    rng = np.random.default_rng(0)
    obs_b, _ = base.reset(seed=3)
    obs_t, info = team.reset(seed=3)
    np.testing.assert_array_equal(obs_b, obs_t)
    resets = 0
    for _ in range(300):  # Hopper falls within tens of steps: several unseeded resets
        action = rng.uniform(-1, 1, 3).astype(np.float32)
        out_b, out_t = base.step(action), team.step(action)
        for a, b in zip(out_b[:4], out_t[:4], strict=True):
            np.testing.assert_array_equal(a, b)
        info = out_t[4]
        assert info["human_source"] == HUMAN_SOURCE_NONE and info["human_action"].shape == (0,)
        np.testing.assert_array_equal(info["joint_action"], action)
        if out_b[2] or out_b[3]:
            resets += 1
            np.testing.assert_array_equal(base.reset()[0], team.reset()[0])  # no draw of a human's
    assert resets >= 2
    with pytest.raises(ValueError, match=r"human_dims=\[0\] need human_policies"):
        TeamEnv(gym.make("Hopper-v5"), human_dims=(0,))


@pytest.mark.parametrize("kwargs, named", HUMAN_ONLY)
def test_each_human_setting_is_refused_by_name_before_any_env_is_built(monkeypatch, kwargs, named):
    def no_env(*args, **kw):
        raise AssertionError("an env was built")

    monkeypatch.setattr(gym, "make", no_env)
    for build in (lambda: TeamPbrlSAC("HalfCheetah-v5", **kwargs), lambda: make_env("HalfCheetah-v5", **kwargs)):
        with pytest.raises(ValueError, match=rf"{named} needs a human, but HalfCheetah-v5 is a single-agent team"):
            build()
    with pytest.raises(ValueError, match=r"human_model_kwargs=\{'net_arch': \[8\]\} need a human"):
        TeamPbrlSAC("HalfCheetah-v5", human_model_kwargs={"net_arch": [8]})
    monkeypatch.undo()
    if "human_policies" not in kwargs:  # TeamEnv itself refuses them too
        with pytest.raises(ValueError, match=named):
            TeamEnv(gym.make("Hopper-v5"), **kwargs)


# ---------------------------------------------------------------------- TeamPbrlSAC
class _JointActions(BaseCallback):
    """Record the joint action the env stepped with, each step."""

    def __init__(self):
        super().__init__()
        self.actions = []

    def _on_step(self) -> bool:
        self.actions.append(self.locals["infos"][0]["joint_action"].copy())
        return True


def test_pebble_learns_from_feedback_on_the_whole_action_and_round_trips(tmp_path):
    model = TeamPbrlSAC("HalfCheetah-v5", seed=0, teacher="noisy", query_sampler="kcenter_disagreement", **SCHEDULE)
    assert model.action_space.shape == (6,) and not model.action_split.has_human and model.team_env_id == "HalfCheetah-v5"
    recorded = _JointActions()
    model.learn(400, callback=[recorded, TeamCheckpointCallback(200, tmp_path / "checkpoints")])
    assert (model.feedback_sessions, model.labels_queried, len(model.preferences)) == (3, 12, 12)
    assert model.preferences.joint_actions.shape[-1] == 6  # segments of the env's full action
    buffer, n = model.replay_buffer, model.replay_buffer.n_stored
    assert buffer.human_actions.shape[-1] == 0
    # The buffer's joint action is the one the env stepped with: the whole action is the AI's.
    np.testing.assert_allclose(buffer.joint_actions(np.arange(n), np.zeros(n, int)), np.array(recorded.actions)[:n], atol=1e-6)
    assert np.abs(buffer.rewards[:n]).max() > 0  # relabelled by the learned reward model
    assert model.logger.name_to_value.get("pref/oracle_share", 0.0) == 0.0  # no human acted
    mean, _ = model.evaluate_team(n_eval_episodes=1)
    assert np.isfinite(mean)

    model.save(tmp_path / "model.zip")
    loaded = TeamPbrlSAC.load(tmp_path / "model.zip")  # rebuilds its single-agent env from the id
    assert loaded.action_split == model.action_split and loaded.env.get_attr("action_split")[0] == model.action_split
    np.testing.assert_array_equal(loaded.preferences.labels, model.preferences.labels)
    obs = model.observation_space.sample()
    np.testing.assert_array_equal(loaded.predict(obs, deterministic=True)[0], model.predict(obs, deterministic=True)[0])

    resumed = load_checkpoint(latest_checkpoint(tmp_path / "checkpoints"))  # step 400: 3 sessions
    assert resumed.num_timesteps == 400 and resumed.feedback_sessions == 3
    resumed.learn(100, reset_num_timesteps=False)
    assert resumed.num_timesteps == 500 and resumed.labels_queried == 12  # the budget spent: no more labels


@pytest.mark.parametrize("method, sampler", [("surf", "entropy"), ("rune", "uniform")])
def test_surf_and_rune_run_on_a_single_agent_env_instance(method, sampler):
    env = gym.make("HalfCheetah-v5")  # an env instance that is no team env
    model = TeamPbrlSAC(env, method=method, seed=1, query_sampler=sampler, **{**SCHEDULE, "max_labels": 4})
    assert model.team_env_id == "HalfCheetah-v5" and model.get_env().get_attr("action_split")[0].human_dims == ()
    model.learn(200)
    assert model.feedback_sessions == 1 and len(model.preferences) == 4
    if method == "surf":
        assert len(model.unlabeled) > 0  # SURF's pseudo-labelled pairs
    else:
        assert model.replay_buffer.reward_source is not None


# ---------------------------------------------------------------------- the zoo CLI and grids
def test_zoo_cli_trains_a_single_agent_and_refuses_a_human_setting(tmp_path):
    params = ["learning_starts:100", "unsupervised_steps:50", "feedback_freq:100", "queries_per_session:4"]
    params += ["max_labels:8", "segment_length:10", "reward_epochs:5", "batch_size:32"]
    command = [CLI, "train", "--env", "Hopper-v5", "-n", "300", "-f", "logs", "--seed", "0", "--num-threads", "1"]
    command += ["--eval-freq", "150", "--eval-episodes", "2", "-params", *params]
    result = subprocess.run(command, cwd=tmp_path, capture_output=True, text=True, timeout=300)
    assert result.returncode == 0, result.stderr[-3000:]
    assert "[pref] step 150: session 1" in result.stdout
    model = TeamPbrlSAC.load(tmp_path / "logs" / "team_pbrl_sac" / "Hopper-v5_1" / "Hopper-v5.zip")
    assert model.num_timesteps == 300 and model.labels_queried == 8 and not model.action_split.has_human
    evaluations = np.load(tmp_path / "logs" / "team_pbrl_sac" / "Hopper-v5_1" / "evaluations.npz")
    assert evaluations["timesteps"].tolist() == [150, 300]

    refused = subprocess.run(
        [*command[: -len(params) - 1], "--env-kwargs", "access_budget:0.1"], cwd=tmp_path, capture_output=True, text=True
    )
    assert refused.returncode != 0
    assert "access_budget=0.1 needs a human, but Hopper-v5 is a single-agent team" in refused.stdout + refused.stderr
    assert not (tmp_path / "logs" / "team_pbrl_sac" / "Hopper-v5_2").exists()  # refused before any run folder


def _spec(tmp_path, **overrides):
    spec = dict(envs=["Hopper-v5"], conditions=["specified"], methods=["pebble"], seeds=[0], n_timesteps=300)
    spec.update(eval_freq=150, eval_episodes=1, profile="cpu", params=TINY_GRID_PARAMS, references=[], **overrides)
    path = tmp_path / "single.yml"
    path.write_text(yaml.safe_dump(spec))
    return path


def test_a_grid_spec_runs_a_single_agent_cell(tmp_path):
    spec = load_spec(_spec(tmp_path))
    assert run_experiment(spec, tmp_path / "out", workers=0, progress_bar=False) == {"Hopper-v5/specified/pebble/seed_0": "done"}
    cell = tmp_path / "out" / "Hopper-v5" / "specified" / "pebble" / "seed_0"
    result = json.loads((cell / CELL_FILES["result"]).read_text())
    assert result["timestep"] == 300 and result["labels"] == 8  # sessions at 200 and 300, 4 queries each
    model = TeamPbrlSAC.load(cell / CELL_FILES["model"])
    assert model.team_env_id == "Hopper-v5" and not model.action_split.has_human


@pytest.mark.parametrize(
    "condition, named",
    [
        ("flexible", "human_policies='flexible'"),
        ("no_access", "access_budget=0.0"),
        ("partial_access", "access_budget=0.1"),
        ("partial_access_bc", "access_budget=0.1 and human_after_budget='bc'"),
        ({"name": "half", "access_budget": 0.5}, "access_budget=0.5"),
    ],
)
def test_a_grid_spec_refuses_a_human_condition_on_a_single_agent(tmp_path, condition, named):
    with pytest.raises(ExperimentSpecError, match=rf"{named} needs? a human, but Hopper-v5 is a single-agent team"):
        load_spec(_spec(tmp_path, conditions=[condition]))
