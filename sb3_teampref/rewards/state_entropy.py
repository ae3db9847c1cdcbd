"""PEBBLE's unsupervised pre-training reward: a k-NN particle estimate of state entropy.

For each sampled state, the reward is the Euclidean distance to its k-th nearest neighbour
among the replay buffer's observations (k = 5, the state itself excluded), divided by a running
std of those distances (Liu & Abbeel 2021; Lee et al. 2021). B-Pref's running-moments update
has an arithmetic slip (``mean + delta + batch_count / tot_count``); the update here is the
standard parallel (Chan et al.) formula.
"""

from __future__ import annotations

import numpy as np
import torch as th

__all__ = ["RunningMeanStd", "StateEntropyReward", "knn_state_entropy"]


class RunningMeanStd:
    """Running mean and variance of a scalar stream (parallel update formula)."""

    def __init__(self, epsilon: float = 1e-4):
        self.mean, self.var, self.count = 0.0, 1.0, epsilon

    def update(self, x: np.ndarray) -> None:
        x = np.asarray(x, dtype=np.float64).ravel()
        batch_mean, batch_var, batch_count = x.mean(), x.var(), x.size
        delta = batch_mean - self.mean
        total = self.count + batch_count
        self.mean = self.mean + delta * batch_count / total
        m2 = self.var * self.count + batch_var * batch_count + delta**2 * self.count * batch_count / total
        self.var, self.count = m2 / total, total

    @property
    def std(self) -> float:
        return float(np.sqrt(self.var))


def knn_state_entropy(states: th.Tensor, all_states: th.Tensor, k: int = 5, chunk: int = 10_000) -> th.Tensor:
    """Distance from each of ``states`` to its k-th nearest neighbour in ``all_states``.

    ``states`` are themselves in ``all_states``, so the (k+1)-th smallest distance is taken,
    as in B-Pref.

    :param states: ``(batch, obs_dim)``.
    :param all_states: ``(n, obs_dim)``.
    :param k: which neighbour.
    :param chunk: rows of ``all_states`` per distance block, to bound memory.
    """
    dists = th.cat([th.cdist(states, all_states[i : i + chunk]) for i in range(0, len(all_states), chunk)], dim=1)
    return th.kthvalue(dists, min(k + 1, dists.shape[1]), dim=1).values


class StateEntropyReward:
    """Replaces sampled SAC rewards by the normalised k-NN state entropy of the sampled states.

    As in B-Pref, the entropy is taken at the transition's own state ``s_t`` (not ``s_t+1``)
    and divided by the running std (no mean subtraction).

    Set as ``TeamReplayBuffer.sample_reward_fn`` during unsupervised pre-training.

    :param buffer: the replay buffer whose observations are the particle set.
    :param k: the neighbour index (PEBBLE: 5).
    """

    def __init__(self, buffer, k: int = 5):
        self.buffer = buffer
        self.k = k
        self.stats = RunningMeanStd()

    def __call__(self, samples):
        n = self.buffer.n_stored
        all_states = th.as_tensor(
            self.buffer.observations[:n].reshape(-1, self.buffer.obs_shape[0]), device=samples.observations.device
        )
        entropy = knn_state_entropy(samples.observations.float(), all_states.float(), self.k)
        self.stats.update(entropy.cpu().numpy())
        return (entropy / max(self.stats.std, 1e-8)).reshape(-1, 1).to(samples.rewards.dtype)
