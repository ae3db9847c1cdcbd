"""Benchmark: what a centralised MA Highway expert does, episode by episode.

Issue 13 asks why the paper's centralised SAC expert (both cars, on the team reward) fails to
overtake, from a profile of what it does. This script plays a trained model (a
``train_oracle`` workdir's ``best_model.zip`` or ``last.zip``; the ``.npz`` actor it exports,
which also folds in ``--normalize-obs``'s statistics; or a ``ScriptedTeamDriver`` with
``--scripted``) for seeded episodes under MA Highway's rules and sorts each episode's end:

* ``success``: ``info["is_success"]``;
* ``crash_<car>_<traffic|barrier>``: the first crash, by which car, into traffic or off the road;
* ``never_passed``: the AI car never got ahead of the human car;
* ``fell_back``: it passed, then fell behind again;
* ``passed_wrong_lane``: it passed through a lane other than the preferred one;
* ``ahead_not_in_human_lane``: it passed through the preferred lane, ends ahead, in another lane.

With ``--team``, the model is instead a team's AI agent (a ``TeamPbrlSAC`` or SAC zip trained
on ``MAHighway<task>-v0``): it drives the AI car beside the env's default human, full access,
as a grid cell's evaluations do (and those of the retired ``benchmarks/pbrl_vs_sac.py`` did).

Usage::

    python benchmarks/highway_expert_profile.py runs/oracle_right/best_model.zip --episodes 20
    python benchmarks/highway_expert_profile.py --team runs/benchmark_checkpoints/MAHighwayRight-v0/<human>/pbrl_seed0/model.zip
    python benchmarks/highway_expert_profile.py oracles/highwayovertakeleft_seed0.npz   # the task: its .json's
    python benchmarks/highway_expert_profile.py --scripted --task Left

Writes ``benchmarks/results/highway_expert_profile.json`` and ``.png`` (``--out`` to change).
"""

from __future__ import annotations

import argparse
import collections
import json
from pathlib import Path

import numpy as np

RESULTS = Path(__file__).parent / "results"


def outcome(base, info: dict, crash: tuple[str, bool] | None) -> str:
    """The class of an episode's end (module docstring)."""
    if info["is_success"]:
        return "success"
    if crash is not None:
        return f"crash_{crash[0]}_{'barrier' if crash[1] else 'traffic'}"
    if not info["overtaken_via"]:
        return "never_passed"
    if not base._ai_ahead:
        return "fell_back"
    if any(lane != base.scenario.preferred_lane for lane in info["overtaken_via"]):
        return "passed_wrong_lane"
    return "ahead_not_in_human_lane"


