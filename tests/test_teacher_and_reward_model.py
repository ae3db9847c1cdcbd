import numpy as np
import torch as th

from sb3_teampref import OracleTeacher, PreferenceDataset, RewardEnsemble, SegmentPairs


def make_pairs(true_rewards, obs=None):
    n, _, length = true_rewards.shape
    obs = np.zeros((n, 2, length, 2), np.float32) if obs is None else obs
    return SegmentPairs(obs, np.zeros((n, 2, length, 1), np.float32), true_rewards, np.zeros((n, 2, 2), np.int64))


def test_oracle_teacher_labels_by_larger_sum():
    rewards = np.array(
        [
            [[1.0, 2.0, 3.0], [0.0, 0.0, 5.9]],  # 6 vs 5.9 -> first
            [[-1.0, -1.0, 0.0], [-0.5, -0.5, -0.5]],  # -2 vs -1.5 -> second
            [[0.1, 0.2, 0.3], [0.3, 0.3, 0.0]],  # 0.6 vs 0.6 in float64 -> tie or not, by the sums
        ],
        dtype=np.float32,
    )
    labels = OracleTeacher(seed=0).label(make_pairs(rewards))
    assert labels[0] == 0.0
    assert labels[1] == 1.0
    sums = rewards.astype(np.float64).sum(-1)
    if sums[2, 0] != sums[2, 1]:
        assert labels[2] == float(sums[2, 1] > sums[2, 0])


def test_oracle_teacher_breaks_ties_uniformly():
    rewards = np.ones((2000, 2, 5), dtype=np.float32)
    labels = OracleTeacher(seed=1).label(make_pairs(rewards))
    assert set(np.unique(labels)) == {0.0, 1.0}
    assert abs(labels.mean() - 0.5) < 0.05


def test_reward_model_learns_separable_preferences():
    th.manual_seed(0)
    rng = np.random.default_rng(0)
    n, length = 400, 10
    obs = rng.normal(size=(n, 2, length, 2)).astype(np.float32)
    true = obs[..., 0]  # true reward: first observation feature
    pairs = make_pairs(true, obs)
    dataset = PreferenceDataset(length, obs_dim=2, action_dim=1)
    dataset.add(pairs, OracleTeacher(seed=0).label(pairs), session=0)
    assert len(dataset) == n
    model = RewardEnsemble(obs_dim=2, action_dim=1)
    first = model.train_on(dataset, max_epochs=1, early_stop_accuracy=1.1)
    later = model.train_on(dataset, max_epochs=30, early_stop_accuracy=1.1)
    assert later["loss"] < 0.5 * first["loss"]
    assert later["accuracy"] > 0.9
    # Batch in, batch out; and the learned reward orders states like the true one.
    grid = np.stack([np.linspace(-2, 2, 50), np.zeros(50)], axis=1).astype(np.float32)
    predicted = model.predict(grid, np.zeros((50, 1), np.float32))
    assert predicted.shape == (50,)
    assert np.corrcoef(predicted, grid[:, 0])[0, 1] > 0.9
    assert model.predict(obs, pairs.joint_actions).shape == (n, 2, length)


def test_reward_model_early_stops_with_skipped_queries_stored_as_nan():
    rng = np.random.default_rng(1)
    obs = rng.normal(size=(64, 2, 5, 2)).astype(np.float32)
    pairs = make_pairs(obs[..., 0], obs)
    labels = OracleTeacher(seed=0).label(pairs)
    labels[[0, 9, 30, 63]] = np.nan  # a teacher that skipped four queries
    dataset = PreferenceDataset(5, 2, 1)
    dataset.add(pairs, labels, session=0)
    assert len(dataset) == 64 and dataset.n_labelled == 60  # every query is kept, in order
    np.testing.assert_array_equal(dataset.labels, labels)
    np.testing.assert_array_equal(np.flatnonzero(~dataset.labelled), [0, 9, 30, 63])
    stats = RewardEnsemble(2, 1).train_on(dataset, max_epochs=200)
    assert stats["accuracy"] > 0.97
    assert stats["epochs"] < 200


def _trained(dataset, surf=None, unlabeled=None):
    th.manual_seed(3)
    model = RewardEnsemble(2, 1, batch_size=16)
    stats = model.train_on(dataset, max_epochs=4, early_stop_accuracy=1.1, surf=surf, unlabeled=unlabeled)
    return stats, [p.detach().clone() for p in model.parameters()]


def test_a_skipped_query_reaches_no_loss_pebble_or_surf():
    import pytest

    from sb3_teampref.rewards.surf import SurfConfig

    rng = np.random.default_rng(2)
    for margin, surf in ((0, None), (2, SurfConfig(mu=1, crop=2))):
        length = 6 + 2 * margin
        obs = rng.normal(size=(41, 2, length, 2)).astype(np.float32)
        pairs = make_pairs(obs[..., 0], obs)
        pairs.margin = margin
        labels = OracleTeacher(seed=0).label(pairs)
        labels[[3, 17, 40]] = np.nan  # three skipped queries
        with_skips, without = PreferenceDataset(length, 2, 1, margin), PreferenceDataset(length, 2, 1, margin)
        with_skips.add(pairs, labels, session=0)
        kept = ~np.isnan(labels)
        without.add(pairs[kept], labels[kept], session=0)
        unlabeled = None
        if surf is not None:  # SURF's pseudo-labelled pairs are their own dataset, all NaN by design
            unlabeled = PreferenceDataset(length, 2, 1, margin)
            extra = SegmentPairs(
                obs[:20, ::-1], pairs.joint_actions[:20], obs[:20, ::-1, :, 1], pairs.buffer_indices[:20], margin
            )
            unlabeled.add(extra, None, session=0)
        stats_a, params_a = _trained(with_skips, surf, unlabeled)
        stats_b, params_b = _trained(without, surf, unlabeled)
        assert stats_a == stats_b and all(np.isfinite(v) for v in stats_a.values())
        assert all(th.equal(a, b) for a, b in zip(params_a, params_b, strict=True)), f"margin {margin}"
    skipped = PreferenceDataset(4, 2, 1)
    skipped.add(make_pairs(np.zeros((2, 2, 4), np.float32)), np.array([np.nan, np.nan]), session=0)
    with pytest.raises(ValueError, match=r"No labelled preferences.*its 2 queries were all skipped"):
        RewardEnsemble(2, 1).train_on(skipped)


