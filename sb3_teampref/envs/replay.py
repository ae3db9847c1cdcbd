"""Scene replay: what a team env records to draw a stored step again, and the drawing itself.

A person-facing teacher (:class:`~sb3_teampref.feedback.web.WebTeacher`) shows each queried
segment as frames, drawn after the fact from what the replay buffer stored. Only when such a
teacher asks for it (:meth:`TeamEnv.record_render_states
<sb3_teampref.envs.team_env.TeamEnv.record_render_states>`), the env puts a small float64
vector into ``info["render_state"]`` at every step, taken *before* the step, so that it
describes the same state as the step's observation. The replay buffer keeps it beside the
step's raw observation, and a segment's ``SegmentPairs.render_states`` row is the two
concatenated: ``[recorded vector, raw observation]``. A :class:`SceneReplay` turns one such
row back into a frame. What is recorded is the least that makes the frame exact:

* **MuJoCo** (:class:`MujocoReplay`): the picture is a function of ``qpos`` alone (velocities
  move nothing in it). Gymnasium's locomotion envs observe ``qpos[k:]`` first
  (``observation_structure["skipped_qpos"]``: ``k = 1`` for HalfCheetah, Hopper and
  Walker2d, 2 for Ant and Swimmer), so only ``qpos[:k]`` is recorded: 8 bytes a step for
  MAHalfCheetah, and ``qpos = row[:nq]``. An env whose observation does not start with
  ``qpos[k:]`` (checked on the live env) records the whole ``qpos``, with the same layout.
  Frames are drawn off-screen by Gymnasium's ``MujocoRenderer`` through the domain's camera,
  without shadows and floor reflections: on this CPU-only machine's software OpenGL they cost
  about 85 % of the drawing time (75 ms instead of 11 ms for a 320 x 240 frame, measured
  under load); the bodies' poses are the stored ones exactly.
* **MA Highway** (:class:`HighwayReplay`): the observation holds only normalised, clipped
  views of the nearest cars, so every car's pose is recorded: the human and the AI car
  (x, y, heading, steering angle, crashed) and each traffic car (x, y, heading, crashed),
  ``10 + 4 * vehicles_count`` floats (50 for the shipped config), unused traffic rows NaN.
  highway-env's own pygame renderer draws them (the road, the cars, the view centred on the
  human car as in the env), pixel for pixel as the live env draws them once its two cars
  carry the team's colours.

The render env paints the team (:mod:`sb3_teampref.envs.team_colors`): the human's part
orange, the AI agent's purple, so that a person can tell them apart (both cars are yellow in
highway-env; Gymnasium's robots are one tan colour or two). MuJoCo's bodies are derived
from the domain's action split, and a crashed car is red, as highway-env paints it.
"""

from __future__ import annotations

import os
from abc import ABC, abstractmethod
from typing import Any

import gymnasium as gym
import numpy as np

__all__ = [
    "FRAME_SIZE",
    "HighwayReplay",
    "MujocoReplay",
    "SceneReplay",
    "base_env_kwargs",
    "make_render_env",
    "make_scene_replay",
]


class SceneReplay(ABC):
    """Records a base env's scene before each step and draws a recorded row again.

    :param env: the base env (``TeamEnv.env``, unwrapped): the training env's, to record; a
        render env's (``render_mode="rgb_array"``, from :func:`make_render_env`), to draw.
    """

    #: length of the vector :meth:`capture` returns
    size: int
    #: frames per second of a segment played at the env's real speed (one frame per env step)
    fps: float

    def __init__(self, env: gym.Env):
        self.env = env

    @abstractmethod
    def capture(self) -> np.ndarray:
        """The recorded vector of the env's current state, float64 ``(size,)``."""

    @abstractmethod
    def draw(self, row: np.ndarray) -> np.ndarray:
        """Put a stored row (``[recorded vector, raw observation]``) into the render env and
        draw it: an ``(H, W, 3)`` uint8 frame."""

    def check_rows(self, rows: np.ndarray) -> np.ndarray:
        """Stored rows (any leading shape, then ``D``) as float64, checked before any is drawn.

        :raises ValueError: when the rows were not recorded for this scene (another domain or
            configuration) or a step has no recorded state (NaN: stored before recording began).
        """
        rows = np.asarray(rows, dtype=np.float64)
        width = max(self.size, self.required)
        if rows.ndim < 2 or rows.shape[-1] < width:
            raise ValueError(f"{type(self).__name__} needs rows of at least {width} values, got shape {rows.shape}")
        if np.isnan(rows[..., : self.required]).any():
            raise ValueError(
                "a segment step has no recorded render state (it was stored before a web teacher asked the env to record)"
            )
        return rows

    def draw_segment(self, rows: np.ndarray) -> np.ndarray:
        """Frames of a stored segment, ``(L, H, W, 3)`` uint8 from rows ``(L, D)`` (:meth:`check_rows`)."""
        rows = self.check_rows(rows)
        if rows.ndim != 2:
            raise ValueError(f"a segment's rows are (steps, values), got shape {rows.shape}")
        return np.stack([self.draw(row) for row in rows])

    @property
    def required(self) -> int:
        """Leading entries of a row that must not be NaN."""
        return self.size


