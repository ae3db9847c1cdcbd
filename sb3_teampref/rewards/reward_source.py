"""The reward SAC sees, in one place: PEBBLE's pre-training reward, then the learned reward.

:class:`RewardSource` is in one of four phases, switched by the reward-model callback only:

* ``"before_labels"`` (no pre-training, before the first session): no learned reward is
  computed for new transitions and SAC sees the stored zeros (the first session relabels the
  whole buffer; SAC only trains in this phase when that session found no full segment yet);
* ``"state_entropy"`` (PEBBLE's unsupervised pre-training): a sampled batch's rewards are the
  normalised k-NN state entropy of its raw states; no learned reward is computed for new
  transitions (the first feedback session relabels the whole buffer);
* ``"learned"``: the reward model's ensemble mean ``r_hat``, written for each new transition
  and relabeled after every session;
* ``"learned_with_bonus"`` (RUNE): ``r_hat_mean + beta_t * r_hat_std``, mean and std stored
  per transition and relabeled together, ``beta_t`` set with :meth:`set_beta`.

In both learned phases SAC's reward is shifted by the config's ``learned_reward_offset`` (1.0 on
envs that end an episode when the body falls, else 0.0): the stored ``r_hat`` is not.

The replay buffer asks it twice: :meth:`transition_rewards` when a transition is added and
:meth:`sample_rewards` / :meth:`entropy_rewards` when SAC samples a batch. Nothing here sees
the env reward. It is the buffer's
:class:`~sb3_teampref.common.reward_protocol.RewardSourceProtocol`, which is defined below the
``data`` and ``rewards`` folders with :data:`RewardFn` and :func:`split_mean_std` (exported here
too), so that the buffer imports nothing from ``rewards``.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np

from sb3_teampref.common.reward_protocol import RewardFn, split_mean_std

__all__ = ["REWARD_PHASES", "RewardFn", "RewardSource", "split_mean_std"]

#: The phases of :class:`RewardSource`: one of the first two until the first label, then one of the last two.
REWARD_PHASES = ("before_labels", "state_entropy", "learned", "learned_with_bonus")


class RewardSource:
    """The reward SAC trains on, by phase.

    :param reward_fn: the learned reward, ``(obs, joint_actions) -> rewards`` or ``(rewards,
        stds)`` on batches (:data:`RewardFn`).
    :param state_entropy: the pre-training reward, called with a sampled batch whose
        observations are the raw stored states (a
        :class:`~sb3_teampref.rewards.state_entropy.StateEntropyReward`); needed for the
        ``"state_entropy"`` phase.
    :param phase: the phase to start in (:data:`REWARD_PHASES`).
    :param offset: added to the sampled learned reward in both learned phases (the config's
        ``learned_reward_offset``).
    """

    def __init__(
        self,
        reward_fn: RewardFn,
        state_entropy: Callable[[Any], Any] | None = None,
        phase: str = "learned",
        offset: float = 0.0,
    ):
        self.reward_fn = reward_fn
        self.offset = float(offset)
        self.state_entropy = state_entropy
        self.phase = ""
        self.beta = 0.0
        self.last_bonus = 0.0  # mean bonus of the last sampled batch (RUNE)
        self.switch(phase)

    def switch(self, phase: str) -> None:
        """Enter ``phase``; the callback calls this when pre-training ends."""
        if phase not in REWARD_PHASES:
            raise ValueError(f"unknown reward phase {phase!r}; choose one of {list(REWARD_PHASES)}")
        if phase == "state_entropy" and self.state_entropy is None:
            raise ValueError("the state_entropy phase needs a state_entropy reward")
        self.phase = phase

    def set_beta(self, beta: float) -> None:
        """RUNE's ``beta_t``, the weight of the ensemble std in the sampled reward."""
        self.beta = float(beta)

    @property
    def uses_state_entropy(self) -> bool:
        return self.phase == "state_entropy"

    @property
    def has_labels(self) -> bool:
        """Whether the learned reward is in use (the first label has come)."""
        return self.phase in ("learned", "learned_with_bonus")

    def transition_rewards(self, obs: np.ndarray, joint_actions: np.ndarray) -> tuple[np.ndarray, np.ndarray | None] | None:
        """The learned reward (and std) of new transitions; ``None`` before the first label."""
        if not self.has_labels:
            return None
        return split_mean_std(self.reward_fn(obs, joint_actions))

    def sample_rewards(self, rewards: np.ndarray, stds: np.ndarray) -> np.ndarray:
        """A sampled batch's rewards from the stored learned rewards and stds (learned phases)."""
        if self.offset and self.has_labels:
            rewards = rewards + self.offset
        if self.phase != "learned_with_bonus":
            return rewards
        bonus = self.beta * stds
        self.last_bonus = float(bonus.mean()) if bonus.size else 0.0
        return rewards + bonus

    def entropy_rewards(self, raw_samples: Any) -> Any:
        """Pre-training: the sampled batch's rewards from its raw states."""
        return self.state_entropy(raw_samples)
