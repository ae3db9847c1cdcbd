"""Query samplers: which candidate segment pairs are shown to the teacher (B-Pref's feed types).

A sampler gets ``n_candidates`` uniformly drawn pairs and the reward model, and returns the
indices of the ``n`` pairs to query. Uncertainty-based samplers score ``large_batch`` (10)
times as many candidates as they keep. The reward-model callback always uses uniform sampling
for the first session, when the reward model is untrained.
"""

from __future__ import annotations

from abc import ABC, abstractmethod

import numpy as np

from sb3_teampref.data.preferences import SegmentPairs
from sb3_teampref.rewards.reward_model import RewardEnsemble

__all__ = ["QUERY_SAMPLERS", "DisagreementSampler", "QuerySampler", "UniformSampler", "make_query_sampler"]


class QuerySampler(ABC):
    """Base class: set ``candidates_per_query`` and implement :meth:`select`."""

    #: How many uniformly drawn candidate pairs are scored per pair kept.
    candidates_per_query: int = 1

    @abstractmethod
    def select(self, candidates: SegmentPairs, n: int, reward_model: RewardEnsemble, rng: np.random.Generator) -> np.ndarray:
        """Indices of the ``n`` candidates to query."""


class UniformSampler(QuerySampler):
    """Uniform queries: the candidates are already uniform draws."""

    def select(self, candidates: SegmentPairs, n: int, reward_model: RewardEnsemble, rng: np.random.Generator) -> np.ndarray:
        return np.arange(n)


class DisagreementSampler(QuerySampler):
    """Ensemble disagreement: keep the pairs with the largest std across members of P[σ1 ≻ σ0].

    :param large_batch: candidates scored per pair kept (B-Pref: 10).
    """

    def __init__(self, large_batch: int = 10):
        self.candidates_per_query = int(large_batch)

    def select(self, candidates: SegmentPairs, n: int, reward_model: RewardEnsemble, rng: np.random.Generator) -> np.ndarray:
        probs = reward_model.preference_probabilities(candidates.observations, candidates.joint_actions)
        return np.argsort(-probs.std(axis=0), kind="stable")[:n]


QUERY_SAMPLERS: dict[str, type[QuerySampler]] = {"uniform": UniformSampler, "disagreement": DisagreementSampler}


def make_query_sampler(sampler: str | QuerySampler) -> QuerySampler:
    """A sampler from its name (``"uniform"``, ``"disagreement"``) or an instance."""
    if isinstance(sampler, QuerySampler):
        return sampler
    if sampler not in QUERY_SAMPLERS:
        raise ValueError(f"Unknown query sampler {sampler!r}; choose one of {sorted(QUERY_SAMPLERS)} or pass a QuerySampler")
    return QUERY_SAMPLERS[sampler]()