class MujocoReplay(SceneReplay):
    """A MuJoCo env's scene: ``qpos``, from the recorded ``qpos[:k]`` and the observation."""

    def __init__(self, env: gym.Env):
        from gymnasium.envs.mujoco.mujoco_env import MujocoEnv

        super().__init__(env)
        if not isinstance(env, MujocoEnv):
            raise TypeError(f"MujocoReplay needs a Gymnasium MujocoEnv, got {type(env).__name__}")
        self.nq = int(env.model.nq)
        self.fps = 1.0 / float(env.dt)
        skipped = getattr(env, "observation_structure", {}).get("skipped_qpos")
        self.skipped = self.nq
        if isinstance(skipped, int) and 0 <= skipped < self.nq:
            obs = np.asarray(env._get_obs(), dtype=np.float64).ravel()
            if obs.size >= self.nq - skipped and np.array_equal(obs[: self.nq - skipped], env.data.qpos[skipped:]):
                self.skipped = skipped
        self.size = self.skipped
        self._viewer_ready = False

    def capture(self) -> np.ndarray:
        return np.array(self.env.data.qpos[: self.skipped], dtype=np.float64)

    @property
    def required(self) -> int:
        return self.nq

    def draw(self, row: np.ndarray) -> np.ndarray:
        import mujoco

        env = self.env
        env.data.qpos[:] = row[: self.nq]
        env.data.qvel[:] = 0.0
        mujoco.mj_forward(env.model, env.data)
        if not self._viewer_ready:
            if env.mujoco_renderer.viewer is None:
                env.render()  # makes the off-screen viewer
            viewer = env.mujoco_renderer.viewer
            viewer.scn.flags[mujoco.mjtRndFlag.mjRND_SHADOW] = 0
            viewer.scn.flags[mujoco.mjtRndFlag.mjRND_REFLECTION] = 0
            self._viewer_ready = True
        return np.asarray(env.render(), dtype=np.uint8)


class HighwayReplay(SceneReplay):
    """An MA Highway env's scene: the pose of the two cars and of every traffic car."""

    #: recorded per controlled car: x, y, heading, steering, crashed
    CAR = 5
    #: recorded per traffic car: x, y, heading, crashed
    TRAFFIC = 4

    def __init__(self, env: gym.Env):
        from sb3_teampref.envs.highway import TeamHighwayEnv

        super().__init__(env)
        if not isinstance(env, TeamHighwayEnv):
            raise TypeError(f"HighwayReplay needs a TeamHighwayEnv, got {type(env).__name__}")
        self.n_traffic = int(env.config["vehicles_count"])
        self.size = 2 * self.CAR + self.TRAFFIC * self.n_traffic
        self.fps = float(env.config["policy_frequency"])
        self._pool: list[Any] = []
        self._reset = False

    def capture(self) -> np.ndarray:
        env = self.env
        row = np.full(self.size, np.nan)
        for i, car in enumerate(env.controlled_vehicles):  # the human car, then the AI car
            row[i * self.CAR : (i + 1) * self.CAR] = (*car.position, car.heading, car.action["steering"], car.crashed)
        traffic = [v for v in env.road.vehicles if v not in env.controlled_vehicles]
        if len(traffic) > self.n_traffic:
            raise ValueError(f"{len(traffic)} traffic cars on the road, more than vehicles_count={self.n_traffic}")
        if traffic:
            table = np.array([(*v.position, v.heading, v.crashed) for v in traffic], dtype=np.float64)
            row[2 * self.CAR : 2 * self.CAR + table.size] = table.ravel()
        return row

    @property
    def required(self) -> int:
        return 2 * self.CAR

    def draw(self, row: np.ndarray) -> np.ndarray:
        from highway_env.vehicle.behavior import IDMVehicle

        from sb3_teampref.envs.team_colors import paint_highway_team

        env = self.env
        if not self._reset:
            env.reset(seed=0)  # builds the road and the two cars; their poses come from the row
            self._reset = True
        human, ai = env.controlled_vehicles
        for i, car in enumerate((human, ai)):
            x, y, heading, steering, crashed = row[i * self.CAR : (i + 1) * self.CAR]
            car.position, car.heading, car.crashed = np.array([x, y]), float(heading), bool(crashed)
            car.action["steering"] = float(steering)
        paint_highway_team(human, ai)
        table = row[2 * self.CAR : self.size].reshape(-1, self.TRAFFIC)
        table = table[~np.isnan(table[:, 0])]
        while len(self._pool) < len(table):
            self._pool.append(IDMVehicle(env.road, np.zeros(2), 0.0, 0.0))
        for car, (x, y, heading, crashed) in zip(self._pool, table, strict=False):
            car.position, car.heading, car.crashed = np.array([x, y]), float(heading), bool(crashed)
        env.road.vehicles = [human, ai, *self._pool[: len(table)]]
        return np.asarray(env.render(), dtype=np.uint8)


