"""``python -m sb3_teampref.humans.diversity``: how differently the oracles of a flexibility set behave.

:func:`flexibility_report` measures it on the states visited by every oracle of a domain's set
in its own full-body rollouts, pooled (:func:`~sb3_teampref.humans.diversity.shared_states`):
for every pair of oracles, the mean Euclidean distance between their human actions, next to
the same distance between two independent uniform random actions as a scale. The command
prints it and writes it into each oracle's provenance file under ``"flexibility_set"``
(``--no-write``: print only). ``python -m sb3_teampref.cli.diversity`` is the same command.

Usage::

    python -m sb3_teampref.humans.diversity --env MAHalfCheetah-v0
"""

from __future__ import annotations

import argparse
import json
from itertools import combinations
from typing import Any

import numpy as np

from sb3_teampref.envs.registry import DOMAINS, resolve_env_id
from sb3_teampref.humans.diversity import pairwise_action_distance, shared_states
from sb3_teampref.humans.policies import ORACLE_DIR, MLPActorHuman, oracle_path

__all__ = ["flexibility_report", "main"]


def flexibility_report(env_id: str, steps_per_actor: int = 1000, seed: int = 0) -> dict[str, Any]:
    """Pairwise human-action distances of a domain's shipped oracles on shared states.

    :param env_id: a registered team env id with at least two shipped oracles.
    :param steps_per_actor: states collected per oracle.
    :param seed: seed of the rollouts and of the random reference.
    """
    env_id = resolve_env_id(env_id)
    domain = DOMAINS[env_id]
    if len(domain.oracles) < 2:
        raise ValueError(f"{env_id} ships one oracle {list(domain.oracles)}: there is no flexibility set to compare")
    actors = [MLPActorHuman(oracle_path(name), dims=domain.human_dims) for name in domain.oracles]
    states = shared_states(domain.base_env_id, actors, steps_per_actor, seed)
    distance = pairwise_action_distance([actor(states) for actor in actors])
    low, high = actors[0].low[list(domain.human_dims)], actors[0].high[list(domain.human_dims)]
    rng = np.random.default_rng(seed)
    random_pair = [rng.uniform(low, high, size=(len(states), len(low))) for _ in range(2)]
    return {
        "domain": env_id,
        "oracles": list(domain.oracles),
        "human_dims": list(domain.human_dims),
        "n_shared_states": len(states),
        "shared_states": f"{steps_per_actor} states from each oracle's own full-body rollout (seed {seed}), pooled",
        "mean_human_action_distance": {
            f"{domain.oracles[i]}|{domain.oracles[j]}": round(distance[i, j], 4) for i, j in combinations(range(len(actors)), 2)
        },
        "uniform_random_reference": round(float(pairwise_action_distance(random_pair)[0, 1]), 4),
    }


def main(argv: list[str] | None = None) -> None:
    """Print the domain's report and write it into each oracle's provenance file.

    :param argv: the flags; default ``sys.argv[1:]``.
    """
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--env", default="MAHalfCheetah-v0")
    parser.add_argument("--steps-per-oracle", type=int, default=1000)
    parser.add_argument("--no-write", action="store_true", help="print only; leave the provenance files alone")
    args = parser.parse_args(argv)
    report = flexibility_report(args.env, args.steps_per_oracle)
    print(json.dumps(report, indent=2))
    if not args.no_write:
        for name in report["oracles"]:
            path = ORACLE_DIR / f"{name}.json"
            record = json.loads(path.read_text())
            record["flexibility_set"] = report
            path.write_text(json.dumps(record, indent=2) + "\n")


if __name__ == "__main__":
    main()
