"""B-Pref's scripted teachers and query samplers, on synthetic pairs with known answers."""

import numpy as np
import pytest

from sb3_teampref import PreferenceDataset, RewardEnsemble, SegmentPairs, TeamPbrlSAC
from sb3_teampref.feedback import ScriptedTeacher, k_center_greedy, make_query_sampler, make_teacher


def pairs_from(true_rewards, obs=None):
    n, _, length = true_rewards.shape
    obs = np.zeros((n, 2, length, 1), np.float32) if obs is None else obs.astype(np.float32)
    return SegmentPairs(
        obs, np.zeros((n, 2, length, 1), np.float32), true_rewards.astype(np.float32), np.zeros((n, 2, 2), np.int64)
    )


def random_pairs(n=20_000, length=10, seed=0):
    return pairs_from(np.random.default_rng(seed).normal(size=(n, 2, length)))


def test_mistake_teacher_flips_at_rate_eps():
    pairs = random_pairs()
    rational = make_teacher("oracle", seed=0).label(pairs)
    mistaken = make_teacher("mistake", seed=0, eps_mistake=0.2).label(pairs)
    rate = np.mean(rational != mistaken)
    assert abs(rate - 0.2) < 0.015  # Binomial(20000, 0.2): std 0.003
    assert abs(np.mean(make_teacher("mistake", seed=1).label(pairs) != rational) - 0.1) < 0.01  # preset ε = 0.1


def test_noisy_teacher_follows_bradley_terry():
    d = 1.0  # second segment better by 1 in return
    rewards = np.zeros((20_000, 2, 5))
    rewards[:, 1, 0] = d
    labels = make_teacher("noisy", seed=0).label(pairs_from(rewards))  # beta = 1
    assert abs(labels.mean() - 1 / (1 + np.exp(-d))) < 0.015


def test_skip_and_equal_thresholds_scale_with_recent_returns():
    pairs = random_pairs(length=50)
    returns = pairs.true_rewards.astype(np.float64).sum(-1)
    # margin = mean return 300 * segment 50 / episode 1000 = 15
    skip = make_teacher("skip", seed=0, eps_skip=0.2)
    skip.set_return_scale(300.0, 50, 1000)
    assert skip.threshold_skip == pytest.approx(3.0)
    labels = skip.label(pairs)
    skipped = np.isnan(labels)
    np.testing.assert_array_equal(skipped, returns.max(1) < 3.0)
    assert 0 < skipped.mean() < 1
    equal = make_teacher("equal", seed=0, eps_equal=0.1)
    equal.set_return_scale(300.0, 50, 1000)
    labels = equal.label(pairs)
    ties = np.abs(returns[:, 0] - returns[:, 1]) < 1.5
    np.testing.assert_array_equal(labels == 0.5, ties)
    assert set(np.unique(labels[~ties])) == {0.0, 1.0}
    # Before any episode has ended the thresholds are 0: nothing skipped.
    assert not np.isnan(make_teacher("skip", seed=0).label(pairs)).any()


def test_myopic_teacher_weights_steps_by_gamma_power():
    T, gamma = 10, 0.9
    rewards = np.zeros((T, 2, T))
    for t in range(T):
        rewards[t, 0, t] = 1.0  # first segment: reward 1 at step t
        rewards[t, 1, T - 1] = gamma ** (T - 1 - t) * 1.01  # second: just above the discounted value, at the end
    labels = make_teacher("myopic", seed=0).label(pairs_from(rewards))
    np.testing.assert_array_equal(labels[:-1], 1.0)  # the discounted first segment loses ...
    rewards[:, 1, T - 1] /= 1.01**2  # ... and wins once the second is just below it
    np.testing.assert_array_equal(make_teacher("myopic", seed=0).label(pairs_from(rewards))[:-1], 0.0)


def test_teacher_input_errors_name_the_value():
    with pytest.raises(ValueError, match="lazy"):
        make_teacher("lazy")
    with pytest.raises(ValueError, match="eps_mistak"):
        make_teacher("mistake", eps_mistak=0.1)
    with pytest.raises(ValueError, match=r"1\.5"):
        ScriptedTeacher(eps_skip=1.5)


def test_skipped_queries_are_stored_as_nan_and_count_against_the_label_budget(tiny_schedule, tmp_path):
    given = []

    def skip_every_other(queries):
        labels = (queries.true_rewards.sum(-1)[:, 1] > queries.true_rewards.sum(-1)[:, 0]).astype(np.float32)
        labels[::2] = np.nan
        given.append(labels)
        return labels

    schedule = {**tiny_schedule, "max_labels": 12}
    model = TeamPbrlSAC(
        "MAHalfCheetah", seed=0, teacher=skip_every_other, preferences_path=str(tmp_path / "labels.npz"), **schedule
    )
    model.learn(700)  # sessions at 300 and 600
    # B-Pref's budget counts queries asked: the four skips of the first session leave 4 queries for the second
    assert [len(labels) for labels in given] == [8, 4]
    assert model.labels_queried == 12 and model.labels_left == 0
    # every query is stored, in the order asked, a skip as NaN; the reward model trained on the 6 labels
    assert len(model.preferences) == 12 and model.preferences.n_labelled == 6
    np.testing.assert_array_equal(model.preferences.labels, np.concatenate(given))
    np.testing.assert_array_equal(model.preferences.session, [0] * 8 + [1] * 4)
    assert model.last_session_stats["labels"] == 6
    np.testing.assert_array_equal(PreferenceDataset.load(tmp_path / "labels.npz").labels, np.concatenate(given))
    model.save(tmp_path / "model.zip")
    loaded = TeamPbrlSAC.load(tmp_path / "model.zip")
    np.testing.assert_array_equal(loaded.preferences.labels, model.preferences.labels)
    assert loaded.labels_left == 0


