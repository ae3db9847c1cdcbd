"""``TeamReplayBuffer``: SB3's ``ReplayBuffer`` plus the team's data and reward relabeling.

Besides SB3's arrays it stores, per transition, the human's action (``human_actions``), whether
the real human policy chose it (``human_from_oracle``; :meth:`oracle_human_pairs` reads them
back for behaviour cloning) and the true team reward (``true_rewards``, for the scripted teacher and diagnostics only). The SAC
reward column ``rewards`` only ever holds the learned reward ``r_hat(s, a_joint)``:

* :meth:`add` writes ``reward_fn(obs, joint_action)`` when a reward function is attached (0
  before), never the env reward;
* :meth:`relabel` rewrites every valid transition, including the wrapped part of a full ring
  buffer (B-Pref's relabeling only covers ``[0, pos)``).

What SAC's reward is comes from one object, the buffer's ``reward_source``, a
:class:`~sb3_teampref.rewards.reward_source.RewardSource` (any object of
:class:`~sb3_teampref.common.reward_protocol.RewardSourceProtocol`): it gives the
learned reward (and the ensemble's std, kept in ``reward_stds`` for RUNE) of new transitions,
and turns stored rewards into sampled ones: the k-NN state entropy during PEBBLE's
pre-training, ``r_hat`` after it, ``r_hat + beta_t * std`` with RUNE's bonus. Without a source
the reward column stays 0.

:meth:`sample_segment_pairs` cuts query segments that lie fully inside one episode. It can leave
out the pairs whose two segments both lie wholly in an absorbing state (``absorbing``, stored per
transition from ``info["absorbing"]``: MA Highway's crash), whose true returns tie exactly.
:meth:`sample` draws SAC's batches as SB3 does, uniformly over the buffer; with a
``recent_batch_share`` (:meth:`set_recent_batches`) a share of each batch comes from the most
recent transitions instead (QPA's hybrid experience replay).
"""

from __future__ import annotations

from typing import Any

import numpy as np
from gymnasium import spaces
from stable_baselines3.common.buffers import ReplayBuffer
from stable_baselines3.common.type_aliases import ReplayBufferSamples
from stable_baselines3.common.vec_env import VecNormalize

from sb3_teampref.common.reward_protocol import RewardFn, RewardSourceProtocol, split_mean_std
from sb3_teampref.common.team import HUMAN_SOURCE_ORACLE, INFO_ABSORBING, ActionSplit
from sb3_teampref.data.preferences import SegmentPairs

__all__ = ["RewardFn", "TeamReplayBuffer"]


class NoSegmentError(RuntimeError):
    """No segment of the asked length fits inside one stored episode yet."""


