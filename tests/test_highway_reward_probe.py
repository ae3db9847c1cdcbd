"""benchmarks/highway_reward_probe.py: the error within a reward class is measured as defined,
and the candidates' reward-model settings reach the fitted model, on real MAHighwayRight data."""

from pathlib import Path

import numpy as np
import pytest
from conftest import load_benchmark


@pytest.fixture(scope="module")
def probe():
    return load_benchmark("highway_reward_probe")


@pytest.fixture(scope="module")
def data(probe):
    """Two random-AI episodes per level and one held-out episode: a real, tiny probe dataset."""
    train = {str(eps): probe.rollouts(probe.ENV_ID, 2, eps, probe.TRAIN_SEED) for eps in probe.LEVELS[:1]}
    held = {str(eps): probe.rollouts(probe.ENV_ID, 1, eps, probe.HELD_OUT_SEED) for eps in (0.0, 1.0)}
    return {"train": train, "held": held}


def test_within_class_is_one_for_a_function_of_the_class_and_low_for_noise(probe):
    rng = np.random.default_rng(0)
    true = rng.choice([-0.5, 0.25, 1.0], size=3000)
    exact = probe.within_class(3.0 * true - 2.0, true)  # any scale and offset
    assert exact["driving_class_r2"] == pytest.approx(1.0)
    assert exact["driving_within_std"] == pytest.approx(0.0, abs=1e-9)
    noisy = probe.within_class(true + rng.normal(0.0, 0.5, size=true.size), true)
    assert noisy["driving_within_std"] == pytest.approx(0.5, rel=0.05)
    between = np.var(true)
    assert noisy["driving_class_r2"] == pytest.approx(between / (between + 0.25), abs=0.03)
    assert probe.within_class(rng.normal(size=true.size), true)["driving_class_r2"] < 0.01


def test_a_candidates_model_settings_reach_the_fit(probe, data, monkeypatch):
    import torch as th

    monkeypatch.syspath_prepend(str(Path(probe.__file__).parent))  # score() imports a sibling script

    from sb3_teampref.rewards.reward_model import RewardEnsemble

    seen = {}
    train_on = RewardEnsemble.train_on

    def spy(self, dataset, max_epochs=50, early_stop_accuracy=0.97, **kwargs):
        seen.setdefault("early_stop", set()).add(early_stop_accuracy)
        seen["optimizer"] = self.optimizer
        return train_on(self, dataset, max_epochs=2, early_stop_accuracy=early_stop_accuracy, **kwargs)

    monkeypatch.setattr(RewardEnsemble, "train_on", spy)
    candidate = probe.Candidate(
        labels=20, queries_per_session=10, segment_length=10, ensemble_size=2, early_stop_accuracy=1.01, weight_decay=1e-3
    )
    model, stats = probe.fit(candidate, data, seed=0)
    assert model.ensemble_size == 2
    assert seen["early_stop"] == {1.01}
    assert isinstance(seen["optimizer"], th.optim.Adam)
    assert seen["optimizer"].param_groups[0]["weight_decay"] == 1e-3
    assert stats["labels"] == 20 and stats["sessions"] == 2
    scores = probe.score(model, data, candidate.segment_length, seed=0)
    assert 0.0 <= scores["driving_class_r2"] <= 1.0
    assert scores["driving_within_std"] >= 0.0
