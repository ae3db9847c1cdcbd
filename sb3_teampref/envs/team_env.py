"""``TeamEnv``: a two-agent human-AI team on one continuous-control env.

The human and the AI agent each control part of the joint action (paper, Table 4). The
wrapper exposes only the AI agent's sub-box as its action space; on every step it asks the
human for the other part, merges both into the joint action in the base env's order and
steps the base env. The observation is the full base observation, shared by both agents.
The reward is the true team reward: it is meant for the scripted teacher and for evaluation
only; :class:`~sb3_teampref.TeamPbrlSAC` never trains on it.

With no human (``TeamEnv(env)``: no ``human_dims``, no ``human_policies``) the team is a single
agent, the paper's "single-agent PbRL setting": the AI agent controls the whole action, the
action space is the base env's, the human action in ``info`` is empty and
``info["human_source"]`` is ``"none"``. The data take the same path as a team's; the human's
settings (access budget, Human Flexibility, a behaviour-cloned human) do not apply and are refused.

Two dimensions of the paper are settings of this wrapper:

* **Human Flexibility** (section 4.2): with several human policies, one is drawn uniformly
  at the start of every episode. With one policy and full access this is
  **Specified Orchestration** (section 4.4).
* **Access to the human policy** (section 4.3): an access budget ``H_B`` in ``[0, 1]`` is the
  share of training timesteps, counted from the first step, during which the human's actions
  come from the human policy. Afterwards uniform random actions from the human's sub-box stand
  in (``human_after_budget="random"``, the paper's setting), or a behaviour-cloned model of the
  human (``"bc"``, :class:`~sb3_teampref.humans.human_model.HumanModel`, set by
  ``TeamPbrlSAC.learn()`` through :meth:`TeamEnv.set_human_model`). ``info["human_source"]``
  says which acted: ``"oracle"``, ``"random"`` or ``"model"``. The budget is turned into a step
  count by :meth:`TeamEnv.set_access_schedule`, which ``TeamPbrlSAC.learn()`` calls with the
  global timestep of each sub-env, so the switch is exact to the step for any ``n_envs``.

:class:`ActionSplit` and the info keys (``HUMAN_SOURCE_*``, ``INFO_ABSORBING``) are defined in
:mod:`sb3_teampref.common.team`, below every other folder, so that the replay buffer reads them
without importing the env; this module exports them as before.
"""

from __future__ import annotations

import difflib
from collections.abc import Sequence
from typing import Any, Protocol, SupportsFloat

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from sb3_teampref.common.team import (
    HUMAN_SOURCE_MODEL,
    HUMAN_SOURCE_NONE,
    HUMAN_SOURCE_ORACLE,
    HUMAN_SOURCE_RANDOM,
    INFO_ABSORBING,
    ActionSplit,
)
from sb3_teampref.envs.replay import SceneReplay, make_scene_replay
from sb3_teampref.humans.policies import HumanPolicy, HumanPolicySpec, make_human_policy

__all__ = [
    "HUMAN_AFTER_BUDGET",
    "HUMAN_SOURCE_MODEL",
    "HUMAN_SOURCE_NONE",
    "HUMAN_SOURCE_ORACLE",
    "HUMAN_SOURCE_RANDOM",
    "INFO_ABSORBING",
    "ActionSplit",
    "HumanActionModel",
    "TeamEnv",
    "check_access_budget",
    "check_human_after_budget",
    "check_no_human_settings",
]

#: What stands in for the human once the access budget is spent: uniform random actions (the
#: paper) or a behaviour-cloned model of the human.
HUMAN_AFTER_BUDGET = ("random", "bc")


class HumanActionModel(Protocol):
    """What acts for the human after the budget with ``human_after_budget="bc"``."""

    def predict(self, obs: np.ndarray) -> np.ndarray:
        """The human's action for one observation."""
        ...


def check_access_budget(access_budget: Any) -> None:
    """Raise a ``ValueError`` naming ``access_budget`` unless it is a number in [0, 1]."""
    if isinstance(access_budget, bool) or not isinstance(access_budget, (int, float)) or not 0.0 <= access_budget <= 1.0:
        raise ValueError(f"access_budget must be a number in [0, 1], got {access_budget!r}")


