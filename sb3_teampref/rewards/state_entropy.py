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
    as in B-Pref. Each block of ``chunk`` particles keeps only its k+1 smallest distances
    (``topk``), merged into a running k+1 smallest: the same values as a ``kthvalue`` over the
    whole distance matrix, several times faster, and memory bounded by ``chunk``.

    :param states: ``(batch, obs_dim)``.
    :param all_states: ``(n, obs_dim)``.
    :param k: which neighbour.
    :param chunk: rows of ``all_states`` per distance block, to bound memory.
    """
    kth = min(k + 1, len(all_states))
    nearest: th.Tensor | None = None
    for i in range(0, len(all_states), chunk):
        dists = th.cdist(states, all_states[i : i + chunk])
        if nearest is not None:
            dists = th.cat([nearest, dists], dim=1)
        nearest = th.topk(dists, min(kth, dists.shape[1]), dim=1, largest=False).values
    assert nearest is not None, "all_states is empty"
    return nearest[:, kth - 1]


class StateEntropyReward:
    """Replaces sampled SAC rewards by the normalised k-NN state entropy of the sampled states.

    As in B-Pref, the entropy is taken at the transition's own state ``s_t`` (not ``s_t+1``)
    and divided by the running std (no mean subtraction).

    The particle set (every stored observation, as float32 on the sampling device) is kept
    between calls and only the newly stored rows are converted and copied, so no call copies
    the whole buffer; once the ring buffer is full (old rows get overwritten), it is copied
    again on every call.

    The reward of the ``"state_entropy"`` phase of :class:`~sb3_teampref.rewards.reward_source.RewardSource`
    (PEBBLE's unsupervised pre-training).

    :param buffer: the replay buffer whose observations are the particle set.
    :param k: the neighbour index (PEBBLE: 5).
    """

    def __init__(self, buffer, k: int = 5):
        self.buffer = buffer
        self.k = k
        self.stats = RunningMeanStd()
        self._particles: th.Tensor | None = None  # float32 rows of buffer.observations, flattened
        self._synced_steps = 0  # buffer positions [0, _synced_steps) are in _particles

    def particles(self, device: th.device) -> th.Tensor:
        """Every stored observation, ``(n_stored * n_envs, obs_dim)`` float32 on ``device``.

        :param device: where the sampled batch lives.
        """
        buffer = self.buffer
        n, dim = buffer.n_stored, int(np.prod(buffer.obs_shape))
        stale = self._particles is None or self._particles.device != device or buffer.full or n < self._synced_steps
        if stale:
            capacity = buffer.buffer_size * buffer.n_envs
            if self._particles is None or self._particles.device != device:
                self._particles = th.empty((capacity, dim), dtype=th.float32, device=device)
            self._synced_steps = 0
        if n > self._synced_steps:
            new = th.as_tensor(buffer.observations[self._synced_steps : n].reshape(-1, dim)).to(device, th.float32)
            self._particles[self._synced_steps * buffer.n_envs : n * buffer.n_envs] = new
            self._synced_steps = n
        return self._particles[: n * buffer.n_envs]

    def __call__(self, samples):
        entropy = knn_state_entropy(samples.observations.float(), self.particles(samples.observations.device), self.k)
        self.stats.update(entropy.cpu().numpy())
        return (entropy / max(self.stats.std, 1e-8)).reshape(-1, 1).to(samples.rewards.dtype)
