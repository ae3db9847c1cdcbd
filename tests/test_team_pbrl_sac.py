import dataclasses

import gymnasium as gym
import numpy as np
import pandas as pd
import pytest
from stable_baselines3.common.callbacks import BaseCallback
from stable_baselines3.common.logger import configure

from sb3_teampref import PreferenceDataset, TeamEnv, TeamPbrlSAC
from sb3_teampref.algorithms.pbrl_config import CONFIG_FIELDS, PbrlConfig
from sb3_teampref.algorithms.reward_model_callback import FeedbackSchedule, PreferenceLearner


def buffer_predictions(model):
    buf = model.replay_buffer
    n = buf.n_stored
    positions = np.arange(n)[:, None].repeat(buf.n_envs, 1)
    envs = np.tile(np.arange(buf.n_envs), (n, 1))
    return buf.rewards[:n], model.reward_model.predict(buf.observations[:n], buf.joint_actions(positions, envs))


class CountSteps(BaseCallback):
    def __init__(self):
        super().__init__()
        self.calls = 0

    def _on_step(self):
        self.calls += 1
        return True


def test_short_learn_uses_labels_and_relabels_the_buffer(tiny_schedule, tmp_path):
    prefs_file = tmp_path / "labels.npz"
    model = TeamPbrlSAC("MAHalfCheetah", seed=0, preferences_path=str(prefs_file), **tiny_schedule)
    model.set_logger(configure(str(tmp_path), ["csv"]))
    user_cb = CountSteps()
    model.learn(1000, callback=user_cb, log_interval=1)  # logs are written when the episode ends
    assert user_cb.calls == 1000  # the user's callbacks still run
    # Sessions at 300 (first, after 100 seed + 200 pre-training steps), 600 and 900.
    assert model.feedback_sessions == 3
    assert len(model.preferences) == 24
    assert model.labels_left == 8
    on_disk = PreferenceDataset.load(str(prefs_file))  # labels are on disk after every session
    assert len(on_disk) == 24
    np.testing.assert_array_equal(on_disk.labels, model.preferences.labels)
    np.testing.assert_array_equal(on_disk.observations, model.preferences.observations)
    stored, predicted = buffer_predictions(model)
    np.testing.assert_allclose(stored, predicted, rtol=1e-5, atol=1e-6)
    assert not np.allclose(stored, model.replay_buffer.true_rewards[: len(stored)])
    assert model.last_session_stats["labels"] == 24
    assert -1.0 <= model.last_session_stats["true_reward_corr"] <= 1.0
    log = pd.read_csv(tmp_path / "progress.csv")
    row = log.iloc[-1]
    assert row["pref/labels"] == 24
    assert row["pref/oracle_share"] == 1.0  # full access: every human action from the oracle
    assert {"pref/reward_loss", "pref/reward_accuracy", "pref/true_reward_corr"} <= set(log.columns)
    mean, _ = model.evaluate_team(n_eval_episodes=1)
    assert np.isfinite(mean)


def test_critic_is_reset_after_pretraining_and_actor_kept(tiny_schedule):
    model = TeamPbrlSAC("MAHalfCheetah", seed=0, **tiny_schedule)
    model.learn(299)  # just before the first session
    actor_before = [p.detach().clone() for p in model.actor.parameters()]
    critic_before = model.critic
    model.config = dataclasses.replace(model.config, reset_critic_updates=0)
    model.learn(2, reset_num_timesteps=False)  # crosses step 300
    assert model.feedback_sessions == 1
    assert model.critic is not critic_before and model.policy.critic is model.critic
    for before, after in zip(actor_before, model.actor.parameters(), strict=True):
        # One SAC gradient step after the reset moves the actor a little, not a re-init.
        assert (after - before).abs().max() < 0.05
    assert model.replay_buffer.reward_source.phase == "learned"  # pre-training reward switched off


