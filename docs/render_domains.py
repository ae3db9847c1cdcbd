"""Render one frame of every registered team domain, for the domains page of the docs.

MA MuJoCo domains render off-screen through MuJoCo (``MUJOCO_GL=egl`` without a display) with
the XML's tracking camera, after ``--mujoco-steps`` steps of the team: the oracle human and the
expert's own AI half (the ceiling of Specified Orchestration). MA Highway domains render
through highway-env's pygame renderer (a 900 x 180 pixel view of about 180 m of road, at its
native size), after ``--highway-steps`` steps in which the AI car holds its speed and lane
(action 0) behind the scripted human car.

Usage::

    MUJOCO_GL=egl python docs/render_domains.py   # writes docs/_static/domains/<env id>.png
"""

from __future__ import annotations

import argparse
import os
from pathlib import Path

OUT = Path(__file__).parent / "_static" / "domains"
#: highway-env's renderer settings for the MA Highway frames (its defaults: 600 x 150, 5.5 px/m).
HIGHWAY_VIEW = {"screen_width": 900, "screen_height": 180, "scaling": 5.0}


def render_domain(env_id: str, mujoco_steps: int, highway_steps: int, seed: int):
    """One RGB frame (``H x W x 3`` uint8) of ``env_id`` after some team steps."""
    import gymnasium as gym
    import numpy as np

    from sb3_teampref import DOMAINS
    from sb3_teampref.humans.policies import MLPActorHuman, oracle_path

    domain = DOMAINS[env_id]
    kwargs = {} if domain.family == "mujoco" else {"config": HIGHWAY_VIEW}
    env = gym.make(env_id, render_mode="rgb_array", **kwargs)
    try:
        obs, _ = env.reset(seed=seed)
        if domain.family == "mujoco":
            agent = MLPActorHuman(oracle_path(domain.oracles[0]), dims=domain.agent_dims)
            steps = mujoco_steps
        else:
            action = np.zeros(env.action_space.shape, dtype=env.action_space.dtype)
            agent, steps = (lambda _obs: action), highway_steps
        for _ in range(steps):
            obs, _, terminated, truncated, _ = env.step(agent(obs))
            if terminated or truncated:
                break
        return env.render()
    finally:
        env.close()


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--env", nargs="*", help="env ids (default: every registered team domain)")
    parser.add_argument("--mujoco-steps", type=int, default=60)
    parser.add_argument("--highway-steps", type=int, default=5)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--width", type=int, default=360, help="width of the written MuJoCo PNGs in pixels")
    parser.add_argument("--out", type=Path, default=OUT)
    args = parser.parse_args(argv)
    os.environ.setdefault("MUJOCO_GL", "egl")

    from PIL import Image

    from sb3_teampref import DOMAINS, team_env_ids

    args.out.mkdir(parents=True, exist_ok=True)
    for env_id in args.env or team_env_ids():
        frame = Image.fromarray(render_domain(env_id, args.mujoco_steps, args.highway_steps, args.seed))
        if DOMAINS[env_id].family == "mujoco":
            frame = frame.resize((args.width, round(frame.height * args.width / frame.width)), Image.LANCZOS)
        path = args.out / f"{env_id}.png"
        frame.save(path, optimize=True)
        print(f"{path}: {frame.width}x{frame.height}, {path.stat().st_size // 1024} KiB")


if __name__ == "__main__":
    main()
