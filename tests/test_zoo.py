"""RL Zoo integration: the sb3-teampref CLI over rl_zoo3, the zoo_configs/ files, Optuna search.

Everything that imports rl_zoo3 runs in a subprocess: rl_zoo3 patches Gymnasium's TimeLimit on
import, and the rest of the suite must run on stock Gymnasium.
"""

import ast
import json
import os
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import optuna
import pytest
import torch as th
import yaml
from stable_baselines3.common.save_util import load_from_zip_file

from sb3_teampref import DOMAINS, TeamPbrlSAC
from sb3_teampref.zoo import PROFILES, ZOO_KEYS, ZooConfigError, validate_zoo_config, zoo_config_path
from sb3_teampref.zoo.plots import main as plots_main
from sb3_teampref.zoo.plots import run_groups, zoo_runs

ROOT = Path(__file__).parents[1]
CLI = str(Path(sys.executable).parent / "sb3-teampref")
# A schedule that reaches feedback sessions within a few hundred steps.
TINY = ["learning_starts:100", "unsupervised_steps:50", "feedback_freq:100", "queries_per_session:5", "max_labels:100"]
#: TINY with a few reward-model epochs a session and SAC networks of 2 x 32 with batch 32: the tests
#: of the zoo's plumbing, not of the reward model or SAC (SURF's 50 epochs took 13 of a 200-step
#: run's 42 s).
TINY_TRAIN = [*TINY, "reward_epochs:5", "batch_size:32", "policy_kwargs:dict(net_arch=[32,32])"]


def cli(*args, cwd, check=True, timeout=300, env=None):
    threads = ["--num-threads", "1"] if args[0] in ("train", "enjoy") else []
    result = subprocess.run([CLI, *args, *threads], cwd=cwd, capture_output=True, text=True, timeout=timeout, env=env)
    if check and result.returncode != 0:
        raise AssertionError(f"sb3-teampref {' '.join(args)} failed:\n{result.stdout[-3000:]}\n{result.stderr[-3000:]}")
    return result


def journal(path):
    return optuna.storages.JournalStorage(optuna.storages.journal.JournalFileBackend(str(path)))