def test_save_load_round_trips_reward_model_labels_and_schedule(tiny_schedule, tmp_path):
    model = TeamPbrlSAC("MAHalfCheetah", seed=0, human_policies="halfcheetah_seed0", access_budget=0.5, **tiny_schedule)
    model.learn(700)
    model.save(tmp_path / "model.zip")
    model.save_replay_buffer(tmp_path / "buffer.pkl")
    loaded = TeamPbrlSAC.load(tmp_path / "model.zip")
    obs = np.random.default_rng(0).normal(size=(64, 17)).astype(np.float32)
    acts = np.random.default_rng(1).uniform(-1, 1, size=(64, 6)).astype(np.float32)
    np.testing.assert_array_equal(loaded.reward_model.predict(obs, acts), model.reward_model.predict(obs, acts))
    assert len(loaded.preferences) == len(model.preferences) == 16
    np.testing.assert_array_equal(loaded.preferences.labels, model.preferences.labels)
    assert (loaded.feedback_sessions, loaded.next_feedback_step, loaded.feedback_started) == (2, 900, True)
    assert loaded.access_budget == 0.5 and loaded.human_policies == "halfcheetah_seed0"
    # The query and teacher random streams continue rather than restart.
    assert loaded.query_rng.bit_generator.state == model.query_rng.bit_generator.state
    assert loaded.teacher.rng.bit_generator.state == model.teacher.rng.bit_generator.state
    opt_a = model.reward_model.optimizer.state_dict()["state"][0]["exp_avg"]
    opt_b = loaded.reward_model.optimizer.state_dict()["state"][0]["exp_avg"]
    np.testing.assert_array_equal(opt_a.numpy(), opt_b.numpy())
    loaded.load_replay_buffer(tmp_path / "buffer.pkl")
    np.testing.assert_array_equal(loaded.replay_buffer.true_rewards, model.replay_buffer.true_rewards)
    np.testing.assert_array_equal(loaded.replay_buffer.human_actions, model.replay_buffer.human_actions)
    # It continues where it stopped: the next session is at 900.
    loaded.learn(300, reset_num_timesteps=False)
    assert loaded.num_timesteps == 1000
    assert loaded.feedback_sessions == 3 and len(loaded.preferences) == 24
    stored, predicted = buffer_predictions(loaded)
    np.testing.assert_allclose(stored, predicted, rtol=1e-5, atol=1e-6)


def test_vecenv_and_sb3_arguments_keep_working(tiny_schedule):
    from stable_baselines3.common.env_util import make_vec_env

    vec = make_vec_env("MAHalfCheetah-v0", n_envs=2, seed=0)
    model = TeamPbrlSAC(
        vec, policy="MlpPolicy", gamma=0.98, tau=0.01, **{**tiny_schedule, "policy_kwargs": {"net_arch": [64, 64]}}
    )
    model.learn(800)
    assert model.gamma == 0.98 and model.feedback_sessions >= 1
    stored, predicted = buffer_predictions(model)
    np.testing.assert_allclose(stored, predicted, rtol=1e-5, atol=1e-6)


def test_bad_team_env_construction():
    with pytest.raises(ValueError, match=r"overlap at \[2\]"):
        TeamEnv(gym.make("HalfCheetah-v5"), [2, 3, 4], [0, 1, 2, 5], human_policies=lambda o: np.zeros(3))
    with pytest.raises(ValueError, match=r"\[6\] outside"):
        TeamEnv(gym.make("HalfCheetah-v5"), [3, 4, 6], [0, 1, 2], human_policies=lambda o: np.zeros(3))
    with pytest.raises(TypeError, match="Box"):
        TeamEnv(gym.make("CartPole-v1"), [0], [1], human_policies=lambda o: 0)
    # TeamPbrlSAC's own bad arguments: tests/test_bad_input.py


def test_first_session_waits_until_a_segment_fits():
    model = TeamPbrlSAC(
        "MAHalfCheetah", seed=0, learning_starts=10, unsupervised_steps=0, segment_length=20, queries_per_session=2, max_labels=4
    )
    model.learn(19)  # only 19 transitions: no 20-step segment yet, the session is postponed
    assert model.feedback_sessions == 0 and len(model.preferences) == 0
    model.learn(1, reset_num_timesteps=False)
    assert model.feedback_sessions == 1 and len(model.preferences) == 2