def check_human_after_budget(human_after_budget: Any, access_budget: Any = 1.0) -> None:
    """Raise a ``ValueError`` naming the value unless it is one of :data:`HUMAN_AFTER_BUDGET`.

    ``"bc"`` also needs ``access_budget > 0``: with no access the human policy never acts, so
    there is nothing to clone.

    :param human_after_budget: ``"random"`` or ``"bc"``.
    :param access_budget: the access budget it goes with.
    """
    if not isinstance(human_after_budget, str) or human_after_budget not in HUMAN_AFTER_BUDGET:
        close = difflib.get_close_matches(str(human_after_budget), HUMAN_AFTER_BUDGET, n=1)
        hint = f"; did you mean {close[0]!r}?" if close else ""
        raise ValueError(f"human_after_budget must be one of {list(HUMAN_AFTER_BUDGET)}, got {human_after_budget!r}{hint}")
    if human_after_budget == "bc" and isinstance(access_budget, (int, float)) and access_budget <= 0:
        raise ValueError(
            f"human_after_budget='bc' needs access_budget > 0, got access_budget={access_budget!r}: "
            "the human policy never acts, so there is nothing to clone"
        )


def check_no_human_settings(
    human_policies: Any = None, access_budget: Any = None, human_after_budget: Any = None, where: str = ""
) -> None:
    """Raise a ``ValueError`` naming a human setting given to a single-agent team (no human).

    Such a team has no human to draw (Human Flexibility), to give access to (an access budget
    below 1) or to clone (``human_after_budget="bc"``). ``None`` (left out), ``access_budget=1``
    and ``human_after_budget="random"`` (the defaults, which change nothing) pass.

    :param human_policies: must be ``None``.
    :param access_budget: ``None`` or 1.
    :param human_after_budget: ``None`` or ``"random"``.
    :param where: what the team is, for the message (e.g. ``"HalfCheetah-v5"``).
    """
    bad = []
    if human_policies is not None:
        bad.append(f"human_policies={human_policies!r}")
    if access_budget is not None and (isinstance(access_budget, bool) or access_budget != 1.0):
        bad.append(f"access_budget={access_budget!r}")
    if human_after_budget is not None and human_after_budget != "random":
        bad.append(f"human_after_budget={human_after_budget!r}")
    if bad:
        team = f"{where} is a single-agent team" if where else "a single-agent team has no human"
        verb = "needs" if len(bad) == 1 else "need"
        raise ValueError(
            f"{' and '.join(bad)} {verb} a human, but {team}: the AI agent controls every action dimension "
            "and there is no human policy to draw, give access to or clone; leave it out"
        )


def _sub_box(box: spaces.Box, dims: Sequence[int]) -> spaces.Box:
    idx = list(dims)
    return spaces.Box(low=box.low[idx], high=box.high[idx], dtype=box.dtype)


