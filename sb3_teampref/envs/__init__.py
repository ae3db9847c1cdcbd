from sb3_teampref.envs.registry import (
    DOMAINS,
    FLEXIBLE,
    TeamDomain,
    domain_human_policies,
    make_env,
    make_team_env,
    register_domain,
    resolve_env_id,
    team_env_ids,
)
from sb3_teampref.envs.team_env import HUMAN_AFTER_BUDGET, ActionSplit, TeamEnv

__all__ = [
    "DOMAINS",
    "FLEXIBLE",
    "HUMAN_AFTER_BUDGET",
    "ActionSplit",
    "TeamDomain",
    "TeamEnv",
    "domain_human_policies",
    "make_env",
    "make_team_env",
    "register_domain",
    "resolve_env_id",
    "team_env_ids",
]
