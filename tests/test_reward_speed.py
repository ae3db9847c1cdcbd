"""Issue 14 item 5: no learned reward before the first label, fast predictions, relabeling and epochs.

The fast prediction path is compared with the model's own autograd forward
(``RewardEnsemble.forward``), which the reward model trains through; micro-batched reward
training with one pass per batch (``micro_batch >= batch_size``, the computation as it was).
"""

import numpy as np
import pytest
import torch as th
from gymnasium import spaces

from sb3_teampref import ActionSplit, PreferenceDataset, TeamPbrlSAC, TeamReplayBuffer
from sb3_teampref.data.preferences import SegmentPairs
from sb3_teampref.rewards.reward_model import RewardEnsemble
from sb3_teampref.rewards.surf import SurfConfig
from sb3_teampref.rewards.trainer import train_reward_model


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


def preference_data(n_pairs, length, margin, seed):
    rng = np.random.default_rng(seed)
    obs = rng.normal(size=(n_pairs, 2, length, 17)).astype(np.float32)
    acts = rng.uniform(-1, 1, size=(n_pairs, 2, length, 6)).astype(np.float32)
    rewards = obs[..., 0] + acts[..., 0]
    data = PreferenceDataset(length, 17, 6, margin)
    pairs = SegmentPairs(obs, acts, rewards, np.zeros((n_pairs, 2, 2), dtype=np.int64), margin)
    labels = (rewards[:, 1].sum(-1) > rewards[:, 0].sum(-1)).astype(np.float32)
    labels[::7] = 0.5  # some equally good pairs
    data.add(pairs, labels, session=0)
    return data


@pytest.mark.parametrize("method", ["pebble", "surf"])
def test_micro_batches_give_the_loss_and_gradient_of_whole_batches(method):
    surf = SurfConfig(tau=0.6) if method == "surf" else None  # tau 0.6: pseudo-labels are kept
    margin = surf.crop if surf else 0
    labelled = preference_data(150, 10 + 2 * margin, margin, seed=0)
    unlabeled = preference_data(300, 10 + 2 * margin, margin, seed=1) if surf else None

    def train(micro_batch, lr):
        th.manual_seed(0)
        model = RewardEnsemble(17, 6, batch_size=64)
        model.optimizer.param_groups[0]["lr"] = lr
        stats = train_reward_model(model, labelled, 2, 2.0, surf, unlabeled, micro_batch=micro_batch)
        return model, stats

    # lr 0: every batch at the same weights, so the losses and the last batch's gradients must agree
    (whole, whole_stats), (micro, micro_stats) = train(64, 0.0), train(10, 0.0)
    assert micro_stats["loss"] == pytest.approx(whole_stats["loss"], rel=1e-6)
    assert micro_stats["accuracy"] == whole_stats["accuracy"]
    if surf:
        assert 0 < micro_stats["pseudo_label_share"] == whole_stats["pseudo_label_share"]
    for p, q in zip(whole.parameters(), micro.parameters(), strict=True):
        np.testing.assert_allclose(q.grad.numpy(), p.grad.numpy(), rtol=1e-4, atol=1e-7)
    # training: the same losses up to float rounding (Adam's sign-like first steps amplify it in the weights)
    (_, whole_stats), (_, micro_stats) = train(64, 3e-4), train(10, 3e-4)
    assert micro_stats["loss"] == pytest.approx(whole_stats["loss"], rel=1e-5)
    with pytest.raises(ValueError, match="micro_batch must be a positive number of pairs, got 0"):
        train(0, 3e-4)
