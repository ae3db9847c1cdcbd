"""``sb3-teampref plot_runs``: learning curves of zoo runs, a line per condition and method.

::

    sb3-teampref plot_runs -f logs --env MAHalfCheetah-v0 -o curves.png

rl_zoo3's ``all_plots`` averages every run under ``-f`` into one curve, whatever its env kwargs.
Here each ``<folder>/<algo>/<env>_N`` run that holds an ``evaluations.npz`` (rl_zoo3's
EvalCallback) is one curve, and its group is the run's condition (its env kwargs, read from the
saved ``<env>/config.yml``, else ``args.yml``: a named condition of the experiment grids such as
``specified`` or ``no_access`` where they match one) and its method (the config's ``method``,
else the algo key). The figure draws a line per group, mean +/- std over its runs, in the style
of the grid's report (:mod:`sb3_teampref.experiments.report`). Evaluation uses the real human
(access budget 1), so the curves are true team returns. Needs the ``[plots]`` extra.
"""

from __future__ import annotations

import argparse
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from sb3_teampref.envs.conditions import CONDITIONS
from sb3_teampref.envs.registry import DOMAINS

__all__ = ["RUN_COLUMNS", "main", "plot_curves", "plot_zoo_runs", "run_condition", "run_groups", "zoo_runs"]

#: The columns of :func:`zoo_runs`: one row per run and evaluation.
RUN_COLUMNS = ("env_id", "condition", "method", "seed", "timestep", "return_mean", "run")


class _ConfigLoader(yaml.SafeLoader):
    """Reads rl_zoo3's saved ``config.yml``/``args.yml`` (OrderedDicts, tuples) without running code."""


_ConfigLoader.add_constructor(
    "tag:yaml.org,2002:python/object/apply:collections.OrderedDict",
    lambda loader, node: dict(loader.construct_sequence(node, deep=True)[0]),
)
_ConfigLoader.add_constructor(
    "tag:yaml.org,2002:python/tuple", lambda loader, node: tuple(loader.construct_sequence(node, deep=True))
)


def _read_config(path: Path) -> dict[str, Any]:
    if not path.is_file():
        return {}
    try:
        return dict(yaml.load(path.read_text(), Loader=_ConfigLoader) or {})
    except yaml.YAMLError as error:
        raise ValueError(f"cannot read {path}: {str(error).splitlines()[0]}") from None


def run_condition(env_id: str, env_kwargs: Mapping[str, Any] | None) -> str:
    """The name of a run's condition: a grid condition's name where its env kwargs match one.

    :param env_id: the run's env id, e.g. ``"MAHalfCheetah-v0"``.
    :param env_kwargs: the env kwargs the run trained with.
    :return: e.g. ``"specified"``, ``"no_access"``, ``"flexible"``, or the env kwargs written
        out (``"access_budget=0.3"``) for any other setting.
    """
    kwargs = dict(env_kwargs or {})
    if env_id in DOMAINS:
        team = {"human_policies": kwargs.get("human_policies"), "access_budget": float(kwargs.get("access_budget", 1.0))}
        if set(kwargs) <= set(team):
            for name, per_family in CONDITIONS.items():
                condition = per_family[DOMAINS[env_id].family]
                if team == {"human_policies": condition.get("human_policies"), "access_budget": condition["access_budget"]}:
                    return name
    return ", ".join(f"{key}={value}" for key, value in sorted(kwargs.items())) or "default"


def zoo_runs(folder: str | Path, env_id: str, algos: Sequence[str] | None = None):
    """Every evaluation of every zoo run of one env under a log folder, as a pandas ``DataFrame``.

    :param folder: rl_zoo3's log folder (``-f``), holding ``<algo>/<env_id>_N`` runs.
    :param env_id: the env id, e.g. ``"MAHalfCheetah-v0"``.
    :param algos: the algo folders to read; default: all of them.
    :return: a table with :data:`RUN_COLUMNS`, one row per run and evaluation step; runs
        without ``evaluations.npz`` (``--eval-freq -1``, an empty run folder) are left out.
    :raises FileNotFoundError: when the folder, or an algo folder asked for, does not exist.
    """
    import pandas as pd

    folder = Path(folder)
    if not folder.is_dir():
        raise FileNotFoundError(f"log folder {str(folder)!r} does not exist")
    algo_dirs = sorted(p for p in folder.iterdir() if p.is_dir()) if algos is None else [folder / a for a in algos]
    rows = []
    for algo_dir in algo_dirs:
        if not algo_dir.is_dir():
            raise FileNotFoundError(
                f"no algo folder {str(algo_dir)!r}; {folder} holds {sorted(p.name for p in folder.iterdir())}"
            )
        for run in sorted(algo_dir.glob(f"{env_id}_*")):
            evaluations = run / "evaluations.npz"
            if not run.name[len(env_id) + 1 :].isdigit() or not evaluations.is_file():
                continue
            args = _read_config(run / env_id / "args.yml")
            config = _read_config(run / env_id / "config.yml")
            env_kwargs = config.get("env_kwargs", args.get("env_kwargs"))
            condition = run_condition(env_id, env_kwargs)
            method = str(config.get("method", algo_dir.name))
            with np.load(evaluations) as data:
                timesteps, returns = data["timesteps"], data["results"].mean(axis=1)
            rows += [
                (env_id, condition, method, args.get("seed"), int(t), float(r), str(run))
                for t, r in zip(timesteps, returns, strict=True)
            ]
    return pd.DataFrame(rows, columns=list(RUN_COLUMNS))


