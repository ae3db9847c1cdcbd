"""The team's colours in replayed frames: the human's part orange, the AI agent's purple.

A person who labels segments (:class:`~sb3_teampref.feedback.web.WebTeacher`) must see which
part of the robot, or which car, the human moves and which the AI agent moves. The replayed
frames paint them as the paper's figures do: :data:`HUMAN_COLOR` (orange) for the human,
:data:`AI_COLOR` (purple) for the AI agent; the labelling page's legend names the colours and
the parts (:func:`team_legend`).

* **MA MuJoCo** (:func:`paint_mujoco_team`): the bodies are derived from the team's
  :class:`~sb3_teampref.common.team.ActionSplit`, not listed by hand. Joint-action index ``i``
  is the model's actuator ``i``; the joint it drives moves its body
  (``model.jnt_bodyid``), and a body without an actuated joint of its own (a rigid part, or the
  free-floating torso) goes with its parent. The geoms of the human's bodies are painted
  orange, those of the AI agent's purple, and the rest of the robot (the torso the two share,
  and any body both drive) :data:`BODY_COLOR` (grey); the floor and every other world geom keep
  their colours. A painted geom drops its material, so the colour is the geom's own.
* **MA Highway** (:func:`paint_highway_team`): the human car orange, the AI car purple; a car
  that has crashed is red, as highway-env paints crashed cars; the traffic keeps highway-env's
  blue.

The painting changes only the render env's model (:func:`~sb3_teampref.envs.replay.make_render_env`),
never the training env's, and it is a pure function of the model and the split.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from sb3_teampref.common.team import ActionSplit

__all__ = [
    "AI_COLOR",
    "BODY_COLOR",
    "CRASHED_COLOR",
    "HUMAN_COLOR",
    "hex_color",
    "mujoco_body_owners",
    "paint_highway_team",
    "paint_mujoco_team",
    "team_legend",
]

#: The human's part, RGB 0-255: orange (the paper's colour for the human).
HUMAN_COLOR: tuple[int, int, int] = (255, 128, 14)
#: The AI agent's part, RGB 0-255: purple (the paper's colour for the AI agent).
AI_COLOR: tuple[int, int, int] = (128, 51, 204)
#: The rest of a MuJoCo robot (the torso both move through the physics), RGB 0-255: grey.
BODY_COLOR: tuple[int, int, int] = (150, 150, 150)
#: highway-env's colour of a crashed car (``VehicleGraphics.RED``).
CRASHED_COLOR: tuple[int, int, int] = (255, 100, 100)
#: :func:`mujoco_body_owners`' owner names.
HUMAN, AI, SHARED = "human", "ai", "shared"


def hex_color(color: tuple[int, int, int]) -> str:
    """An RGB 0-255 colour as CSS writes it, e.g. ``"#ff800e"``."""
    return "#" + "".join(f"{int(c):02x}" for c in color)


def _rgba(color: tuple[int, int, int]) -> np.ndarray:
    return np.array([*(c / 255.0 for c in color), 1.0])


def mujoco_body_owners(model: Any, split: ActionSplit) -> dict[int, str]:
    """Who moves each body of a MuJoCo model: ``{body id: "human" | "ai" | "shared"}``.

    A body whose own joints are driven by actuators of the human only is the human's, by the AI
    agent's only the AI agent's, by both ``"shared"``; a body with no actuated joint of its own
    goes with its parent (``"shared"`` under the world body: the free-floating torso).

    :param model: a compiled ``mujoco.MjModel``.
    :param split: the team's action split; joint-action index ``i`` is actuator ``i``.
    :raises ValueError: when the split's joint action is not the model's actuators, or an
        actuator of the split drives something other than a joint (naming it).
    """
    import mujoco

    if split.joint_dim != model.nu:
        raise ValueError(f"the action split has {split.joint_dim} joint-action dimensions, the model {model.nu} actuators")
    drivers: dict[int, set[str]] = {}
    for owner, dims in ((HUMAN, split.human_dims), (AI, split.agent_dims)):
        for i in dims:
            if model.actuator_trntype[i] != mujoco.mjtTrn.mjTRN_JOINT:
                raise ValueError(f"actuator {i} does not drive a joint (transmission {int(model.actuator_trntype[i])})")
            body = int(model.jnt_bodyid[model.actuator_trnid[i, 0]])
            drivers.setdefault(body, set()).add(owner)
    owners: dict[int, str] = {}
    for body in range(1, model.nbody):  # parents come before their children in MuJoCo's body order
        own = drivers.get(body)
        if own:
            owners[body] = next(iter(own)) if len(own) == 1 else SHARED
        else:
            owners[body] = owners.get(int(model.body_parentid[body]), SHARED)
    return owners


def paint_mujoco_team(model: Any, split: ActionSplit) -> dict[int, str]:
    """Paint the geoms of a MuJoCo model in the team's colours (in place); return the owners.

    :param model: a compiled ``mujoco.MjModel``, the render env's.
    :param split: the team's action split (:func:`mujoco_body_owners`).
    :returns: :func:`mujoco_body_owners`' ``{body id: owner}``.
    """
    owners = mujoco_body_owners(model, split)
    colors = {HUMAN: _rgba(HUMAN_COLOR), AI: _rgba(AI_COLOR), SHARED: _rgba(BODY_COLOR)}
    for geom in range(model.ngeom):
        owner = owners.get(int(model.geom_bodyid[geom]))
        if owner is not None:  # not a world geom (the floor)
            model.geom_rgba[geom] = colors[owner]
            model.geom_matid[geom] = -1
    return owners


def paint_highway_team(human: Any, ai: Any) -> None:
    """Paint the two cars of an MA Highway scene: the human car orange, the AI car purple,
    either red once it has crashed (highway-env's ``color`` attribute, read when drawn)."""
    for car, color in ((human, HUMAN_COLOR), (ai, AI_COLOR)):
        car.color = CRASHED_COLOR if car.crashed else color


def _part_name(actuator: str) -> str:
    return actuator.removesuffix("_joint").replace("_", " ")


def team_legend(env_id: str) -> dict[str, Any]:
    """What the labelling page's legend says about a registered team domain.

    :param env_id: a registered team env id.
    :returns: ``{"human": {"color", "parts"}, "ai": {"color", "parts"}, "body": color or None,
        "crashed": color or None}``: CSS colours, and the parts each moves (MuJoCo: the
        actuated joints, e.g. ``["thigh", "leg", "foot"]``; MA Highway: the car).
    """
    from sb3_teampref.envs.registry import DOMAINS

    domain = DOMAINS[env_id]
    if domain.family == "highway":
        human_parts, ai_parts = ["the human car"], ["the AI car"]
    else:
        human_parts = [_part_name(n) for n in domain.part_names(domain.human_dims)]
        ai_parts = [_part_name(n) for n in domain.part_names(domain.agent_dims)]
    mujoco = domain.family == "mujoco"
    return {
        HUMAN: {"color": hex_color(HUMAN_COLOR), "parts": human_parts},
        AI: {"color": hex_color(AI_COLOR), "parts": ai_parts},
        "body": hex_color(BODY_COLOR) if mujoco else None,
        "crashed": None if mujoco else hex_color(CRASHED_COLOR),
    }
