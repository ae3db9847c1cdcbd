import numpy as np
import pytest
from gymnasium import spaces
from scipy import stats

from sb3_teampref import ActionSplit, TeamReplayBuffer
from sb3_teampref.data.buffers import NoSegmentError
from sb3_teampref.rewards.reward_source import RewardSource

SPLIT = ActionSplit.build([2], [0, 1], 3)


def make_buffer(size=50, n_envs=1, **kwargs):
    obs_space = spaces.Box(-np.inf, np.inf, (2,), np.float32)
    act_space = spaces.Box(-1, 1, (2,), np.float32)
    return TeamReplayBuffer(size, obs_space, act_space, device="cpu", n_envs=n_envs, action_split=SPLIT, **kwargs)


def fill(buf, n_steps, episode_length=None, n_envs=1, reward_fn=None, start=0):
    """Write steps ``start .. start+n_steps-1``; obs[0] carries the step (plus 1000 per env)."""
    buf.reward_source = None if reward_fn is None else RewardSource(reward_fn)
    for i in range(n_steps):
        t = start + i
        obs = np.full((n_envs, 2), t, np.float32) + np.arange(n_envs)[:, None] * 1000
        done = np.full(n_envs, episode_length is not None and (i + 1) % episode_length == 0)
        infos = [{"human_action": np.array([0.5]), "human_source": "oracle"} for _ in range(n_envs)]
        buf.add(obs, obs + 1, np.full((n_envs, 2), 0.1, np.float32), np.full(n_envs, 100.0 + t), done, infos)


def obs_sum(obs, joint):
    return obs.sum(-1) + joint.sum(-1)


def test_relabel_covers_the_wrapped_part_of_a_full_buffer():
    buf = make_buffer(size=50)
    fill(buf, 80)  # wraps: positions 0..29 hold steps 50..79
    assert buf.full and buf.pos == 30
    assert buf.relabel(obs_sum) == 50
    expected = buf.observations[:, 0].sum(-1) + 0.1 + 0.1 + 0.5
    np.testing.assert_allclose(buf.rewards[:, 0], expected, rtol=1e-6)


def test_rewards_hold_the_learned_reward_never_the_true_one():
    buf = make_buffer(size=50, n_envs=2)
    fill(buf, 20, n_envs=2, reward_fn=obs_sum)
    n = buf.pos
    np.testing.assert_allclose(buf.true_rewards[:n, 0], 100.0 + np.arange(n))
    joint = buf.joint_actions(np.arange(n)[:, None].repeat(2, 1), np.tile([0, 1], (n, 1)))
    np.testing.assert_allclose(buf.rewards[:n], obs_sum(buf.observations[:n], joint))
    assert not np.isclose(buf.rewards[:n], buf.true_rewards[:n]).any()
    np.testing.assert_allclose(buf.human_actions[:n], 0.5)
    # Without a reward function SAC sees zeros, not the true reward.
    plain = make_buffer()
    fill(plain, 5)
    np.testing.assert_array_equal(plain.rewards[:5], 0.0)


