"""Query samplers: which candidate segment pairs are shown to the teacher (B-Pref's feed types).

A sampler gets ``n * candidates_per_query`` uniformly drawn candidate pairs, the reward model
and the labelled dataset, and returns the indices of the ``n`` pairs to query. Uncertainty
samplers score ``large_batch`` (10) times as many candidates as they keep. The reward-model
callback always uses uniform sampling for the first session, when the reward model is
untrained.

========================  ============================================================
name                      keeps
========================  ============================================================
``uniform``               the first ``n`` candidates (they are uniform draws)
``disagreement``          the largest std across members of ``P[σ1 ≻ σ0]``
``entropy``               the largest preference entropy (mean over members, as B-Pref)
``kcenter``               greedy k-center on the pairs' states, away from labelled pairs
``kcenter_disagreement``  k-center among the more disagreed half
``kcenter_entropy``       k-center among the higher-entropy half
========================  ============================================================

Plug in your own by subclassing :class:`QuerySampler`.
"""

from __future__ import annotations

from abc import ABC, abstractmethod

import numpy as np

from sb3_teampref.data.preferences import PreferenceDataset, SegmentPairs
from sb3_teampref.rewards.reward_model import RewardEnsemble

__all__ = [
    "QUERY_SAMPLERS",
    "DisagreementSampler",
    "EntropySampler",
    "KCenterSampler",
    "QuerySampler",
    "UniformSampler",
    "k_center_greedy",
    "make_query_sampler",
]


class QuerySampler(ABC):
    """Base class: set ``candidates_per_query`` and implement :meth:`select`."""

    #: How many uniformly drawn candidate pairs are scored per pair kept.
    candidates_per_query: int = 1

    @abstractmethod
    def select(
        self,
        candidates: SegmentPairs,
        n: int,
        reward_model: RewardEnsemble,
        rng: np.random.Generator,
        labelled: PreferenceDataset | None = None,
    ) -> np.ndarray:
        """Indices of the ``n`` candidates to query.

        :param candidates: uniformly drawn candidate pairs.
        :param n: how many to keep.
        :param reward_model: the current reward ensemble.
        :param rng: the model's query random generator.
        :param labelled: the preference dataset so far; diversity-based samplers use its
            labelled pairs (skipped ones are stored too, with label ``NaN``).
        """


class UniformSampler(QuerySampler):
    """Uniform queries: the candidates are already uniform draws."""

    def select(self, candidates, n, reward_model, rng, labelled=None) -> np.ndarray:
        return np.arange(n)


def _top(scores: np.ndarray, n: int) -> np.ndarray:
    return np.argsort(-scores, kind="stable")[:n]


class DisagreementSampler(QuerySampler):
    """Ensemble disagreement: keep the pairs with the largest std across members of P[σ1 ≻ σ0].

    :param large_batch: candidates scored per pair kept (B-Pref: 10).
    """

    def __init__(self, large_batch: int = 10):
        self.candidates_per_query = int(large_batch)

    @staticmethod
    def scores(candidates: SegmentPairs, reward_model: RewardEnsemble) -> np.ndarray:
        return reward_model.preference_probabilities(candidates.observations, candidates.joint_actions).std(axis=0)

    def select(self, candidates, n, reward_model, rng, labelled=None) -> np.ndarray:
        return _top(self.scores(candidates, reward_model), n)


class EntropySampler(DisagreementSampler):
    """Preference entropy: keep the pairs whose predicted preference is closest to a coin flip.

    The score is the mean over members of each member's entropy of ``P[σ1 ≻ σ0]``, as in
    B-Pref's ``get_entropy``.
    """

    @staticmethod
    def scores(candidates: SegmentPairs, reward_model: RewardEnsemble) -> np.ndarray:
        p = np.clip(reward_model.preference_probabilities(candidates.observations, candidates.joint_actions), 1e-12, 1 - 1e-12)
        return (-(p * np.log(p) + (1 - p) * np.log(1 - p))).mean(axis=0)


