"""``sb3-teampref``'s rl_zoo3 commands: RL Baselines3 Zoo's scripts with TeamPbrlSAC registered.

::

    sb3-teampref train --env MAHalfCheetah-v0 -n 100000          # --algo team_pbrl_sac is the default
    sb3-teampref train --algo team_rune --env MAHighwayRight-v0 -conf paper
    sb3-teampref train --env MAHalfCheetah-v0 -optimize --n-trials 20 --storage logs/study.log --study-name cheetah
    sb3-teampref train --env MAHalfCheetah-v0 -optimize --max-total-trials 40 --storage postgresql://u:pw@db:5432/optuna \
        --study-name cheetah --seed 3 --heartbeat-interval 60 --grace-period 120 --max-retry 3
    sb3-teampref enjoy --env MAHalfCheetah-v0 -f logs --no-render
    sb3-teampref record_video --env MAHalfCheetah-v0 -f logs -n 1000
    sb3-teampref plot_train --algo team_pbrl_sac --env MAHalfCheetah-v0 -f logs   # needs the [plots] extra

The ``sb3-teampref`` command itself, with its other verbs (``experiment``, ``plot_runs``), is
:func:`sb3_teampref.cli.main`; it hands these to :func:`main`. Every rl_zoo3 flag works as
documented by rl_zoo3. :func:`register_team_algos` adds the algorithm keys
(:data:`~sb3_teampref.zoo.exp_manager.ALGO_METHODS`) to rl_zoo3's ``ALGOS`` and to its sampler
and converter dicts in place, and lets ``train`` build a
:class:`~sb3_teampref.zoo.exp_manager.TeamExperimentManager`. Importing rl_zoo3 patches
Gymnasium's ``TimeLimit`` and NumPy globally, so only this module imports it: a plain
``import sb3_teampref`` does not.

``train`` also takes the heartbeat flags of :data:`~sb3_teampref.zoo.distributed.HEARTBEAT_PARSER`
(``--heartbeat-interval``, ``--grace-period``, ``--max-retry``), listed at the end of
``sb3-teampref train --help``.
"""

from __future__ import annotations

import argparse
import functools
import importlib
import runpy
import sys
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

from sb3_teampref.zoo.config import ZooConfigError

__all__ = ["SCRIPTS", "latest_run_with_model", "main", "register_team_algos", "require_plots_extra"]

#: ``sb3-teampref <script>`` -> (rl_zoo3 module, function; ``None``: the module is a script).
SCRIPTS: dict[str, tuple[str, str | None]] = {
    "train": ("rl_zoo3.train", "train"),
    "enjoy": ("rl_zoo3.enjoy", "enjoy"),
    "record_video": ("rl_zoo3.record_video", None),
    "plot_train": ("rl_zoo3.plots.plot_train", "plot_train"),
    "plot_from_file": ("rl_zoo3.plots.plot_from_file", "plot_from_file"),
    "all_plots": ("rl_zoo3.plots.all_plots", "all_plots"),
}
PLOT_SCRIPTS = ("plot_train", "plot_from_file", "all_plots")  # need the [plots] extra, take no --algo default
DEFAULT_ALGO = "team_pbrl_sac"


def register_team_algos() -> None:
    """Register TeamPbrlSAC's keys in rl_zoo3 (``ALGOS``, sampler, converter); idempotent."""
    import rl_zoo3
    import rl_zoo3.hyperparams_opt
    import rl_zoo3.train
    import rl_zoo3.utils

    from sb3_teampref import TeamPbrlSAC
    from sb3_teampref.zoo.exp_manager import ALGO_METHODS, TeamExperimentManager, accept_bare_words
    from sb3_teampref.zoo.hyperparams_opt import convert_team_pbrl_sac_params, sample_team_pbrl_sac_params

    for key in ALGO_METHODS:
        rl_zoo3.utils.ALGOS[key] = TeamPbrlSAC  # the same dict as rl_zoo3.ALGOS
        rl_zoo3.hyperparams_opt.HYPERPARAMS_SAMPLER[key] = sample_team_pbrl_sac_params
        rl_zoo3.hyperparams_opt.HYPERPARAMS_CONVERTER[key] = convert_team_pbrl_sac_params
    # train() builds its manager by this module-level name; the subclass changes nothing for
    # rl_zoo3's own algorithms.
    rl_zoo3.train.ExperimentManager = TeamExperimentManager
    accept_bare_words()  # --env-kwargs human_policies:flexible, without inner quotes
    assert rl_zoo3.ALGOS is rl_zoo3.utils.ALGOS