def test_segments_lie_inside_one_episode_and_skip_short_episodes():
    buf = make_buffer(size=200, n_envs=2)
    fill(buf, 7, episode_length=7, n_envs=2)  # one 7-step episode: shorter than a segment
    fill(buf, 60, episode_length=15, n_envs=2, start=7)
    start_k, env, _ = buf.valid_segment_starts(segment_length=10)
    # Per env: the first 7-step episode gives nothing; each 15-step episode gives 6 starts.
    np.testing.assert_array_equal(np.bincount(env), [4 * 6, 4 * 6])
    assert len(start_k) == 2 * 4 * 6
    pairs = buf.sample_segment_pairs(100, 10, np.random.default_rng(0))
    assert pairs.observations.shape == (100, 2, 10, 2)
    steps = pairs.observations[..., 0] % 1000  # the step counter written into obs
    # Consecutive steps and never across an episode boundary.
    assert np.all(np.diff(steps, axis=-1) == 1)
    assert np.all(steps[..., 0] >= 7)
    assert np.all((steps[..., 0] - 7) // 15 == (steps[..., -1] - 7) // 15)
    np.testing.assert_allclose(pairs.true_rewards[..., 0], 100.0 + steps[..., 0])


def test_segments_in_a_wrapped_buffer_do_not_straddle_the_write_head():
    buf = make_buffer(size=50)
    fill(buf, 80)  # one long episode; positions 29 -> 30 jump from step 79 back to step 30
    pairs = buf.sample_segment_pairs(200, 10, np.random.default_rng(1))
    assert np.all(np.diff(pairs.observations[..., 0], axis=-1) == 1)


def fill_absorbing(buf, n_steps, absorbing_from):
    """One episode whose steps from ``absorbing_from`` on report ``info["absorbing"]``."""
    for t in range(n_steps):
        obs = np.full((1, 2), t, np.float32)
        info = {"human_action": np.array([0.5]), "human_source": "oracle", "absorbing": t >= absorbing_from}
        buf.add(obs, obs + 1, np.full((1, 2), 0.1, np.float32), np.full(1, -1.0 * (t >= absorbing_from)), np.zeros(1), [info])


def test_skipping_absorbing_pairs_draws_uniformly_among_the_other_pairs():
    buf = make_buffer(size=100)
    fill_absorbing(buf, 40, absorbing_from=20)
    np.testing.assert_array_equal(buf.absorbing[:40, 0], np.arange(40) >= 20)
    # 36 starts of 5-step segments: 0..19 reach outside the absorbing state, 20..35 lie wholly in it.
    pairs = buf.sample_segment_pairs(104_000, 5, np.random.default_rng(0), skip_absorbing_pairs=True)
    starts = pairs.observations[:, :, 0, 0].astype(int)
    assert not np.any((starts >= 20).all(axis=1))  # never two wholly absorbing segments
    # every other ordered pair equally often: 36**2 - 16**2 = 1 040 of them, 100 draws each
    counts = np.zeros((36, 36))
    np.add.at(counts, (starts[:, 0], starts[:, 1]), 1)
    allowed = ~((np.arange(36)[:, None] >= 20) & (np.arange(36)[None, :] >= 20))
    assert stats.chisquare(counts[allowed]).pvalue > 1e-3
    # without the option, such pairs come up (16**2 / 36**2 = 20 % of the draws)
    plain = buf.sample_segment_pairs(1000, 5, np.random.default_rng(0)).observations[:, :, 0, 0]
    assert 0.15 < np.mean((plain >= 20).all(axis=1)) < 0.25
    # SURF's margin: the labelled centre decides. A 9-step cut from step 18 reaches outside the
    # absorbing state, but its 5-step centre (steps 20..24) does not.
    surf = buf.sample_segment_pairs(5000, 5, np.random.default_rng(1), margin=2, skip_absorbing_pairs=True)
    cut_starts = surf.observations[:, :, 0, 0]
    assert not np.any((cut_starts >= 18).all(axis=1)) and np.any((cut_starts >= 18).any(axis=1))


def test_skipping_absorbing_pairs_with_only_absorbing_segments_is_no_segment_yet():
    buf = make_buffer(size=100)
    fill_absorbing(buf, 30, absorbing_from=0)
    with pytest.raises(NoSegmentError, match=r"All 26 segments .* absorbing"):
        buf.sample_segment_pairs(4, 5, np.random.default_rng(0), skip_absorbing_pairs=True)
    assert buf.sample_segment_pairs(4, 5, np.random.default_rng(0)).observations.shape == (4, 2, 5, 2)


def test_replay_buffer_pickles_without_reward_hooks(tmp_path):
    import pickle

    buf = make_buffer()
    fill(buf, 10, reward_fn=obs_sum)
    copy = pickle.loads(pickle.dumps(buf))
    assert copy.reward_source is None
    np.testing.assert_array_equal(copy.human_actions, buf.human_actions)
    np.testing.assert_array_equal(copy.true_rewards, buf.true_rewards)


def test_sampling_draws_as_sb3_and_runes_bonus_uses_the_same_transitions():
    from stable_baselines3.common.buffers import ReplayBuffer

    buf = make_buffer(size=180, n_envs=3)  # 60 steps per env
    fill(buf, 40, n_envs=3)
    values = np.arange(40 * 3, dtype=np.float32).reshape(40, 3) + 1.0
    buf.rewards[:40], buf.reward_stds[:40] = values, 2.0 * values
    sb3 = ReplayBuffer(180, buf.observation_space, buf.action_space, device="cpu", n_envs=3)
    for name in ("observations", "next_observations", "actions", "dones", "rewards"):
        setattr(sb3, name, getattr(buf, name).copy())
    sb3.pos = buf.pos
    np.random.seed(0)
    ours = buf.sample(256)
    np.random.seed(0)
    theirs = sb3.sample(256)
    for field in ("observations", "actions", "next_observations", "dones", "rewards"):
        np.testing.assert_array_equal(getattr(ours, field).numpy(), getattr(theirs, field).numpy())
    # RUNE: reward + beta * std of the very transition sampled (3 envs: a wrong env index shows)
    buf.reward_source = RewardSource(obs_sum, phase="learned_with_bonus")
    buf.reward_source.set_beta(1.0)
    sampled = buf.sample(512).rewards.numpy().ravel() / 3.0
    assert np.isin(sampled, values).all()
    assert buf.reward_source.last_bonus > 0


def test_the_state_entropy_sees_raw_states_and_norm_reward_is_refused():
    import gymnasium as gym
    import pytest
    from stable_baselines3.common.vec_env import DummyVecEnv, VecNormalize

    buf = make_buffer(size=60)
    fill(buf, 40)
    seen = []
    buf.reward_source = RewardSource(
        obs_sum, lambda samples: seen.append(samples.observations.numpy()) or samples.rewards, "state_entropy"
    )
    normalizer = VecNormalize(DummyVecEnv([lambda: gym.make("Pendulum-v1")]), norm_obs=True, norm_reward=False)
    normalizer.obs_rms.mean, normalizer.obs_rms.var = np.full(2, 500.0), np.full(2, 1e4)
    samples = buf.sample(16, env=normalizer)
    assert (seen[0] >= 0).all() and (seen[0] < 40).all()  # raw stored steps 0..39
    assert (samples.observations.numpy() < 0).all()  # SAC gets the normalised states
    normalizer.norm_reward = True
    with pytest.raises(ValueError, match="norm_reward=True"):
        buf.sample(16, env=normalizer)


def test_no_learned_reward_is_computed_before_the_first_label_and_phases_are_checked():
    import pytest

    calls = []

    def reward_fn(obs, joint):
        calls.append(len(obs))
        return obs_sum(obs, joint)

    buf = make_buffer(size=50)
    fill(buf, 15)
    source = RewardSource(reward_fn, state_entropy=lambda samples: samples.rewards, phase="state_entropy")
    buf.reward_source = source
    info = [{"human_action": np.array([0.5]), "human_source": "oracle"}]
    for _ in range(5):  # pre-training: new transitions get no learned reward
        buf.add(
            np.ones((1, 2), np.float32), np.ones((1, 2), np.float32), np.zeros((1, 2), np.float32), np.ones(1), np.zeros(1), info
        )
    assert calls == [] and (buf.rewards[:20] == 0).all()
    source.switch("learned")
    buf.relabel(source.reward_fn)  # what the first session does
    assert calls and (buf.rewards[:20] != 0).all()
    with pytest.raises(ValueError, match="unknown reward phase 'entropy'"):
        source.switch("entropy")
    with pytest.raises(ValueError, match="needs a state_entropy reward"):
        RewardSource(reward_fn, phase="state_entropy")
