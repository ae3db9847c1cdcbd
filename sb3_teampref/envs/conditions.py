"""The paper's experimental conditions, by name: the human side's env kwargs per domain family.

The experiment grids (:mod:`sb3_teampref.experiments.spec`, which exports the same
:data:`CONDITIONS`) and the zoo runs' plots (:mod:`sb3_teampref.zoo.plots`) name a team's
setting by them; the guide's page on the paper's conditions describes each.
"""

from __future__ import annotations

from typing import Any

from sb3_teampref.envs.registry import FLEXIBLE

__all__ = ["CONDITIONS"]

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
