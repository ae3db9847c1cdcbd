"""Bad input at every public entry point (issue 17, item 5): one table.

Each row is a bad input and the error it must end in: the message names the bad value and what
was expected, the error comes before any work (no env stepped, no run folder, no label file),
and nothing in the test's folder is created or changed. More rows of the same kind, for entry
points with many keys of their own, live beside their code's tests:
``test_zoo.py::test_bad_zoo_config_fails_naming_the_value`` (YAML entries),
``test_zoo.py::test_cli_checks_flags_before_any_work`` (``sb3-teampref train`` flags) and
``test_experiments.py::test_a_bad_spec_stops_before_anything_runs_naming_the_value`` (grid specs).
"""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest
import yaml
from stable_baselines3 import SAC

from sb3_teampref import PreferenceDataset, TeamPbrlSAC
from sb3_teampref.algorithms.checkpoint import TeamCheckpointCallback, load_checkpoint
from sb3_teampref.experiments.cli import main as experiment_main
from sb3_teampref.experiments.spec import ExperimentSpecError, load_spec
from sb3_teampref.zoo.config import ZooConfigError, validate_zoo_config

CHEETAH = "MAHalfCheetah"
#: Learns until the first session within a second: where a teacher's labels are checked.
QUICK = dict(learning_starts=10, unsupervised_steps=0, segment_length=5, queries_per_session=2, max_labels=4, buffer_size=200)


def _human_of_wrong_shape(obs):
    return np.zeros(2)


def _labels(value):
    """A callable teacher that answers every query with ``value``."""
    return lambda queries: np.full(len(queries), value)


def model(**kwargs):
    return lambda tmp: TeamPbrlSAC(kwargs.pop("env", CHEETAH), **kwargs)


def teaching(teacher):
    """Train until the first session with ``teacher``, the label file in the test's folder."""

    def run(tmp):
        agent = TeamPbrlSAC(CHEETAH, seed=0, teacher=teacher, preferences_path=str(tmp / "labels.npz"), **QUICK)
        try:
            agent.learn(100)
        finally:
            agent.env.close()

    return run


def dataset_file(content: bytes | None, name: str = "labels.npz"):
    """``PreferenceDataset.load`` on a file holding ``content`` (``None``: no file)."""

    def prepare(tmp: Path) -> None:
        if content is not None:
            (tmp / name).write_bytes(content)

    return prepare, lambda tmp: PreferenceDataset.load(tmp / name)


def foreign_npz(tmp: Path) -> None:
    np.savez(tmp / "labels.npz", weights=np.zeros(3))


def truncated_npz(tmp: Path) -> None:
    data = PreferenceDataset(5, 17, 6)
    data.save(tmp / "whole.npz")
    (tmp / "labels.npz").write_bytes((tmp / "whole.npz").read_bytes()[:200])


def spec_file(**change):
    """A one-cell grid spec with ``change`` written to the test's folder, then loaded."""
    spec = dict(envs=["MAHopper-v0"], conditions=["specified"], methods=["pebble"], seeds=[0], n_timesteps=500)
    spec.update(eval_freq=250, eval_episodes=1, profile="cpu", references=[])
    spec.update(change)

    def prepare(tmp: Path) -> None:
        (tmp / "grid.yml").write_text(yaml.safe_dump(spec))

    return prepare, lambda tmp: load_spec(tmp / "grid.yml")


def checkpoint_without_buffer(tmp: Path) -> None:
    agent = TeamPbrlSAC(CHEETAH, seed=0, buffer_size=100)
    agent.save(tmp / "rl_model_0_steps.zip")
    agent.env.close()


def nothing(tmp: Path) -> None:
    pass


def zoo_cli(*flags: str):
    cli = str(Path(sys.executable).parent / "sb3-teampref")

    def run(tmp: Path) -> None:
        command = [cli, "train", "--env", "MAHalfCheetah-v0", "-n", "100", "-f", "logs", "--num-threads", "1", *flags]
        result = subprocess.run(command, cwd=tmp, capture_output=True, text=True, timeout=180)
        assert "Traceback" not in result.stderr, result.stderr[-3000:]
        if result.returncode != 0:
            raise SystemExit(result.stderr.strip().splitlines()[-1])

    return run