def profile(task: str, model_path: str | None, episodes: int, first_seed: int, team: bool = False) -> list[dict]:
    import zipfile

    import gymnasium as gym
    import torch as th
    from stable_baselines3 import SAC

    import sb3_teampref  # noqa: F401  (registers the base envs)
    from sb3_teampref import FastSAC, TeamPbrlSAC
    from sb3_teampref.humans.drivers import ScriptedTeamDriver
    from sb3_teampref.humans.policies import MLPActorHuman

    th.set_num_threads(1)
    # --team: the AI car's half, beside the team env's default human; else both cars.
    env = gym.make(f"MAHighway{task}-v0" if team else f"sb3_teampref/HighwayOvertake{task}-v0")
    base = env.unwrapped
    if model_path is None:
        model = None
    elif model_path.endswith(".npz"):  # an exported actor: raw observations in, the deterministic action out
        model = MLPActorHuman(model_path).full_action
    else:
        if not team:
            cls = FastSAC
        else:  # a TeamPbrlSAC zip holds its reward model beside the policy
            cls = TeamPbrlSAC if "reward_model.pth" in zipfile.ZipFile(model_path).namelist() else SAC
        sac = cls.load(model_path, device="cpu")
        model = lambda obs: sac.predict(obs, deterministic=True)[0]  # noqa: E731
    scripted = ScriptedTeamDriver.for_env(base)
    rows = []
    for episode in range(episodes):
        obs, _ = env.reset(seed=first_seed + episode)
        scripted.reset()
        total, steps, crash, crash_step = 0.0, 0, None, None
        while True:
            action = model(obs) if model is not None else scripted(base)
            obs, reward, terminated, truncated, info = env.step(action)
            total, steps = total + float(reward), steps + 1
            if info["crashed"] and crash is None:
                car = "ai" if base.ai_vehicle.crashed else "human"
                off = not (base._on_road(base.ai_vehicle.position[1]) and base._on_road(base.human_vehicle.position[1]))
                crash, crash_step = (car, off), steps
            if terminated or truncated:
                break
        rows.append(
            {
                "seed": first_seed + episode,
                "outcome": outcome(base, info, crash),
                "return": round(total, 2),
                "crash_step": crash_step,
                "overtaken_via": info["overtaken_via"],
                "final_gap_m": round(float(base.ai_vehicle.position[0] - base.human_vehicle.position[0]), 1),
            }
        )
    env.close()
    return rows


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("model", nargs="?", help="a FastSAC / SAC zip of a centralised expert, or its exported .npz actor")
    parser.add_argument("--scripted", action="store_true", help="profile ScriptedTeamDriver instead of a model")
    parser.add_argument("--team", action="store_true", help="the model is a team's AI agent, beside the default human")
    parser.add_argument(
        "--task", choices=["Right", "Left", "Middle"], help="default: the task in the .npz's provenance, else Right"
    )
    parser.add_argument("--episodes", type=int, default=20)
    parser.add_argument("--first-seed", type=int, default=1000)
    parser.add_argument("--out", default=str(RESULTS / "highway_expert_profile"))
    args = parser.parse_args(argv)
    if args.episodes < 1:
        parser.error(f"--episodes must be >= 1, got {args.episodes}")
    if (args.model is None) == (not args.scripted):
        parser.error("give a model zip or --scripted (one of them)")
    if args.model is not None and not Path(args.model).is_file():
        parser.error(f"no model zip or .npz actor at {args.model!r}")
    if args.team and (args.scripted or args.model.endswith(".npz")):
        parser.error("--team profiles a team's AI agent: give its TeamPbrlSAC or SAC zip")
    provenance = Path(args.model or "").with_suffix(".json")
    trained_on = json.loads(provenance.read_text()).get("env", "") if args.model and provenance.is_file() else ""
    trained_task = next((t for t in ("Right", "Left", "Middle") if trained_on.endswith(f"HighwayOvertake{t}-v0")), None)
    if args.task is not None and trained_task is not None and args.task != trained_task:
        parser.error(f"--task {args.task}: {args.model!r} was trained on {trained_on!r} ({provenance.name})")
    args.task = args.task or trained_task or "Right"

    rows = profile(args.task, args.model, args.episodes, args.first_seed, team=args.team)
    counts = collections.Counter(r["outcome"] for r in rows)
    crash_steps = [r["crash_step"] for r in rows if r["crash_step"] is not None]
    record = {
        "task": f"MAHighway{args.task}-v0",
        "driver": args.model or "ScriptedTeamDriver",
        "team": args.team,  # the model drove the AI car only, beside the default human
        "episodes": args.episodes,
        "first_seed": args.first_seed,
        "outcomes": dict(counts.most_common()),
        "success_rate": counts["success"] / args.episodes,
        "return_mean": float(np.mean([r["return"] for r in rows])),
        "median_crash_step": float(np.median(crash_steps)) if crash_steps else None,
        "episodes_detail": rows,
    }
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.with_suffix(".json").write_text(json.dumps(record, indent=2) + "\n")
    print(json.dumps({k: v for k, v in record.items() if k != "episodes_detail"}, indent=2))

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    names = sorted(counts, key=lambda k: (k != "success", k))
    fig, ax = plt.subplots(figsize=(7, 3.2))
    ax.barh(names, [counts[n] for n in names], color=["tab:green" if n == "success" else "tab:gray" for n in names])
    ax.set_xlabel(f"episodes of {args.episodes}")
    ax.set_title(f"{record['task']}: {Path(record['driver']).name}", fontsize=9)
    fig.tight_layout()
    fig.savefig(out.with_suffix(".png"), dpi=120)


if __name__ == "__main__":
    main()
