"""The contract between a team env and its learner: the action split and the info keys.

:class:`~sb3_teampref.envs.team_env.TeamEnv` splits the joint action by an :class:`ActionSplit`
and reports, in every step's ``info``, who acted for the human (``info["human_source"]``, one of
the ``HUMAN_SOURCE_*`` values) and, for a base env with an absorbing state, ``info[INFO_ABSORBING]``.
The replay buffer and the reward-model callback read them back.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

__all__ = [
    "HUMAN_SOURCE_MODEL",
    "HUMAN_SOURCE_NONE",
    "HUMAN_SOURCE_ORACLE",
    "HUMAN_SOURCE_RANDOM",
    "INFO_ABSORBING",
    "ActionSplit",
]

#: ``info["human_source"]`` of a step where the human policy acted.
HUMAN_SOURCE_ORACLE = "oracle"
#: ``info["human_source"]`` of a step where uniform random actions stood in for the human
#: after the access budget (``human_after_budget="random"``).
HUMAN_SOURCE_RANDOM = "random"
#: ``info["human_source"]`` of a step where the behaviour-cloned human model acted after the
#: access budget (``human_after_budget="bc"``).
HUMAN_SOURCE_MODEL = "model"
#: ``info["human_source"]`` of every step of a single-agent team (no human: the AI agent
#: controls the whole action; ``TeamEnv(env)``).
HUMAN_SOURCE_NONE = "none"
#: The info key of a base env's absorbing state: ``info[INFO_ABSORBING]`` is ``True`` on a step
#: after which the episode is stuck at one reward until its time limit (MA Highway's crash). The
#: replay buffer stores it per transition; ``skip_absorbing_pairs`` reads it.
INFO_ABSORBING = "absorbing"


@dataclass(frozen=True)
class ActionSplit:
    """Which joint-action dimensions belong to the human and which to the AI agent.

    A single-agent team has no human: ``human_dims`` is empty and ``agent_dims`` is the whole
    action (``ActionSplit.build((), range(n), n, no_human=True)``); :meth:`merge` and
    :meth:`split` then pass the AI agent's action through, with an empty human action.

    :param human_dims: indices of the human's action dimensions in the joint action.
    :param agent_dims: indices of the AI agent's action dimensions in the joint action.
    :param joint_dim: size of the joint action.
    """

    human_dims: tuple[int, ...]
    agent_dims: tuple[int, ...]
    joint_dim: int

    @classmethod
    def build(cls, human_dims: Sequence[int], agent_dims: Sequence[int], joint_dim: int, no_human: bool = False) -> ActionSplit:
        """Validate the index lists and return the split; errors name the bad indices.

        :param human_dims: the human's indices; empty exactly when ``no_human``.
        :param agent_dims: the AI agent's indices, never empty.
        :param joint_dim: size of the joint action.
        :param no_human: a single-agent team: the AI agent controls every dimension.
        """
        human, agent = [int(i) for i in human_dims], [int(i) for i in agent_dims]
        if no_human:
            if human:
                raise ValueError(f"A team with no human (no_human=True) has no human_dims, got human_dims={human}")
            if not agent:
                raise ValueError(f"The AI agent needs at least one action dimension, got agent_dims={agent}")
        elif not human or not agent:
            raise ValueError(
                f"Both agents need at least one action dimension, got human_dims={human}, agent_dims={agent} "
                "(a single-agent team with no human: TeamEnv(env))"
            )
        for name, dims in (("human_dims", human), ("agent_dims", agent)):
            bad = [i for i in dims if not 0 <= i < joint_dim]
            if bad:
                raise ValueError(f"{name} {dims} has indices {bad} outside the joint action range [0, {joint_dim})")
            if len(set(dims)) != len(dims):
                raise ValueError(f"{name} {dims} repeats an index")
        overlap = sorted(set(human) & set(agent))
        if overlap:
            raise ValueError(f"human_dims {human} and agent_dims {agent} overlap at {overlap}")
        missing = sorted(set(range(joint_dim)) - set(human) - set(agent))
        if missing:
            raise ValueError(f"Joint action dimensions {missing} belong to neither human_dims {human} nor agent_dims {agent}")
        return cls(tuple(human), tuple(agent), joint_dim)

    @property
    def has_human(self) -> bool:
        """Whether a human controls part of the action (``False``: a single-agent team)."""
        return bool(self.human_dims)

    def merge(self, agent_action: np.ndarray, human_action: np.ndarray) -> np.ndarray:
        """Joint action(s) in the base env's order; works on single actions and batches."""
        agent_action, human_action = np.asarray(agent_action), np.asarray(human_action)
        joint = np.empty((*agent_action.shape[:-1], self.joint_dim), dtype=np.result_type(agent_action, human_action))
        joint[..., list(self.agent_dims)] = agent_action
        joint[..., list(self.human_dims)] = human_action
        return joint

    def split(self, joint_action: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Inverse of :meth:`merge`: ``(agent_action, human_action)``."""
        joint_action = np.asarray(joint_action)
        return joint_action[..., list(self.agent_dims)], joint_action[..., list(self.human_dims)]