# (id, prepare the inputs in tmp, the bad call, the error, a pattern naming value and expectation)
CASES = [
    # ---- TeamPbrlSAC arguments
    ("env id", nothing, model(env="MAWalrus"), ValueError, r"Unknown env id 'MAWalrus'. sb3_teampref registers: \['MAAnt-v0'"),
    ("env type", nothing, model(env=42), TypeError, r"env must be a team env id, a TeamEnv .* got 42"),
    ("env not a team", nothing, lambda tmp: TeamPbrlSAC(gym.make("CartPole-v1")), TypeError, "needs a TeamEnv"),
    (
        "policy first",
        nothing,
        lambda tmp: TeamPbrlSAC("MlpPolicy"),
        TypeError,
        r"env first: TeamPbrlSAC\(env, policy='MlpPolicy'\)",
    ),
    (
        "method",
        nothing,
        model(method="pebbel"),
        ValueError,
        r"unknown method 'pebbel'; did you mean 'pebble'\? \(choose one of \['pebble', 'rune', 'surf'\]\)",
    ),
    (
        "access_budget range",
        nothing,
        model(access_budget=1.5),
        ValueError,
        r"access_budget must be a number in \[0, 1\], got 1.5",
    ),
    ("access_budget sign", nothing, model(access_budget=-0.1), ValueError, r"in \[0, 1\], got -0.1"),
    ("access_budget type", nothing, model(access_budget="half"), ValueError, r"in \[0, 1\], got 'half'"),
    (
        "human of wrong dim",
        nothing,
        model(human_policies=_human_of_wrong_shape),
        ValueError,
        r"shape \(2,\).*expected shape \(3,\)",
    ),
    ("human oracle name", nothing, model(human_policies="no_such_oracle"), (ValueError, FileNotFoundError), "no_such_oracle"),
    ("human file missing", nothing, model(human_policies="missing.npz"), FileNotFoundError, "'missing.npz' does not exist"),
    (
        "flexible on one oracle",
        nothing,
        model(env="MAHopper", human_policies="flexible"),
        ValueError,
        "ships a single human oracle",
    ),
    ("human_after_budget", nothing, model(human_after_budget="bcc"), ValueError, r"one of \['random', 'bc'\], got 'bcc'"),
    (
        "human_model_kwargs",
        nothing,
        model(human_after_budget="bc", access_budget=0.5, human_model_kwargs={"lr": 1}),
        TypeError,
        r"'lr'; it takes \['net_arch'",
    ),
    (
        "segment_length too long",
        nothing,
        model(segment_length=1001),
        ValueError,
        "segment_length=1001 is longer than the episode limit of 1000",
    ),
    ("segment_length zero", nothing, model(segment_length=0), ValueError, "segment_length must be a positive integer, got 0"),
    (
        "segment_length float",
        nothing,
        model(segment_length=2.5),
        ValueError,
        "segment_length must be a positive integer, got 2.5",
    ),
    ("learning_starts", nothing, model(learning_starts=-1), ValueError, "learning_starts must be a non-negative integer, got -1"),
    ("ensemble_size", nothing, model(ensemble_size=0), ValueError, "ensemble_size must be a positive integer, got 0"),
    (
        "budget below a session",
        nothing,
        model(queries_per_session=20, max_labels=10),
        ValueError,
        "queries_per_session=20 is more than the max_labels=10",
    ),
    ("query_window", nothing, model(query_window=0), ValueError, "query_window must be a positive integer, got 0"),
    ("rune_decay", nothing, model(rune_decay=1.5), ValueError, r"rune_decay must be in \[0, 1\), got 1.5"),
    ("surf_tau", nothing, model(method="surf", surf_tau=1.5), ValueError, r"surf_tau must be in \[0.5, 1\], got 1.5"),
    (
        "reward_learning_rate",
        nothing,
        model(reward_learning_rate=-1),
        ValueError,
        "reward_learning_rate must be a number > 0, got -1",
    ),
    ("sampler name", nothing, model(query_sampler="psychic"), ValueError, r"'psychic'; choose one of \['disagreement'"),
    ("teacher name", nothing, model(teacher="lazy"), ValueError, r"teacher 'lazy'; choose one of \['equal'"),
    (
        "teacher_kwargs",
        nothing,
        model(teacher_kwargs={"eps_mistak": 0.1}),
        ValueError,
        r"\['eps_mistak'\]; ScriptedTeacher takes beta",
    ),
    ("SB3 keyword typo", nothing, model(gama=0.9), TypeError, "unexpected keyword argument 'gama'; did you mean 'gamma'"),
    (
        "labels folder missing",
        nothing,
        model(preferences_path="no/such/labels.npz"),
        ValueError,
        "'no/such/labels.npz' must be a file in an existing folder",
    ),
    # ---- gym.make kwargs
    ("make access_budget", nothing, lambda tmp: gym.make("MAHalfCheetah-v0", access_budget=2), ValueError, r"in \[0, 1\], got 2"),
    (
        "make keyword typo",
        nothing,
        lambda tmp: gym.make("MAHalfCheetah-v0", acess_budget=0.5),
        TypeError,
        "'acess_budget'; did you mean 'access_budget'",
    ),
    (
        "make human_after_budget",
        nothing,
        lambda tmp: gym.make("MAHalfCheetah-v0", human_after_budget="bcc"),
        ValueError,
        "got 'bcc'",
    ),
    # ---- a teacher's labels (checked before any is stored: no label file)
    (
        "teacher label 0.7",
        nothing,
        teaching(_labels(0.7)),
        ValueError,
        r"label 0\.7 for query 0: a label is 0 \(first segment preferred\), 1",
    ),
    ("teacher label -1", nothing, teaching(_labels(-1.0)), ValueError, r"label -1 for query 0: a label is 0"),
    (
        "teacher wrong shape",
        nothing,
        teaching(lambda queries: np.zeros(len(queries) + 1)),
        ValueError,
        r"shape \(3,\) for 2 queries; expected \(2,\)",
    ),
    # ---- label files
    ("labels missing", *dataset_file(None), FileNotFoundError, "labels.npz"),
    (
        "labels text",
        *dataset_file(b"not an archive"),
        ValueError,
        r"labels\.npz: not a whole preference dataset written by PreferenceDataset\.save",
    ),
    (
        "labels foreign",
        foreign_npz,
        lambda tmp: PreferenceDataset.load(tmp / "labels.npz"),
        ValueError,
        "labels.npz: not a whole preference dataset",
    ),
    (
        "labels truncated",
        truncated_npz,
        lambda tmp: PreferenceDataset.load(tmp / "labels.npz"),
        ValueError,
        "labels.npz: not a whole preference dataset",
    ),
    # ---- checkpoints
    (
        "checkpoint without buffer",
        checkpoint_without_buffer,
        lambda tmp: load_checkpoint(tmp / "rl_model_0_steps.zip"),
        FileNotFoundError,
        r"replay buffer file .*rl_model_replay_buffer_0_steps\.pkl does not exist",
    ),
    (
        "checkpoint of SAC with labels",
        nothing,
        lambda tmp: load_checkpoint(tmp / "model.zip", env=CHEETAH, preferences_path=tmp / "l.npz", learner=SAC),
        ValueError,
        r"\{'preferences_path': .*l\.npz'\)\}: a SAC checkpoint has no labels",
    ),
    (
        "checkpoint of SAC without env",
        nothing,
        lambda tmp: load_checkpoint(tmp / "model.zip", learner=SAC),
        ValueError,
        "env=None: a SAC checkpoint resumes on an env given here",
    ),
    (
        "checkpoint every 0 steps",
        nothing,
        lambda tmp: TeamCheckpointCallback(0, tmp / "ckpt"),
        ValueError,
        "save_freq must be a positive integer .* got 0",
    ),
    # ---- YAML entries
    (
        "yaml max_labels",
        nothing,
        lambda tmp: validate_zoo_config({"MAHalfCheetah-v0": {"max_labels": -5}}),
        ZooConfigError,
        "MAHalfCheetah-v0: max_labels must be a positive integer, got -5",
    ),
    (
        "yaml session budget",
        nothing,
        lambda tmp: validate_zoo_config({"MAHalfCheetah-v0": {"queries_per_session": 50, "max_labels": 10}}),
        ZooConfigError,
        "queries_per_session=50 is more than the max_labels=10 labels left",
    ),
    (
        "yaml teacher",
        nothing,
        lambda tmp: validate_zoo_config({"MAHalfCheetah-v0": {"teacher": "lazy"}}),
        ZooConfigError,
        r"unknown teacher 'lazy' \(choose one of",
    ),
    (
        "yaml sampler",
        nothing,
        lambda tmp: validate_zoo_config({"MAHalfCheetah-v0": {"query_sampler": "psychic"}}),
        ZooConfigError,
        r"unknown query_sampler 'psychic' \(choose one of",
    ),
    # ---- grid specs and the experiment CLI
    ("spec seeds", *spec_file(seeds="zero"), ExperimentSpecError, "seeds='zero' must be list"),
    ("spec eval_freq", *spec_file(eval_freq=0), ExperimentSpecError, "eval_freq must be a positive integer, got 0"),
    (
        "experiment spec name",
        nothing,
        lambda tmp: experiment_main(["status", "figure44"]),
        SystemExit,
        "no shipped experiment spec 'figure44'; did you mean 'figure4'",
    ),
    # ---- sb3-teampref train flags (a subprocess: rl_zoo3 patches Gymnasium on import)
    (
        "train -i without buffer",
        checkpoint_without_buffer,
        zoo_cli("-i", "rl_model_0_steps.zip"),
        SystemExit,
        r"replay buffer file .*rl_model_replay_buffer_0_steps\.pkl does not exist",
    ),
]


def _snapshot(folder: Path) -> dict[str, bytes]:
    """Every file under ``folder`` but MuJoCo's own warning log (``MUJOCO_LOG.TXT``, see README)."""
    files = (p for p in sorted(folder.rglob("*")) if p.is_file() and p.name != "MUJOCO_LOG.TXT")
    return {str(p.relative_to(folder)): p.read_bytes() for p in files}


@pytest.mark.parametrize(("prepare", "call", "error", "pattern"), [case[1:] for case in CASES], ids=[case[0] for case in CASES])
def test_bad_input_stops_naming_the_value_with_nothing_written(tmp_path, monkeypatch, prepare, call, error, pattern):
    monkeypatch.chdir(tmp_path)  # relative paths in the rows land here too
    prepare(tmp_path)
    before = _snapshot(tmp_path)
    with pytest.raises(error, match=pattern):
        call(tmp_path)
    assert _snapshot(tmp_path) == before, "a bad input left files behind or changed one"


def test_the_table_has_thirty_rows_over_every_entry_point():
    assert len(CASES) >= 30 and len({case[0] for case in CASES}) == len(CASES)