def test_queries_come_from_the_last_100_episodes_by_default(tiny_schedule):
    # 10-step episodes: the default window is 100 episodes = the last 1 000 transitions.
    env = gym.make("MAHalfCheetah-v0", max_episode_steps=10)
    schedule = {**tiny_schedule, "segment_length": 5, "feedback_freq": 1500, "buffer_size": 3000, "query_sampler": "uniform"}
    model = TeamPbrlSAC(env, seed=0, **schedule)
    model.learn(2000)  # sessions at 300 and 1 800: the second one may only look at steps 800..1 800
    buffer, labels = model.replay_buffer, model.preferences
    last = labels.session == labels.session.max()
    assert labels.session.max() == 1 and last.sum() == 8
    stored = buffer.observations[: buffer.n_stored, 0].astype(np.float32)

    def position(first_obs):
        (found,) = np.nonzero((stored == first_obs).all(-1))
        assert len(found) == 1
        return found[0]

    starts = [position(segment[0]) for segment in labels.observations[last].reshape(-1, *labels.observations.shape[2:])]
    assert min(starts) >= 800 and max(starts) < 1800
    # an explicit window narrows it further
    pairs = buffer.sample_segment_pairs(50, 5, np.random.default_rng(0), window=100)
    assert pairs.buffer_indices[..., 0].min() >= 1900


def test_no_path_carries_the_true_reward_to_sac_or_the_reward_model(tiny_schedule):
    # An affine, order-keeping change of the env reward leaves every oracle label as it was. If
    # the true reward reached SAC (buffer, sampling, normalisation) or the reward model by any
    # other path than the teacher's labels, the two trainings would differ.
    def train(scale, shift):
        env = gym.wrappers.TransformReward(gym.make("MAHalfCheetah-v0"), lambda r: scale * r + shift)
        model = TeamPbrlSAC(env, seed=3, method="rune", **tiny_schedule)
        model.learn(700)
        return model

    a, b = train(1.0, 0.0), train(1000.0, 5.0)
    np.testing.assert_array_equal(a.preferences.labels, b.preferences.labels)
    assert a.feedback_sessions == b.feedback_sessions == 2
    n = a.replay_buffer.n_stored
    np.testing.assert_array_equal(a.replay_buffer.rewards[:n], b.replay_buffer.rewards[:n])
    for (name, pa), pb in zip(a.policy.state_dict().items(), b.policy.state_dict().values(), strict=True):
        np.testing.assert_array_equal(pa.numpy(), pb.numpy(), err_msg=name)
    for pa, pb in zip(a.reward_model.parameters(), b.reward_model.parameters(), strict=True):
        np.testing.assert_array_equal(pa.detach().numpy(), pb.detach().numpy())
    assert not np.allclose(a.replay_buffer.true_rewards[:n], b.replay_buffer.true_rewards[:n])


def test_the_same_seed_gives_the_same_labels_and_weights_another_seed_does_not(tiny_schedule):
    def train(seed):
        model = TeamPbrlSAC("MAHalfCheetah", seed=seed, **{**tiny_schedule, "max_labels": 16})
        model.learn(450)
        return model.preferences.labels.copy(), np.concatenate([p.detach().numpy().ravel() for p in model.policy.parameters()])

    (labels_a, weights_a), (labels_b, weights_b), (_, weights_c) = train(0), train(0), train(1)
    assert len(labels_a) == 8
    np.testing.assert_array_equal(labels_a, labels_b)
    np.testing.assert_array_equal(weights_a, weights_b)
    assert not np.array_equal(weights_a, weights_c)


@pytest.mark.parametrize("share", [False, True])
def test_the_critic_reset_keeps_sb3s_features_extractor_sharing(share, tiny_schedule):
    model = TeamPbrlSAC("MAHalfCheetah", seed=0, policy_kwargs={"share_features_extractor": share}, buffer_size=500)
    old_critic = model.policy.critic
    model.reset_critic()
    policy = model.policy
    assert policy.critic is not old_critic and model.critic is policy.critic
    assert (policy.critic.features_extractor is policy.actor.features_extractor) == share
    optimised = {id(p) for group in policy.critic.optimizer.param_groups for p in group["params"]}
    shared = {id(p) for p in policy.actor.features_extractor.parameters()}
    expected = {id(p) for n, p in policy.critic.named_parameters() if not (share and "features_extractor" in n)}
    assert optimised == expected and (not share or not optimised & shared)
    np.testing.assert_array_equal(  # the target starts as a copy of the new critic
        policy.critic_target.q_networks[0][0].weight.detach().numpy(), policy.critic.q_networks[0][0].weight.detach().numpy()
    )


