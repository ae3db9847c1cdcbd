"""``python -m sb3_teampref.evaluation``: the team sanity band of a domain, as JSON.

The team return with a uniformly random AI agent and with the expert's own AI half, each teamed
with the domain's default human under full access
(:func:`~sb3_teampref.evaluation.team_sanity_band`). ``python -m sb3_teampref.cli.evaluation``
is the same command.

Usage::

    python -m sb3_teampref.evaluation --env MAHalfCheetah-v0 --episodes 5
"""

from __future__ import annotations

import argparse
import json

from sb3_teampref.evaluation import team_sanity_band

__all__ = ["main"]


def main(argv: list[str] | None = None) -> None:
    """Print the band of ``--env`` as JSON.

    :param argv: the flags; default ``sys.argv[1:]``.
    """
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--env", default="MAHalfCheetah-v0")
    parser.add_argument("--episodes", type=int, default=5)
    parser.add_argument("--seed", type=int, default=100)
    args = parser.parse_args(argv)
    print(json.dumps(team_sanity_band(args.env, args.episodes, args.seed), indent=2))


if __name__ == "__main__":
    main()
