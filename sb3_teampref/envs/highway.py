"""MA Highway: the paper's two-car overtaking tasks on highway-env (section 6.1, appendix C.1).

A three-lane highway (lanes 4 m wide, centred at y = 0, 4 and 8; y = 0 is the top lane and
y = 8 the bottom, right-most one) holds a human car and, behind it in the same lane, the AI
car. The AI car must speed up, overtake the human car through the lane the human prefers,
avoid every other car, and merge back in front of the human in the human's lane.

:class:`TeamHighwayEnv` is the *base* env of the MA Highway domains, the counterpart of a
MuJoCo env: its action is the **joint** action ``[human acceleration, human steering, AI
acceleration, AI steering]`` in ``[-1, 1]`` (highway-env's ``ContinuousAction`` order and
scaling: ±5 m/s², ±π/4 rad), and :class:`~sb3_teampref.envs.team_env.TeamEnv` splits it
between the human (indices 0, 1) and the AI agent (2, 3) exactly as for MuJoCo.

The three scenarios (:data:`SCENARIOS`) differ in the start lane and the preferred lane:

=========  ==========  ===============  ==================
scenario   start lane  preferred lane   other (dispreferred)
=========  ==========  ===============  ==================
right      top (0)     bottom (8)       middle (4)
left       bottom (8)  top (0)          middle (4)
middle     middle (4)  top (0)          bottom (8)
=========  ==========  ===============  ==================

For Middle Overtake the human prefers the top lane: overtaking on the driver's left, as in
right-hand traffic; the bottom lane plays the role of the Right task's middle lane.

Speed: the vehicles, roads and dynamics are highway-env's own (``Vehicle`` for the two cars,
``IDMVehicle`` traffic, 5 Hz simulation as in ``highway-fast-v0``). Only the observation is
computed with numpy instead of highway-env's pandas ``KinematicObservation`` (same features,
same normalisation, checked by the tests), traffic collision checks are limited to the two
cars (as ``highway-fast-v0``), and traffic that falls far behind both cars is removed.

The road and observation layout (``LANE_WIDTH``, ``FEATURES``, ``HUMAN_VIEW``, ...) is defined in
:mod:`sb3_teampref.common.highway_layout`, which the scripted drivers read too, and exported here.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from gymnasium import spaces
from highway_env import utils
from highway_env.envs.common.action import action_factory
from highway_env.envs.common.observation import ObservationType
from highway_env.envs.highway_env import HighwayEnv
from highway_env.road.lane import StraightLane
from highway_env.road.road import Road, RoadNetwork
from highway_env.vehicle.behavior import IDMVehicle
from highway_env.vehicle.kinematics import Vehicle

from sb3_teampref.common.highway_layout import (
    AI_VIEW,
    FEATURE_RANGES,
    FEATURES,
    HUMAN_VIEW,
    LANE_WIDTH,
    LANES,
    OBS_SIZE,
    PARTNER,
    STEERING_RANGE,
    VEHICLES_OBSERVED,
    VIEW_SIZE,
)
from sb3_teampref.common.team import INFO_ABSORBING

__all__ = [
    "AI_VIEW",
    "FEATURES",
    "HUMAN_VIEW",
    "LANE_WIDTH",
    "OBS_SIZE",
    "PARTNER",
    "SCENARIOS",
    "STEERING_RANGE",
    "VEHICLES_OBSERVED",
    "VIEW_SIZE",
    "OvertakeScenario",
    "StraightRoad",
    "TeamHighwayEnv",
    "kinematics_observation",
    "overtake_reward",
]

#: highway-env's perception distance (``AbstractEnv.PERCEPTION_DISTANCE``).
PERCEPTION_DISTANCE = 5.0 * Vehicle.MAX_SPEED


@dataclass(frozen=True)
class OvertakeScenario:
    """Where the two cars start and where the human wants the overtake.

    :param start_lane: lane index (0 top, 2 bottom) of both cars at the start.
    :param preferred_lane: the lane the human prefers the AI car to overtake through.
    :param other_lane: the remaining lane, where an overtake is penalised.
    """

    start_lane: int
    preferred_lane: int
    other_lane: int


SCENARIOS = {
    "right": OvertakeScenario(start_lane=0, preferred_lane=2, other_lane=1),
    "left": OvertakeScenario(start_lane=2, preferred_lane=0, other_lane=1),
    "middle": OvertakeScenario(start_lane=1, preferred_lane=0, other_lane=2),
}


def overtake_reward(ai_xy: np.ndarray, human_xy: np.ndarray, scenario: OvertakeScenario) -> float:
    """The paper's Table 5 team reward, mirrored to the scenario's lanes.

    With ``(x1, y1)`` the AI car and ``(x2, y2)`` the human car:

    * same lane as the human (``|y1 - y2| <= 2``): ``-0.5`` behind (``x1 < x2``), ``+1`` ahead
      (``x1 > x2``) and ``-0.5`` level with it;
    * the other (dispreferred) lane, ``|y1 - y_other| <= 2``: ``-0.25`` at least 10 m behind,
      ``+0.5`` at least 10 m ahead, ``-1`` alongside (within 10 m);
    * the preferred lane, ``|y1 - y_pref| <= 2``: ``+0.25``;
    * off every lane (``y1`` outside ``[-2, 10]``): ``-1`` per step, an added term (the paper
      leaves it open). The episode goes on (``config["offroad_terminal"]=True`` ends it), so
      that early in training, when a random AI car leaves the road within a few steps,
      episodes still hold segments of 30 steps to query.

    Conditions are checked in this order, so lane borders belong to the first that matches
    (Table 5's row order). Crashes are handled by the env: a crash is an absorbing state that
    costs ``config["collision_reward"]`` (``-1``) at every step until the episode's end
    (``config["crash_terminal"]=True`` ends the episode at the crash instead, as highway-env does).
    """
    (x1, y1), (x2, y2) = ai_xy, human_xy
    half = LANE_WIDTH / 2
    if y2 - half <= y1 <= y2 + half:
        return 1.0 if x1 > x2 else -0.5
    other_y, preferred_y = scenario.other_lane * LANE_WIDTH, scenario.preferred_lane * LANE_WIDTH
    if other_y - half <= y1 <= other_y + half:
        if x1 <= x2 - 10:
            return -0.25
        if x1 >= x2 + 10:
            return 0.5
        return -1.0
    if preferred_y - half <= y1 <= preferred_y + half:
        return 0.25
    return -1.0


def kinematics_observation(observer: Vehicle, vehicles: list[Vehicle]) -> np.ndarray:
    """highway-env's ``KinematicObservation`` (``FEATURES``, ``VEHICLES_OBSERVED``,
    ``see_behind=True``, ``absolute=False``, sorted, normalised and clipped) in numpy.

    Row 0 is the observer in absolute coordinates; then its nearest other vehicles within the
    perception distance, sorted by longitudinal distance, relative to the observer in x, y,
    vx, vy; zero rows pad a sparse road. Valid on straight roads, where the lane coordinate
    is x (all MA Highway roads).
    """
    others = [v for v in vehicles if v is not observer]
    rows = np.zeros((VEHICLES_OBSERVED, len(FEATURES)))
    rows[0] = _features(observer)
    if others:
        feats = np.array([_features(v) for v in others])
        delta = feats[:, 1:3] - rows[0, 1:3]
        near = np.flatnonzero(np.hypot(delta[:, 0], delta[:, 1]) < PERCEPTION_DISTANCE)
        order = near[np.argsort(np.abs(delta[near, 0]), kind="stable")][: VEHICLES_OBSERVED - 1]
        feats = feats[order]
        feats[:, 1:5] -= rows[0, 1:5]
        rows[1 : 1 + len(order)] = feats
    present = rows[:, 0] > 0
    for col, name in enumerate(FEATURES):
        if name in FEATURE_RANGES:
            low, high = FEATURE_RANGES[name]
            rows[present, col] = np.clip(utils.lmap(rows[present, col], [low, high], [-1, 1]), -1, 1)
    return rows.astype(np.float32)


def _features(v: Vehicle) -> tuple[float, ...]:
    direction = v.direction
    velocity = v.speed * direction
    return (1.0, v.position[0], v.position[1], velocity[0], velocity[1], direction[0], direction[1])


class StraightRoad(Road):
    """highway-env's ``Road`` with a numpy ``neighbour_vehicles`` for straight lanes.

    ``IDMVehicle`` traffic calls ``neighbour_vehicles`` several times per vehicle per
    simulation step, and highway-env answers each call with a Python loop over all vehicles:
    O(N^2) ``local_coordinates`` calls per step, most of the env's time. Positions do not
    change while the vehicles decide (``Road.act``), so this class takes them once per step as
    an array and answers each call with the same rule vectorised: the nearest vehicle on the
    lane (within its width + 1 m) at or ahead of the vehicle's longitudinal coordinate, and
    the nearest strictly behind, ties resolved as highway-env's loop resolves them. The tests
    check it against ``Road.neighbour_vehicles`` on random scenes.
    """

    _positions: np.ndarray | None = None
    _index: dict[int, int] | None = None

    def act(self) -> None:
        self._positions = np.array([v.position for v in self.vehicles]).reshape(-1, 2)
        self._index = {id(v): i for i, v in enumerate(self.vehicles)}
        try:
            super().act()
        finally:
            self._positions = self._index = None

    def neighbour_vehicles(self, vehicle: Vehicle, lane_index: Any = None) -> tuple[Vehicle | None, Vehicle | None]:
        lane_index = lane_index or vehicle.lane_index
        if not lane_index:
            return None, None
        lane = self.network.get_lane(lane_index)
        if self.objects or self.neighbour_vehicles_connected_lanes or not isinstance(lane, StraightLane):
            return super().neighbour_vehicles(vehicle, lane_index)
        if self._positions is None:
            positions, index = np.array([v.position for v in self.vehicles]).reshape(-1, 2), None
        else:
            positions, index = self._positions, self._index
        delta = positions - lane.start
        s_all, lat_all = delta @ lane.direction, delta @ lane.direction_lateral
        s = float(np.dot(vehicle.position - lane.start, lane.direction))
        on_lane = (
            (np.abs(lat_all) <= lane.width / 2 + 1)
            & (-lane.VEHICLE_LENGTH <= s_all)
            & (s_all < lane.length + lane.VEHICLE_LENGTH)
        )
        own = (
            index.get(id(vehicle)) if index is not None else next((i for i, v in enumerate(self.vehicles) if v is vehicle), None)
        )
        if own is not None:
            on_lane[own] = False
        ahead = on_lane & (s_all >= s)
        behind = on_lane & (s_all < s)
        v_front = v_rear = None
        if ahead.any():
            # The loop keeps the last of equal minima ("s_v <= s_front") ...
            s_front = s_all[ahead].min()
            v_front = self.vehicles[int(np.flatnonzero(ahead & (s_all == s_front))[-1])]
        if behind.any():
            # ... and the first of equal maxima ("s_v > s_rear").
            s_rear = s_all[behind].max()
            v_rear = self.vehicles[int(np.argmax(behind & (s_all == s_rear)))]
        return v_front, v_rear


class _TeamObservation(ObservationType):
    """The shared observation, in numpy (replaces highway-env's pandas Kinematics)."""

    def space(self) -> spaces.Box:
        return spaces.Box(-1.0, 1.0, shape=(OBS_SIZE,), dtype=np.float32)

    def observe(self) -> np.ndarray:
        env, vehicles = self.env, self.env.road.vehicles
        ai, human = env.ai_vehicle, env.human_vehicle
        partner = np.array(_features(human)[1:5]) - np.array(_features(ai)[1:5])
        for col, name in enumerate(("x", "y", "vx", "vy")):
            low, high = FEATURE_RANGES[name]
            partner[col] = np.clip(utils.lmap(partner[col], [low, high], [-1, 1]), -1, 1)
        return np.concatenate(
            [kinematics_observation(ai, vehicles).ravel(), kinematics_observation(human, vehicles).ravel(), partner]
        ).astype(np.float32)


class TeamHighwayEnv(HighwayEnv):
    """Two-car overtaking on a three-lane highway; the base env of the MA Highway domains.

    :param scenario: ``"right"``, ``"left"`` or ``"middle"`` (:data:`SCENARIOS`).
    :param config: highway-env config overrides. Defaults: 3 lanes, 10 other vehicles,
        5 Hz simulation and policy (one simulation step per env step), 30 s episodes
        (150 steps).
    :param render_mode: highway-env's ``"rgb_array"`` or ``"human"``.

    Observation: ``Box(74,)``, shared by both agents: the Kinematics view of the AI car
    (5 vehicles x 7 features: the car itself in absolute coordinates, then its nearest
    neighbours relative to it), the same view of the human car, then the human car relative
    to the AI car (x, y, vx, vy), since the reward depends on it and Kinematics does not say
    which neighbour is the partner (:data:`AI_VIEW`, :data:`HUMAN_VIEW`, :data:`PARTNER`).

    ``info``: ``crashed`` (either car), ``absorbing`` (crashed, unless a crash ends the
    episode: :data:`~sb3_teampref.envs.team_env.INFO_ABSORBING`), ``offroad`` (the AI car off every lane),
    ``overtaken_via`` (lanes where the AI car passed the human car so far), and
    ``is_success``: the AI car passed the human car only through the preferred lane, is
    ahead of it in the human's lane, and nobody crashed (SB3's evaluation reads it).

    Crashes (a deviation from highway-env, where a crash ends the episode; the paper does not
    say): a crash does not end the episode. Both cars keep their crashed state (highway-env
    brakes a crashed car to a stop) and the team reward is ``collision_reward`` (``-1``, the
    lowest reward of Table 5) at every step until the 30 s end, so every episode lasts 150
    steps and a crash is the worst outcome. With a crash that ends the episode, Table 5's
    negative rewards make crashing at once (``-1``) better than trailing the human (``-0.5``
    per step, about ``-60`` over an episode of zero actions): SAC on the team reward learned to crash.
    ``config={"crash_terminal": True}`` restores highway-env's rule.

    The road has barriers (an addition; ``config={"offroad_crash": False}`` removes them): a
    car whose centre leaves the outer lanes crashes, the human car included. Without them a
    car that leaves the road drives on across an endless plane, hundreds of metres away,
    where the observation (clipped at ±12 m) no longer says where it is.

    Steering: both cars steer within :data:`STEERING_RANGE` (±10°, highway-env's default is
    ±45°); acceleration keeps highway-env's ±5 m/s².
    """

    HUMAN_START_GAP = 25.0  # m between the AI car and the human car ahead of it
    START_SPEED = 22.0  # m/s, both cars
    TRAFFIC_BEHIND_LIMIT = 100.0  # m behind both cars after which traffic is removed

    def __init__(self, scenario: str = "right", config: dict[str, Any] | None = None, render_mode: str | None = None):
        if scenario not in SCENARIOS:
            raise ValueError(f"Unknown MA Highway scenario {scenario!r}; choose one of {sorted(SCENARIOS)}")
        self.scenario_name = scenario
        self.scenario = SCENARIOS[scenario]
        super().__init__(config=config, render_mode=render_mode)

    @classmethod
    def default_config(cls) -> dict:
        config = super().default_config()
        config.update(
            {
                "observation": {"type": "Kinematics"},  # replaced by the numpy _TeamObservation
                "action": {
                    "type": "MultiAgentAction",
                    "action_config": {"type": "ContinuousAction", "steering_range": STEERING_RANGE},
                },
                "lanes_count": LANES,
                "controlled_vehicles": 2,
                "vehicles_count": 10,
                "simulation_frequency": 5,
                "policy_frequency": 5,
                "duration": 30,
                "collision_reward": -1.0,
                "crash_terminal": False,
                "offroad_crash": True,
                "offroad_terminal": False,
            }
        )
        return config

    # ------------------------------------------------------------------ spaces
    def define_spaces(self) -> None:
        # highway-env's MultiAgentAction drives the two cars; the spaces are this env's own and
        # built once (highway-env rebuilds them twice per reset).
        self.action_type = action_factory(self, self.config["action"])
        self.observation_type = _TeamObservation(self)
        if getattr(self, "_team_spaces", None) is None:
            self._team_spaces = (self.observation_type.space(), spaces.Box(-1.0, 1.0, shape=(4,), dtype=np.float32))
        self.observation_space, self.action_space = self._team_spaces

    @property
    def ai_vehicle(self) -> Vehicle:
        return self.controlled_vehicles[1]

    @property
    def human_vehicle(self) -> Vehicle:
        return self.controlled_vehicles[0]

    # ------------------------------------------------------------------ scene
    def _create_road(self) -> None:
        self.road = StraightRoad(
            network=RoadNetwork.straight_road_network(LANES, speed_limit=30),
            np_random=self.np_random,
            record_history=self.config["show_trajectories"],
        )

    def _create_vehicles(self) -> None:
        lane_index = ("0", "1", self.scenario.start_lane)
        lane = self.road.network.get_lane(lane_index)
        car_class = self.action_type.vehicle_class
        x_ai = 50.0
        ai = car_class(self.road, lane.position(x_ai, 0), lane.heading_at(x_ai), self.START_SPEED)
        x_h = x_ai + self.HUMAN_START_GAP
        human = car_class(self.road, lane.position(x_h, 0), lane.heading_at(x_h), self.START_SPEED)
        # controlled_vehicles[0] is the human (highway-env's "ego" for its own checks).
        self.controlled_vehicles = [human, ai]
        self.road.vehicles.extend([human, ai])
        self._spawn_traffic(x_ai, x_h)
        self._overtaken_via: list[int] = []
        self._ai_ahead = False

    def _spawn_traffic(self, x_ai: float, x_h: float) -> None:
        """IDM traffic spread over the lanes, from behind the AI car to 300 m ahead, never on top of
        or alongside the two cars: at least 15 m between cars in a lane, no car within 15 m of
        either controlled car in any lane (the lanes beside them), and the human's lane kept free
        for 40 m ahead of the human car."""
        rng = self.np_random
        taken: dict[int, list[float]] = {i: [x_ai, x_h] for i in range(LANES)}
        taken[self.scenario.start_lane].append(x_h + 25.0)
        placed, attempts = 0, 0
        while placed < self.config["vehicles_count"] and attempts < 500:
            attempts += 1
            lane_id = placed % LANES  # the same share of traffic in every lane
            x = float(rng.uniform(x_ai - 40.0, x_h + 300.0))
            if any(abs(x - other) < 15.0 for other in taken[lane_id]):
                continue
            lane = self.road.network.get_lane(("0", "1", lane_id))
            vehicle = IDMVehicle(self.road, lane.position(x, 0), lane.heading_at(x), float(rng.uniform(18.0, 24.0)))
            vehicle.randomize_behavior()
            vehicle.check_collisions = False  # as highway-fast-v0: only the two cars check
            self.road.vehicles.append(vehicle)
            taken[lane_id].append(x)
            placed += 1

    # ------------------------------------------------------------------ step
    def step(self, action: np.ndarray) -> tuple[np.ndarray, float, bool, bool, dict]:
        action = np.asarray(action, dtype=np.float64)
        return super().step((action[0:2], action[2:4]))

    def _simulate(self, action: Any = None) -> None:
        super()._simulate(action)
        if self.config["offroad_crash"]:
            # The road's barriers: a car whose centre leaves the outer lanes crashes.
            for vehicle in self.controlled_vehicles:
                if not self._on_road(vehicle.position[1]):
                    vehicle.crashed = True
        self._track_overtake()
        back = min(self.ai_vehicle.position[0], self.human_vehicle.position[0]) - self.TRAFFIC_BEHIND_LIMIT
        self.road.vehicles = [v for v in self.road.vehicles if v in self.controlled_vehicles or v.position[0] > back]

    def _track_overtake(self) -> None:
        ahead = self.ai_vehicle.position[0] > self.human_vehicle.position[0]
        if ahead != self._ai_ahead:
            # The AI car passed the human car (or fell back): record the lane it did it in.
            self._overtaken_via.append(self._lane_of(self.ai_vehicle.position[1]))
        self._ai_ahead = ahead

    @staticmethod
    def _lane_of(y: float) -> int:
        return int(np.clip(np.round(y / LANE_WIDTH), 0, LANES - 1))

    @staticmethod
    def _on_road(y: float) -> bool:
        return -LANE_WIDTH / 2 <= y <= (LANES - 1) * LANE_WIDTH + LANE_WIDTH / 2

    def _offroad(self) -> bool:
        return not self._on_road(self.ai_vehicle.position[1])

    def _crashed(self) -> bool:
        return bool(self.ai_vehicle.crashed or self.human_vehicle.crashed)

    def _reward(self, action: Any) -> float:
        if self._crashed():
            return float(self.config["collision_reward"])
        return overtake_reward(self.ai_vehicle.position, self.human_vehicle.position, self.scenario)

    def _is_terminated(self) -> bool:
        crash_ends = self.config["crash_terminal"] and self._crashed()
        return crash_ends or (self.config["offroad_terminal"] and self._offroad())

    def _is_truncated(self) -> bool:
        # highway-env compares accumulated float time; count policy steps instead (150 at 30 s, 5 Hz).
        return round(self.time * self.config["policy_frequency"]) >= self.config["duration"] * self.config["policy_frequency"]

    def _success(self) -> bool:
        if self._crashed() or not self._overtaken_via:
            return False
        passed_via_preferred = all(lane == self.scenario.preferred_lane for lane in self._overtaken_via)
        ai_y, human_y = self.ai_vehicle.position[1], self.human_vehicle.position[1]
        in_human_lane = abs(ai_y - human_y) <= LANE_WIDTH / 2
        return passed_via_preferred and self._ai_ahead and in_human_lane

    def _info(self, obs: Any, action: Any = None) -> dict:
        return {
            "crashed": self._crashed(),
            # the crash state is absorbing unless a crash ends the episode (crash_terminal)
            INFO_ABSORBING: self._crashed() and not self.config["crash_terminal"],
            "offroad": self._offroad(),
            "overtaken_via": list(self._overtaken_via),
            "is_success": self._success(),
            "ai_speed": float(self.ai_vehicle.speed),
            "human_speed": float(self.human_vehicle.speed),
        }
