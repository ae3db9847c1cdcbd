"""MA Highway's road and observation layout, shared by the env and the scripted drivers.

:class:`~sb3_teampref.envs.highway.TeamHighwayEnv` builds its observation in this layout and
the scripted human drivers (:mod:`sb3_teampref.humans.drivers`) read the human car's view back
from it; defined here, below both folders, so that the drivers need nothing from ``envs``.
:mod:`sb3_teampref.envs.highway` exports the same names.
"""

from __future__ import annotations

import numpy as np
from highway_env.road.lane import AbstractLane
from highway_env.vehicle.kinematics import Vehicle

__all__ = [
    "AI_VIEW",
    "FEATURES",
    "FEATURE_RANGES",
    "HUMAN_VIEW",
    "LANES",
    "LANE_WIDTH",
    "OBS_SIZE",
    "PARTNER",
    "STEERING_RANGE",
    "VEHICLES_OBSERVED",
    "VIEW_SIZE",
]

LANE_WIDTH = AbstractLane.DEFAULT_WIDTH  # 4 m; lane i is centred at y = 4 i
LANES = 3
#: Kinematics features per observed vehicle (highway-env names).
FEATURES = ("presence", "x", "y", "vx", "vy", "cos_h", "sin_h")
#: Vehicles in each car's view: the car itself and its 4 nearest neighbours.
VEHICLES_OBSERVED = 5
#: highway-env's default Kinematics normalisation on a straight 3-lane road, to [-1, 1].
FEATURE_RANGES = {
    "x": (-5.0 * Vehicle.MAX_SPEED, 5.0 * Vehicle.MAX_SPEED),
    "y": (-LANE_WIDTH * LANES, LANE_WIDTH * LANES),
    "vx": (-2.0 * Vehicle.MAX_SPEED, 2.0 * Vehicle.MAX_SPEED),
    "vy": (-2.0 * Vehicle.MAX_SPEED, 2.0 * Vehicle.MAX_SPEED),
}
VIEW_SIZE = VEHICLES_OBSERVED * len(FEATURES)
#: Observation layout: the AI car's Kinematics view, the human car's, then the human car
#: relative to the AI car (x, y, vx, vy, normalised like the views).
AI_VIEW, HUMAN_VIEW, PARTNER = slice(0, VIEW_SIZE), slice(VIEW_SIZE, 2 * VIEW_SIZE), slice(2 * VIEW_SIZE, 2 * VIEW_SIZE + 4)
OBS_SIZE = 2 * VIEW_SIZE + 4
#: Steering range of both cars [rad]: ±10°, where highway-env's ``ContinuousAction`` default is
#: ±45°. At 22 m/s a 45° wheel angle turns the car by about 45° in one 0.2 s step, so any
#: exploration noise on the steering sends the cars off the road within a step or two; ±10°
#: still lets a car change lanes in about a second (see TeamHighwayEnv's docstring).
STEERING_RANGE = (-np.pi / 18, np.pi / 18)