def test_a_label_outside_0_half_1_nan_is_refused_and_nothing_is_stored():
    import pytest

    from sb3_teampref import PreferenceDataset

    pairs = make_pairs(np.zeros((3, 2, 4), np.float32))
    ds = PreferenceDataset(4, 2, 1)
    with pytest.raises(ValueError, match=r"label 0\.7 for query 1: a label is 0 \(first segment preferred\), 1"):
        ds.add(pairs, np.array([1.0, 0.7, 0.0]), session=0)
    with pytest.raises(ValueError, match=r"shape \(2,\) for 3 queries"):
        ds.add(pairs, np.array([1.0, 0.0]), session=0)
    assert len(ds) == 0
    ds.add(pairs, np.array([1.0, np.nan, 0.5]), session=0)
    np.testing.assert_array_equal(ds.labels, [1.0, np.nan, 0.5])  # a skip is kept, where it was asked


def test_loading_a_truncated_or_foreign_label_file_names_the_file(tmp_path):
    import pytest

    from sb3_teampref import PreferenceDataset

    ds = PreferenceDataset(4, 2, 1)
    ds.add(make_pairs(np.ones((3, 2, 4), np.float32)), np.array([1.0, 0.0, 0.5]), session=0)
    ds.save(tmp_path / "labels.npz")
    data = (tmp_path / "labels.npz").read_bytes()
    (tmp_path / "truncated.npz").write_bytes(data[: len(data) // 2])
    np.savez(tmp_path / "foreign.npz", weights=np.zeros(3))
    for name in ("truncated.npz", "foreign.npz"):
        with pytest.raises(ValueError, match=rf"{name}: not a whole preference dataset"):
            PreferenceDataset.load(tmp_path / name)
    np.testing.assert_array_equal(PreferenceDataset.load(tmp_path / "labels.npz").labels, ds.labels)
    assert [p.name for p in tmp_path.iterdir() if p.name.startswith(".")] == []  # no temporary file left


def test_a_label_file_keeps_skips_as_nan_and_old_files_without_them_load(tmp_path):
    ds = PreferenceDataset(4, 2, 1)
    ds.add(make_pairs(np.ones((4, 2, 4), np.float32)), np.array([0.0, np.nan, 1.0, 0.5]), session=0)
    ds.add(make_pairs(np.ones((2, 2, 4), np.float32)), np.array([np.nan, np.nan]), session=1)
    ds.save(tmp_path / "labels.npz")
    loaded = PreferenceDataset.load(tmp_path / "labels.npz")
    np.testing.assert_array_equal(loaded.labels, [0.0, np.nan, 1.0, 0.5, np.nan, np.nan])
    np.testing.assert_array_equal(loaded.session, [0, 0, 0, 0, 1, 1])
    assert (len(loaded), loaded.n_labelled) == (6, 3)
    # a file written before skips were kept (and before the margin was): its labels only, no NaN
    old = {key: getattr(ds, key)[ds.labelled] for key in ("observations", "joint_actions", "true_rewards", "labels", "session")}
    np.savez_compressed(tmp_path / "old.npz", **old)
    loaded = PreferenceDataset.load(tmp_path / "old.npz")
    np.testing.assert_array_equal(loaded.labels, [0.0, 1.0, 0.5])
    assert (len(loaded), loaded.n_labelled, loaded.margin) == (3, 3, 0)


def test_a_save_killed_midway_keeps_the_previous_label_file(tmp_path):
    import os
    import signal
    import subprocess
    import sys
    import time

    from sb3_teampref import PreferenceDataset

    # A process that saves ever larger label sets as fast as it can, killed with SIGKILL mid-save.
    code = f"""
import numpy as np
from sb3_teampref import PreferenceDataset, SegmentPairs
rng = np.random.default_rng(0)
ds = PreferenceDataset(50, 17, 6)
while True:
    n = 20
    obs, acts, rewards = rng.normal(size=(n, 2, 50, 17)), rng.normal(size=(n, 2, 50, 6)), rng.normal(size=(n, 2, 50))
    pairs = SegmentPairs(obs, acts, rewards, np.zeros((n, 2, 2), np.int64))
    ds.add(pairs, rng.integers(0, 2, n).astype(np.float32), session=0)
    ds.save({str(tmp_path / "labels.npz")!r})
"""
    loads = 0
    for kill in range(4):
        proc = subprocess.Popen([sys.executable, "-c", code])
        while not (tmp_path / "labels.npz").exists():
            time.sleep(0.05)
        time.sleep(0.3 + 0.2 * kill)
        os.kill(proc.pid, signal.SIGKILL)
        proc.wait()
        loads += len(PreferenceDataset.load(tmp_path / "labels.npz")) > 0  # never truncated
    assert loads == 4
