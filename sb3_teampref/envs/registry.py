"""The paper's team domains and their Gymnasium registration.

Each domain is one :class:`TeamDomain` entry: the base env, the human's and the AI agent's
action indices (paper, Table 4) and the shipped human oracles. ``import sb3_teampref``
registers every entry, so ``gym.make("MAHalfCheetah-v0")`` and
``TeamPbrlSAC("MAHalfCheetah")`` both work.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import gymnasium as gym

from sb3_teampref.envs.team_env import TeamEnv
from sb3_teampref.humans.policies import HumanPolicySpec

__all__ = ["DOMAINS", "TeamDomain", "make_team_env", "register_domain", "resolve_env_id", "team_env_ids"]


@dataclass(frozen=True)
class TeamDomain:
    """One registered team domain.

    :param env_id: the versioned id, e.g. ``"MAHalfCheetah-v0"``.
    :param base_env_id: the single-agent env it is built on, e.g. ``"HalfCheetah-v5"``.
    :param human_dims: joint-action indices controlled by the human.
    :param agent_dims: joint-action indices controlled by the AI agent.
    :param oracles: names of the shipped human oracles; the first is the default human
        (Specified Orchestration).
    :param max_episode_steps: the episode limit.
    :param family: ``"mujoco"`` or ``"highway"``; selects the PbRL defaults (Table 6).
    """

    env_id: str
    base_env_id: str
    human_dims: tuple[int, ...]
    agent_dims: tuple[int, ...]
    oracles: tuple[str, ...]
    max_episode_steps: int = 1000
    family: str = "mujoco"
    base_kwargs: dict[str, Any] = field(default_factory=dict)


DOMAINS: dict[str, TeamDomain] = {}


def register_domain(domain: TeamDomain) -> None:
    """Add a domain to :data:`DOMAINS` and register it with Gymnasium."""
    DOMAINS[domain.env_id] = domain
    gym.register(
        id=domain.env_id,
        entry_point="sb3_teampref.envs.registry:make_team_env",
        kwargs={"domain": domain.env_id},
        max_episode_steps=domain.max_episode_steps,
    )


def make_team_env(
    domain: str,
    human_policies: HumanPolicySpec | Sequence[HumanPolicySpec] | None = None,
    access_budget: float = 1.0,
    **base_kwargs: Any,
) -> TeamEnv:
    """Build a registered domain's :class:`TeamEnv` (the Gymnasium entry point).

    :param domain: a registered id such as ``"MAHalfCheetah-v0"``.
    :param human_policies: human policies; default: the domain's first shipped oracle.
    :param access_budget: the access budget ``H_B`` in ``[0, 1]``.
    :param base_kwargs: passed to ``gym.make`` of the base env (e.g. ``render_mode``).
    """
    spec = DOMAINS[domain]
    # The registration adds the TimeLimit, so the base env is taken unwrapped.
    base = gym.make(spec.base_env_id, **{**spec.base_kwargs, **base_kwargs}).unwrapped
    try:
        return TeamEnv(
            base,
            human_dims=spec.human_dims,
            agent_dims=spec.agent_dims,
            human_policies=list(spec.oracles[:1]) if human_policies is None else human_policies,
            access_budget=access_budget,
        )
    except Exception:
        base.close()
        raise


def team_env_ids() -> list[str]:
    """All registered team env ids."""
    return sorted(DOMAINS)


def resolve_env_id(env_id: str) -> str:
    """Turn ``"MAHalfCheetah"`` or ``"MAHalfCheetah-v0"`` into a registered versioned id.

    A short id resolves to its highest registered version. Unknown ids raise a ``ValueError``
    that names the id and lists the team envs.
    """
    if env_id in gym.registry:
        return env_id
    versions = [k for k in gym.registry if k.rsplit("-v", 1)[0] == env_id and k.rsplit("-v", 1)[-1].isdigit()]
    if versions:
        return max(versions, key=lambda k: int(k.rsplit("-v", 1)[1]))
    raise ValueError(f"Unknown env id {env_id!r}. sb3_teampref registers: {team_env_ids()}")


register_domain(
    TeamDomain(
        env_id="MAHalfCheetah-v0",
        base_env_id="HalfCheetah-v5",
        human_dims=(3, 4, 5),  # front leg: fthigh, fshin, ffoot
        agent_dims=(0, 1, 2),  # back leg: bthigh, bshin, bfoot
        oracles=("halfcheetah_seed0",),
    )
)