def k_center_greedy(points: np.ndarray, centers: np.ndarray, n: int) -> np.ndarray:
    """Greedy k-center: repeatedly take the point farthest from every center so far.

    :param points: ``(m, d)`` candidates.
    :param centers: ``(c, d)`` already covered points (may be empty).
    :param n: how many points to pick.
    :return: indices into ``points``, in pick order.
    """
    points = np.asarray(points, dtype=np.float64)
    if len(centers):
        centers = np.asarray(centers, dtype=np.float64)
        # |p - c|^2 = |p|^2 + |c|^2 - 2 p.c, as one matmul (pairs have thousands of features)
        sq = (points**2).sum(1)[:, None] + (centers**2).sum(1)[None, :] - 2.0 * points @ centers.T
        nearest = np.sqrt(np.maximum(sq, 0.0)).min(axis=1)
    else:
        nearest = np.full(len(points), np.inf)
    picked: list[int] = []
    available = np.ones(len(points), dtype=bool)
    for _ in range(min(n, len(points))):
        # Ties (e.g. no centers yet) go to the lowest index, as torch.argmax in B-Pref.
        i = int(np.argmax(np.where(available, nearest, -np.inf)))
        picked.append(i)
        available[i] = False
        nearest = np.minimum(nearest, np.sqrt(((points - points[i]) ** 2).sum(-1)))
    return np.asarray(picked, dtype=np.int64)


def _pair_states(observations: np.ndarray) -> np.ndarray:
    """A pair's k-center features: the states of both segments, flattened (B-Pref)."""
    return observations.reshape(len(observations), -1)


class KCenterSampler(QuerySampler):
    """Diversity: greedy k-center on the pairs' states, counting the labelled pairs as centers.

    :param large_batch: candidates per pair kept (B-Pref: 10).
    :param uncertainty: ``None`` (plain k-center), ``"disagreement"`` or ``"entropy"``: first
        keep the more uncertain half of the candidates, then run k-center on them (B-Pref's
        ``kcenter_disagree`` / ``kcenter_entropy``).
    """

    def __init__(self, large_batch: int = 10, uncertainty: str | None = None):
        if uncertainty not in (None, "disagreement", "entropy"):
            raise ValueError(f"uncertainty must be None, 'disagreement' or 'entropy', got {uncertainty!r}")
        self.candidates_per_query = int(large_batch)
        self.uncertainty = uncertainty

    def select(self, candidates, n, reward_model, rng, labelled=None) -> np.ndarray:
        pool = np.arange(len(candidates))
        if self.uncertainty is not None:
            scorer = DisagreementSampler if self.uncertainty == "disagreement" else EntropySampler
            pool = _top(scorer.scores(candidates, reward_model), max(n, len(candidates) // 2))
        centers = np.zeros((0, 1))
        if labelled is not None and labelled.n_labelled:
            # the labelled pairs are the centers (B-Pref's label buffer: skipped queries are not in it);
            # SURF stores w more steps at each end
            stored, w = labelled.observations[labelled.labelled], labelled.margin
            centers = _pair_states(stored[:, :, w : stored.shape[2] - w])
        return pool[k_center_greedy(_pair_states(candidates.observations[pool]), centers, n)]


#: The query samplers by name (``query_sampler=``): a class, or a class with its arguments.
QUERY_SAMPLERS: dict[str, type[QuerySampler] | tuple[type[QuerySampler], dict]] = {
    "uniform": UniformSampler,
    "disagreement": DisagreementSampler,
    "entropy": EntropySampler,
    "kcenter": KCenterSampler,
    "kcenter_disagreement": (KCenterSampler, {"uncertainty": "disagreement"}),
    "kcenter_entropy": (KCenterSampler, {"uncertainty": "entropy"}),
}


def make_query_sampler(sampler: str | QuerySampler) -> QuerySampler:
    """A sampler from its name (see the module table) or an instance."""
    if isinstance(sampler, QuerySampler):
        return sampler
    if sampler not in QUERY_SAMPLERS:
        raise ValueError(f"Unknown query sampler {sampler!r}; choose one of {sorted(QUERY_SAMPLERS)} or pass a QuerySampler")
    entry = QUERY_SAMPLERS[sampler]
    cls, kwargs = entry if isinstance(entry, tuple) else (entry, {})
    return cls(**kwargs)
