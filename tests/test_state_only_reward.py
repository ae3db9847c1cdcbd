"""``state_only_reward``: the reward model reads the observation only, ``r_hat(s)`` (issue 33: on
MA Highway the action input let ``r_hat`` vary with the AI's action at a fixed state)."""

import copy

import numpy as np
import pytest
import torch as th

from sb3_teampref import TeamPbrlSAC
from sb3_teampref.rewards.reward_model import RewardEnsemble
from sb3_teampref.rewards.surf import SurfConfig
from sb3_teampref.rewards.trainer import train_reward_model


def action_spread(model: TeamPbrlSAC, n_states: int = 50, n_actions: int = 16) -> float:
    """The mean over stored states of ``max - min`` of ``r_hat`` over random AI actions."""
    buffer, rng = model.replay_buffer, np.random.default_rng(0)
    obs = np.repeat(buffer.observations[:n_states, 0][:, None], n_actions, axis=1)
    joint = np.repeat(buffer.joint_actions(np.arange(n_states))[:, 0][:, None], n_actions, axis=1)
    ai = list(model.action_split.agent_dims)
    joint[..., ai] = rng.uniform(-1, 1, size=(*joint.shape[:-1], len(ai)))
    rewards = model.reward_model.predict(obs, joint)
    return float((rewards.max(axis=1) - rewards.min(axis=1)).mean())


@pytest.mark.parametrize("state_only", [False, True])
def test_a_state_only_reward_ignores_the_action_and_survives_save_and_load(state_only, tiny_schedule, tmp_path):
    model = TeamPbrlSAC("MAHighwayRight-v0", seed=0, state_only_reward=state_only, **tiny_schedule)
    model.learn(700)
    assert model.schedule.last_session is not None and model.preferences.n_labelled > 0
    assert model.reward_model.reads_actions is not state_only
    spread = action_spread(model)
    if state_only:
        assert spread == 0.0, "r_hat(s) cannot move with the action"
    else:
        assert spread > 1e-3, "r_hat(s, a) moves with the AI's action (the test could not fail otherwise)"
    model.save(tmp_path / "model.zip")
    loaded = TeamPbrlSAC.load(tmp_path / "model.zip")
    assert loaded.config.state_only_reward is state_only and loaded.reward_model.reads_actions is not state_only
    obs, joint = model.replay_buffer.observations[:20, 0], model.replay_buffer.joint_actions(np.arange(20))[:, 0]
    np.testing.assert_array_equal(loaded.reward_model.predict(obs, joint), model.reward_model.predict(obs, joint))


def test_surfs_distinct_rows_train_a_state_only_model_as_autograd_does():
    rng = np.random.default_rng(0)
    from sb3_teampref import PreferenceDataset
    from sb3_teampref.data.preferences import SegmentPairs

    surf, length, obs_dim, act_dim = SurfConfig(tau=0.6), 10, 5, 3

    def pairs(n: int, labelled: bool) -> PreferenceDataset:
        stored = length + 2 * surf.crop
        data = PreferenceDataset(stored, obs_dim, act_dim, surf.crop)
        segments = SegmentPairs(
            observations=rng.normal(size=(n, 2, stored, obs_dim)).astype(np.float32),
            joint_actions=rng.uniform(-1, 1, size=(n, 2, stored, act_dim)).astype(np.float32),
            true_rewards=np.zeros((n, 2, stored), np.float32),
            buffer_indices=np.zeros((n, 2, 2), np.int64),
            margin=surf.crop,
        )
        labels = rng.integers(0, 2, size=n).astype(np.float32) if labelled else None
        data.add(segments, labels, 0)
        return data

    labelled, unlabeled = pairs(64, True), pairs(128, False)
    th.manual_seed(0)
    start = RewardEnsemble(obs_dim, act_dim, hidden_dim=32, batch_size=32, reads_actions=False)
    runs = []
    for distinct in (False, True):
        model = copy.deepcopy(start)
        model.optimizer = th.optim.Adam(model.parameters(), lr=1e-3)
        th.manual_seed(1)
        runs.append((model, train_reward_model(model, labelled, 2, 2.0, surf, unlabeled, distinct=distinct)))
    (old, old_stats), (new, new_stats) = runs
    assert new_stats["loss"] == pytest.approx(old_stats["loss"], rel=1e-5)
    for p, q in zip(old.parameters(), new.parameters(), strict=True):
        np.testing.assert_allclose(q.detach().numpy(), p.detach().numpy(), rtol=1e-5, atol=3e-5)
    assert start.net[0].weight.shape[1] == obs_dim, "the first layer reads the observation only"


def test_a_bad_flag_is_named():
    with pytest.raises(ValueError, match="state_only_reward must be True or False, got 'yes'"):
        TeamPbrlSAC("MAHighwayRight-v0", state_only_reward="yes", buffer_size=100)
