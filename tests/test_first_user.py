"""What a first-time user hits (issue 19): TensorBoard, short runs, checks before any work, loading.

Real components throughout: MuJoCo team envs, SB3's training loop, logger and save/load.
The zoo's CLI cases run in a subprocess in tests/test_zoo.py.
"""

import re
import warnings

import gymnasium as gym
import numpy as np
import pandas as pd
import pytest
from stable_baselines3.common.env_util import make_vec_env
from stable_baselines3.common.logger import configure
from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

from sb3_teampref import TeamPbrlSAC
from sb3_teampref.zoo import ZooConfigError, validate_zoo_config


# ---------------------------------------------------------------------- 1. TensorBoard
def test_tensorboard_log_holds_the_pref_scalars(tiny_schedule, tmp_path):
    model = TeamPbrlSAC("MAHalfCheetah", seed=0, tensorboard_log=str(tmp_path), **tiny_schedule)
    model.learn(310)  # one session, at step 300; far less than SB3's 4 logged episodes
    (run,) = [p for p in tmp_path.iterdir() if p.is_dir()]
    events = EventAccumulator(str(run))
    events.Reload()
    assert {"pref/labels", "pref/reward_accuracy", "pref/true_reward_corr"} <= set(events.Tags()["scalars"])
    labels = events.Scalars("pref/labels")
    assert (labels[0].step, labels[0].value) == (300, 8.0)


# ---------------------------------------------------------------------- 2. short runs
def test_learn_shorter_than_four_episodes_writes_every_session(tiny_schedule, tmp_path):
    model = TeamPbrlSAC("MAHalfCheetah", seed=0, **tiny_schedule)
    model.set_logger(configure(str(tmp_path), ["csv"]))
    model.learn(610)  # sessions at 300 and 600; SB3's own dump would come after 4 000 steps
    log = pd.read_csv(tmp_path / "progress.csv")
    sessions = log.dropna(subset=["pref/reward_accuracy"])
    assert sessions["time/total_timesteps"].tolist() == [300, 600]
    assert sessions["pref/labels"].tolist() == [8, 16]


@pytest.mark.parametrize(
    "schedule, steps, message",
    [
        ({}, 1000, r"learn\(1000\) ends at step 1000, before the first feedback session at step 6000 \(learning_starts"),
        ({"learning_starts": 100, "unsupervised_steps": 200}, 50, "before the first feedback session at step 300"),
    ],
)
def test_learn_before_the_first_session_warns_once(schedule, steps, message):
    model = TeamPbrlSAC("MAHalfCheetah", seed=0, buffer_size=2000, **schedule)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        model.learn(steps)
    mine = [w for w in caught if "first feedback session" in str(w.message)]
    assert len(mine) == 1 and mine[0].category is UserWarning
    assert re.search(message, str(mine[0].message))
    assert mine[0].filename == __file__  # points at the user's learn() call
    model.env.close()


# ---------------------------------------------------------------------- 6. checks before any work
@pytest.mark.parametrize(
    "entry, message",
    [
        ({"env_kwargs": {"acess_budget": 1.0}}, "unknown env keyword argument 'acess_budget'; did you mean 'access_budget'"),
        ({"env_kwargs": {"ctrl_cost_weigth": 0.1}}, "'ctrl_cost_weigth'; did you mean 'ctrl_cost_weight'"),
        ({"method": "pebbel"}, "unknown method 'pebbel'; did you mean 'pebble'"),
        ({"query_sampler": "kcentre"}, "unknown query_sampler 'kcentre'; did you mean 'kcenter'"),
        ({"teacher": "mistakes"}, "unknown teacher 'mistakes'; did you mean 'mistake'"),
        ({"env_kwargs": {"human_policies": "no/such/human.npz"}}, "Human policy file 'no/such/human.npz' does not exist"),
        ({"env_kwargs": {"human_policies": ["halfcheetah_seed0", "halfcheetah_sed1"]}}, "did you mean 'halfcheetah_seed1'"),
    ],
)
def test_zoo_entry_with_a_bad_value_fails_naming_it(entry, message):
    with pytest.raises(ZooConfigError, match=message):
        validate_zoo_config({"MAHalfCheetah-v0": entry})