def python_json(code, cwd):
    """Run ``code`` in a fresh interpreter; it prints one JSON line last."""
    out = subprocess.run([sys.executable, "-c", textwrap.dedent(code)], cwd=cwd, capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr[-3000:]
    return json.loads(out.stdout.strip().splitlines()[-1])


# ---------------------------------------------------------------------- commands refused, in one interpreter
#: Flags refused before any work, each with the message it must get.
FLAG_REFUSALS = [
    (["-params", "method:'pebbel'"], "unknown method 'pebbel'; did you mean 'pebble'"),
    (["-params", "method:pebbel"], "unknown method 'pebbel'; did you mean 'pebble'"),  # a bare word is a string
    (["--env-kwargs", "human_policies:'missing.npz'"], "Human policy file 'missing.npz' does not exist"),
    (["--env-kwargs", "acess_budget:0.5"], "unknown env keyword argument 'acess_budget'; did you mean 'access_budget'"),
    (["--eval-env-kwargs", "human_policies:halfcheetah_sed1"], "did you mean 'halfcheetah_seed1'"),
    (["--env-kwargs", "access_budget:0.5.0"], "'0.5.0' is not a Python value; quote a string as access_budget:\"'0.5.0'\""),
]
THREAD = ["--num-threads", "1"]  # what ``cli`` adds to train and enjoy
#: Flags that build the env (unquoted ``flexible``), then a model that refuses its segment length.
FAILING_RUN = ["--env-kwargs", "human_policies:flexible", "access_budget:0.0", "-params", "segment_length:2000"]
#: The ``sb3-teampref`` commands that fail (all but ``failed_run`` before any work), each from a
#: folder of its own: name -> (folder, argv). The ``refused`` fixture runs them.
REFUSED = {
    **{
        f"flags{i}": (f"flags{i}", ["train", "--env", "MAHalfCheetah-v0", "-n", "100", "-f", "logs", *flags, *THREAD])
        for i, (flags, _) in enumerate(FLAG_REFUSALS)
    },
    "enjoy": ("enjoy", ["enjoy", "--env", "MAHalfCheetah-v0", "-f", "logs", "--no-render", *THREAD]),
    "enjoy --exp-id": ("enjoy", ["enjoy", "--env", "MAHalfCheetah-v0", "-f", "logs", "--exp-id", "1", *THREAD]),
    "method key": (
        "method",
        [*"train --algo team_surf --env MAHalfCheetah-v0 -n 200 -f logs -params method:rune".split(), *THREAD],
    ),
    "max_labels": ("max_labels", ["train", "--env", "MAHalfCheetah-v0", "-params", "max_labels:'many'", *THREAD]),
    "failed run": (
        "failed_run",
        [*"train --env MAHalfCheetah-v0 -n 100 -f logs".split(), *FAILING_RUN, *THREAD],
    ),
}

#: ``sb3-teampref``'s entry point on each ``[folder, argv]`` of ``sys.argv[1]`` (JSON), one after
#: another in one interpreter, each from its folder; prints each one's exit status, stdout and
#: stderr as the interpreter would end the command (a ``SystemExit`` message or an uncaught
#: traceback on stderr), as one JSON line.
CLI_IN_ONE_PROCESS = """
import contextlib, io, json, os, sys, traceback
from sb3_teampref.cli import main
results = []
for folder, argv in json.loads(sys.argv[1]):
    os.chdir(folder)
    out, err, code = io.StringIO(), io.StringIO(), 0
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        try:
            main(argv)
        except SystemExit as exit_:
            code = exit_.code
            if code is not None and not isinstance(code, int):
                print(code, file=sys.stderr)
                code = 1
            code = code or 0
        except BaseException:
            traceback.print_exc()
            code = 1
    results.append(dict(returncode=code, stdout=out.getvalue(), stderr=err.getvalue()))
print(json.dumps(results))
"""


@pytest.fixture(scope="module")
def refused(tmp_path_factory):
    """Each of :data:`REFUSED`, in its order: name -> (folder, result), the result's
    ``returncode``, ``stdout`` and ``stderr`` as of a process. One interpreter for all of them
    (rl_zoo3 stays out of the test's process): a CLI process each paid Python's, torch's and
    rl_zoo3's imports eleven times."""
    root = tmp_path_factory.mktemp("refused")
    (root / "enjoy" / "logs" / "team_pbrl_sac" / "MAHalfCheetah-v0_1").mkdir(parents=True)  # a run without a model
    for folder, _ in REFUSED.values():
        (root / folder).mkdir(exist_ok=True)
    calls = [[str(root / folder), argv] for folder, argv in REFUSED.values()]
    command = [sys.executable, "-c", CLI_IN_ONE_PROCESS, json.dumps(calls)]
    done = subprocess.run(command, cwd=ROOT, capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, done.stderr[-3000:]
    results = json.loads(done.stdout.strip().splitlines()[-1])
    return {name: (root / folder, result) for (name, (folder, _)), result in zip(REFUSED.items(), results, strict=True)}


# ---------------------------------------------------------------------- zoo_configs/
@pytest.mark.parametrize("profile", sorted(PROFILES))
def test_every_zoo_config_entry_validates_and_builds_a_model(profile):
    path = zoo_config_path(profile)
    assert path.parent == ROOT / "zoo_configs"
    config = validate_zoo_config(path)
    assert set(config) == {*DOMAINS, "default"}  # every domain has an entry in both profiles; default: single agents
    for key, hyperparams in config.items():
        env_id = "HalfCheetah-v5" if key == "default" else key  # default: a single-agent team
        kwargs = {k: v for k, v in hyperparams.items() if k not in ZOO_KEYS}
        if "policy_kwargs" in kwargs:  # RL Zoo evaluates this string
            call = ast.parse(kwargs["policy_kwargs"], mode="eval").body
            kwargs["policy_kwargs"] = {kw.arg: ast.literal_eval(kw.value) for kw in call.keywords}
        kwargs["buffer_size"] = 1000  # keep the test light
        model = TeamPbrlSAC(env_id, **kwargs, **hyperparams.get("env_kwargs", {}))
        for name in ("segment_length", "feedback_freq", "queries_per_session", "max_labels", "unsupervised_steps", "method"):
            assert getattr(model, name) == hyperparams[name], (profile, env_id, name)
        assert model.access_budget == hyperparams.get("env_kwargs", {}).get("access_budget")
        assert model.action_split.has_human == (key != "default")
        model.env.close()


@pytest.mark.parametrize(
    "entry, message",
    [
        ({"Pendulm-v1": {}}, "unknown env id 'Pendulm-v1'"),
        (
            {"Hopper-v5": {"env_kwargs": {"access_budget": 0.1}}},
            "access_budget=0.1 needs a human, but Hopper-v5 is a single-agent",
        ),
        (
            {"Hopper-v5": {"env_kwargs": {"access_budget": 1.0}}},
            "Hopper-v5 is a single-agent team .no human.: leave out access_budget=1.0",
        ),
        ({"MAHalfCheetah": {}}, "did you mean 'MAHalfCheetah-v0'"),
        ({"MAHalfCheetah-v0": {"segment_lenght": 50}}, "unknown hyperparameter 'segment_lenght'; did you mean 'segment_length'"),
        ({"MAHalfCheetah-v0": {"segment_length": "50"}}, r"segment_length='50' \(str\) must be int"),
        ({"MAHalfCheetah-v0": {"reward_learning_rate": "fast"}}, "reward_learning_rate='fast'"),
        ({"MAHalfCheetah-v0": {"exploration_bonus": 1}}, "exploration_bonus=1"),
        ({"MAHalfCheetah-v0": {"n_timesteps": "1e5"}}, "n_timesteps='1e5' must be int or float"),
        ({"MAHalfCheetah-v0": {"seed": 1}}, "'seed' is set by rl_zoo3's --seed flag"),
        ({"MAHalfCheetah-v0": {"env_kwargs": {"access_budget": 1.5}}}, "access_budget must be a number in \\[0, 1\\], got 1.5"),
        ({"MAHopper-v0": {"env_kwargs": {"human_policies": "flexible"}}}, "ships a single human oracle"),
        ({"MAHalfCheetah-v0": [1, 2]}, "an entry must be a mapping"),
    ],
)
def test_bad_zoo_config_fails_naming_the_value(entry, message):
    with pytest.raises(ZooConfigError, match=message):
        validate_zoo_config(entry)


def test_zoo_config_accepts_rl_zoo_string_forms():
    entry = {
        "learning_rate": "lin_3e-4",
        "policy_kwargs": "dict(net_arch=[64])",
        "train_freq": [1, "episode"],
        "ent_coef": "auto_0.1",
    }
    validate_zoo_config({"MAHalfCheetah-v0": {**entry, "teacher": "mistake", "teacher_kwargs": {"eps_mistake": 0.2}}})


def test_plain_import_keeps_rl_zoo3_and_its_patches_out():
    result = python_json(
        """
        import json, sys, gymnasium
        import sb3_teampref, sb3_teampref.zoo
        print(json.dumps(["rl_zoo3" in sys.modules, gymnasium.wrappers.TimeLimit.__module__]))
        """,
        ROOT,
    )
    assert result == [False, "gymnasium.wrappers.common"]


# ---------------------------------------------------------------------- CLI over rl_zoo3
def test_cli_train_enjoy_and_load_on_mujoco(tmp_path):
    flags = "--env MAHalfCheetah-v0 -n 300 -f logs --seed 3 --eval-freq 150 --eval-episodes 2"  # all_plots needs 2
    team = "--env-kwargs human_policies:'flexible' access_budget:0.5"
    out = cli("train", *flags.split(), *team.split(), "-params", *TINY_TRAIN, "segment_length:20", cwd=tmp_path)
    run = tmp_path / "logs" / "team_pbrl_sac" / "MAHalfCheetah-v0_1"
    assert "[pref] step 150: session 1" in out.stdout  # after 100 seed + 50 pre-training steps
    model = TeamPbrlSAC.load(run / "MAHalfCheetah-v0.zip")
    assert model.num_timesteps == 300 and model.labels_queried >= 10 and len(model.preferences) == model.labels_queried
    # The env came from rl_zoo3, yet the model knows its domain and human settings.
    assert (model.team_env_id, model.human_policies, model.access_budget) == ("MAHalfCheetah-v0", "flexible", 0.5)
    assert len(model.env.get_attr("human_policies")[0]) == 3
    evaluations = dict(__import__("numpy").load(run / "evaluations.npz"))
    assert evaluations["timesteps"].tolist() == [150, 300]
    assert (evaluations["results"] > 1000).all()  # true team returns with the oracle human

    # rl_zoo3's plots read the same logs (the [plots] extra, part of [tests]).
    table = cli("all_plots", "-a", "team_pbrl_sac", "-e", "MAHalfCheetah-v0", "-f", "logs", "-o", "curves", "--no-display",
                cwd=tmp_path, env={**os.environ, "MPLBACKEND": "Agg"})  # fmt: skip
    row = next(line for line in table.stdout.splitlines() if line.startswith("|MAHalfCheetah-v0|"))
    assert float(row.split("|")[2].split("+/-")[0]) == pytest.approx(
        evaluations["results"][-1].mean(), abs=0.5
    )  # printed rounded
    assert (tmp_path / "curves.pkl").is_file()

    # A later run folder without a model (left by -optimize, or an older version) is skipped.
    (run.parent / "MAHalfCheetah-v0_2").mkdir()
    skipped = "Loading the latest run with a model: logs/team_pbrl_sac/MAHalfCheetah-v0_1 (skipping MAHalfCheetah-v0_2: no model)"

    # rl_zoo3's record_video, off-screen through EGL.
    env = {**os.environ, "MUJOCO_GL": "egl"}
    video = cli("record_video", "--env", "MAHalfCheetah-v0", "-f", "logs", "-n", "50", "-o", "videos", cwd=tmp_path, env=env)
    assert [p.suffix for p in (tmp_path / "videos").iterdir()] == [".mp4"]
    assert skipped in video.stdout

    shown = cli("enjoy", "--env", "MAHalfCheetah-v0", "-f", "logs", "--no-render", "-n", "1001", "--deterministic", cwd=tmp_path)
    assert "Episode Reward" in shown.stdout and skipped in shown.stdout
    assert "The team plays with the real human (access_budget=1.0" in shown.stdout  # trained with 0.5


def test_cli_enjoy_without_any_model_says_so_in_one_line(refused):
    _, result = refused["enjoy"]  # from a folder with logs/team_pbrl_sac/MAHalfCheetah-v0_1 and no model
    assert result["returncode"] != 0 and "Traceback" not in result["stderr"]
    assert "none of the run folders under logs/team_pbrl_sac (MAHalfCheetah-v0_1) holds a model" in result["stderr"]
    _, explicit = refused["enjoy --exp-id"]
    assert "No model found" in explicit["stderr"]  # an --exp-id given is rl_zoo3's to check


def test_plot_runs_draws_a_line_per_condition(tmp_path, monkeypatch):
    """Two real zoo runs of different conditions: two curves (all_plots would average them into one)."""
    flags = "--env MAHalfCheetah-v0 -n 200 -f logs --seed 1 --eval-freq 100 --eval-episodes 1"
    cli("train", *flags.split(), "-params", *TINY_TRAIN, "segment_length:20", cwd=tmp_path)
    cli("train", *flags.split(), "--env-kwargs", "access_budget:0.0", "-params", *TINY_TRAIN, "segment_length:20", cwd=tmp_path)
    (tmp_path / "logs" / "team_pbrl_sac" / "MAHalfCheetah-v0_3").mkdir()  # no evaluations: left out

    out = cli("plot_runs", "-f", "logs", "--env", "MAHalfCheetah-v0", "-o", "figures/curves.png", cwd=tmp_path)
    png = tmp_path / "figures" / "curves.png"
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    runs = zoo_runs(tmp_path / "logs", "MAHalfCheetah-v0")
    root = tmp_path / "logs" / "team_pbrl_sac"
    assert run_groups(runs) == {
        ("no_access", "pebble"): [str(root / "MAHalfCheetah-v0_2")],
        ("specified", "pebble"): [str(root / "MAHalfCheetah-v0_1")],
    }
    assert runs.timestep.tolist() == [100, 200, 100, 200] and runs.seed.tolist() == [1, 1, 1, 1]
    assert "pebble, no_access: 1 run(s), step 200" in out.stdout and "pebble, specified: 1 run(s), step 200" in out.stdout

    monkeypatch.chdir(tmp_path)  # in this process: the CLI's dispatch is tested above
    with pytest.raises(SystemExit, match=r"no MAHopper-v0 run under logs has an evaluations\.npz"):
        plots_main(["-f", "logs", "--env", "MAHopper-v0"])


def test_cli_method_key_on_highway_applies_the_method_defaults(tmp_path):
    flags = "--algo team_surf --env MAHighwayRight-v0 -n 200 -f logs --eval-freq -1"
    cli("train", *flags.split(), "-params", *TINY_TRAIN, cwd=tmp_path)
    run = tmp_path / "logs" / "team_surf" / "MAHighwayRight-v0_1"
    config = dict(yaml.load((run / "MAHighwayRight-v0" / "config.yml").read_text(), Loader=yaml.UnsafeLoader))
    assert config["method"] == "surf" and config["segment_length"] == 15  # Table 7, over the file's 30
    model = TeamPbrlSAC.load(run / "MAHighwayRight-v0.zip")
    assert model.semi_supervised and model.segment_length == 15 and model.labels_queried > 0


def test_cli_method_key_refuses_another_method_in_params(refused):
    folder, result = refused["method key"]  # --algo team_surf ... -params method:rune
    assert result["returncode"] != 0 and "Traceback" not in result["stderr"]
    assert "-params method:'rune': --algo team_surf trains method 'surf'" in result["stderr"]
    assert not (folder / "logs").exists() or not any((folder / "logs").rglob("*.zip"))


def test_cli_rejects_a_bad_config_before_building_anything(tmp_path, refused):
    (tmp_path / "bad.yml").write_text("MAHalfCheetah-v0:\n  segment_lenght: 50\n  n_timesteps: 100\n")
    command = [sys.executable, "-m", "sb3_teampref.train", "--env", "MAHalfCheetah-v0", "-conf", "bad.yml", "-f", "logs"]
    result = subprocess.run(command, cwd=tmp_path, capture_output=True, text=True, timeout=120)
    assert result.returncode != 0
    assert "unknown hyperparameter 'segment_lenght'; did you mean 'segment_length'" in result.stderr
    assert "Traceback" not in result.stderr
    assert not (tmp_path / "logs" / "team_pbrl_sac").exists() or not any((tmp_path / "logs" / "team_pbrl_sac").iterdir())
    _, result = refused["max_labels"]  # -params max_labels:'many'
    assert "max_labels='many' (str) must be int" in result["stderr"]


# ---------------------------------------------------------------------- Optuna search
def test_optimize_two_trials_then_train_from_trial_zero(tmp_path):
    """A trial's model is the one ``train --trial-id`` builds: its hyperparameters, its seed, its
    training and its evaluation (the trial's value) to the last digit."""
    search = "-optimize --n-trials 2 --n-startup-trials 2 --n-evaluations 1 --eval-episodes 1 --no-optim-plots"
    study_flags = "--storage study.log --study-name cheetah"
    run = "--env MAHalfCheetah-v0 -n 200 -f logs --seed 2".split()
    tiny = ["-params", "learning_starts:100", "unsupervised_steps:50", "max_labels:100"]  # none of them searched
    cli("train", *run, *search.split(), *study_flags.split(), "--optimization-log-path", "trials", *tiny, cwd=tmp_path)
    study = optuna.load_study(study_name="cheetah", storage=journal(tmp_path / "study.log"))
    trials = study.get_trials(states=[optuna.trial.TrialState.COMPLETE])
    assert len(study.trials) == 2 and len(trials) == 2
    for trial in trials:
        assert {"segment_length", "feedback_freq", "queries_per_session", "reward_learning_rate", "reward_epochs",
                "query_sampler", "learning_rate", "batch_size_pow"} <= set(trial.params)  # fmt: skip
        assert "rune_beta0" not in trial.params and "surf_tau" not in trial.params  # PEBBLE has neither
        assert trial.user_attrs["family"] == "mujoco"
        assert trial.value > 0  # the true team return (a random AI alone scores ~1700 with the oracle human)

    # --trial-id 0 (rl_zoo3 itself skips a falsy id) trains with trial 0's values, and with the
    # same flags it is trial 0's run: the model evaluated (and saved) at step 200 and its return.
    cli("train", *run, "--eval-freq", "200", "--eval-episodes", "1", "--trial-id", "0", *study_flags.split(), *tiny, cwd=tmp_path)
    folder = next((tmp_path / "logs").rglob("best_model.zip")).parent  # after the folder -optimize left
    config = dict(yaml.load((folder / "MAHalfCheetah-v0" / "config.yml").read_text(), Loader=yaml.UnsafeLoader))
    first = study.trials[0]
    assert config["segment_length"] == first.params["segment_length"] and config["query_sampler"] == first.params["query_sampler"]
    evaluations = np.load(folder / "evaluations.npz")
    assert evaluations["timesteps"].tolist() == [200] and evaluations["results"].mean() == first.value
    _, trained, _ = load_from_zip_file(folder / "best_model.zip")
    _, in_trial, _ = load_from_zip_file(tmp_path / "trials" / "trial_0" / "best_model.zip")
    assert trained.keys() == in_trial.keys() and "reward_model" in trained
    for name in (name for name in trained if not name.endswith("optimizer")):  # the networks
        for key, tensor in trained[name].items():
            assert th.equal(tensor, in_trial[name][key]), f"{name}.{key}"


def test_two_workers_share_one_journal_study(tmp_path):
    """Two real processes attach to one study through --storage/--study-name: 2 + 2 trials."""
    flags = "--env MAHalfCheetah-v0 -n 150 --storage shared.log --study-name team --num-threads 1"
    search = "-optimize --n-trials 2 --n-startup-trials 4 --n-evaluations 1 --eval-episodes 1 --no-optim-plots"
    tiny = "-params learning_starts:100 unsupervised_steps:50 max_labels:100"
    workers = [
        subprocess.Popen(
            [CLI, "train", *flags.split(), *search.split(), *tiny.split(), "-f", f"logs{seed}", "--seed", str(seed)],
            cwd=tmp_path,
            stdout=subprocess.PIPE,
            stderr=subprocess.STDOUT,
            text=True,
        )
        for seed in (1, 2)
    ]
    logs = [worker.communicate(timeout=400)[0] for worker in workers]
    assert all(worker.returncode == 0 for worker in workers), logs[0][-2000:] + logs[1][-2000:]
    study = optuna.load_study(study_name="team", storage=journal(tmp_path / "shared.log"))
    assert sorted(t.number for t in study.trials) == [0, 1, 2, 3]  # none lost, none duplicated
    assert all(t.state == optuna.trial.TrialState.COMPLETE for t in study.trials)
    assert len({json.dumps(t.params, sort_keys=True) for t in study.trials}) == 4  # seeded apart
    for log in logs:
        assert log.count("finished with value") == 2  # each worker ran its two


def test_sampler_and_evaluation_env_inside_rl_zoo3(tmp_path):
    """The PbRL search space follows family and method; evaluation uses the real human."""
    result = python_json(
        """
        import argparse, json, optuna
        from sb3_teampref.zoo.cli import register_team_algos
        register_team_algos()
        from rl_zoo3.hyperparams_opt import HYPERPARAMS_SAMPLER
        from rl_zoo3.utils import ALGOS
        from sb3_teampref.zoo.exp_manager import TeamExperimentManager

        spaces = {}
        for family, rune, surf in (("highway", True, False), ("mujoco", False, True)):
            # One study per domain family, as in a real search (its categorical spaces differ).
            trial = optuna.create_study(sampler=optuna.samplers.RandomSampler(seed=0)).ask()
            trial.set_user_attr("family", family)
            trial.set_user_attr("exploration_bonus", rune)
            trial.set_user_attr("semi_supervised", surf)
            spaces[family] = HYPERPARAMS_SAMPLER["team_rune"](trial, 3, 1, {"using_her_replay_buffer": False})
        manager = TeamExperimentManager(argparse.Namespace(), "team_pbrl_sac", "MAHalfCheetah-v0", "logs")
        manager.env_kwargs = {"human_policies": "flexible", "access_budget": 0.0}
        train_env = manager.create_envs(1, no_log=True)
        eval_env = manager.create_envs(1, eval_env=True)
        print(json.dumps({
            "algos": sorted(k for k in ALGOS if k.startswith("team_")),
            "spaces": {f: {k: v for k, v in s.items() if not isinstance(v, dict)} for f, s in spaces.items()},
            "access": [train_env.get_attr("access_budget")[0], eval_env.get_attr("access_budget")[0]],
            "humans": [len(train_env.get_attr("human_policies")[0]), len(eval_env.get_attr("human_policies")[0])],
        }))
        """,
        tmp_path,
    )
    assert result["algos"] == ["team_pbrl_sac", "team_pebble", "team_rune", "team_surf"]
    highway, mujoco = result["spaces"]["highway"], result["spaces"]["mujoco"]
    assert highway["segment_length"] in (10, 15, 20, 30) and "rune_beta0" in highway and "surf_tau" not in highway
    assert mujoco["segment_length"] in (25, 50, 100) and "surf_tau" in mujoco and "rune_beta0" not in mujoco
    assert 0.8 <= mujoco["surf_tau"] <= 0.99 and 1e-3 <= highway["rune_beta0"] <= 0.5
    assert result["access"] == [0.0, 1.0] and result["humans"] == [3, 3]


# ---------------------------------------------------------------------- a first-time user's flags
@pytest.mark.parametrize("flags, message", FLAG_REFUSALS)
def test_cli_checks_flags_before_any_work(refused, flags, message):
    folder, result = refused[f"flags{FLAG_REFUSALS.index((flags, message))}"]
    assert result["returncode"] != 0
    assert message in result["stderr"]
    assert "Traceback" not in result["stderr"]
    assert not list(folder.glob("logs/team_pbrl_sac/MAHalfCheetah-v0_*"))


def test_cli_failed_run_prints_the_eval_env_used_and_leaves_no_run_folder(refused):
    """Unquoted ``human_policies:flexible`` builds the env; a run failing later leaves no empty folder."""
    folder, result = refused["failed run"]  # --env-kwargs human_policies:flexible access_budget:0.0 -params segment_length:2000
    assert result["returncode"] != 0
    assert "segment_length=2000 is longer than the episode limit of 1000 steps" in result["stderr"]  # the model's check
    assert "env_kwargs={'human_policies': 'flexible', 'access_budget': 0.0}" in result["stdout"]
    assert "eval_env_kwargs={'human_policies': 'flexible', 'access_budget': 1.0}" in result["stdout"]  # what evaluation uses
    assert "Removed logs/team_pbrl_sac/MAHalfCheetah-v0_1" in result["stdout"]
    assert (folder / "logs" / "team_pbrl_sac").is_dir() and not list(folder.glob("logs/team_pbrl_sac/MAHalfCheetah-v0_*"))
