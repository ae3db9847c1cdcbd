"""PbRL methods on PEBBLE's backbone: RUNE's exploration bonus, SURF's semi-supervision."""

import numpy as np
import pytest
import torch as th
from stable_baselines3.common.env_util import make_vec_env

from sb3_teampref import TeamPbrlSAC
from sb3_teampref.rewards import crop_masks, pseudo_labels


def test_rune_bonus_is_beta_t_times_the_ensemble_std(tiny_schedule, tmp_path):
    vec = make_vec_env("MAHalfCheetah-v0", n_envs=2, seed=0)
    model = TeamPbrlSAC(vec, seed=0, method="rune", rune_decay=1e-3, **tiny_schedule)
    assert model.exploration_bonus and model.rune_beta0 == 0.05
    model.learn(800)
    buf = model.replay_buffer
    # beta_t = beta_0 (1 - rho)^t at the global step of the last gradient phase
    assert buf.reward_source.beta == pytest.approx(0.05 * (1 - 1e-3) ** model.num_timesteps)
    assert buf.reward_source.beta < 0.05 * 0.5  # decayed on schedule: (1 - 1e-3)^800 = 0.45
    # The stored std is the ensemble's, relabeled with the mean.
    n = buf.n_stored
    mean, std = model.reward_model.predict_mean_std(buf.observations[:n], buf.joint_actions(slice(0, n)))
    np.testing.assert_allclose(buf.rewards[:n], mean, rtol=1e-5, atol=1e-6)
    np.testing.assert_allclose(buf.reward_stds[:n], std, rtol=1e-5, atol=1e-6)
    assert std.mean() > 0
    # What SAC samples is mean + beta_t * std, at the env index SB3 drew for each sample.
    inds = np.arange(0, n, 7)
    np.random.seed(123)
    samples = buf._get_samples(inds)
    np.random.seed(123)
    env_indices = np.random.randint(0, high=2, size=len(inds))
    expected = buf.rewards[inds, env_indices] + buf.reward_source.beta * buf.reward_stds[inds, env_indices]
    np.testing.assert_allclose(samples.rewards.numpy().ravel(), expected, rtol=1e-5, atol=1e-7)
    assert buf.reward_source.last_bonus == pytest.approx(
        float((buf.reward_source.beta * buf.reward_stds[inds, env_indices]).mean())
    )
    # Save / load keeps the method and its settings.
    model.save(tmp_path / "rune.zip")
    loaded = TeamPbrlSAC.load(tmp_path / "rune.zip", env=make_vec_env("MAHalfCheetah-v0", n_envs=2, seed=0))
    assert (loaded.method, loaded.exploration_bonus, loaded.rune_beta0, loaded.rune_decay) == ("rune", True, 0.05, 1e-3)


def test_pebble_has_no_bonus_and_methods_set_segment_defaults():
    pebble = TeamPbrlSAC("MAHalfCheetah", buffer_size=1000)
    assert not pebble.exploration_bonus and pebble.replay_buffer.reward_source is None  # set by learn()
    assert TeamPbrlSAC("MAHighwayRight", method="rune", buffer_size=1000).segment_length == 20  # Table 8
    assert TeamPbrlSAC("MAHalfCheetah", method="rune", buffer_size=1000).segment_length == 50
    assert TeamPbrlSAC("MAHalfCheetah", method="pebble", exploration_bonus=True, buffer_size=1000).exploration_bonus
    with pytest.raises(ValueError, match="pebbel"):
        TeamPbrlSAC("MAHalfCheetah", method="pebbel")
    with pytest.raises(ValueError, match=r"-0\.1"):
        TeamPbrlSAC("MAHalfCheetah", rune_beta0=-0.1)


def test_rune_bonus_applies_in_the_updates_right_after_the_critic_reset(tiny_schedule):
    # learning_starts = the first session's step: the only gradient steps are the reset's 10.
    schedule = {**tiny_schedule, "learning_starts": 300, "unsupervised_steps": 0}
    model = TeamPbrlSAC("MAHalfCheetah", seed=0, method="rune", **schedule)
    model.learn(300)
    assert model.feedback_sessions == 1 and model._n_updates == 10
    assert model.replay_buffer.reward_source.beta > 0 and model.replay_buffer.reward_source.last_bonus > 0


def test_vec_normalize_of_the_reward_is_refused_before_any_step(tiny_schedule):
    from stable_baselines3.common.vec_env import VecNormalize

    env = VecNormalize(make_vec_env("MAHalfCheetah-v0", n_envs=1, seed=0), norm_obs=True, norm_reward=True)
    model = TeamPbrlSAC(env, seed=0, **tiny_schedule)
    with pytest.raises(ValueError, match=r"norm_reward=True\) would scale the learned reward"):
        model.learn(200)
    assert model.num_timesteps == 0
    # norm_obs alone is fine: the k-NN entropy works on the raw stored states
    ok = TeamPbrlSAC(VecNormalize(make_vec_env("MAHalfCheetah-v0", n_envs=1, seed=0), norm_reward=False), seed=0, **tiny_schedule)
    ok.learn(400)
    assert ok.feedback_sessions == 1


