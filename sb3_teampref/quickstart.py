"""Quickstart: a short TeamPbrlSAC training with a progress bar, then the team's evaluated return.

Usage::

    python -m sb3_teampref.quickstart                       # MAHalfCheetah, 15k steps
    python -m sb3_teampref.quickstart --steps 100000 --access-budget 0.1

The AI agent learns only from the scripted teacher's preferences; the evaluated return is the
true team return with the oracle human (full access), as in the paper's figures.
"""

from __future__ import annotations

import argparse

__all__ = ["main"]


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--env", default="MAHalfCheetah")
    parser.add_argument("--steps", type=int, default=15_000)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--access-budget", type=float, default=None, help="H_B in [0, 1] (default: 1, full access)")
    parser.add_argument("--feedback-freq", type=int, default=2000)
    parser.add_argument("--queries-per-session", type=int, default=20)
    parser.add_argument("--max-labels", type=int, default=200)
    parser.add_argument("--unsupervised-steps", type=int, default=2000)
    parser.add_argument("--eval-episodes", type=int, default=5)
    parser.add_argument("--save", default=None, help="save the trained model to this path")
    parser.add_argument("--no-progress-bar", action="store_true")
    args = parser.parse_args(argv)

    from sb3_teampref.zoo.run_builder import build_run

    # The run builder with no profile: TeamPbrlSAC's own defaults under these flags.
    schedule = {
        "access_budget": args.access_budget,
        "feedback_freq": args.feedback_freq,
        "queries_per_session": args.queries_per_session,
        "max_labels": args.max_labels,
        "unsupervised_steps": args.unsupervised_steps,
    }
    model = build_run(args.env, None, "pebble", args.seed, profile=None, overrides=schedule, verbose=1)
    model.learn(args.steps, progress_bar=not args.no_progress_bar, log_interval=None)
    mean, std = model.evaluate_team(n_eval_episodes=args.eval_episodes)
    print(
        f"{model.team_env_id}: {model.preferences.n_labelled} labels used; "
        f"evaluated team return {mean:.1f} +/- {std:.1f} over {args.eval_episodes} episodes (oracle human, full access)"
    )
    if args.save:
        model.save(args.save)
        print(f"saved to {args.save}")


if __name__ == "__main__":
    main()
