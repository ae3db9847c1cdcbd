"""sb3_teampref: preference-based RL for two-agent human-AI teams, on Stable-Baselines3.

Importing the package registers the team environments with Gymnasium.
"""

from pathlib import Path

from sb3_teampref.algorithms import PBRL_DEFAULTS, FastSAC, RewardModelCallback, TeamPbrlSAC
from sb3_teampref.data import PreferenceDataset, SegmentPairs, TeamReplayBuffer
from sb3_teampref.envs import DOMAINS, FLEXIBLE, ActionSplit, TeamDomain, TeamEnv, make_team_env, register_domain, team_env_ids
from sb3_teampref.feedback import OracleTeacher, QuerySampler, Teacher
from sb3_teampref.humans.human_model import HumanModel
from sb3_teampref.rewards import RewardEnsemble

__version__ = (Path(__file__).parent / "version.txt").read_text().strip()

__all__ = [
    "DOMAINS",
    "FLEXIBLE",
    "PBRL_DEFAULTS",
    "ActionSplit",
    "FastSAC",
    "HumanModel",
    "OracleTeacher",
    "PreferenceDataset",
    "QuerySampler",
    "RewardEnsemble",
    "RewardModelCallback",
    "SegmentPairs",
    "Teacher",
    "TeamDomain",
    "TeamEnv",
    "TeamPbrlSAC",
    "TeamReplayBuffer",
    "__version__",
    "make_team_env",
    "register_domain",
    "team_env_ids",
]
