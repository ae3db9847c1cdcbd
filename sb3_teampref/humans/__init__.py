"""Human policies of the team: the shipped oracles, SB3 model files and callables."""

from sb3_teampref.humans import policies
from sb3_teampref.humans.policies import *  # noqa: F403

__all__ = policies.__all__