class TeamEnv(gym.Wrapper):
    """A human-AI team on a continuous-control env; its action space is the AI agent's.

    ``TeamEnv(env)``, with neither ``human_dims`` nor ``human_policies``, is a single-agent team:
    no human, the AI agent controls every action dimension, and the base env's steps and random
    draws are exactly those of ``env`` alone (the human's settings are refused).

    :param env: the base env, with a ``Box`` action space (the joint action).
    :param human_dims: indices of the joint action controlled by the human; empty (the
        default) only with no human.
    :param agent_dims: indices of the joint action controlled by the AI agent (default: all
        those not in ``human_dims``).
    :param human_policies: one human policy (Specified Orchestration) or several (Human
        Flexibility, one drawn uniformly per episode). Each is a callable
        ``obs -> human_action``, a shipped oracle name, an ``.npz`` actor or an SB3 ``.zip``.
        ``None`` (the default): no human, a single-agent team.
    :param access_budget: the access budget ``H_B`` in ``[0, 1]``: the share of the training
        timesteps during which human actions come from the human policy (with no human: 1 only).
    :param human_after_budget: who acts for the human once the budget is spent: ``"random"``
        (uniform random actions, the paper) or ``"bc"`` (the model given to
        :meth:`set_human_model`; ``TeamPbrlSAC`` fits and sets it).
    """

    def __init__(
        self,
        env: gym.Env,
        human_dims: Sequence[int] = (),
        agent_dims: Sequence[int] | None = None,
        human_policies: HumanPolicySpec | Sequence[HumanPolicySpec] | None = None,
        access_budget: float = 1.0,
        human_after_budget: str = "random",
    ):
        if not isinstance(env.action_space, spaces.Box):
            raise TypeError(f"TeamEnv needs a Box (continuous) action space, got {env.action_space}")
        no_human = human_policies is None
        if no_human:
            if len(human_dims):
                raise ValueError(f"human_dims={list(human_dims)} need human_policies: with none, TeamEnv has no human")
            check_no_human_settings(access_budget=access_budget, human_after_budget=human_after_budget)
        check_access_budget(access_budget)
        check_human_after_budget(human_after_budget, access_budget)
        super().__init__(env)
        joint_space: spaces.Box = env.action_space
        joint_dim = int(np.prod(joint_space.shape))
        if agent_dims is None:
            agent_dims = [i for i in range(joint_dim) if i not in {int(h) for h in human_dims}]
        self.action_split = ActionSplit.build(human_dims, agent_dims, joint_dim, no_human=no_human)
        self.action_space = _sub_box(joint_space, self.action_split.agent_dims)
        self.human_action_space = _sub_box(joint_space, self.action_split.human_dims)
        self.access_budget = float(access_budget)
        self.human_after_budget = human_after_budget
        self.human_model: HumanActionModel | None = None

        if no_human:
            specs = []
        elif isinstance(human_policies, (str, bytes)) or callable(human_policies):
            specs = [human_policies]
        else:
            specs = list(human_policies)
        if not specs and not no_human:
            raise ValueError("human_policies is empty: give at least one human policy")
        self.human_policies: list[HumanPolicy] = [make_human_policy(s, self.action_split.human_dims) for s in specs]
        if not no_human:
            self._check_human_policies()

        # Access schedule: global index of this sub-env's next step, and the budget in steps.
        self._next_global_step = 0
        self._global_stride = 1
        self._access_steps: int | None = None
        self.human_policy_index = 0
        #: Set by :meth:`record_render_states`: what ``info["render_state"]`` holds.
        self.scene_replay: SceneReplay | None = None

    # ------------------------------------------------------------------ access budget
    def set_access_schedule(self, total_timesteps: int, start_timestep: int = 0, env_index: int = 0, n_envs: int = 1) -> None:
        """Fix the access budget in steps for a training run of ``total_timesteps`` steps.

        The vectorised env steps its ``n_envs`` sub-envs in lockstep, so the ``k``-th step of
        sub-env ``env_index`` is global step ``start_timestep + k * n_envs + env_index``. The
        human policy acts for global steps ``0 .. round(H_B * total_timesteps) - 1``.

        :param total_timesteps: the total training timesteps (SB3's ``_total_timesteps``).
        :param start_timestep: the model's ``num_timesteps`` when this run starts.
        :param env_index: this sub-env's index in the VecEnv.
        :param n_envs: number of sub-envs in the VecEnv.
        """
        self._access_steps = round(self.access_budget * total_timesteps)
        self._next_global_step = int(start_timestep) + int(env_index)
        self._global_stride = int(n_envs)

    @property
    def access_steps(self) -> int | None:
        """The access budget in global steps, once a schedule is set (``None`` before)."""
        return self._access_steps

    def set_human_model(self, human_model: HumanActionModel | None) -> None:
        """The model that acts for the human after the budget (``human_after_budget="bc"``).

        :param human_model: anything with ``predict(obs) -> human_action``, e.g. a fitted
            :class:`~sb3_teampref.humans.human_model.HumanModel`.
        """
        self.human_model = human_model

    def record_render_states(self, record: bool = True) -> int:
        """Put the scene before each step into ``info["render_state"]``, so that a stored
        segment can be drawn again (:mod:`sb3_teampref.envs.replay`; a web teacher asks for it).

        :param record: ``False`` stops recording.
        :return: the length of the recorded vector (0 when not recording).
        :raises TypeError: for a base env that cannot be replayed (neither MuJoCo nor MA Highway).
        """
        self.scene_replay = make_scene_replay(self.env) if record else None
        return 0 if self.scene_replay is None else self.scene_replay.size

    def _human_has_access(self) -> bool:
        if self._access_steps is None:
            # No training schedule (e.g. an evaluation env): the budget's extremes still hold.
            return self.access_budget > 0.0
        return self._next_global_step < self._access_steps

    # ------------------------------------------------------------------ gym API
    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None) -> tuple[Any, dict[str, Any]]:
        obs, info = self.env.reset(seed=seed, options=options)
        if self.action_split.has_human:  # with no human, the base env's random stream is its own
            if seed is not None:
                self.human_action_space.seed(int(self.np_random.integers(2**31)))
            # Human Flexibility: one human policy per episode, drawn uniformly.
            self.human_policy_index = int(self.np_random.integers(len(self.human_policies)))
        self._last_obs = obs
        info["human_policy_index"] = self.human_policy_index
        return obs, info

    def step(self, action: np.ndarray) -> tuple[Any, SupportsFloat, bool, bool, dict[str, Any]]:
        if not self.action_split.has_human:
            human_action = np.zeros(0, dtype=self.human_action_space.dtype)
            source = HUMAN_SOURCE_NONE
        elif self._human_has_access():
            human_action = np.asarray(
                self.human_policies[self.human_policy_index](self._last_obs), dtype=self.human_action_space.dtype
            )
            source = HUMAN_SOURCE_ORACLE
        elif self.human_after_budget == "bc":
            if self.human_model is None:
                raise RuntimeError(
                    f"TeamEnv(human_after_budget='bc') reached global step {self._next_global_step}, after the "
                    f"access budget of {self._access_steps} steps, with no human model: TeamPbrlSAC.learn() "
                    "fits and sets it; for another learner call env.set_human_model(model)"
                )
            human_action = np.asarray(self.human_model.predict(self._last_obs), dtype=self.human_action_space.dtype)
            source = HUMAN_SOURCE_MODEL
        else:
            human_action = self.human_action_space.sample()
            source = HUMAN_SOURCE_RANDOM
        self._next_global_step += self._global_stride
        joint_action = self.action_split.merge(np.asarray(action, dtype=self.action_space.dtype), human_action)
        scene = None if self.scene_replay is None else self.scene_replay.capture()  # the state of this step's obs
        obs, reward, terminated, truncated, info = self.env.step(joint_action)
        self._last_obs = obs
        if scene is not None:
            info["render_state"] = scene
        info.update(
            human_action=human_action,
            joint_action=joint_action,
            human_source=source,
            human_policy_index=self.human_policy_index,
        )
        return obs, reward, terminated, truncated, info

    def _check_human_policies(self) -> None:
        """Call each human policy once on a sampled observation; errors name the policy and the env."""
        obs = self.env.observation_space.sample()
        expected = self.human_action_space.shape
        env_name = self.env.spec.id if self.env.spec is not None else type(self.env).__name__
        obs_dim = int(np.prod(self.env.observation_space.shape))
        for i, policy in enumerate(self.human_policies):
            wants = getattr(policy, "obs_dim", None)
            if wants is not None and wants != obs_dim:
                raise ValueError(
                    f"Human policy {i} ({policy!r}) takes observations of size {wants}, but {env_name} "
                    f"observations have size {obs_dim}: is it the policy of another env?"
                )
            try:
                out = np.asarray(policy(obs))
            except Exception as error:
                raise ValueError(
                    f"Human policy {i} ({policy!r}) fails on a {env_name} observation of shape {obs.shape}: {error}"
                ) from error
            if out.shape != expected:
                raise ValueError(
                    f"Human policy {i} ({policy!r}) returns actions of shape {out.shape}, "
                    f"but the human controls {len(self.action_split.human_dims)} dimensions "
                    f"{list(self.action_split.human_dims)}: expected shape {expected}"
                )