def test_equal_labels_train_the_reward_model_towards_a_coin_flip():
    rng = np.random.default_rng(0)
    obs = rng.normal(size=(256, 2, 5, 1)).astype(np.float32)
    pairs = pairs_from(obs[..., 0], obs)
    probs = {}
    for name, labels in (
        ("equal", np.full(256, 0.5, np.float32)),
        ("hard", (obs[:, 1, :, 0].sum(1) > obs[:, 0, :, 0].sum(1)) * 1.0),
    ):
        data = PreferenceDataset(5, 1, 1)
        data.add(pairs, labels, session=0)
        model = RewardEnsemble(1, 1)
        model.train_on(data, max_epochs=30, early_stop_accuracy=1.1)
        probs[name] = model.preference_probabilities(obs, pairs.joint_actions).mean(0)
    assert np.abs(probs["equal"] - 0.5).mean() < 0.05
    assert np.abs(probs["hard"] - 0.5).mean() > 0.2


class HandBuiltEnsemble(RewardEnsemble):
    """Member m's reward is observation feature m: the preference of each member is set by hand."""

    def _members_np(self, obs, joint_actions, chunk=65_536):
        return np.moveaxis(np.asarray(obs)[..., : self.ensemble_size], -1, 0)


def candidates_with_member_margins(margins, positions):
    """Length-1 segment pairs whose member-m return difference (second - first) is margins[i][m];
    features 3.. hold a position for the k-center samplers."""
    n = len(margins)
    obs = np.zeros((n, 2, 1, 4), np.float32)
    obs[:, 1, 0, :3] = margins
    obs[:, :, 0, 3] = np.asarray(positions)[:, None]
    return pairs_from(np.zeros((n, 2, 1)), obs)


MARGINS = [(4, 4, 4), (-3, 0, 3), (0, 0, 0), (1, 1.2, 0.8)]  # agree / disagree / coin flip / mild


def test_disagreement_and_entropy_pick_the_known_pairs():
    model = HandBuiltEnsemble(obs_dim=4, action_dim=1)
    pairs = candidates_with_member_margins(MARGINS, positions=[0, 0, 0, 0])
    rng = np.random.default_rng(0)
    assert make_query_sampler("disagreement").select(pairs, 1, model, rng).tolist() == [1]
    assert make_query_sampler("entropy").select(pairs, 1, model, rng).tolist() == [2]
    assert make_query_sampler("uniform").select(pairs, 2, model, rng).tolist() == [0, 1]


def test_k_center_picks_what_is_farthest_from_the_labels():
    assert k_center_greedy(np.array([[0.0], [1.0], [5.0], [9.0]]), np.array([[0.5]]), 2).tolist() == [3, 2]
    assert k_center_greedy(np.array([[0.0], [1.0], [2.0]]), np.zeros((0, 1)), 2).tolist() == [0, 2]
    # duplicates are never picked twice, even when every point is asked for
    assert sorted(k_center_greedy(np.zeros((5, 3)), np.zeros((0, 3)), 5).tolist()) == [0, 1, 2, 3, 4]
    model = HandBuiltEnsemble(obs_dim=4, action_dim=1)
    labelled = PreferenceDataset(1, 4, 1)
    labelled.add(candidates_with_member_margins([(0, 0, 0)], positions=[0.0]), np.array([0.0]), session=0)
    pairs = candidates_with_member_margins(MARGINS, positions=[50.0, 1.0, 2.0, 30.0])
    rng = np.random.default_rng(0)
    assert make_query_sampler("kcenter").select(pairs, 1, model, rng, labelled).tolist() == [0]
    # With uncertainty first, the far but confidently agreed pair 0 is out of the running.
    assert make_query_sampler("kcenter_disagreement").select(pairs, 1, model, rng, labelled).tolist() == [3]
    assert make_query_sampler("kcenter_entropy").select(pairs, 1, model, rng, labelled).tolist() == [3]


def test_k_center_matches_the_direct_greedy_definition():
    rng = np.random.default_rng(0)
    points, centers = rng.normal(size=(300, 8)), rng.normal(size=(20, 8))
    # farthest-first by definition: each pick maximises the distance to centers and earlier picks
    covered, expected = list(centers), []
    for _ in range(25):
        dist = np.array([min(np.linalg.norm(p - c) for c in covered) for p in points])
        dist[expected] = -np.inf
        expected.append(int(np.argmax(dist)))
        covered.append(points[expected[-1]])
    assert k_center_greedy(points, centers, 25).tolist() == expected


def test_every_sampler_selects_from_a_real_buffer_and_reward_model(tiny_schedule):
    model = TeamPbrlSAC("MAHalfCheetah", seed=0, query_sampler="kcenter_entropy", teacher="mistake", **tiny_schedule)
    model.learn(700)
    assert model.feedback_sessions == 2 and len(model.preferences) == 16
    candidates = model.replay_buffer.sample_segment_pairs(80, model.segment_length, model.query_rng)
    for name in ("uniform", "disagreement", "entropy", "kcenter", "kcenter_disagreement", "kcenter_entropy"):
        picked = make_query_sampler(name).select(candidates, 8, model.reward_model, model.query_rng, model.preferences)
        assert len(set(picked.tolist())) == 8 and picked.max() < 80, name