class TeamReplayBuffer(ReplayBuffer):
    """Replay buffer of a human-AI team.

    :param buffer_size: max number of transitions (over all envs, as in SB3).
    :param observation_space: the shared observation space.
    :param action_space: the AI agent's action space (what SAC acts in).
    :param device: torch device for sampled batches.
    :param n_envs: number of parallel envs.
    :param optimize_memory_usage: SB3's memory-saving variant.
    :param handle_timeout_termination: SB3's timeout handling.
    :param action_split: the human / AI split of the joint action.
    """

    def __init__(
        self,
        buffer_size: int,
        observation_space: spaces.Space,
        action_space: spaces.Box,
        device: Any = "auto",
        n_envs: int = 1,
        optimize_memory_usage: bool = False,
        handle_timeout_termination: bool = True,
        action_split: ActionSplit | None = None,
    ):
        if action_split is None:
            raise ValueError("TeamReplayBuffer needs the team's action_split (TeamEnv.action_split)")
        super().__init__(
            buffer_size, observation_space, action_space, device, n_envs, optimize_memory_usage, handle_timeout_termination
        )
        self.action_split = action_split
        self.human_actions = np.zeros((self.buffer_size, self.n_envs, len(action_split.human_dims)), dtype=np.float32)
        self.true_rewards = np.zeros((self.buffer_size, self.n_envs), dtype=np.float32)
        self.human_from_oracle = np.zeros((self.buffer_size, self.n_envs), dtype=bool)
        self.reward_stds = np.zeros((self.buffer_size, self.n_envs), dtype=np.float32)
        #: Whether the env was in an absorbing state after the step (``info["absorbing"]``).
        self.absorbing = np.zeros((self.buffer_size, self.n_envs), dtype=bool)
        #: What SAC's reward is (set by the reward-model callback); ``None``: zeros.
        self.reward_source: RewardSourceProtocol | None = None
        #: ``info["render_state"]`` of every step, once the env records it (a web teacher asks
        #: for it; :mod:`sb3_teampref.envs.replay`): float64 ``(buffer_size, n_envs, k)``, NaN
        #: where nothing was recorded; ``None`` until the first recorded step.
        self.render_states: np.ndarray | None = None
        #: The share of each :meth:`sample` batch drawn from the most recent
        #: ``recent_batch_window`` transitions (over all envs); 0.0: SB3's uniform sampling. Set
        #: by :meth:`set_recent_batches` (the reward-model callback, from the model's config).
        self.recent_batch_share: float = 0.0
        self.recent_batch_window: int | None = None

    # ------------------------------------------------------------------ storage
    def add(
        self,
        obs: np.ndarray,
        next_obs: np.ndarray,
        action: np.ndarray,
        reward: np.ndarray,
        done: np.ndarray,
        infos: list[dict[str, Any]],
    ) -> None:
        pos = self.pos
        human = np.stack([np.asarray(info["human_action"], dtype=np.float32) for info in infos])
        self.human_actions[pos] = human
        self.true_rewards[pos] = np.asarray(reward, dtype=np.float32)
        self.human_from_oracle[pos] = [info.get("human_source") == HUMAN_SOURCE_ORACLE for info in infos]
        self.absorbing[pos] = [bool(info.get(INFO_ABSORBING, False)) for info in infos]
        if "render_state" in infos[0]:
            scenes = np.stack([np.asarray(info["render_state"], dtype=np.float64) for info in infos])
            if self.render_states is None:
                self.render_states = np.full((self.buffer_size, self.n_envs, scenes.shape[1]), np.nan)
            self.render_states[pos] = scenes
        # SAC never sees the true reward: the reward column holds r_hat only.
        super().add(obs, next_obs, action, np.zeros(self.n_envs, dtype=np.float32), done, infos)
        learned = (
            None
            if self.reward_source is None
            else self.reward_source.transition_rewards(self.observations[pos], self.joint_actions(pos))
        )
        if learned is not None:
            self.rewards[pos] = learned[0]
            if learned[1] is not None:
                self.reward_stds[pos] = learned[1]

    def _unscale(self, scaled: np.ndarray) -> np.ndarray:
        """SB3 stores SAC actions rescaled to [-1, 1]; map them back to env units."""
        low, high = self.action_space.low, self.action_space.high
        return low + 0.5 * (scaled + 1.0) * (high - low)

    def joint_actions(self, positions: np.ndarray | int | slice, env_indices: np.ndarray | None = None) -> np.ndarray:
        """Joint actions (human + AI, in env units and the base env's order) of transitions.

        :param positions: buffer positions.
        :param env_indices: env index of each position; ``None``: every env.
        """
        idx = positions if env_indices is None else (positions, env_indices)
        return self.action_split.merge(self._unscale(self.actions[idx]), self.human_actions[idx])

    @property
    def n_stored(self) -> int:
        """Number of stored time steps per env."""
        return self.buffer_size if self.full else self.pos

    def _chronological_positions(self) -> np.ndarray:
        """Buffer positions from oldest to newest valid transition."""
        if not self.full:
            return np.arange(self.pos)
        order = (self.pos + np.arange(self.buffer_size)) % self.buffer_size
        # With optimize_memory_usage the oldest slot holds the newest next_obs.
        return order[1:] if self.optimize_memory_usage else order

    def oracle_human_pairs(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The (observation, human action) pairs of the steps the real human policy acted on.

        The behaviour-cloning data of ``human_after_budget="bc"``, oldest first.

        :return: ``(observations, human_actions, time_index)``: ``(n, obs_dim)`` float32,
            ``(n, human_dim)`` float32, and each pair's chronological step (the same for the
            envs' pairs of one step).
        """
        chrono = self._chronological_positions()
        steps, envs = np.nonzero(self.human_from_oracle[chrono])
        positions = chrono[steps]
        observations = self.observations[positions, envs].reshape(len(positions), -1).astype(np.float32)
        return observations, self.human_actions[positions, envs].astype(np.float32), steps

    # ------------------------------------------------------------------ relabeling
    def relabel(self, reward_fn: RewardFn, batch_size: int = 65_536) -> int:
        """Rewrite the reward of every valid transition with ``reward_fn``.

        Covers the whole ring buffer once it is full, the wrapped part included. Positions
        ``[0, n_stored)`` are read and written as slices (views, no gathered copies).

        :param reward_fn: ``(obs, joint_actions) -> rewards`` (or ``(rewards, stds)``) on batches.
        :param batch_size: buffer positions per call of ``reward_fn``.
        :return: number of relabeled transitions.
        """
        if batch_size < 1:
            raise ValueError(f"relabel: batch_size must be a positive number of positions, got {batch_size}")
        n = self.n_stored
        for start in range(0, n, batch_size):
            p = slice(start, min(start + batch_size, n))
            mean, std = split_mean_std(reward_fn(self.observations[p], self.joint_actions(p)))  # obs: (b, n_envs, obs)
            self.rewards[p] = np.reshape(mean, self.rewards[p].shape)
            if std is not None:
                self.reward_stds[p] = np.reshape(std, self.reward_stds[p].shape)
        return n * self.n_envs

    # ------------------------------------------------------------------ segments
    def valid_segment_starts(self, segment_length: int, window: int | None = None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Where a segment fits inside one episode: ``(start_k, env, chrono)``.

        ``chrono`` lists buffer positions from oldest to newest; a segment starts at buffer
        position ``chrono[start_k[i]]`` of env ``env[i]``.

        A segment of ``L`` steps starting at chronological index ``k`` is valid when no episode
        ends among steps ``k .. k+L-2`` (its last step may end the episode). Episodes shorter
        than ``L`` contribute no segment.

        :param segment_length: ``L``.
        :param window: only consider the most recent ``window`` transitions (over all envs).
        """
        chrono = self._chronological_positions()
        if window is not None:
            chrono = chrono[-max(window // self.n_envs, 1) :]
        n = len(chrono)
        if n < segment_length:
            return np.zeros(0, dtype=np.int64), np.zeros(0, dtype=np.int64), chrono
        dones = self.dones[chrono].astype(np.int64)  # (n, n_envs)
        csum = np.concatenate([np.zeros((1, self.n_envs), dtype=np.int64), np.cumsum(dones, axis=0)])
        k = np.arange(n - segment_length + 1)
        ends_inside = csum[k + segment_length - 1] - csum[k]  # dones among k .. k+L-2
        start_k, env = np.nonzero(ends_inside == 0)
        return start_k, env, chrono

    def sample_segment_pairs(
        self,
        n_pairs: int,
        segment_length: int,
        rng: np.random.Generator,
        window: int | None = None,
        margin: int = 0,
        skip_absorbing_pairs: bool = False,
    ) -> SegmentPairs:
        """Draw ``n_pairs`` pairs of segments, each segment uniformly among the valid starts.

        :param n_pairs: number of pairs.
        :param segment_length: steps per segment, the labelled centre (``2 * margin`` more are cut).
        :param margin: steps cut at each end beyond the centre (SURF's ``w``).
        :param rng: random generator.
        :param window: restrict to the most recent ``window`` transitions (B-Pref keeps the
            last 100 episodes).
        :param skip_absorbing_pairs: draw uniformly among the pairs that are not two segments
            whose centres lie wholly in an absorbing state (:attr:`absorbing`); ``False``: among
            all pairs, with the same random draws as before the option existed.
        :raises NoSegmentError: when no segment fits inside one stored episode (with
            ``skip_absorbing_pairs``: none outside an absorbing state).
        """
        centre_length, segment_length = segment_length, segment_length + 2 * margin
        start_k, env, chrono = self.valid_segment_starts(segment_length, window)
        if len(start_k) == 0:
            raise NoSegmentError(
                f"No segment of {segment_length} steps fits inside one episode among the "
                f"{self.n_stored * self.n_envs} stored transitions"
            )
        if skip_absorbing_pairs:
            wholly = self._wholly_absorbing(start_k + margin, env, chrono, centre_length)
            pick = _pairs_not_both_in(wholly, n_pairs, rng)
        else:
            pick = rng.integers(len(start_k), size=(n_pairs, 2))
        steps = chrono[start_k[pick][..., None] + np.arange(segment_length)]  # (n, 2, L) positions
        envs = np.broadcast_to(env[pick][..., None], steps.shape)
        render_states = None
        if self.render_states is not None:  # the recorded scene, then the raw (float64) observation
            raw_obs = self.observations[steps, envs].reshape(*steps.shape, -1).astype(np.float64)
            render_states = np.concatenate([self.render_states[steps, envs], raw_obs], axis=-1)
        return SegmentPairs(
            observations=self.observations[steps, envs].astype(np.float32),
            joint_actions=self.joint_actions(steps, envs).astype(np.float32),
            true_rewards=self.true_rewards[steps, envs],
            buffer_indices=np.stack([steps[..., 0], envs[..., 0]], axis=-1),
            margin=margin,
            render_states=render_states,
        )

    def _wholly_absorbing(self, start_k: np.ndarray, env: np.ndarray, chrono: np.ndarray, length: int) -> np.ndarray:
        """Whether the ``length`` steps from chronological index ``start_k`` of ``env`` are all absorbing."""
        absorbing = self.absorbing[chrono].astype(np.int64)  # (n, n_envs)
        csum = np.concatenate([np.zeros((1, self.n_envs), dtype=np.int64), np.cumsum(absorbing, axis=0)])
        return csum[start_k + length, env] - csum[start_k, env] == length

    # ------------------------------------------------------------------ sampling
    def set_recent_batches(self, share: float, window: int | None) -> None:
        """Have :meth:`sample` draw ``round(share * batch_size)`` of each batch uniformly from the
        most recent ``window`` transitions and the rest uniformly from the whole buffer (QPA's
        hybrid experience replay, ``her_ratio``).

        :param share: in [0, 1); 0.0: SB3's uniform sampling, with SB3's random draws.
        :param window: transitions over all envs (``window // n_envs`` buffer positions, at
            least one; as :meth:`valid_segment_starts`); needed when ``share > 0``.
        :raises ValueError: naming a share outside [0, 1) or a window below 1.
        """
        if not 0 <= share < 1:
            raise ValueError(f"recent_batch_share must be in [0, 1), got {share!r}")
        if (share > 0 or window is not None) and not (isinstance(window, (int, np.integer)) and window >= 1):
            raise ValueError(f"recent_batch_window must be a positive integer, got {window!r}")
        self.recent_batch_share, self.recent_batch_window = float(share), None if window is None else int(window)

    def sample(self, batch_size: int, env: VecNormalize | None = None) -> ReplayBufferSamples:
        """A batch of ``batch_size`` transitions: SB3's ``ReplayBuffer.sample`` (the same random
        draws) while :attr:`recent_batch_share` is 0.

        With a share, ``round(share * batch_size)`` buffer positions are drawn uniformly among
        the most recent :attr:`recent_batch_window` transitions, the others as SB3 draws them,
        uniformly over the valid positions (with ``optimize_memory_usage`` never ``pos`` once the
        buffer is full); across the ring buffer's wrap, and never more recent positions than are
        stored. Each position's env is drawn in :meth:`_get_samples`, as SB3 draws it.

        :param batch_size: transitions per batch.
        :param env: the VecNormalize whose statistics normalise the observations, if any.
        """
        if self.recent_batch_share == 0:
            return super().sample(batch_size, env=env)
        n_recent = round(self.recent_batch_share * batch_size)
        n_uniform = batch_size - n_recent
        if self.optimize_memory_usage and self.full:  # SB3's draws: never the invalid slot pos
            uniform = (np.random.randint(1, self.buffer_size, size=n_uniform) + self.pos) % self.buffer_size
        else:
            uniform = np.random.randint(0, self.buffer_size if self.full else self.pos, size=n_uniform)
        valid = self.buffer_size - int(self.optimize_memory_usage) if self.full else self.pos
        n_positions = min(max(self.recent_batch_window // self.n_envs, 1), valid)
        recent = (self.pos - 1 - np.random.randint(0, n_positions, size=n_recent)) % self.buffer_size
        return self._get_samples(np.concatenate([uniform, recent]), env=env)

    def _get_samples(self, batch_inds: np.ndarray, env: VecNormalize | None = None) -> ReplayBufferSamples:
        """SB3's sampling, owned here: the same draws, then the reward SAC sees.

        The env index of each sample is drawn as SB3 draws it (one ``np.random.randint``), so
        plain sampling is SB3's. The rewards are the reward source's: from the stored learned
        rewards and stds of the same transitions (RUNE's bonus), or during pre-training the
        state entropy of the samples' *raw* states (the particle set of the k-NN entropy is the
        raw stored states too). Rewards are never
        normalised: ``VecNormalize(norm_reward=True)`` would scale them by statistics of the
        env's true reward, so it is refused.
        """
        if env is not None and env.norm_reward:
            raise ValueError(
                "TeamReplayBuffer: VecNormalize(norm_reward=True) would scale the learned reward by "
                "statistics of the true env reward; use norm_reward=False"
            )
        env_indices = np.random.randint(0, high=self.n_envs, size=(len(batch_inds),))
        raw_obs = self.observations[batch_inds, env_indices, :]
        if self.optimize_memory_usage:
            raw_next_obs = self.observations[(batch_inds + 1) % self.buffer_size, env_indices, :]
        else:
            raw_next_obs = self.next_observations[batch_inds, env_indices, :]
        rewards = self.rewards[batch_inds, env_indices].reshape(-1, 1)
        source = self.reward_source
        if source is not None and not source.uses_state_entropy:
            rewards = source.sample_rewards(rewards, self.reward_stds[batch_inds, env_indices].reshape(-1, 1))
        data = (
            self._normalize_obs(raw_obs, env),
            self.actions[batch_inds, env_indices, :],
            self._normalize_obs(raw_next_obs, env),
            # only dones that are not due to timeouts (SB3)
            (self.dones[batch_inds, env_indices] * (1 - self.timeouts[batch_inds, env_indices])).reshape(-1, 1),
            rewards.astype(np.float32),
        )
        samples = ReplayBufferSamples(*tuple(map(self.to_torch, data)))
        if source is not None and source.uses_state_entropy:
            raw = samples if env is None else samples._replace(observations=self.to_torch(raw_obs))
            samples = samples._replace(rewards=source.entropy_rewards(raw))
        return samples

    def __setstate__(self, state: dict[str, Any]) -> None:
        # A buffer pickled before ``absorbing`` existed: nothing was marked absorbing ...
        self.__dict__.update(state)
        if "absorbing" not in state:
            self.absorbing = np.zeros((self.buffer_size, self.n_envs), dtype=bool)
        # ... or before ``recent_batch_share``: SB3's uniform batches.
        if "recent_batch_share" not in state:
            self.recent_batch_share, self.recent_batch_window = 0.0, None

    def __getstate__(self) -> dict[str, Any]:
        # The reward source belongs to the model, not to the pickled buffer.
        state = self.__dict__.copy()
        state["reward_source"] = None
        return state


def _pairs_not_both_in(excluded: np.ndarray, n_pairs: int, rng: np.random.Generator) -> np.ndarray:
    """``(n_pairs, 2)`` indices, uniform over the ordered pairs not both in ``excluded``.

    Exact, without rejection: of the ``T**2 - a**2`` allowed pairs (``a`` excluded indices, ``m``
    others, ``T = a + m``), ``m * T`` start with an allowed index and any second one, and
    ``a * m`` start with an excluded index and an allowed second one.

    :param excluded: boolean mask over the candidate indices.
    :raises NoSegmentError: when every index is excluded.
    """
    inside, outside = np.flatnonzero(excluded), np.flatnonzero(~excluded)
    a, m = len(inside), len(outside)
    if m == 0:
        raise NoSegmentError(f"All {a} segments that fit lie wholly in an absorbing state")
    total = a + m
    first_outside = rng.random(n_pairs) < m * total / (total**2 - a**2)
    pairs = np.empty((n_pairs, 2), dtype=np.int64)
    k = int(first_outside.sum())
    pairs[first_outside, 0] = outside[rng.integers(m, size=k)]
    pairs[first_outside, 1] = rng.integers(total, size=k)
    if a:
        pairs[~first_outside, 0] = inside[rng.integers(a, size=n_pairs - k)]
        pairs[~first_outside, 1] = outside[rng.integers(m, size=n_pairs - k)]
    return pairs
