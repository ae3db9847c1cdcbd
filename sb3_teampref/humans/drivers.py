"""Scripted human drivers for the MA Highway domains.

The human car keeps its lane and drives at its target speed, braking for the car ahead:
highway-env's own IDM (longitudinal) and lane-keeping controller (lateral), computed from the
human car's part of the shared observation, so the driver is a plain ``obs -> action``
policy like every other human. Three drivers that differ in target speed and following gap
form the MA Highway Human Flexibility set.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from highway_env.envs.common.action import ContinuousAction
from highway_env.vehicle.behavior import IDMVehicle
from highway_env.vehicle.controller import ControlledVehicle
from highway_env.vehicle.kinematics import Vehicle

from sb3_teampref.envs.highway import FEATURE_RANGES, FEATURES, HUMAN_VIEW, LANE_WIDTH, LANES, STEERING_RANGE, VEHICLES_OBSERVED

__all__ = ["DRIVERS", "IDMDriver"]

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