def _with_real_human(create_test_env: Callable[..., Any], argv: Sequence[str]) -> Callable[..., Any]:
    """``create_test_env`` that shows a team with the real human (``access_budget=1``).

    A model trained with access budget 0 would otherwise be replayed with a random human.
    ``--env-kwargs access_budget:X`` on the command line still wins.
    """
    from rl_zoo3.utils import StoreDict

    from sb3_teampref.envs.registry import DOMAINS

    parser = argparse.ArgumentParser(add_help=False, allow_abbrev=False)
    parser.add_argument("--env-kwargs", nargs="+", action=StoreDict, default={})
    given = parser.parse_known_args(list(argv))[0].env_kwargs or {}

    def wrapped(env_id: Any, *args: Any, env_kwargs: dict[str, Any] | None = None, **kwargs: Any) -> Any:
        if getattr(env_id, "gym_id", str(env_id)) in DOMAINS and "access_budget" not in given:
            env_kwargs = {**(env_kwargs or {}), "access_budget": 1.0}
            print("The team plays with the real human (access_budget=1.0; --env-kwargs access_budget:X changes it)")
        return create_test_env(env_id, *args, env_kwargs=env_kwargs, **kwargs)

    return wrapped


def latest_run_with_model(
    folder: str,
    algo: str,
    env_name: str,
    load_best: bool = False,
    load_checkpoint: int | None = None,
    load_last_checkpoint: bool = False,
) -> tuple[int, list[str]] | None:
    """The latest ``<folder>/<algo>/<env_name>_N`` run that holds the model asked for.

    rl_zoo3 takes the highest ``N`` whether it holds a model or not, so a run folder left
    empty (by ``-optimize``, or by a failed run of an older version) stops ``enjoy``.

    :param folder: the log folder (rl_zoo3's ``-f``).
    :param algo: the algorithm key, e.g. ``"team_pbrl_sac"``.
    :param env_name: the env id as rl_zoo3 names its folders, e.g. ``"MAHalfCheetah-v0"``.
    :param load_best: look for ``best_model.zip`` (rl_zoo3's ``--load-best``).
    :param load_checkpoint: look for this checkpoint's steps (``--load-checkpoint``).
    :param load_last_checkpoint: look for any checkpoint (``--load-last-checkpoint``).
    :return: ``(N, the names of the later run folders skipped)``, or ``None`` when there is
        no run folder at all.
    :raises FileNotFoundError: when there are run folders but none holds the model.
    """
    from rl_zoo3.utils import get_model_path

    prefix, log_path = f"{env_name}_", Path(folder) / algo
    runs = [p.name[len(prefix) :] for p in log_path.iterdir() if p.name.startswith(prefix)] if log_path.is_dir() else []
    run_ids = sorted((int(run) for run in runs if run.isdigit()), reverse=True)
    for i, run_id in enumerate(run_ids):
        try:
            get_model_path(run_id, folder, algo, env_name, load_best, load_checkpoint, load_last_checkpoint)
        except (AssertionError, ValueError):
            continue
        return run_id, [f"{prefix}{skipped}" for skipped in run_ids[:i]]
    if not run_ids:
        return None
    names = ", ".join(f"{prefix}{run_id}" for run_id in run_ids)
    raise FileNotFoundError(f"none of the run folders under {log_path} ({names}) holds a model for {env_name}")


def _with_latest_model(script: str, flags: list[str]) -> list[str]:
    """``flags`` with ``--exp-id`` set to the latest run that holds a model (enjoy, record_video).

    An ``--exp-id`` the user gave is kept as given; so are flags rl_zoo3 rejects later.
    """
    from rl_zoo3.utils import EnvironmentName

    parser = argparse.ArgumentParser(add_help=False, allow_abbrev=False)
    parser.add_argument("--env", type=EnvironmentName, default="CartPole-v1")
    parser.add_argument("-f", "--folder", default="rl-trained-agents")
    parser.add_argument("--algo", default=DEFAULT_ALGO)
    parser.add_argument("--exp-id", type=int, default=0)
    parser.add_argument("--load-best", action="store_true")
    parser.add_argument("--load-checkpoint", type=int)
    parser.add_argument("--load-last-checkpoint", action="store_true")
    try:
        args = parser.parse_known_args(flags)[0]
    except SystemExit:  # a malformed flag: rl_zoo3's own parser says what is wrong
        return flags
    if args.exp_id != 0:
        return flags
    try:
        found = latest_run_with_model(
            args.folder, args.algo, args.env, args.load_best, args.load_checkpoint, args.load_last_checkpoint
        )
    except FileNotFoundError as error:
        raise SystemExit(f"sb3-teampref {script}: {error}") from None
    if found is None:
        return flags
    run_id, skipped = found
    note = f" (skipping {', '.join(skipped)}: no model)" if skipped else ""
    print(f"Loading the latest run with a model: {Path(args.folder) / args.algo / f'{args.env}_{run_id}'}{note}")
    return ["--exp-id", str(run_id), *flags]  # first, so that a later --exp-id wins


