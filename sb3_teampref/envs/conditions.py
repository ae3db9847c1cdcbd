"""The paper's experimental conditions, by name: the human side's env kwargs per domain family.

The experiment grids (:mod:`sb3_teampref.experiments.spec`, which exports the same
:data:`CONDITIONS`) and the zoo runs' plots (:mod:`sb3_teampref.zoo.plots`) name a team's
setting by them; the guide's page on the paper's conditions describes each.

A condition's keys (:data:`CONDITION_KWARGS`) are :class:`~sb3_teampref.envs.team_env.TeamEnv`'s
human-side arguments, read from its signature, and :func:`check_human_side` checks their values
with TeamEnv's own checks: the grid specs' conditions and the zoo's ``env_kwargs`` are refused
by the rules (and with the messages) that TeamEnv applies, before any env is built.
"""

from __future__ import annotations

import inspect
from collections.abc import Mapping
from typing import Any

from sb3_teampref.common.validation import unknown
from sb3_teampref.envs.registry import FLEXIBLE, HUMAN_ENV_KWARGS
from sb3_teampref.envs.team_env import TeamEnv, check_access_budget, check_human_after_budget

__all__ = ["CONDITIONS", "CONDITION_KWARGS", "check_condition_kwargs", "check_human_side"]

#: The env kwargs a condition may set: TeamEnv's human-side arguments
#: (:data:`~sb3_teampref.envs.registry.HUMAN_ENV_KWARGS`, read from its signature).
CONDITION_KWARGS: tuple[str, ...] = HUMAN_ENV_KWARGS


def check_human_side(env_kwargs: Mapping[str, Any]) -> None:
    """Check the access budget and who acts after it, as :class:`TeamEnv` does; the others are
    left alone.

    :param env_kwargs: team env kwargs (a condition, an entry's ``env_kwargs``, ``--env-kwargs``).
    :raises ValueError: naming the bad value.
    """
    budget = env_kwargs.get("access_budget", inspect.signature(TeamEnv.__init__).parameters["access_budget"].default)
    if "access_budget" in env_kwargs:
        check_access_budget(budget)
    if "human_after_budget" in env_kwargs:
        check_human_after_budget(env_kwargs["human_after_budget"], budget)


def check_condition_kwargs(condition: Mapping[str, Any], extra: tuple[str, ...] = ()) -> None:
    """Check a condition given as env kwargs: only :data:`CONDITION_KWARGS` (and ``extra``), and
    their values by :func:`check_human_side`.

    :param condition: the condition's env kwargs.
    :param extra: other keys it may hold (a spec's ``name``).
    :raises ValueError: naming the first unknown key (and the closest one) or bad value.
    """
    for key in condition:
        if key not in (*CONDITION_KWARGS, *extra):
            raise ValueError(unknown("key", key, [*CONDITION_KWARGS, *extra]))
    check_human_side(condition)


#: The paper's experimental conditions (section 6), by name: the env kwargs of the human side,
#: per domain family. ``partial_access`` is H_B = 0.5 on MA Highway and 0.1 on MA MuJoCo (6.4);
#: ``partial_access_bc`` is the same budget with a behaviour-cloned human after it instead of
#: random actions (beyond the paper; ``human_after_budget``).
CONDITIONS: dict[str, dict[str, dict[str, Any]]] = {
    "specified": {"mujoco": {"access_budget": 1.0}, "highway": {"access_budget": 1.0}},
    "flexible": {
        "mujoco": {"human_policies": FLEXIBLE, "access_budget": 1.0},
        "highway": {"human_policies": FLEXIBLE, "access_budget": 1.0},
    },
    "no_access": {"mujoco": {"access_budget": 0.0}, "highway": {"access_budget": 0.0}},
    "partial_access": {"mujoco": {"access_budget": 0.1}, "highway": {"access_budget": 0.5}},
    "partial_access_bc": {
        "mujoco": {"access_budget": 0.1, "human_after_budget": "bc"},
        "highway": {"access_budget": 0.5, "human_after_budget": "bc"},
    },
}
