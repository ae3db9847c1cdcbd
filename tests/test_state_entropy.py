import numpy as np
import torch as th

from sb3_teampref.rewards.state_entropy import RunningMeanStd, knn_state_entropy


def test_knn_distance_matches_brute_force_and_skips_the_state_itself():
    rng = np.random.default_rng(0)
    all_states = rng.normal(size=(300, 4)).astype(np.float32)
    batch = all_states[:20]
    got = knn_state_entropy(th.as_tensor(batch), th.as_tensor(all_states), k=5, chunk=64).numpy()
    dists = np.linalg.norm(batch[:, None] - all_states[None], axis=-1)
    expected = np.sort(dists, axis=1)[:, 5]  # index 0 is the state itself
    np.testing.assert_allclose(got, expected, rtol=1e-5)


def test_running_std_matches_numpy_over_batches():
    rng = np.random.default_rng(1)
    data = rng.normal(3.0, 2.0, size=1000)
    stats = RunningMeanStd(epsilon=0.0)
    stats.count = 0.0
    for chunk in np.split(data, 10):
        stats.update(chunk)
    assert abs(stats.mean - data.mean()) < 1e-9
    assert abs(stats.std - data.std()) < 1e-9


def _kthvalue_knn(states, all_states, k, chunk):
    """The previous implementation: ``kthvalue`` over the whole (chunk-wise computed) distance matrix."""
    dists = th.cat([th.cdist(states, all_states[i : i + chunk]) for i in range(0, len(all_states), chunk)], dim=1)
    return th.kthvalue(dists, min(k + 1, dists.shape[1]), dim=1).values


def test_topk_selection_gives_exactly_the_kthvalue_result():
    rng = np.random.default_rng(2)
    for n, k, chunk in [(300, 5, 10_000), (300, 5, 64), (300, 5, 3), (4, 5, 2), (1000, 1, 128)]:
        all_states = th.as_tensor(rng.normal(size=(n, 17)).astype(np.float32))
        batch = all_states[rng.integers(n, size=32)]
        got = knn_state_entropy(batch, all_states, k=k, chunk=chunk)
        assert th.equal(got, _kthvalue_knn(batch, all_states, k, chunk)), (n, k, chunk)


def test_state_entropy_particles_follow_the_buffer_without_full_copies():
    import gymnasium as gym

    import sb3_teampref  # noqa: F401  (registers the team envs)
    from sb3_teampref.data.buffers import TeamReplayBuffer
    from sb3_teampref.rewards.state_entropy import StateEntropyReward

    env = gym.make("MAHalfCheetah-v0")
    buffer = TeamReplayBuffer(
        50, env.observation_space, env.action_space, device="cpu", action_split=env.get_wrapper_attr("action_split")
    )
    reward = StateEntropyReward(buffer, k=5)
    obs, _ = env.reset(seed=0)
    for step in range(80):  # past the buffer's 50 slots: the ring wraps
        action = env.action_space.sample()
        next_obs, r, terminated, _truncated, info = env.step(action)
        buffer.add(obs[None], next_obs[None], action[None], np.array([r]), np.array([terminated]), [info])
        obs = next_obs
        if step >= 5 and step % 7 == 0:
            expected = th.as_tensor(buffer.observations[: buffer.n_stored].reshape(-1, obs.shape[0])).float()
            assert th.equal(reward.particles(th.device("cpu")), expected), step
            samples = buffer.sample(16)
            got = reward(samples)
            assert got.shape == (16, 1) and th.isfinite(got).all()
