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
envs that end an episode when the body falls, else 0.0) and then multiplied by ``scale`` (1.0;
with ``normalize_learned_reward``, ``1 / std`` of the buffer's ``r_hat`` at the last relabeling,
:func:`normalising_scale`): the stored ``r_hat`` is neither.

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

__all__ = ["MIN_REWARD_STD", "REWARD_PHASES", "RewardFn", "RewardSource", "normalising_scale", "split_mean_std"]

#: The phases of :class:`RewardSource`: one of the first two until the first label, then one of the last two.
REWARD_PHASES = ("before_labels", "state_entropy", "learned", "learned_with_bonus")

#: The floor of the std in :func:`normalising_scale`: a learned reward flatter than this (early,
#: when most labels are ties) is scaled by at most ``1 / MIN_REWARD_STD``.
MIN_REWARD_STD = 0.01


def normalising_scale(stored_rewards: np.ndarray) -> float:
    """``1 / std`` of the stored learned rewards (floored at :data:`MIN_REWARD_STD`): the scale
    that gives SAC's learned reward a unit standard deviation over the buffer.

    :param stored_rewards: the buffer's stored ``r_hat`` (at least one).
    """
    if stored_rewards.size == 0:
        raise ValueError("normalising_scale needs at least one stored reward")
    return 1.0 / max(float(np.std(stored_rewards)), MIN_REWARD_STD)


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
    :param scale: multiplies the sampled learned reward (offset and bonus included) in both
        learned phases (``model.schedule.reward_scale``; :meth:`set_scale`).
    """

    def __init__(
        self,
        reward_fn: RewardFn,
        state_entropy: Callable[[Any], Any] | None = None,
        phase: str = "learned",
        offset: float = 0.0,
        scale: float = 1.0,
    ):
        self.reward_fn = reward_fn
        self.offset = float(offset)
        self.scale = 1.0
        self.set_scale(scale)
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

    def set_scale(self, scale: float) -> None:
        """The factor on SAC's learned reward (``normalize_learned_reward``: after each relabeling)."""
        if not (np.isfinite(scale) and scale > 0):
            raise ValueError(f"the learned reward's scale must be a finite number > 0, got {scale!r}")
        self.scale = float(scale)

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
        """A sampled batch's rewards from the stored learned rewards and stds (learned phases):
        ``scale * (r_hat + offset [+ beta * std])``."""
        if self.offset and self.has_labels:
            rewards = rewards + self.offset
        if self.phase == "learned_with_bonus":
            bonus = self.beta * stds
            self.last_bonus = float(bonus.mean()) if bonus.size else 0.0
            rewards = rewards + bonus
        if self.scale != 1.0 and self.has_labels:
            rewards = rewards * self.scale
        return rewards

    def entropy_rewards(self, raw_samples: Any) -> Any:
        """Pre-training: the sampled batch's rewards from its raw states."""
        return self.state_entropy(raw_samples)
