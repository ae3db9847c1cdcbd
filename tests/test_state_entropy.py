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