def test_zoo_entry_with_base_env_and_gym_make_kwargs_validates():
    env_kwargs = {"access_budget": 0.5, "human_policies": "flexible", "ctrl_cost_weight": 0.2, "max_episode_steps": 500}
    validate_zoo_config({"MAHalfCheetah-v0": {"env_kwargs": env_kwargs}, "MAHighwayRight-v0": {"env_kwargs": {"config": {}}}})


def test_misspelled_env_kwarg_fails_before_the_base_env_is_built():
    with pytest.raises(TypeError, match="MAHalfCheetah-v0 got an unknown env keyword argument 'acess_budget'"):
        gym.make("MAHalfCheetah-v0", acess_budget=0.5)


@pytest.mark.parametrize("build", ["gym.make", "TeamPbrlSAC"])
def test_human_policy_of_another_env_names_the_policy_and_the_env(build):
    message = r"MAHalfCheetah-v0: Human policy 0 \(MLPActorHuman\('hopper_seed0.npz'.*size 11, but HalfCheetah-v5 .* size 17"
    with pytest.raises(ValueError, match=message):
        if build == "gym.make":
            gym.make("MAHalfCheetah-v0", human_policies="hopper_seed0")
        else:
            TeamPbrlSAC("MAHalfCheetah", human_policies="hopper_seed0")


def test_reward_model_asks_for_the_joint_action():
    model = TeamPbrlSAC("MAHalfCheetah", buffer_size=1000)
    obs = np.zeros((4, 17), dtype=np.float32)
    ai_actions = np.zeros((4, 3), dtype=np.float32)
    with pytest.raises(ValueError, match=r"wants the joint action \(human \+ AI, .*\) of width 6, got actions of shape \(4, 3\)"):
        model.reward_model.predict(obs, ai_actions)
    joint = model.action_split.merge(ai_actions, np.zeros((4, 3), dtype=np.float32))  # the way the message gives
    assert model.reward_model.predict(obs, joint).shape == (4,)
    with pytest.raises(ValueError, match="observations of width 17, got shape"):
        model.reward_model.predict(obs[:, :11], joint)
    model.env.close()


@pytest.mark.parametrize(
    "kwargs, message",
    [
        (
            {"feedbak_freq": 500},
            r"TeamPbrlSAC\(\) got an unexpected keyword argument 'feedbak_freq'; did you mean 'feedback_freq'",
        ),
        ({"learnig_rate": 1e-3}, "'learnig_rate'; did you mean 'learning_rate'"),
        ({"batchsize": 64}, "'batchsize'; did you mean 'batch_size'"),
    ],
)
def test_misspelled_keyword_names_team_pbrl_sac_and_the_closest_argument(kwargs, message):
    with pytest.raises(TypeError, match=message):
        TeamPbrlSAC("MAHalfCheetah", **kwargs)


# ---------------------------------------------------------------------- 3. loading a VecEnv model
@pytest.mark.parametrize("n_envs", [1, 2])
def test_load_without_env_rebuilds_the_vec_env_it_was_trained_on(n_envs, tmp_path):
    venv = make_vec_env("MAHalfCheetah-v0", n_envs=n_envs, env_kwargs={"access_budget": 0.5})
    schedule = dict(learning_starts=50, unsupervised_steps=0, feedback_freq=50, segment_length=10, queries_per_session=4)
    model = TeamPbrlSAC(venv, method="surf", seed=0, buffer_size=2000, batch_size=32, max_labels=8, reward_epochs=2, **schedule)
    model.learn(70)  # a session at step 50, the next one due at step 100
    assert model.labels_queried == 4
    model.save(tmp_path / "surf.zip")
    loaded = TeamPbrlSAC.load(tmp_path / "surf.zip")
    assert loaded.get_env().num_envs == n_envs
    assert loaded.get_env().get_attr("access_budget") == [0.5] * n_envs
    # The schedule resumes on the rebuilt env: a session once its new buffer holds a stored segment.
    loaded.learn(40 * n_envs, reset_num_timesteps=False)
    assert loaded.num_timesteps == 70 + 40 * n_envs and loaded.labels_queried == 8