def test_crops_stay_inside_the_stored_segment_with_lengths_in_range():
    L, w = 20, 5
    masks = crop_masks((3, 500, 2), L, w, generator=th.Generator().manual_seed(0))
    assert masks.shape == (3, 500, 2, L + 2 * w)
    lengths = masks.sum(-1)
    assert lengths.min() == L - w and lengths.max() == L + w
    assert set(lengths.unique().tolist()) == set(range(L - w, L + w + 1))  # uniform over the range
    # one contiguous run of ones per segment: exactly one 0 -> 1 edge (or it starts at step 0)
    edges = (masks[..., 1:] - masks[..., :-1] == 1).sum(-1) + masks[..., 0]
    assert (edges == 1).all()
    starts = masks.argmax(-1)
    assert len(starts.unique()) > 5
    # SURF's code: one length per pair, shared by its two segments; independent starts
    assert (lengths[..., 0] == lengths[..., 1]).all()
    assert (starts[..., 0] != starts[..., 1]).float().mean() > 0.5
    with pytest.raises(ValueError, match=r"last axis"):
        crop_masks((3, 500), L, w)


def test_pseudo_labels_only_above_tau():
    # member returns on the centre (steps 1..2 of 4): pair 0 confident for segment 1, pair 1 unsure
    steps = th.zeros((1, 2, 2, 4))
    steps[0, 0, 1, 1:3] = 2.0  # centre return 4 vs 0: P = 0.982
    steps[0, 1, 0, 1:3] = 0.1  # 0.2 vs 0: P = 0.55
    steps[0, :, 0, 0] = 100.0  # outside the centre: ignored
    labels, keep = pseudo_labels(steps, crop=1, tau=0.95)
    assert labels.tolist() == [[1, 0]] and keep.tolist() == [[1.0, 0.0]]
    assert pseudo_labels(steps, crop=1, tau=0.5)[1].tolist() == [[1.0, 1.0]]


def test_surf_stores_longer_segments_labels_the_centre_and_round_trips(tiny_schedule, tmp_path):
    model = TeamPbrlSAC("MAHalfCheetah", seed=0, method="surf", surf_mu=2, reward_epochs=5, **tiny_schedule)
    assert model.semi_supervised and not model.exploration_bonus and model.stored_segment_length == 30
    model.learn(700)  # sessions at 300 and 600
    prefs = model.preferences
    assert prefs.observations.shape[2] == 30 and len(prefs) == 16
    centre = prefs.true_rewards[:, :, 5:25].astype(np.float64).sum(-1)
    np.testing.assert_array_equal(prefs.labels, (centre[:, 1] > centre[:, 0]).astype(np.float32))  # oracle on the centre
    assert len(model.unlabeled) == 160 and np.isnan(model.unlabeled.labels).all()
    share = model.last_session_stats["pseudo_label_share"]
    assert 0.0 <= share <= 1.0
    model.save(tmp_path / "surf.zip")
    loaded = TeamPbrlSAC.load(tmp_path / "surf.zip")
    assert loaded.surf == model.surf and len(loaded.unlabeled) == 160 and loaded.method == "surf"
    assert TeamPbrlSAC("MAHighwayRight", method="surf", buffer_size=1000).segment_length == 15  # Table 7
    with pytest.raises(ValueError, match="surf_tau"):
        TeamPbrlSAC("MAHalfCheetah", method="surf", surf_tau=0.2)


def test_rune_and_surf_combine(tiny_schedule):
    model = TeamPbrlSAC(
        "MAHalfCheetah", seed=0, method="rune", semi_supervised=True, reward_epochs=5, query_sampler="kcenter", **tiny_schedule
    )
    model.learn(700)  # the second session runs k-center against the stored (longer) labelled segments
    assert model.exploration_bonus and model.semi_supervised
    assert model.replay_buffer.reward_source.beta > 0 and len(model.unlabeled) == 160 and model.feedback_sessions == 2


def test_surfs_margin_travels_with_the_segments_and_is_checked():
    from sb3_teampref import PreferenceDataset, SegmentPairs

    model = TeamPbrlSAC("MAHalfCheetah", method="surf", segment_length=20, buffer_size=1000)
    assert (model.margin, model.stored_segment_length) == (5, 30)
    assert model.preferences.margin == model.unlabeled.margin == 5
    pairs = SegmentPairs(
        np.zeros((2, 2, 30, 1)), np.zeros((2, 2, 30, 1)), np.arange(120.0).reshape(2, 2, 30), np.zeros((2, 2, 2)), 5
    )
    centre = pairs.centre()
    assert centre.observations.shape[2] == 20 and centre.margin == 0 and centre.true_rewards[0, 0, 0] == 5.0
    assert pairs[np.array([1])].margin == 5
    with pytest.raises(ValueError, match="queries with margin 0 for a dataset with margin 5"):
        model.preferences.add(
            SegmentPairs(*(getattr(pairs, f) for f in ("observations", "joint_actions", "true_rewards", "buffer_indices"))),
            np.zeros(2),
            0,
        )
    other = PreferenceDataset(30, 1, 1, margin=4)
    other.add(
        SegmentPairs(np.zeros((1, 2, 30, 1)), np.zeros((1, 2, 30, 1)), np.zeros((1, 2, 30)), np.zeros((1, 2, 2)), 4),
        np.ones(1),
        0,
    )
    with pytest.raises(ValueError, match=r"SURF crops w=5 need segments stored with that margin, got margin 4"):
        model.reward_model.train_on(other, max_epochs=1, surf=model.surf)
