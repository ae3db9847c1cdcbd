"""``sb3-teampref``: the command line, a verb per job.

::

    sb3-teampref experiment run figure4_cheetah_cpu --workers 2     # the paper's grids (sb3_teampref.experiments.cli)
    sb3-teampref study run team_cooperation                         # the team cooperation study (sb3_teampref.study.cli)
    sb3-teampref plot_runs -f logs --env MAHalfCheetah-v0 -o curves.png  # zoo runs' curves (sb3_teampref.zoo.plots)
    sb3-teampref train --env MAHalfCheetah-v0 -n 100000             # rl_zoo3's scripts (sb3_teampref.zoo.cli)

``sb3-teampref``, ``python -m sb3_teampref.cli`` and ``python -m sb3_teampref.zoo`` are the same
command; ``sb3-teampref -h`` lists the verbs.
"""

from __future__ import annotations

import sys
from collections.abc import Sequence

from sb3_teampref.experiments.cli import main as experiment_main
from sb3_teampref.study.cli import main as study_main
from sb3_teampref.zoo.cli import SCRIPTS, require_plots_extra
from sb3_teampref.zoo.cli import main as zoo_main
from sb3_teampref.zoo.plots import main as plot_runs_main

__all__ = ["USAGE", "main"]

USAGE = "\n".join(
    [
        f"usage: sb3-teampref {{{','.join(['experiment', 'study', 'plot_runs', *SCRIPTS])}}} ...",
        "",
        *(
            f"  {usage:38s}{text}"
            for usage, text in [
                ("experiment {run,status,report} SPEC", "the paper's experiment grids (sb3-teampref experiment --help)"),
                ("study {run,report} STUDY", "the team cooperation study in the browser (sb3-teampref study --help)"),
                ("plot_runs -f logs --env ENV -o PNG", "zoo runs' curves, a line per condition and method"),
                *((name, f"rl_zoo3's {module}, with TeamPbrlSAC registered") for name, (module, _) in SCRIPTS.items()),
            ]
        ),
        "",
        "Each rl_zoo3 command takes rl_zoo3's own flags: sb3-teampref train --help.",
    ]
)


def main(argv: Sequence[str] | None = None) -> None:
    """Run one ``sb3-teampref`` verb.

    :param argv: ``[verb, *flags]``; default ``sys.argv[1:]``.
    """
    argv = list(sys.argv[1:] if argv is None else argv)
    if argv and argv[0] == "experiment":
        experiment_main(argv[1:])
        return
    if argv and argv[0] == "study":
        study_main(argv[1:])
        return
    if argv and argv[0] in ("-h", "--help"):
        print(USAGE)
        return
    if argv and argv[0] == "plot_runs":
        require_plots_extra("plot_runs")
        plot_runs_main(argv[1:])
        return
    if not argv or argv[0] not in SCRIPTS:
        got = f" (got {argv[0]!r})" if argv else ""
        raise SystemExit(f"{USAGE}\nsb3-teampref: choose a command{got}")
    zoo_main(argv)


if __name__ == "__main__":
    main()