def require_plots_extra(script: str) -> None:
    """Exit with the install command when the ``[plots]`` extra is missing.

    :param script: the command that needs it, for the message.
    """
    try:
        importlib.import_module("seaborn")  # with pandas and matplotlib
    except ImportError:
        raise SystemExit(f"sb3-teampref {script} needs the plots extra: pip install 'sb3_teampref[plots]'") from None


def main(argv: Sequence[str] | None = None) -> None:
    """Run one rl_zoo3 script with TeamPbrlSAC registered.

    ``sb3-teampref`` (:func:`sb3_teampref.cli.main`) hands its rl_zoo3 commands (:data:`SCRIPTS`)
    to this function; any other verb goes the other way, to :func:`sb3_teampref.cli.main`, so
    that an ``sb3-teampref`` script installed when this was the entry point runs every verb.

    :param argv: ``[script, *rl_zoo3 flags]``; default ``sys.argv[1:]``.
    """
    argv = list(sys.argv[1:] if argv is None else argv)
    if not argv or argv[0] not in SCRIPTS:
        # An install made before the command moved to the CLI layer has its ``sb3-teampref``
        # script pointing here: hand every other verb (``experiment``, ``study``, ``plot_runs``, ``-h``, or
        # none) to the command, looked up by name so that ``zoo`` imports nothing above it.
        importlib.import_module("sb3_teampref.cli").main(argv)
        return
    script, flags = argv[0], argv[1:]
    module_name, function = SCRIPTS[script]
    if script in PLOT_SCRIPTS:
        require_plots_extra(script)
    register_team_algos()
    if script not in PLOT_SCRIPTS and not any(flag == "--algo" or flag.startswith("--algo=") for flag in flags):
        flags = ["--algo", DEFAULT_ALGO, *flags]
    sys.argv = [f"sb3-teampref {script}", *flags]
    import rl_zoo3.utils

    if script in ("enjoy", "record_video"):
        flags = _with_latest_model(script, flags)
        sys.argv = [f"sb3-teampref {script}", *flags]
        rl_zoo3.utils.create_test_env = _with_real_human(rl_zoo3.utils.create_test_env, flags)
    if function is None:
        runpy.run_module(module_name, run_name="__main__", alter_sys=True)
        return
    module = importlib.import_module(module_name)
    if hasattr(module, "create_test_env"):
        module.create_test_env = rl_zoo3.utils.create_test_env
    try:
        if script == "train":
            _train(module, flags)
        else:
            getattr(module, function)()
    except ZooConfigError as error:  # a bad file, -params or --storage: the message, not a traceback
        raise SystemExit(f"sb3-teampref {script}: {error}") from None


def _train(module: Any, flags: list[str]) -> None:
    """rl_zoo3's ``train()`` with the heartbeat flags taken out and handed to the manager."""
    from sb3_teampref.zoo.distributed import HEARTBEAT_PARSER, parse_heartbeat_flags
    from sb3_teampref.zoo.exp_manager import TeamExperimentManager

    heartbeat, flags = parse_heartbeat_flags(flags)
    sys.argv = [sys.argv[0], *flags]
    module.ExperimentManager = functools.partial(TeamExperimentManager, heartbeat=heartbeat)
    try:
        module.train()
    except SystemExit as done:
        if done.code in (0, None) and any(flag in ("-h", "--help") for flag in flags):
            print("\n" + HEARTBEAT_PARSER.format_help().split("\n", 2)[-1].strip())  # without its usage line
        raise
    finally:
        module.ExperimentManager = TeamExperimentManager


if __name__ == "__main__":
    main()