def oracle_that_skips_the_second_query(queries):
    """The oracle's labels, with each session's second query skipped (``NaN``)."""
    returns = queries.true_rewards.sum(-1)
    labels = (returns[:, 1] > returns[:, 0]).astype(np.float32)
    labels[1] = np.nan
    return labels


def test_labels_given_after_the_last_save_are_recovered_on_resume(tiny_schedule, tmp_path):
    labels_file = tmp_path / "labels.npz"
    model = TeamPbrlSAC(
        "MAHalfCheetah", seed=0, preferences_path=str(labels_file), teacher=oracle_that_skips_the_second_query, **tiny_schedule
    )
    model.learn(700)  # sessions at 300 and 600
    model.save(tmp_path / "checkpoint.zip")
    model.save_replay_buffer(tmp_path / "buffer.pkl")
    model.learn(300, reset_num_timesteps=False)  # a third session at 900, then "the crash": no save
    assert model.feedback_sessions == 3 and len(PreferenceDataset.load(labels_file)) == 24

    resumed = TeamPbrlSAC.load(tmp_path / "checkpoint.zip")
    resumed.load_replay_buffer(tmp_path / "buffer.pkl")
    assert (resumed.feedback_sessions, len(resumed.preferences), resumed.next_feedback_step) == (2, 16, 900)
    assert resumed.recover_labels(labels_file) == 8  # the skip included: the file holds it as NaN
    np.testing.assert_array_equal(resumed.preferences.labels, model.preferences.labels)
    assert np.isnan(resumed.preferences.labels[[1, 9, 17]]).all() and resumed.preferences.n_labelled == 21
    assert (resumed.feedback_sessions, resumed.labels_queried, resumed.next_feedback_step) == (3, 24, 1200)
    n = resumed.replay_buffer.n_stored
    expected = resumed.reward_model.predict(
        resumed.replay_buffer.observations[:n], resumed.replay_buffer.joint_actions(slice(0, n))
    )
    np.testing.assert_allclose(resumed.replay_buffer.rewards[:n], expected, rtol=1e-5, atol=1e-6)  # relabeled
    assert resumed.recover_labels(labels_file) == 0  # nothing new the second time
    other = TeamPbrlSAC("MAHalfCheetah", seed=5, preferences_path=str(tmp_path / "other.npz"), **tiny_schedule)
    other.learn(1000)  # 24 labels of another run
    fresh = TeamPbrlSAC.load(tmp_path / "checkpoint.zip")
    with pytest.raises(ValueError, match=r"other\.npz: its first 16 labels are not this model's"):
        fresh.recover_labels(tmp_path / "other.npz")


def test_the_settings_are_one_frozen_config():
    model = TeamPbrlSAC("MAHalfCheetah", method="rune", seed=0, buffer_size=500, feedback_freq=2000, queries_per_session=7)
    assert model.config == PbrlConfig.resolve(
        "rune", "mujoco", feedback_freq=2000, queries_per_session=7, learned_reward_offset=0.0
    )
    assert (model.exploration_bonus, model.feedback_freq, model.segment_length, model.max_labels) == (True, 2000, 50, 1400)
    with pytest.raises(AttributeError):
        model.feedback_freq = 10  # a frozen view: settings change through the config
    with pytest.raises(dataclasses.FrozenInstanceError):
        model.config.feedback_freq = 10
    with pytest.raises(ValueError, match="queries_per_session=7 is more than the max_labels=5"):
        dataclasses.replace(model.config, max_labels=5)  # a replaced config is checked again
    assert {name: getattr(model, name) for name in CONFIG_FIELDS} == {
        f.name: getattr(model.config, f.name) for f in dataclasses.fields(model.config)
    }
    # The schedule's state reads as attributes too.
    model.schedule = FeedbackSchedule(True, 3, 42, 9000, 12.5, {"epochs": 4})
    assert (model.feedback_started, model.feedback_sessions, model.labels_queried, model.next_feedback_step) == (
        True,
        3,
        42,
        9000,
    )
    assert (model.feedback_seconds, model.last_session_stats, model.labels_left) == (12.5, {"epochs": 4}, 1400 - 42)
    # The callback's narrow interface: every member it uses beside SB3's, on the model.
    members = [*PreferenceLearner.__annotations__, "learn_reward", "reset_critic"]
    assert [name for name in members if not hasattr(model, name)] == []
