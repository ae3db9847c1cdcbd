"""Scripted human drivers for the MA Highway domains.

The human car keeps its lane and drives at its target speed, braking for the car ahead:
highway-env's own IDM (longitudinal) and lane-keeping controller (lateral), computed from the
human car's part of the shared observation, so the driver is a plain ``obs -> action``
policy like every other human. Three drivers that differ in target speed and following gap
form the MA Highway Human Flexibility set.

:class:`ScriptedTeamDriver` is no human: a hand-written controller of *both* cars that reads
the simulator's state. It shows that a task can be solved by a controller of both cars
(``benchmarks/highway_rules.py``) and gives the centralised SAC expert demonstrations
(``train_oracle --demonstrations``).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from highway_env.envs.common.action import ContinuousAction
from highway_env.vehicle.behavior import IDMVehicle
from highway_env.vehicle.controller import ControlledVehicle
from highway_env.vehicle.kinematics import Vehicle

from sb3_teampref.common.highway_layout import (
    FEATURE_RANGES,
    FEATURES,
    HUMAN_VIEW,
    LANE_WIDTH,
    LANES,
    STEERING_RANGE,
    VEHICLES_OBSERVED,
)

__all__ = ["DRIVERS", "IDMDriver", "ScriptedTeamDriver"]

_COL = {name: i for i, name in enumerate(FEATURES)}


def _denormalise(value: np.ndarray, feature: str) -> np.ndarray:
    low, high = FEATURE_RANGES[feature]
    return low + (np.asarray(value) + 1.0) * 0.5 * (high - low)


@dataclass(frozen=True)
class IDMDriver:
    """A lane-keeping IDM driver on the human car.

    :param target_speed: desired speed [m/s].
    :param time_headway: desired time gap to the car ahead [s] (IDM's ``T``).
    :param min_gap: jam distance to the car ahead, bumper to bumper [m] (IDM's ``s0``).
    :param name: a label for reprs and logs.

    The other IDM constants (comfort acceleration 3 m/s², comfort braking 5 m/s², exponent
    4) and the lateral gains are highway-env's ``IDMVehicle`` / ``ControlledVehicle`` values.
    """

    target_speed: float
    time_headway: float
    min_gap: float = 5.0
    name: str = "driver"

    def acceleration(self, speed: float, gap: float | None, approach_speed: float) -> float:
        """IDM acceleration [m/s²] for a bumper-to-bumper ``gap`` to the car ahead (``None``:
        free road) closing at ``approach_speed``."""
        a_max, b = IDMVehicle.COMFORT_ACC_MAX, -IDMVehicle.COMFORT_ACC_MIN
        accel = a_max * (1.0 - (max(speed, 0.0) / self.target_speed) ** IDMVehicle.DELTA)
        if gap is not None:
            desired = self.min_gap + speed * self.time_headway + speed * approach_speed / (2.0 * np.sqrt(a_max * b))
            accel -= a_max * (max(desired, 0.0) / max(gap, 1e-2)) ** 2
        return accel

    @staticmethod
    def steering(y: float, heading: float, speed: float, lane_y: float | None = None) -> float:
        """highway-env's lane-keeping steering angle [rad] toward ``lane_y`` (default: the
        centre of the nearest lane)."""
        if lane_y is None:
            lane_y = float(np.clip(np.round(y / LANE_WIDTH), 0, LANES - 1)) * LANE_WIDTH
        speed = max(speed, 1.0)
        lateral_speed = -ControlledVehicle.KP_LATERAL * (y - lane_y)
        heading_ref = np.clip(np.arcsin(np.clip(lateral_speed / speed, -1, 1)), -np.pi / 4, np.pi / 4)
        heading_rate = ControlledVehicle.KP_HEADING * (heading_ref - heading)
        slip = np.arcsin(np.clip(Vehicle.LENGTH / 2 / speed * heading_rate, -1, 1))
        return float(np.arctan(2 * np.tan(slip)))

    def __call__(self, obs: np.ndarray) -> np.ndarray:
        view = np.asarray(obs, dtype=np.float64)[HUMAN_VIEW].reshape(VEHICLES_OBSERVED, len(FEATURES))
        ego = view[0]
        y = float(_denormalise(ego[_COL["y"]], "y"))
        vx, vy = (float(_denormalise(ego[_COL[k]], k)) for k in ("vx", "vy"))
        speed = float(np.hypot(vx, vy))
        heading = float(np.arctan2(ego[_COL["sin_h"]], ego[_COL["cos_h"]]))
        gap, approach = None, 0.0
        for row in view[1:]:
            if row[_COL["presence"]] <= 0:
                continue
            dx = float(_denormalise(row[_COL["x"]], "x"))
            dy = float(_denormalise(row[_COL["y"]], "y"))
            if dx > 0 and abs(dy) < LANE_WIDTH / 2 and (gap is None or dx - Vehicle.LENGTH < gap):
                gap, approach = dx - Vehicle.LENGTH, -float(_denormalise(row[_COL["vx"]], "vx"))
        accel = self.acceleration(speed, gap, approach)
        (a_low, a_high), (s_low, s_high) = ContinuousAction.ACCELERATION_RANGE, STEERING_RANGE
        action = [
            2.0 * (accel - a_low) / (a_high - a_low) - 1.0,
            2.0 * (self.steering(y, heading, speed) - s_low) / (s_high - s_low) - 1.0,
        ]
        return np.clip(np.asarray(action, dtype=np.float32), -1.0, 1.0)

    def __repr__(self) -> str:
        return f"IDMDriver({self.name!r}, target_speed={self.target_speed}, time_headway={self.time_headway})"


#: The shipped scripted drivers: the default first, then the other two of the flexibility set.
DRIVERS: dict[str, IDMDriver] = {
    "driver_steady": IDMDriver(target_speed=22.0, time_headway=1.5, name="driver_steady"),
    "driver_cautious": IDMDriver(target_speed=18.0, time_headway=2.5, min_gap=8.0, name="driver_cautious"),
    "driver_hasty": IDMDriver(target_speed=26.0, time_headway=0.8, min_gap=3.0, name="driver_hasty"),
}


class ScriptedTeamDriver:
    """A scripted centralised controller of both MA Highway cars, from the simulator's state.

    In three phases: the AI car moves to the scenario's preferred lane (braking while it is
    level with the human car), passes at up to 35 m/s, and merges back ahead of the human car
    once it leads by 12 m. The human car follows IDM at 15 m/s in its lane until the AI car has
    passed, then at 20 m/s. Both cars follow IDM behind the nearest car in their lane. It reads
    positions and speeds from the env, not the observation, and never checks a lane's gaps
    before it changes lanes, so it crashes into traffic now and then.

    Call :meth:`reset` at each episode's start; each call returns the joint action
    ``[human accel, human steer, AI accel, AI steer]`` in ``[-1, 1]``.

    :param steering_limit: the env's steering bound [rad] (its action's ``steering_range``).
    """

    def __init__(self, steering_limit: float = STEERING_RANGE[1]):
        if not (isinstance(steering_limit, (int, float)) and 0 < steering_limit <= np.pi / 2):
            raise ValueError(f"steering_limit must be an angle in (0, pi/2] radians, got {steering_limit!r}")
        self.steering_limit = float(steering_limit)
        self.phase = 0

    @classmethod
    def for_env(cls, env) -> ScriptedTeamDriver:
        """The driver for ``env`` (a ``TeamHighwayEnv``, unwrapped), with its steering bound."""
        if not hasattr(env, "ai_vehicle") or not hasattr(env, "scenario"):
            raise ValueError(f"ScriptedTeamDriver drives the two cars of an MA Highway base env, got {type(env).__name__}")
        action = env.config.get("action", {}).get("action_config", {})
        return cls(float(action.get("steering_range", STEERING_RANGE)[1]))

    def reset(self) -> None:
        """Start a new episode (phase 0: to the preferred lane)."""
        self.phase = 0

    def _action(self, accel: float, steer: float) -> np.ndarray:
        a_low, a_high = ContinuousAction.ACCELERATION_RANGE
        return np.clip([2 * (accel - a_low) / (a_high - a_low) - 1, steer / self.steering_limit], -1, 1)

    @staticmethod
    def _idm(driver: IDMDriver, vehicle, road_vehicles) -> float:
        ahead = [
            (v.position[0] - vehicle.position[0], v)
            for v in road_vehicles
            if v is not vehicle and abs(v.position[1] - vehicle.position[1]) < 2.5 and v.position[0] > vehicle.position[0]
        ]
        if not ahead:
            return driver.acceleration(vehicle.speed, None, 0.0)
        gap, other = min(ahead, key=lambda item: item[0])
        return driver.acceleration(vehicle.speed, gap - 5.0, vehicle.speed - other.speed)

    def __call__(self, env) -> np.ndarray:
        """The joint action for the current state of ``env`` (a ``TeamHighwayEnv``, unwrapped)."""
        ai, human, scenario = env.ai_vehicle, env.human_vehicle, env.scenario
        vehicles = env.road.vehicles
        dx = ai.position[0] - human.position[0]
        preferred_y, start_y = scenario.preferred_lane * LANE_WIDTH, scenario.start_lane * LANE_WIDTH
        if self.phase == 0 and abs(ai.position[1] - preferred_y) < 0.5:
            self.phase = 1
        if self.phase == 1 and dx > 12:
            self.phase = 2
        human_driver = IDMDriver(target_speed=15.0 if self.phase < 2 else 20.0, time_headway=1.5)
        human_accel = self._idm(human_driver, human, vehicles)
        human_steer = IDMDriver.steering(human.position[1], human.heading, human.speed, start_y)
        ai_driver = IDMDriver(target_speed={0: 22.0, 1: 35.0, 2: 30.0}[self.phase], time_headway=1.0, min_gap=4.0)
        ai_accel = -3.0 if self.phase == 0 and dx > -12 else self._idm(ai_driver, ai, vehicles)
        target_y = start_y if self.phase == 2 else preferred_y
        ai_steer = IDMDriver.steering(ai.position[1], ai.heading, ai.speed, target_y)
        return np.concatenate([self._action(human_accel, human_steer), self._action(ai_accel, ai_steer)]).astype(np.float32)