def make_scene_replay(env: gym.Env) -> SceneReplay:
    """The :class:`SceneReplay` of a base env (MuJoCo or MA Highway).

    :raises TypeError: for any other env, naming it.
    """
    from gymnasium.envs.mujoco.mujoco_env import MujocoEnv

    from sb3_teampref.envs.highway import TeamHighwayEnv

    base = env.unwrapped
    if isinstance(base, MujocoEnv):
        return MujocoReplay(base)
    if isinstance(base, TeamHighwayEnv):
        return HighwayReplay(base)
    raise TypeError(f"no scene replay for {type(base).__name__}: segments can be replayed for MuJoCo and MA Highway envs")


#: Default frame size (width, height) per domain family.
FRAME_SIZE = {"mujoco": (320, 240), "highway": (480, 120)}
#: highway-env's pixels per metre for the MA Highway frames (its default: 5.5): 120 m of road.
HIGHWAY_SCALING = 4.0
#: Team env keywords that are not the base env's.
_TEAM_KEYWORDS = ("domain", "human_policies", "access_budget", "human_after_budget", "render_mode")


def base_env_kwargs(env_kwargs: dict[str, Any]) -> dict[str, Any]:
    """A team env's keyword arguments (e.g. its ``spec.kwargs``) without the team's own
    (``domain``, the human settings, ``render_mode``): what its base env was built with."""
    return {k: v for k, v in env_kwargs.items() if k not in _TEAM_KEYWORDS}


def make_render_env(
    env_id: str,
    env_kwargs: dict[str, Any] | None = None,
    frame_size: tuple[int, int] | None = None,
    team_colors: bool = True,
) -> gym.Env:
    """An off-screen base env of a registered team domain to draw replayed frames in.

    MuJoCo renders through ``MUJOCO_GL``; when it is unset this sets it to ``egl`` (off-screen
    OpenGL, what works without a display), before Gymnasium picks a backend. Its model is
    painted in the team's colours (:func:`~sb3_teampref.envs.team_colors.paint_mujoco_team`,
    from the domain's action split); an MA Highway replay paints its cars when it draws them.

    :param env_id: a registered team env id, e.g. ``"MAHalfCheetah-v0"``.
    :param env_kwargs: the training env's keyword arguments (the base env's are kept, e.g. a
        MuJoCo ``xml_file`` or a highway ``config``, so that the scenes match).
    :param frame_size: ``(width, height)`` in pixels; default :data:`FRAME_SIZE` of the family.
    :param team_colors: paint a MuJoCo robot's human part orange and the AI agent's purple;
        ``False`` keeps Gymnasium's colours.
    """
    from sb3_teampref.envs.registry import DOMAINS

    domain = DOMAINS[env_id]
    width, height = frame_size or FRAME_SIZE[domain.family]
    user = base_env_kwargs(env_kwargs or {})
    defaults = domain.base_kwargs
    if {"camera_id", "camera_name"} & set(user):  # the user's camera, not the domain's (as make_team_env)
        defaults = {k: v for k, v in defaults.items() if k not in ("camera_id", "camera_name")}
    kwargs = {**defaults, **user}
    if domain.family == "mujoco":
        os.environ.setdefault("MUJOCO_GL", "egl")
        kwargs.update(width=int(width), height=int(height))
    else:
        view = {"screen_width": int(width), "screen_height": int(height), "scaling": HIGHWAY_SCALING}
        kwargs["config"] = {**(kwargs.get("config") or {}), **view}
    env = gym.make(domain.base_env_id, render_mode="rgb_array", **kwargs).unwrapped
    if domain.family == "mujoco" and team_colors:
        from sb3_teampref.common.team import ActionSplit
        from sb3_teampref.envs.team_colors import paint_mujoco_team

        paint_mujoco_team(env.model, ActionSplit.build(domain.human_dims, domain.agent_dims, int(env.model.nu)))
    return env
