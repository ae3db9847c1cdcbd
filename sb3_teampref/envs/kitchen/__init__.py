"""The team cooperation study's kitchen game (``TeamKitchen-v0``), its helper agents and plans.

The paper's human-subject study (section "Team Cooperation Human Subject Study", appendix "User
Study Details"): a person and a helper agent cook and deliver an onion soup in a modified
Overcooked kitchen, in the adaptive case (the helper's dynamic strategy) or the rigid case
(Specified Orchestration: the helper's fixed plan and the person's matching plan). It is not
one of the eight PbRL domains of :data:`~sb3_teampref.envs.registry.DOMAINS`.
"""

from sb3_teampref.envs.kitchen.env import Chef, OvenState, TeamKitchenEnv
from sb3_teampref.envs.kitchen.events import KitchenEvent, adaptation_success, task_success
from sb3_teampref.envs.kitchen.helpers import HELPERS, AdaptiveHelper, Helper, IdleHelper, RigidHelper, make_helper
from sb3_teampref.envs.kitchen.layout import LAYOUTS, KitchenLayout, get_layout
from sb3_teampref.envs.kitchen.persons import PlanPerson, ReactivePerson, ScriptedPerson
from sb3_teampref.envs.kitchen.plans import PERSON_PLANS, RIGID_HELPER_PLAN, Task, action_toward, plan_progress, suggested_action
from sb3_teampref.envs.kitchen.rules import ACTIONS, COOK_TIME, DELIVERY_REWARD, ONIONS_PER_SOUP

__all__ = [
    "ACTIONS",
    "COOK_TIME",
    "DELIVERY_REWARD",
    "HELPERS",
    "LAYOUTS",
    "ONIONS_PER_SOUP",
    "PERSON_PLANS",
    "RIGID_HELPER_PLAN",
    "AdaptiveHelper",
    "Chef",
    "Helper",
    "IdleHelper",
    "KitchenEvent",
    "KitchenLayout",
    "OvenState",
    "PlanPerson",
    "ReactivePerson",
    "RigidHelper",
    "ScriptedPerson",
    "Task",
    "TeamKitchenEnv",
    "action_toward",
    "adaptation_success",
    "get_layout",
    "make_helper",
    "plan_progress",
    "suggested_action",
    "task_success",
]
