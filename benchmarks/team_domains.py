"""The team sanity band of every registered MuJoCo domain, for the domains page (docs/guide/domains.md).

For each domain, with the oracle human (full access) on the human's joints:

* **random AI**: a uniformly random AI agent, the floor (the human's half alone);
* **expert AI**: the AI half of the same full-body expert the human comes from, the
  ceiling of Specified Orchestration;
* next to the expert's own full-body return from its provenance file.

Usage::

    python benchmarks/team_domains.py --episodes 10

Writes ``benchmarks/results/team_domains.json`` and ``.png`` and prints the domains page's tables.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

RESULTS = Path(__file__).parent / "results"


def measure(episodes: int, seed: int) -> list[dict]:
    """Splits, oracle returns and the sanity band of every MuJoCo domain."""
    from sb3_teampref import DOMAINS
    from sb3_teampref.evaluation import team_sanity_band
    from sb3_teampref.humans import oracle_provenance

    rows = []
    for env_id, domain in sorted(DOMAINS.items()):
        if domain.family != "mujoco":
            continue
        oracles = {name: oracle_provenance(name) for name in domain.oracles}
        rows.append(
            {
                "env_id": env_id,
                "base_env_id": domain.base_env_id,
                "human": {"dims": list(domain.human_dims), "actuators": domain.part_names(domain.human_dims)},
                "agent": {"dims": list(domain.agent_dims), "actuators": domain.part_names(domain.agent_dims)},
                "oracles": {
                    name: {
                        "mean": rec["eval_return_mean"],
                        "std": rec["eval_return_std"],
                        "steps_trained": rec["steps_trained"],
                        "flexibility_set": rec.get("flexibility_set", {}).get("mean_human_action_distance"),
                    }
                    for name, rec in oracles.items()
                },
                "sanity_band": team_sanity_band(env_id, n_episodes=episodes, seed=seed),
                "episodes": episodes,
                "seed": seed,
            }
        )
    return rows


def plot(rows: list[dict]) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    fig, ax = plt.subplots(figsize=(8, 4))
    x = np.arange(len(rows))
    bars = [
        ("random AI + oracle human", lambda r: r["sanity_band"]["random_ai"]),
        ("expert AI half + oracle human", lambda r: r["sanity_band"]["expert_ai"]),
        ("full-body expert", lambda r: next(iter(r["oracles"].values()))),
    ]
    for k, (label, get) in enumerate(bars):
        # Normalised by the full-body expert, so all domains share one axis.
        scale = np.array([next(iter(r["oracles"].values()))["mean"] for r in rows])
        mean = np.array([get(r)["mean"] for r in rows]) / scale
        std = np.array([get(r)["std"] for r in rows]) / scale
        ax.bar(x + (k - 1) * 0.27, mean, 0.27, yerr=std, label=label, capsize=3)
    ax.set_xticks(x, [r["env_id"] for r in rows])
    ax.set_ylabel("team return / full-body expert return")
    ax.set_title(f"Team sanity band ({rows[0]['episodes']} episodes each)")
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(RESULTS / "team_domains.png", dpi=120)


def table(rows: list[dict]) -> str:
    def fmt(stat: dict) -> str:
        return f"{stat['mean']:,.0f} ± {stat['std']:,.0f}".replace(",", " ")

    lines = [
        "| env id | human controls | AI agent controls | human oracles: full-body return"
        " | team, random AI | team, expert AI half |",
        "|---|---|---|---|---|---|",
    ]
    for r in rows:
        parts = [f"{', '.join(p['actuators'])} ({', '.join(map(str, p['dims']))})" for p in (r["human"], r["agent"])]
        oracles = "<br>".join(f"`{name}` {fmt(o)}" for name, o in r["oracles"].items())
        band = r["sanity_band"]
        lines.append(
            f"| `{r['env_id']}` | {parts[0]} | {parts[1]} | {oracles} | {fmt(band['random_ai'])} | {fmt(band['expert_ai'])} |"
        )
    return "\n".join(lines)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--episodes", type=int, default=10)
    parser.add_argument("--seed", type=int, default=100)
    args = parser.parse_args()
    rows = measure(args.episodes, args.seed)
    RESULTS.mkdir(parents=True, exist_ok=True)
    (RESULTS / "team_domains.json").write_text(json.dumps(rows, indent=2) + "\n")
    plot(rows)
    print(table(rows))


if __name__ == "__main__":
    main()
