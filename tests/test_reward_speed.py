"""Issue 14 item 5: no learned reward before the first label, and fast predictions and relabeling.

The fast prediction path is compared with the model's own autograd forward
(``RewardEnsemble.forward``), which the reward model trains through.
"""

import numpy as np
import pytest
import torch as th
from gymnasium import spaces

from sb3_teampref import ActionSplit, TeamPbrlSAC, TeamReplayBuffer
from sb3_teampref.rewards.reward_model import RewardEnsemble


@pytest.mark.parametrize("unsupervised_steps", [0, 30])
def test_no_learned_reward_is_computed_before_the_first_label(unsupervised_steps):
    model = TeamPbrlSAC(
        "MAHalfCheetah",
        seed=0,
        learning_starts=40,
        unsupervised_steps=unsupervised_steps,
        segment_length=10,
        queries_per_session=4,
        max_labels=4,
        batch_size=32,
        buffer_size=500,
    )
    predict, calls = model.reward_model.predict_mean_std, []

    def counted(obs, joint_actions):
        calls.append((len(model.preferences), model.num_timesteps, len(obs)))
        return predict(obs, joint_actions)

    model.reward_model.predict_mean_std = counted
    model.learn(100)
    first = 40 + unsupervised_steps
    assert model.feedback_sessions == 1
    assert all(labels > 0 for labels, _, _ in calls)  # never before the first label
    assert calls[0] == (4, first, first)  # the first session relabels the whole buffer ...
    assert len(calls) == 1 + 100 - first  # ... then one call per new transition
    n = model.replay_buffer.n_stored
    np.testing.assert_allclose(
        model.replay_buffer.rewards[:n, 0],
        predict(model.replay_buffer.observations[:n, 0], model.replay_buffer.joint_actions(np.arange(n))[:, 0])[0],
        rtol=1e-5,
        atol=1e-6,
    )


def autograd_members(model: RewardEnsemble, x: np.ndarray) -> np.ndarray:
    """The members' rewards through the model's own (autograd) forward, in one batch."""
    with th.no_grad():
        return model(th.as_tensor(x).expand(model.ensemble_size, -1, -1)).numpy()


@pytest.mark.parametrize("n", [1, 5000, 70_000])
def test_fast_predictions_match_the_models_forward(n):
    th.manual_seed(0)
    model = RewardEnsemble(17, 6)
    rng = np.random.default_rng(0)
    obs = rng.normal(size=(n, 17)).astype(np.float32)
    acts = rng.uniform(-1, 1, size=(n, 6)).astype(np.float32)
    members = autograd_members(model, np.concatenate([obs, acts], -1))
    np.testing.assert_allclose(model.predict_members(obs, acts), members, rtol=1e-5, atol=1e-6)
    mean, std = model.predict_mean_std(obs, acts)
    np.testing.assert_allclose(mean, members.mean(0), rtol=1e-5, atol=1e-6)
    np.testing.assert_allclose(std, members.std(0), rtol=1e-4, atol=1e-6)
    np.testing.assert_allclose(model.predict(obs, acts), members.mean(0), rtol=1e-5, atol=1e-6)
    # batch shapes are kept
    assert model.predict(obs[:1].reshape(1, 1, 17), acts[:1].reshape(1, 1, 6)).shape == (1, 1)


def test_relabel_of_a_full_buffer_matches_the_models_forward():
    split = ActionSplit.build([3, 4, 5], [0, 1, 2], 6)
    obs_space = spaces.Box(-np.inf, np.inf, (17,), np.float32)
    buf = TeamReplayBuffer(3000, obs_space, spaces.Box(-2, 2, (3,), np.float32), device="cpu", n_envs=2, action_split=split)
    rng = np.random.default_rng(1)
    buf.observations[:] = rng.normal(size=buf.observations.shape)
    buf.actions[:] = rng.uniform(-1, 1, size=buf.actions.shape)
    buf.human_actions[:] = rng.uniform(-1, 1, size=buf.human_actions.shape)
    buf.full, buf.pos = True, 1234
    th.manual_seed(0)
    model = RewardEnsemble(17, 6)
    assert buf.buffer_size == 1500 and buf.relabel(model.predict_mean_std, batch_size=1000) == 3000  # SB3: 3000 over 2 envs
    joint = split.merge(2.0 * buf.actions, buf.human_actions)  # actions stored in [-1, 1], env range [-2, 2]
    members = autograd_members(model, np.concatenate([buf.observations, joint], -1).reshape(-1, 23))
    np.testing.assert_allclose(buf.rewards.ravel(), members.mean(0), rtol=1e-5, atol=1e-6)
    np.testing.assert_allclose(buf.reward_stds.ravel(), members.std(0), rtol=1e-4, atol=1e-6)