def run_groups(df) -> dict[tuple[str, str], list[str]]:
    """The curves :func:`plot_zoo_runs` draws: ``(condition, method)`` -> the runs averaged into it.

    :param df: a :func:`zoo_runs` table.
    """
    return {key: sorted(sub.run.unique()) for key, sub in df.groupby(["condition", "method"], sort=True)}


def plot_curves(ax, df, env_id: str, condition: str, method: str, column: str = "return_mean", **style: Any) -> bool:
    """Draw one group's evaluations on ``ax``: mean over seeds per timestep, +/- std shaded.

    :param ax: a matplotlib axis.
    :param df: a results table: a grid's (:func:`~sb3_teampref.experiments.report.collect_results`)
        or the zoo runs' (:func:`zoo_runs`).
    :param env_id: the group's env, ``condition`` and ``method``.
    :param column: what to draw: ``return_mean`` (the evaluations, with the real human) or
        ``training_return_mean`` (the training episodes, with the human who acted).
    :param style: matplotlib line style; ``label`` gets the seed count appended.
    :return: whether the group has any value to draw.
    """
    sub = df[(df.env_id == env_id) & (df.condition == condition) & (df.method == method) & df[column].notna()]
    if sub.empty:
        return False
    grouped = sub.groupby("timestep")[column]
    mean, std, n = grouped.mean(), grouped.std(ddof=0).fillna(0), grouped.count()
    label = style.pop("label")
    ax.plot(mean.index, mean.to_numpy(), label=f"{label} (n={n.max()})", **style)
    ax.fill_between(mean.index, (mean - std).to_numpy(), (mean + std).to_numpy(), alpha=0.15, color=style.get("color"))
    return True


def plot_zoo_runs(df, env_id: str, path: str | Path) -> dict[tuple[str, str], list[str]]:
    """Draw a line per condition and method, mean +/- std over runs, into one image.

    :param df: a :func:`zoo_runs` table.
    :param env_id: the env id, for the title.
    :param path: the image file; its suffix picks the format (``.png``, ``.pdf``, ``.svg``).
    :return: :func:`run_groups` of ``df``, the lines drawn.
    :raises ValueError: when ``df`` holds no evaluation.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    groups = run_groups(df)
    if not groups:
        raise ValueError(f"no evaluations to plot for {env_id}")
    fig, ax = plt.subplots(figsize=(6, 4))
    for i, (condition, method) in enumerate(groups):
        plot_curves(ax, df, env_id, condition, method, color=f"C{i}", label=f"{method}, {condition}")
    ax.set_title(env_id, fontsize=9)
    ax.set_xlabel("env steps")
    ax.set_ylabel("true team return (real human)")
    ax.legend(fontsize=7)
    fig.tight_layout()
    Path(path).parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return groups


def main(argv: Sequence[str] | None = None) -> None:
    """``sb3-teampref plot_runs``: read the runs, draw the image, print a line per curve.

    :param argv: the flags; default ``sys.argv[2:]`` as argparse takes them.
    """
    parser = argparse.ArgumentParser(prog="sb3-teampref plot_runs", description=__doc__.split("\n\n")[0])
    parser.add_argument("-f", "--folder", default="logs", help="rl_zoo3's log folder (default: logs)")
    parser.add_argument("--env", required=True, help="env id, e.g. MAHalfCheetah-v0")
    parser.add_argument("--algo", nargs="+", help="algo folders to read (default: all)")
    parser.add_argument("-o", "--output", help="image file (default: <env>.png)")
    args = parser.parse_args(argv)
    try:
        df = zoo_runs(args.folder, args.env, args.algo)
    except (FileNotFoundError, ValueError) as error:
        raise SystemExit(f"sb3-teampref plot_runs: {error}") from None
    if df.empty:
        raise SystemExit(
            f"sb3-teampref plot_runs: no {args.env} run under {args.folder} has an evaluations.npz (train with --eval-freq > 0)"
        )
    output = Path(args.output or f"{args.env}.png")
    groups = plot_zoo_runs(df, args.env, output)
    for (condition, method), runs in groups.items():
        sub = df[(df.condition == condition) & (df.method == method)]
        last = sub.timestep.max()
        final = sub[sub.timestep == last].return_mean
        print(f"{method}, {condition}: {len(runs)} run(s), step {last}: {final.mean():.1f} +/- {final.std(ddof=0):.1f}")
    print(f"Saved {output}")
