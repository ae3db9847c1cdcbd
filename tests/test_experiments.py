"""Experiment grids: specs checked whole, real cells through both backends, kill -9 and resume, the report."""

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
import torch as th
import yaml
from conftest import TINY_GRID_PARAMS as TINY_PARAMS

from sb3_teampref import PreferenceDataset, TeamPbrlSAC
from sb3_teampref.experiments.cell import CELL_FILES, cell_hyperparams, cell_settings, run_cell
from sb3_teampref.experiments.report import RESULT_COLUMNS, evaluate_claims, load_results, welch_interval, write_report
from sb3_teampref.experiments.runner import experiment_status, filter_cells, run_experiment
from sb3_teampref.experiments.spec import ExperimentSpecError, load_spec, shipped_specs

CLI = str(Path(sys.executable).parent / "sb3-teampref")


def tiny_spec(tmp_path, **overrides):
    spec = dict(
        envs=["MAHopper-v0"],
        conditions=["specified"],
        methods=["pebble"],
        seeds=[0],
        n_timesteps=500,
        eval_freq=250,
        eval_episodes=1,
        profile="cpu",
        params=TINY_PARAMS,
        references=["sac"],
    )
    spec.update(overrides)
    path = tmp_path / "tiny.yml"
    path.write_text(yaml.safe_dump(spec))
    return path


# ---------------------------------------------------------------------- specs
def test_shipped_specs_load_with_the_papers_grids():
    assert {"figure4", "figure5", "appendix_highway", "figure4_cheetah_cpu", "figure4_highway_cpu"} <= set(shipped_specs())
    for name in shipped_specs():  # every shipped spec, e.g. no `flexible` on a domain of one oracle
        assert load_spec(name).cells(), name
    fig4 = load_spec("figure4")
    assert fig4.envs == ["MAHighwayRight-v0", "MAHalfCheetah-v0"] and fig4.profile == "paper"
    assert len(fig4.cells()) == 2 * 4 * 3 * 3 + 2 * 3  # + one SAC reference per env and seed
    assert fig4.n_timesteps == {"MAHighwayRight-v0": 100_000, "MAHalfCheetah-v0": 1_000_000}
    assert load_spec("figure5").conditions == {"specified": "specified"}
    cpu = load_spec("figure4_cheetah_cpu")
    assert len(cpu.cells()) == 4 * 3 + 3
    # conditions name the paper's human side, per family
    cheetah = next(c for c in cpu.cells() if c.condition == "partial_access")
    assert cpu.env_kwargs(cheetah) == {"access_budget": 0.1}
    highway = next(c for c in fig4.cells() if c.condition == "partial_access" and c.env_id.startswith("MAHighway"))
    assert fig4.env_kwargs(highway) == {"access_budget": 0.5}
    flexible = next(c for c in cpu.cells() if c.condition == "flexible")
    assert cpu.env_kwargs(flexible) == {"human_policies": "flexible", "access_budget": 1.0}
    sac = next(c for c in cpu.cells() if c.method == "sac")
    assert cpu.env_kwargs(sac) == {"access_budget": 1.0} and sac.condition == "specified"


@pytest.mark.parametrize(
    "names",
    [
        ("bc_cheetah_cpu", "methods_cheetah_cpu"),
        ("methods_cheetah_cpu", "fastsac_cheetah_cpu"),
        ("bc_highway_cpu", "figure4_highway_cpu"),
    ],
)
def test_shipped_specs_said_to_share_cells_resolve_them_alike(names):
    # Their comments and the reproducing page tell users to give them one --out.
    first, second = (load_spec(name) for name in names)
    theirs = {c.key: c for c in second.cells()}
    common = [c for c in first.cells() if c.key in theirs]
    assert common
    for cell in common:
        assert cell_settings(first, cell) == cell_settings(second, theirs[cell.key]), cell.key


@pytest.mark.parametrize(
    ("change", "message"),
    [
        ({"methdos": ["pebble"]}, "unknown key 'methdos'; did you mean 'methods'?"),
        ({"envs": ["MAHalfCheeta-v0"]}, "unknown env id 'MAHalfCheeta-v0'; did you mean 'MAHalfCheetah-v0'?"),
        ({"conditions": ["flexibel"]}, "unknown condition 'flexibel'; did you mean 'flexible'?"),
        ({"methods": ["pebbel"]}, "unknown method 'pebbel'; did you mean 'pebble'?"),
        ({"references": ["sacc"]}, "unknown reference 'sacc'; did you mean 'sac'?"),
        ({"seeds": [0, 0]}, "seeds must be distinct non-negative integers"),
        ({"n_timesteps": {"MAHalfCheetah-v0": 100}}, "n_timesteps has no value for ['MAHopper-v0']"),
        ({"n_timesteps": -5}, "n_timesteps for MAHopper-v0 must be a positive integer, got -5"),
        ({"params": {"feedbak_freq": 10}}, "unknown hyperparameter 'feedbak_freq'; did you mean 'feedback_freq'?"),
        ({"params": {"max_labels": "many"}}, "max_labels='many'"),
        ({"profile": "gpu"}, "profile 'gpu' is neither ['cpu', 'paper'] nor a file"),
        ({"conditions": ["flexible"]}, "MAHopper-v0 ships a single human oracle"),
        ({"conditions": [{"access_budget": 1.5}]}, "access_budget"),
        (
            {"conditions": [{"acess_budget": 0.5}]},
            "condition {'acess_budget': 0.5}: unknown key 'acess_budget'; did you mean 'access_budget'?",
        ),
    ],
)
def test_a_bad_spec_stops_before_anything_runs_naming_the_value(tmp_path, change, message):
    with pytest.raises(ExperimentSpecError) as error:
        load_spec(tiny_spec(tmp_path, **change))
    assert message in str(error.value)
    assert not (tmp_path / "out").exists()


def test_a_condition_can_be_a_mapping_of_env_kwargs_and_only_filters_cells(tmp_path):
    spec = load_spec(tiny_spec(tmp_path, conditions=["specified", {"name": "budget_0.3", "access_budget": 0.3}], seeds=[0, 1]))
    assert list(spec.conditions) == ["specified", "budget_0.3"]
    budget = [c for c in spec.cells() if c.condition == "budget_0.3"]
    assert len(budget) == 2 and spec.env_kwargs(budget[0]) == {"access_budget": 0.3}
    assert [c.key for c in filter_cells(spec.cells(), ["method=sac", "seed=1"])] == ["MAHopper-v0/specified/sac/seed_1"]
    with pytest.raises(ExperimentSpecError, match=r"no cell has method \['rune'\]"):
        filter_cells(spec.cells(), ["method=rune"])
    with pytest.raises(ExperimentSpecError, match="expected KEY=VALUE"):
        filter_cells(spec.cells(), ["colour=red"])


def test_repeated_only_flags_all_filter_the_cells(tmp_path, capsys):
    # `--only env=... --only method=...` (the reproducing guide's slice) once kept the last flag alone.
    from sb3_teampref.experiments.cli import main

    spec_path = tiny_spec(tmp_path, seeds=[0, 1])
    main(["status", str(spec_path), "--out", str(tmp_path / "out"), "--only", "method=sac", "--only", "seed=1"])
    listed = capsys.readouterr().out
    assert "MAHopper-v0/specified/sac/seed_1" in listed
    assert "seed_0" not in listed and "/pebble/" not in listed


def test_cell_hyperparams_merge_profile_params_and_method():
    spec = load_spec("figure4")
    surf_highway = next(c for c in spec.cells() if c.method == "surf" and c.env_id == "MAHighwayRight-v0")
    hp = cell_hyperparams(spec, surf_highway)
    assert hp["method"] == "surf" and hp["segment_length"] == 15  # Table 7
    assert hp["policy_kwargs"] == "dict(net_arch=[1024, 1024])" and hp["buffer_size"] == 100_000
    sac = next(c for c in spec.cells() if c.method == "sac")
    hp = cell_hyperparams(spec, sac)
    assert "max_labels" not in hp and "method" not in hp and hp["batch_size"] == 1024


#: Committed cells made before a default of their spec changed, as the spec's header says:
#: bc_highway_cpu's ran with Table 6's MA Highway schedule, before issue 33's (feedback_freq, ties).
RAN_BEFORE_A_DEFAULT_CHANGED = {"bc_highway_cpu"}


def test_the_committed_cells_still_have_the_settings_of_their_shipped_specs():
    """Every committed cell's config.json records what its report's shipped spec resolves for it
    now: a new argument left at its default (FastSAC's manual_backward) keeps them done, shared
    and resumable (:func:`~sb3_teampref.experiments.cell.settings_mismatch`)."""
    from sb3_teampref.experiments.cell import settings_mismatch
    from sb3_teampref.experiments.spec import Cell

    root = Path(__file__).parents[1] / "benchmarks" / "results" / "experiments"
    mismatched, checked = [], 0
    for folder in sorted(p for p in root.iterdir() if p.name in shipped_specs()):
        spec = load_spec(folder.name)
        for config in sorted((folder / "cells").glob("**/config.json")):
            cell = Cell(**json.loads(config.read_text())["cell"])
            mismatch = settings_mismatch(spec, cell, folder / "cells")
            assert "manual_backward" not in str(mismatch)
            if mismatch is not None and folder.name not in RAN_BEFORE_A_DEFAULT_CHANGED:
                mismatched.append(mismatch)
            checked += 1
    assert checked >= 80 and mismatched == []


# ---------------------------------------------------------------------- cells and backends
def _check_finished_grid(spec, out):
    statuses = experiment_status(spec, out)
    assert [s.state for s in statuses] == ["done", "done"]
    pebble = out / "MAHopper-v0/specified/pebble/seed_0"
    config = json.loads((pebble / CELL_FILES["config"]).read_text())
    assert config["cell"]["seed"] == 0 and config["hyperparams"]["max_labels"] == 12
    assert {"torch", "stable_baselines3", "sb3_teampref"} <= set(config["versions"]) and "git_commit" in config
    assert config["cpu"] and config["cpu_count"] >= 1 and config["cpu_capability"] == th.backends.cpu.get_cpu_capability()
    result = json.loads((pebble / CELL_FILES["result"]).read_text())
    assert result["labels"] == 12 and result["timestep"] == 500 and result["wall_seconds"] > 0
    evaluations = json.loads((pebble / CELL_FILES["evaluations"]).read_text())
    assert [e["timestep"] for e in evaluations] == [250, 500]
    model = TeamPbrlSAC.load(pebble / CELL_FILES["model"])
    labels = PreferenceDataset.load(pebble / CELL_FILES["labels"])
    np.testing.assert_array_equal(labels.labels, model.preferences.labels)
    assert model.num_timesteps == 500 and model.feedback_sessions == 3
    assert not (pebble / CELL_FILES["checkpoint"]).exists()  # the final model replaces it
    # Each evaluation carries the training episodes ended since the one before: together, every
    # episode of the run (Hopper falls within tens of steps: fewer than SB3's last 100), with
    # Monitor's true team returns.
    returns = [info["r"] for info in model.ep_info_buffer]
    assert sum(e["training_episodes"] for e in evaluations) == len(returns) == model._episode_num < 100
    windows = [e["training_return_mean"] * e["training_episodes"] for e in evaluations if e["training_episodes"]]
    assert sum(windows) == pytest.approx(sum(returns))


def test_a_two_cell_grid_runs_on_the_local_pool_and_is_not_run_again(tmp_path):
    spec = load_spec(tiny_spec(tmp_path))
    out = tmp_path / "out"
    outcomes = run_experiment(spec, out, workers=2, progress_bar=False)
    assert outcomes == {"MAHopper-v0/specified/pebble/seed_0": "done", "MAHopper-v0/specified/sac/seed_0": "done"}
    _check_finished_grid(spec, out)
    stamp = (out / "MAHopper-v0/specified/pebble/seed_0" / CELL_FILES["result"]).stat().st_mtime_ns
    assert run_experiment(spec, out, workers=2, progress_bar=False) == {}  # nothing left to run
    assert (out / "MAHopper-v0/specified/pebble/seed_0" / CELL_FILES["result"]).stat().st_mtime_ns == stamp
    # Another spec shares the cells whose settings agree, and refuses the folder where they differ.
    settings = yaml.safe_load((tmp_path / "tiny.yml").read_text())
    (tmp_path / "same.yml").write_text(yaml.safe_dump({**settings, "description": "the same cells"}))
    assert run_experiment(load_spec(tmp_path / "same.yml"), out, workers=1, progress_bar=False) == {}
    (tmp_path / "other.yml").write_text(yaml.safe_dump({**settings, "eval_episodes": 2, "methods": []}))
    with pytest.raises(
        ExperimentSpecError, match=r"1 cell\(s\) in .* other settings than spec 'other'.*eval_episodes: 1 there, 2"
    ):
        run_experiment(load_spec(tmp_path / "other.yml"), out, workers=1, progress_bar=False)
    assert (out / "MAHopper-v0/specified/pebble/seed_0" / CELL_FILES["result"]).stat().st_mtime_ns == stamp


def test_cells_run_in_this_process_one_after_another_equal_cells_run_alone(tmp_path):
    # workers=0: the cells one after another in the test's process, whose global random streams
    # and torch threads are set otherwise first; each cell seeds everything itself, so both
    # give the numbers and labels of the same cells run alone, each in a fresh worker process.
    import random

    from test_fork import _assert_same_cell

    spec = load_spec(tiny_spec(tmp_path, seeds=[0, 1], references=[]))
    random.seed(7)
    np.random.seed(7)
    th.manual_seed(7)
    threads = th.get_num_threads()
    th.set_num_threads(2)
    try:
        in_process = run_experiment(spec, tmp_path / "in_process", workers=0, progress_bar=False)
    finally:
        th.set_num_threads(threads)
    alone = run_experiment(spec, tmp_path / "alone", workers=2, progress_bar=False)
    assert in_process == alone == {f"MAHopper-v0/specified/pebble/seed_{s}": "done" for s in (0, 1)}
    for cell in spec.cells():
        _assert_same_cell(tmp_path / "in_process" / cell.key, tmp_path / "alone" / cell.key)
    evaluations = [json.loads((tmp_path / "alone" / c.key / CELL_FILES["evaluations"]).read_text()) for c in spec.cells()]
    assert evaluations[0] != evaluations[1]  # two seeds: equal cells are not two copies of one run
    with pytest.raises(ExperimentSpecError, match=r"workers must be an integer >= 0 .* got -1"):
        run_experiment(spec, tmp_path / "in_process", workers=-1)


def test_a_two_cell_grid_runs_as_ray_tasks(tmp_path):
    ray = pytest.importorskip("ray")
    spec = load_spec(tiny_spec(tmp_path))
    out = tmp_path / "out"
    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False)
    try:
        outcomes = run_experiment(spec, out, backend="ray", progress_bar=False)
    finally:
        ray.shutdown()
    assert set(outcomes.values()) == {"done"} and len(outcomes) == 2
    _check_finished_grid(spec, out)


def test_a_failing_cell_keeps_its_traceback_and_the_others_go_on(tmp_path):
    # Valid types, so the spec passes; TeamPbrlSAC refuses a segment longer than the episode.
    spec = load_spec(tiny_spec(tmp_path, params={**TINY_PARAMS, "segment_length": 5000}))
    out = tmp_path / "out"
    outcomes = run_experiment(spec, out, workers=0, progress_bar=False)
    assert outcomes == {"MAHopper-v0/specified/pebble/seed_0": "failed", "MAHopper-v0/specified/sac/seed_0": "done"}
    error = (out / "MAHopper-v0/specified/pebble/seed_0" / CELL_FILES["error"]).read_text()
    assert "Traceback" in error and "segment_length=5000 is longer than the episode limit" in error
    status = {s.cell.method: s for s in experiment_status(spec, out)}
    assert status["pebble"].state == "failed" and "segment_length=5000" in status["pebble"].error
    assert status["sac"].state == "done"
    cli = subprocess.run(
        [CLI, "experiment", "status", str(tmp_path / "tiny.yml"), "--out", str(out)], capture_output=True, text=True
    )
    assert cli.returncode == 0 and "1 done, 0 running, 1 failed, 0 todo" in cli.stdout


def test_kill_9_mid_grid_then_the_same_command_finishes_it_without_rerun_or_lost_labels(tmp_path):
    # Two PbRL cells one after the other; the second is killed after its second session.
    spec_path = tiny_spec(tmp_path, seeds=[0, 1], references=[], n_timesteps=600, eval_freq=300)  # sessions at 200-400
    out = tmp_path / "out"
    first, second = (out / f"MAHopper-v0/specified/pebble/seed_{s}" for s in (0, 1))
    command = [CLI, "experiment", "run", str(spec_path), "--out", str(out), "--workers", "1", "--no-progress-bar", "-v", "1"]
    proc = subprocess.Popen(command, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, start_new_session=True)
    try:
        deadline = time.time() + 240
        while time.time() < deadline:
            state = (second / CELL_FILES["checkpoint"] / "state.json").exists() and PreferenceDataset.load(
                second / CELL_FILES["labels"]
            )
            if state and len(state) >= 8 and (first / CELL_FILES["result"]).exists():
                break
            time.sleep(0.02)  # catch the kill between a session's label write and its checkpoint, too
        else:
            pytest.fail("the grid never reached its second cell's second session")
        os.killpg(proc.pid, signal.SIGKILL)  # the runner and its worker, mid-training
        proc.wait(30)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
    assert not (second / CELL_FILES["result"]).exists()
    labels_before = PreferenceDataset.load(second / CELL_FILES["labels"])
    first_result = (first / CELL_FILES["result"]).read_text()
    first_stamp = (first / CELL_FILES["result"]).stat().st_mtime_ns

    rerun = subprocess.run(command, capture_output=True, text=True, timeout=300)
    assert rerun.returncode == 0, rerun.stdout[-2000:] + rerun.stderr[-2000:]
    assert "seed_1] resumed at step" in rerun.stdout and "seed_0] resumed" not in rerun.stdout
    assert (first / CELL_FILES["result"]).read_text() == first_result  # never run again
    assert (first / CELL_FILES["result"]).stat().st_mtime_ns == first_stamp
    result = json.loads((second / CELL_FILES["result"]).read_text())
    assert result["labels"] == 12 and result["timestep"] == 600
    # the resumed cell says where it resumed; the finished one, never stopped, says nothing
    assert "resumed_at" not in json.loads(first_result)
    assert len(result["resumed_at"]) == 1 and 0 < result["resumed_at"][0] < 600
    labels_after = PreferenceDataset.load(second / CELL_FILES["labels"])
    # every label of the killed run is still there, in order, and the budget was kept
    assert len(labels_after) == 12 and len(labels_before) >= 8
    np.testing.assert_array_equal(labels_after.labels[: len(labels_before)], labels_before.labels)
    np.testing.assert_array_equal(labels_after.observations[: len(labels_before)], labels_before.observations)
    assert sorted(set(labels_after.session)) == [0, 1, 2]  # no session repeated
    # The checkpoint keeps the training episodes of the evaluation window it was taken in.
    evaluations = json.loads((second / CELL_FILES["evaluations"]).read_text())
    assert sum(e["training_episodes"] for e in evaluations) == TeamPbrlSAC.load(second / CELL_FILES["model"])._episode_num


def test_run_cell_is_exclusive_per_cell(tmp_path):
    import fcntl

    spec = load_spec(tiny_spec(tmp_path))
    cell = spec.cells()[0]
    folder = tmp_path / "out" / cell.key
    folder.mkdir(parents=True)
    with open(folder / CELL_FILES["lock"], "a") as held:
        fcntl.flock(held, fcntl.LOCK_EX)
        assert run_cell(spec, cell, tmp_path / "out") == "locked"
        assert experiment_status(spec, tmp_path / "out")[0].state == "running"


# ---------------------------------------------------------------------- report
def _fake_cell(out, cell_key, returns, steps, finished=True, training_returns=None):
    """Evaluations as a cell writes them (for report tests: no training needed to test statistics)."""
    folder = out / cell_key
    folder.mkdir(parents=True)
    rows = [
        {"timestep": t, "return_mean": r, "return_std": 1.0, "success_rate": None, "labels": 10, "wall_seconds": t / 10}
        for t, r in zip(steps, returns, strict=True)
    ]
    for row, training_return in zip(rows, training_returns or [], strict=False):
        row.update(training_return_mean=training_return, training_episodes=10)
    (folder / CELL_FILES["evaluations"]).write_text(json.dumps(rows))
    if finished:
        (folder / CELL_FILES["result"]).write_text("{}")


def test_report_writes_table_figures_and_claims_with_verdicts(tmp_path):
    spec = load_spec(
        tiny_spec(
            tmp_path,
            envs=["MAHalfCheetah-v0"],
            conditions=["specified", "flexible", "no_access", "partial_access"],
            seeds=[0, 1, 2],
            n_timesteps=100_000,
            eval_freq=50_000,
        )
    )
    out = tmp_path / "out"
    band = {"MAHalfCheetah-v0": {"random_ai": {"mean": 0.0, "std": 1.0}, "expert_ai": {"mean": 1000.0, "std": 1.0}}}
    finals = {"specified": 950, "flexible": 500, "no_access": 100, "partial_access": 300}
    steps = [10_000, 50_000, 75_000, 100_000]
    for seed in range(3):
        for condition, final in finals.items():
            mid = 600 if condition == "partial_access" else final / 2  # partial: high with access (10k), lower after
            returns = [mid, final - 20 + 10 * seed, final - 10 + 10 * seed, final + 10 * seed]
            _fake_cell(out, f"MAHalfCheetah-v0/{condition}/pebble/seed_{seed}", returns, steps)
        _fake_cell(out, f"MAHalfCheetah-v0/specified/sac/seed_{seed}", [400, 900, 950, 990], steps)
    _fake_cell(out, "MAHalfCheetah-v0/flexible/pebble/seed_9", [1], [10_000], finished=False)  # not in the spec: ignored
    written = write_report(spec, out, tmp_path / "report", bands=band)  # a band of round numbers, not the package's
    names = {p.name for p in written}
    assert {"results.csv", "figure4.png", "figure4.pdf", "figure5.png", "aggregate.png", "aggregate.pdf", "claims.md"} <= names
    df = pd.read_csv(tmp_path / "report" / "results.csv")
    assert list(df.columns[: len(RESULT_COLUMNS)]) == list(RESULT_COLUMNS) and len(df) == 15 * 4
    claims = {c.number: c for c in evaluate_claims(spec, load_results(tmp_path / "report" / "results.csv"), band)}
    assert claims[1].verdict == "holds"  # 0.95 vs 0.50 over the last 3 evaluations
    assert claims[2].verdict == "holds"
    assert claims[3].verdict == "holds"  # 0.6 -> 0.28 after access ends; 0.1 < 0.3 < 0.95
    assert claims[4].verdict == "not measured"  # no Walker/Hopper/Ant/Swimmer, no RUNE
    assert claims[5].verdict == "holds"  # PEBBLE 0.95 >= 0.9, the only method run
    assert all(c.scope == "PEBBLE only" for c in claims.values() if c.number != 4)
    assert {c.training_verdict for c in claims.values()} == {"not recorded", "not measured"}  # no training episodes
    assert claims[3].ci_only["evaluation"]  # the drop: 3 seeds allow no exact p below 0.125
    text = (tmp_path / "report" / "claims.md").read_text()
    summary = (
        "| 1 | Specified Orchestration beats Human Flexibility with 3 policies. | **holds** (PEBBLE only) | **not recorded** |"
    )
    assert summary in text
    assert "MAHalfCheetah-v0 | specified | pebble | 3 | 960 ± 8 | 950 ± 8 |" in text
    assert "**Verdict.** *holds* when the CI lies above 0" in text and "mean of the last 3" not in text


def test_a_report_computes_its_sanity_band_once_and_says_on_which_machine(tmp_path, monkeypatch):
    """An env the package has no band for, no cached band: the report rolls out the random and
    expert AI halves itself (real MAHopper, 5 episodes each), keeps the band with its
    provenance, and reads it back next time."""
    from sb3_teampref.experiments import report

    package = json.loads(report.SANITY_BANDS.read_text())
    del package["MAHopper-v0"]  # the package ships every domain's band: take Hopper's out
    (tmp_path / "bands.json").write_text(json.dumps(package))
    monkeypatch.setattr(report, "SANITY_BANDS", tmp_path / "bands.json")
    spec = load_spec(tiny_spec(tmp_path, n_timesteps=1000, eval_freq=500, seeds=[0, 1]))
    out = tmp_path / "out"
    for seed in range(2):
        _fake_cell(out, f"MAHopper-v0/specified/pebble/seed_{seed}", [500.0, 900.0 + seed], [500, 1000])
    write_report(spec, out, tmp_path / "report")
    cache = tmp_path / "report" / "sanity_band.json"
    band = json.loads(cache.read_text())["MAHopper-v0"]
    assert band["random_ai"]["mean"] < band["expert_ai"]["mean"]
    where = band["computed_on"]
    assert where["episodes"] == 5 and where["cpu_capability"] == th.backends.cpu.get_cpu_capability()
    assert where["cpu"] and "torch" in where["versions"] and "git_commit" in where
    text = (tmp_path / "report" / "claims.md").read_text()
    assert f"computed on {where['cpu']} ({where['cpu_capability']})" in text
    stamp = cache.stat().st_mtime_ns
    write_report(spec, out, tmp_path / "report")
    assert cache.stat().st_mtime_ns == stamp  # read back, not computed again


def test_a_report_reads_its_numbers_from_the_copies_it_keeps(tmp_path, monkeypatch):
    """A cell still training writes an evaluation while the report renders: the kept copy and
    results.csv agree on what was read, and that the cell had not finished."""
    from sb3_teampref.experiments import report

    spec = load_spec(tiny_spec(tmp_path, n_timesteps=1000, eval_freq=250, seeds=[0, 1]))
    out, report_dir = tmp_path / "out", tmp_path / "report"
    report_dir.mkdir()
    band = {"MAHopper-v0": {"random_ai": {"mean": 0.0, "std": 1.0}, "expert_ai": {"mean": 1000.0, "std": 1.0}}}
    (report_dir / "sanity_band.json").write_text(json.dumps(band))
    _fake_cell(out, "MAHopper-v0/specified/pebble/seed_0", [500.0, 900.0], [500, 1000])
    _fake_cell(out, "MAHopper-v0/specified/pebble/seed_1", [400.0], [250], finished=False)
    reevaluations = json.dumps([{"episodes": 2, "seed": 0, "returns": [880.0, 920.0]}])
    (out / "MAHopper-v0/specified/pebble/seed_0" / CELL_FILES["reevaluations"]).write_text(reevaluations)
    training = out / "MAHopper-v0/specified/pebble/seed_1"
    render = report.render_report

    def render_while_the_cell_trains(*args):
        rows = json.loads((training / CELL_FILES["evaluations"]).read_text())
        rows.append({**rows[-1], "timestep": 500, "return_mean": 450.0})
        (training / CELL_FILES["evaluations"]).write_text(json.dumps(rows))
        return render(*args)

    monkeypatch.setattr(report, "render_report", render_while_the_cell_trains)
    write_report(spec, out, report_dir)
    df = pd.read_csv(report_dir / "results.csv")
    kept = json.loads((report_dir / "cells" / "MAHopper-v0/specified/pebble/seed_1" / CELL_FILES["evaluations"]).read_text())
    assert len(json.loads((training / CELL_FILES["evaluations"]).read_text())) == 2  # the cell went on
    assert [e["timestep"] for e in kept] == df[df.seed == 1].timestep.tolist() == [250]
    assert not df[df.seed == 1].finished.any() and df[df.seed == 0].finished.all()
    assert not (report_dir / "cells" / "MAHopper-v0/specified/pebble/seed_1" / CELL_FILES["result"]).exists()
    kept_reevaluations = report_dir / "cells" / "MAHopper-v0/specified/pebble/seed_0" / CELL_FILES["reevaluations"]
    assert kept_reevaluations.read_text() == reevaluations  # the re-evaluations travel with the cell
    assert sorted(p.name for p in report_dir.iterdir() if p.is_dir()) == ["cells"]  # no snapshot left behind


def test_claim_3_also_reads_the_team_as_it_trains(tmp_path):
    # With the real human the return rises after the budget (10k steps); the training episodes,
    # where the human's actions turn random, fall: the verdict reads the first, a note the second.
    spec = load_spec(
        tiny_spec(
            tmp_path,
            envs=["MAHalfCheetah-v0"],
            conditions=["partial_access"],
            seeds=[0, 1, 2],
            n_timesteps=100_000,
            eval_freq=10_000,
            references=[],
        )
    )
    out = tmp_path / "out"
    band = {"MAHalfCheetah-v0": {"random_ai": {"mean": 0.0, "std": 1.0}, "expert_ai": {"mean": 1000.0, "std": 1.0}}}
    for seed in range(3):
        cell = f"MAHalfCheetah-v0/partial_access/pebble/seed_{seed}"
        _fake_cell(out, cell, [300 + seed, 400 + seed], [10_000, 20_000], training_returns=[500 + seed, -100 + 5 * seed])
    from sb3_teampref.experiments.report import collect_results

    df = collect_results(spec, out)
    assert df.training_return_mean.tolist() == [500, -100, 501, -95, 502, -90]
    (claim,) = [c for c in evaluate_claims(spec, df, band) if c.number == 3]
    assert claim.verdict == "does not hold" and claim.training_verdict == "holds"
    drops = {r.protocol: r for r in claim.rows if r.reading == "drop"}
    assert drops["evaluation"].measured().startswith("drop -0.10") and drops["evaluation"].ci_only
    assert drops["training"].measured().startswith("drop 0.60 [") and drops["training"].verdict == "holds"
    assert drops["training"].effect.design == "one-sample" and drops["training"].effect.min_p == 0.125
    assert claim.note.startswith("The two protocols disagree (with the real human: does not hold; as the team trained: holds)")
    # A results.csv from before the record reads with the column empty, and claim 3 has no note.
    df.drop(columns="training_return_mean").to_csv(tmp_path / "old.csv", index=False)
    old = load_results(tmp_path / "old.csv")
    assert list(old.columns[: len(RESULT_COLUMNS)]) == list(RESULT_COLUMNS) and old.training_return_mean.isna().all()
    (claim,) = [c for c in evaluate_claims(spec, old, band) if c.number == 3]
    assert claim.verdict == "does not hold" and claim.training_verdict == "not recorded" and claim.note == ""


def test_claims_are_inconclusive_when_the_cis_overlap(tmp_path):
    spec = load_spec(
        tiny_spec(tmp_path, envs=["MAHalfCheetah-v0"], conditions=["specified", "no_access"], seeds=[0, 1, 2], references=[])
    )
    out = tmp_path / "out"
    band = {"MAHalfCheetah-v0": {"random_ai": {"mean": 0.0, "std": 1.0}, "expert_ai": {"mean": 1000.0, "std": 1.0}}}
    for seed, (a, b) in enumerate([(500, 450), (300, 520), (700, 600)]):
        _fake_cell(out, f"MAHalfCheetah-v0/specified/pebble/seed_{seed}", [a], [500])
        _fake_cell(out, f"MAHalfCheetah-v0/no_access/pebble/seed_{seed}", [b], [500])
    from sb3_teampref.experiments.report import collect_results

    claims = {c.number: c for c in evaluate_claims(spec, collect_results(spec, out), band)}
    assert claims[2].verdict == "inconclusive"
    assert claims[1].verdict == "not measured"


def test_report_gives_the_share_of_the_gap_the_cloned_human_closes(tmp_path):
    spec = load_spec(
        tiny_spec(
            tmp_path,
            envs=["MAHalfCheetah-v0"],
            conditions=["specified", "partial_access", "partial_access_bc"],
            seeds=[0, 1, 2],
            references=[],
        )
    )
    out = tmp_path / "out"
    band = {"MAHalfCheetah-v0": {"random_ai": {"mean": 0.0, "std": 1.0}, "expert_ai": {"mean": 1000.0, "std": 1.0}}}
    finals = {"specified": [900, 910, 920], "partial_access": [300, 310, 320], "partial_access_bc": [700, 720, 740]}
    # As it trains, random actions after the budget fall far below (section 6.4's drop).
    training = {"specified": [880, 890, 900], "partial_access": [10, 20, 30], "partial_access_bc": [400, 440, 480]}
    for condition, returns in finals.items():
        for seed, final in enumerate(returns):
            _fake_cell(
                out,
                f"MAHalfCheetah-v0/{condition}/pebble/seed_{seed}",
                [final],
                [500],
                training_returns=[training[condition][seed]],
            )
    _fake_cell(out, "MAHalfCheetah-v0/partial_access_bc/pebble/seed_3", [0], [500])  # not in the spec: ignored
    from sb3_teampref.experiments.report import bc_gap_closed, collect_results

    (row,) = bc_gap_closed(spec, collect_results(spec, out))
    assert row["gap_closed"] == pytest.approx((720 - 310) / (910 - 310))  # 0.683
    low, high = row["gap_closed_ci95"]
    assert 0.5 < low < row["gap_closed"] < high < 1.0
    assert row["verdict"] == "met" and row["seeds"]["partial_access_bc"] == [0, 1, 2]
    assert row["training_gap_closed"] == pytest.approx((440 - 20) / (890 - 20))  # 0.483
    assert row["training_gap_closed_ci95"][0] < row["training_gap_closed"] < row["training_gap_closed_ci95"][1]
    assert row["training_final_return"]["partial_access"]["mean"] == pytest.approx(20)
    gained, gap = row["return_differences"]["evaluation"].values()
    assert gained[0] == pytest.approx(720 - 310) and gap[0] == pytest.approx(910 - 310)
    # Welch t-intervals (no pairing: these cells have no evaluation up to the budget step), wider
    # than the seeds' extremes that the percentile bootstrap gave (380 to 440, 580 to 620)
    bc, random, full = (np.array(finals[c], dtype=float) for c in ("partial_access_bc", "partial_access", "specified"))
    assert gained[1:] == pytest.approx([float(x) for x in welch_interval(bc, random)])
    assert gap[1:] == pytest.approx([float(x) for x in welch_interval(full, random)])
    assert gained[1] < 380 and gap[1] < 580 and row["paired"] == dict.fromkeys(row["paired"], False)
    assert row["return_differences"]["as_it_trains"]["bc_minus_random"][0] == pytest.approx(420)
    (tmp_path / "report_met").mkdir()
    (tmp_path / "report_met" / "sanity_band.json").write_text(json.dumps(band))
    write_report(spec, out, tmp_path / "report_met")
    text = (tmp_path / "report_met" / "claims.md").read_text()
    assert "| real human | last 3 (verdict) |" in text and "68% [" in text and "| **met** |" in text
    assert "| as trained | last 3 (verdict) | 20 ± 8 (n=3) | 440 ± 33 (n=3) | 890 ± 8 (n=3) | 420 [" in text
    assert ", p 0.050 | 870 [" in text
    # A cloned human no better than random actions closes none of it, and misses the target.
    for seed, final in enumerate(finals["partial_access"]):
        (out / f"MAHalfCheetah-v0/partial_access_bc/pebble/seed_{seed}/evaluations.json").write_text(
            json.dumps([{"timestep": 500, "return_mean": final + 5 * (seed - 1), "return_std": 1.0}])
        )
    (row,) = bc_gap_closed(spec, collect_results(spec, out))
    assert abs(row["gap_closed"]) < 0.05 and row["gap_closed_ci95"][1] < 0.5 and row["verdict"] == "not met"
    assert row["training_gap_closed"] is None  # those cells recorded no training episodes
    (tmp_path / "report").mkdir()
    (tmp_path / "report" / "sanity_band.json").write_text(json.dumps(band))
    names = {p.name for p in write_report(spec, out, tmp_path / "report")}
    assert {"human_model_gap.json", "figure4.png", "claims.md"} <= names
    assert "figure5.png" not in names  # one method and no reference: nothing to compare there
    text = (tmp_path / "report" / "claims.md").read_text()
    assert "## Beyond the paper: a behaviour-cloned human after the budget" in text and "| **not met** |" in text
    assert "| real human | last 3 (verdict) |" in text and "| as trained | last 3 (verdict) | | | | | | | not recorded |" in text
    # Full access within seed noise of random actions: no gap to share out. The share (8.6, CI
    # about -58 to 64, from a denominator near 0) means nothing, and the verdict says why.
    for seed, (full, bc) in enumerate(zip([330, 290, 345], [400, 410, 420], strict=True)):
        for condition, final in (("specified", full), ("partial_access_bc", bc)):
            (out / f"MAHalfCheetah-v0/{condition}/pebble/seed_{seed}/evaluations.json").write_text(
                json.dumps([{"timestep": 500, "return_mean": final, "return_std": 1.0}])
            )
    (row,) = bc_gap_closed(spec, collect_results(spec, out))
    assert row["return_differences"]["evaluation"]["full_minus_random"][1] <= 0
    assert row["verdict"] == "inconclusive (no gap: full access is within seed noise of random actions)"
    assert np.isinf(row["late_gap_closed_ci95"]).all()  # Fieller's interval: unbounded where the denominator is not apart from 0


def test_a_gap_share_without_a_ci_is_written_as_strict_json(tmp_path):
    """One seed a condition: no CI. The JSON says null, which every parser reads, not NaN; and
    the report leaves no figure open."""
    spec = load_spec(
        tiny_spec(
            tmp_path,
            envs=["MAHalfCheetah-v0"],
            conditions=["specified", "partial_access", "partial_access_bc"],
            references=[],
        )
    )
    out, report_dir = tmp_path / "out", tmp_path / "report"
    for condition, final in {"specified": 900.0, "partial_access": 300.0, "partial_access_bc": 600.0}.items():
        _fake_cell(out, f"MAHalfCheetah-v0/{condition}/pebble/seed_0", [final], [500])
    report_dir.mkdir()
    band = {"MAHalfCheetah-v0": {"random_ai": {"mean": 0.0, "std": 1.0}, "expert_ai": {"mean": 1000.0, "std": 1.0}}}
    (report_dir / "sanity_band.json").write_text(json.dumps(band))
    import matplotlib.pyplot as plt

    open_figures = plt.get_fignums()
    write_report(spec, out, report_dir)
    assert plt.get_fignums() == open_figures  # every figure the report drew is closed

    def refuse(constant):
        raise ValueError(f"not strict JSON: {constant}")

    (row,) = json.loads((report_dir / "human_model_gap.json").read_text(), parse_constant=refuse)
    assert row["gap_closed"] == pytest.approx(0.5) and row["gap_closed_ci95"] == [None, None]
    assert row["verdict"].startswith("inconclusive")


def test_the_gap_share_over_the_last_evaluations_reads_each_cells_last_three(tmp_path):
    """Full access dips at its last evaluation: the verdict's share (the last evaluation) is over
    1, the share of each cell's mean over its last 3 evaluations is not; the first is left out."""
    spec = load_spec(
        tiny_spec(tmp_path, conditions=["specified", "partial_access", "partial_access_bc"], seeds=[0, 1], references=[])
    )
    out = tmp_path / "out"
    curves = {"specified": [0, 1000, 1000, 400], "partial_access": [0, 100, 100, 100], "partial_access_bc": [0, 550, 550, 550]}
    for condition, curve in curves.items():
        for seed in (0, 1):
            returns = [r + 10 * seed for r in curve]
            _fake_cell(out, f"MAHopper-v0/{condition}/pebble/seed_{seed}", returns, [100, 200, 300, 400])
    from sb3_teampref.experiments.report import bc_gap_closed, collect_results

    (row,) = bc_gap_closed(spec, collect_results(spec, out))
    assert row["gap_closed"] == pytest.approx((555 - 105) / (405 - 105))  # 1.5
    assert row["late_evaluations"] == 3 and row["late_final_return"]["specified"]["mean"] == pytest.approx(805)
    assert row["late_gap_closed"] == pytest.approx((555 - 105) / (805 - 105))  # 0.64
    low, high = row["late_gap_closed_ci95"]
    assert low <= row["late_gap_closed"] <= high
    (tmp_path / "report").mkdir()
    band = {"MAHopper-v0": {"random_ai": {"mean": 0.0, "std": 1.0}, "expert_ai": {"mean": 1000.0, "std": 1.0}}}
    (tmp_path / "report" / "sanity_band.json").write_text(json.dumps(band))
    write_report(spec, out, tmp_path / "report")
    text = (tmp_path / "report" / "claims.md").read_text()
    # Welch 95% t-intervals over 2 against 2 seeds (the percentile bootstrap gave the extremes, [440, 460])
    (low, high), (gap_low, gap_high) = (
        [float(x) for x in welch_interval(np.array([a, a + 10.0]), np.array([100.0, 110.0]))] for a in (550.0, 800.0)
    )
    row_text = (
        f"| real human | last 3 (verdict) | 105 ± 5 (n=2) | 555 ± 5 (n=2) | 805 ± 5 (n=2) | 450 [{low:.0f}, {high:.0f}], "
        f"p 0.167 (min p 0.167) | 700 [{gap_low:.0f}, {gap_high:.0f}], p 0.167 (min p 0.167) | 64%"
    )
    assert row_text in text


def test_the_final_evaluation_is_the_last_row_whole_not_the_last_value_per_column(tmp_path):
    # Each cell records training episodes at its first evaluation only: the final one has none, so
    # the as-it-trains share is not given (pandas' groupby().last() took the earlier value instead).
    spec = load_spec(
        tiny_spec(
            tmp_path,
            envs=["MAHalfCheetah-v0"],
            conditions=["specified", "partial_access", "partial_access_bc"],
            seeds=[0, 1],
            references=[],
        )
    )
    out = tmp_path / "out"
    for condition, final in {"specified": 900, "partial_access": 300, "partial_access_bc": 600}.items():
        for seed in range(2):
            cell = f"MAHalfCheetah-v0/{condition}/pebble/seed_{seed}"
            _fake_cell(out, cell, [final - 50, final + seed], [250, 500], training_returns=[final - 100])
    from sb3_teampref.experiments.report import bc_gap_closed, collect_results

    df = collect_results(spec, out)
    assert df.training_return_mean.notna().sum() == 6
    (row,) = bc_gap_closed(spec, df)
    assert row["final_return"]["partial_access_bc"]["mean"] == pytest.approx(600.5)
    assert row["training_gap_closed"] is None and row["training_final_return"] is None


def test_report_sets_the_methods_side_by_side_against_the_first(tmp_path):
    spec = load_spec(
        tiny_spec(tmp_path, envs=["MAHalfCheetah-v0"], methods=["pebble", "rune", "surf"], seeds=[0, 1, 2], references=[])
    )
    out = tmp_path / "out"
    finals = {"pebble": [5400, 5500, 5450], "rune": [5420, 5480, 5460], "surf": [4000, 4100, 4050]}
    for method, returns in finals.items():
        for seed, final in enumerate(returns):
            _fake_cell(out, f"MAHalfCheetah-v0/specified/{method}/seed_{seed}", [final - 1000, final], [250, 500])
    _fake_cell(out, "MAHalfCheetah-v0/specified/surf/seed_3", [0, 0], [250, 500])  # not in the spec: ignored
    from sb3_teampref.experiments.report import collect_results, method_comparison

    rows = {r["method"]: r for r in method_comparison(spec, collect_results(spec, out))}
    assert rows["pebble"]["final_return"] == {0: 5400, 1: 5500, 2: 5450} and rows["pebble"]["difference"] is None
    assert rows["pebble"]["curve_mean"] == pytest.approx(5450 - 500)
    assert rows["rune"]["difference"] == pytest.approx(10 / 3) and rows["rune"]["verdict"] == "agree within seed noise"
    low, high = rows["surf"]["difference_ci95"]
    assert rows["surf"]["difference"] == pytest.approx(-1400) and rows["surf"]["verdict"] == "surf lower"
    # the Welch interval of the last evaluations (here the final minus 500 in every cell), wider
    # than the seeds' extremes (-1500 to -1300) that the percentile bootstrap gave
    surf, pebble = (np.array(finals[m], dtype=float) - 500 for m in ("surf", "pebble"))
    assert [low, high] == pytest.approx([float(x) for x in welch_interval(surf, pebble)]) and low < -1500
    assert rows["surf"]["p_less"] == pytest.approx(0.05) and not rows["surf"]["ci_only"]  # 3 against 3: complete separation
    assert rows["surf"]["readings"]["final"]["effect"] == pytest.approx(-1400) and rows["surf"]["late_mean"] == 3550
    band = {"MAHalfCheetah-v0": {"random_ai": {"mean": 0.0, "std": 1.0}, "expert_ai": {"mean": 6000.0, "std": 1.0}}}
    (tmp_path / "report").mkdir()
    (tmp_path / "report" / "sanity_band.json").write_text(json.dumps(band))
    names = {p.name for p in write_report(spec, out, tmp_path / "report")}
    assert {"methods.json", "figure5.png"} <= names
    text = (tmp_path / "report" / "claims.md").read_text()
    assert "| MAHalfCheetah-v0 | surf | 4000, 4100, 4050 | 4050 ± 41 | 3550 | 3550 | 1 | -1400 [" in text
    assert "| 0.050 |" in text and "| **surf lower** |" in text
    # One method: nothing to set side by side.
    one = load_spec(tiny_spec(tmp_path, envs=["MAHalfCheetah-v0"], seeds=[0, 1, 2], references=[]))
    assert method_comparison(one, collect_results(one, out)) == []


def test_a_references_only_grid_trains_fastsac_beside_sb3_sac(tmp_path):
    from stable_baselines3 import SAC

    from sb3_teampref import FastSAC

    spec = load_spec(tiny_spec(tmp_path, conditions=[], methods=[], references=["sac", "fastsac"]))
    assert [c.key for c in spec.cells()] == ["MAHopper-v0/specified/sac/seed_0", "MAHopper-v0/specified/fastsac/seed_0"]
    out = tmp_path / "out"
    assert set(run_experiment(spec, out, workers=0, progress_bar=False).values()) == {"done"}
    for name, cls in (("sac", SAC), ("fastsac", FastSAC)):
        folder = out / f"MAHopper-v0/specified/{name}/seed_0"
        assert json.loads((folder / CELL_FILES["result"]).read_text())["timestep"] == 500
        assert type(cls.load(folder / CELL_FILES["model"])) is cls
    with pytest.raises(ExperimentSpecError, match="conditions is empty"):
        load_spec(tiny_spec(tmp_path, conditions=[], references=[]))


def test_a_specs_manual_backward_reaches_its_cells_config_and_models(tmp_path):
    from stable_baselines3 import SAC

    from sb3_teampref import FastSAC

    spec = load_spec(tiny_spec(tmp_path, params={**TINY_PARAMS, "manual_backward": True}, references=["fastsac", "sac"]))
    out = tmp_path / "out"
    assert set(run_experiment(spec, out, workers=0, progress_bar=False).values()) == {"done"}
    # FastSAC's argument: the PbRL cell's and the fastsac reference's; SB3's SAC has none
    for method, cls, recorded in (("pebble", TeamPbrlSAC, True), ("fastsac", FastSAC, True), ("sac", SAC, None)):
        folder = out / f"MAHopper-v0/specified/{method}/seed_0"
        config = json.loads((folder / CELL_FILES["config"]).read_text())
        assert config["hyperparams"].get("manual_backward") is recorded, method
        model = cls.load(folder / CELL_FILES["model"])
        assert getattr(model, "manual_backward", None) is recorded, method
    # A spec without it records no such key: the cells made before the argument still match.
    plain = load_spec(tiny_spec(tmp_path, references=["fastsac", "sac"]))
    assert all("manual_backward" not in cell_settings(plain, cell)["hyperparams"] for cell in plain.cells())


def test_a_cells_evaluations_are_reproducible(tmp_path):
    # The evaluation env is reseeded before each evaluation: the same cell run twice scores the
    # same, and a cell scores from the same start states at every evaluation.
    params = {**TINY_PARAMS, "learning_starts": 1000}  # no update in 500 steps: one policy
    spec = load_spec(tiny_spec(tmp_path, conditions=[], methods=[], references=["sac"], params=params))
    returns = []
    for out in (tmp_path / "a", tmp_path / "b"):
        assert set(run_experiment(spec, out, workers=0, progress_bar=False).values()) == {"done"}
        evaluations = json.loads((out / "MAHopper-v0/specified/sac/seed_0" / CELL_FILES["evaluations"]).read_text())
        returns.append([e["return_mean"] for e in evaluations])
    assert len(returns[0]) == 2 and returns[0] == returns[1]
    assert returns[0][0] == returns[0][1]


def test_evaluate_reruns_the_kept_policies_in_the_cells_own_evaluation_env(tmp_path, capsys):
    import gymnasium as gym
    from stable_baselines3.common.evaluation import evaluate_policy
    from stable_baselines3.common.vec_env import DummyVecEnv
    from stable_baselines3.sac.policies import SACPolicy

    from sb3_teampref.experiments.cell import EVAL_SEED_OFFSET
    from sb3_teampref.experiments.cli import main
    from sb3_teampref.experiments.evaluate import ReevaluationError, reevaluate_experiment

    # The human side differs from the training env's (no access: a random human) and from
    # gym.make's default human: only the cell's own evaluation env (the flexible humans, full
    # access) scores as it did. eval_freq divides n_timesteps: the last evaluation still comes
    # after the last gradient update, so it is of the policy saved (an evaluation in the last
    # step's on_step would precede that step's update: 2078.19 against 2121.16 before the fix).
    condition = {"name": "flexible_no_access", "human_policies": "flexible", "access_budget": 0.0}
    spec_path = tiny_spec(tmp_path, envs=["MAHalfCheetah-v0"], conditions=[condition], n_timesteps=300, eval_freq=150)
    spec = load_spec(spec_path)
    out = tmp_path / "out"
    assert set(run_experiment(spec, out, workers=0, progress_bar=False).values()) == {"done"}
    keys = {c.method: c.key for c in spec.cells()}
    folders = {method: out / key for method, key in keys.items()}
    assert set(folders) == {"pebble", "sac"}
    finals = {m: json.loads((f / CELL_FILES["result"]).read_text())["final"]["return_mean"] for m, f in folders.items()}

    with pytest.raises(ReevaluationError, match="episodes must be a positive integer, got 0"):
        reevaluate_experiment(spec, out, 0, 0)
    with pytest.raises(SystemExit):
        main(["evaluate", str(spec_path), "--out", str(out), "--episodes", "0", "--seed", "0"])
    assert "expected an integer >= 1, got '0'" in capsys.readouterr().err
    assert not any(f.joinpath(CELL_FILES["reevaluations"]).exists() for f in folders.values())

    main(["evaluate", str(spec_path), "--out", str(out), "--episodes", "2", "--seed", "7"])
    assert "re-evaluated 2 cells, skipped 0" in capsys.readouterr().out
    for folder in folders.values():
        (entry,) = json.loads((folder / CELL_FILES["reevaluations"]).read_text())
        assert (entry["episodes"], entry["seed"]) == (2, 7) and len(entry["returns"]) == 2
        assert entry["return_mean"] == pytest.approx(np.mean(entry["returns"]))
        assert len(entry["policy_sha256"]) == 64 and entry["git_commit"] and entry["cpu"]
    table = pd.read_csv(out / "reevaluation_2ep_seed7.csv", float_precision="round_trip")
    assert table.method.tolist() == ["pebble", "sac"] and table.final_return_mean.tolist() == [finals["pebble"], finals["sac"]]

    # The cell's own settings (its eval episodes, from its evaluation seed) give its final
    # evaluation again, to the last bit; the entry is added beside the first.
    lines = []
    again = reevaluate_experiment(spec, out, spec.eval_episodes, EVAL_SEED_OFFSET + 0, log=lines.append)
    for method, folder in folders.items():
        assert again.evaluated[keys[method]]["return_mean"] == finals[method], method
        assert [(e["episodes"], e["seed"]) for e in json.loads((folder / CELL_FILES["reevaluations"]).read_text())] == [
            (2, 7),
            (1, EVAL_SEED_OFFSET),
        ]
    # ... which another env does not: the training env (a random human) or gym.make's default human.
    policy = SACPolicy.load(str(folders["pebble"] / CELL_FILES["policy"]), device="cpu")
    for kwargs in (spec.env_kwargs(spec.cells()[0]), {}):
        env = DummyVecEnv([lambda kwargs=kwargs: gym.make("MAHalfCheetah-v0", **kwargs)])
        env.seed(EVAL_SEED_OFFSET)
        mean, _ = evaluate_policy(policy, env, n_eval_episodes=1, deterministic=True, warn=False)
        assert mean != finals["pebble"], kwargs

    # A cell without its policy is named and skipped; none at all to evaluate is an error.
    (folders["sac"] / CELL_FILES["policy"]).unlink()
    main(["evaluate", str(spec_path), "--out", str(out), "--episodes", "1", "--seed", str(EVAL_SEED_OFFSET)])
    printed = capsys.readouterr().out
    assert f"[{keys['sac']}] skipped: no policy.zip" in printed and "re-evaluated 1 cells, skipped 1" in printed
    with pytest.raises(SystemExit, match=r"no cell in .* could be re-evaluated \(1 skipped\)"):
        main(["evaluate", str(spec_path), "--out", str(out), "--episodes", "1", "--seed", "0", "--only", "method=sac"])


def test_report_says_whether_fastsac_and_sac_learn_alike(tmp_path):
    from sb3_teampref.experiments.report import collect_results, reference_agreement

    spec = load_spec(tiny_spec(tmp_path, conditions=[], methods=[], seeds=[0, 1, 2], references=["sac", "fastsac"]))
    out = tmp_path / "out"
    finals = {"sac": [4000, 4600, 5200], "fastsac": [4300, 4700, 5000]}
    for name, returns in finals.items():
        for seed, final in enumerate(returns):
            _fake_cell(out, f"MAHopper-v0/specified/{name}/seed_{seed}", [final / 2, final], [250, 500])
    (row,) = reference_agreement(spec, collect_results(spec, out))
    assert row["readings"]["final"]["effect"] == pytest.approx(4666.67 - 4600, abs=0.01)
    assert row["difference"] == pytest.approx(0.75 * (4666.67 - 4600), abs=0.01)  # the last evaluations: (final / 2 + final) / 2
    assert row["difference_ci95"][0] < 0 < row["difference_ci95"][1] and row["verdict"] == "agree within seed noise"
    assert row["final_return"]["fastsac"] == {0: 4300, 1: 4700, 2: 5000}
    for seed in range(3):  # FastSAC far below: the CI leaves 0
        _write = out / f"MAHopper-v0/specified/fastsac/seed_{seed}" / CELL_FILES["evaluations"]
        _write.write_text(json.dumps([{"timestep": 500, "return_mean": 1000.0 + seed, "return_std": 1.0}]))
    (row,) = reference_agreement(spec, collect_results(spec, out))
    assert row["difference_ci95"][1] < 0 and row["verdict"] == "fastsac lower"
    band = {"MAHopper-v0": {"random_ai": {"mean": 0.0, "std": 1.0}, "expert_ai": {"mean": 5000.0, "std": 1.0}}}
    (tmp_path / "report").mkdir()
    (tmp_path / "report" / "sanity_band.json").write_text(json.dumps(band))
    names = {p.name for p in write_report(spec, out, tmp_path / "report")}
    assert {"references.png", "claims.md"} <= names
    assert "| **fastsac lower** |" in (tmp_path / "report" / "claims.md").read_text()


# ---------------------------------------------------------------------- statistics at small n
def test_the_welch_interval_covers_its_label_at_3_against_3_where_the_old_percentile_bootstrap_did_not():
    """Normal data, 3 runs against 3, 4 000 draws: the report's Welch 95% t-interval covers the
    true difference at least 90% of the time (about 96%, and about 95% with unequal spreads). The
    percentile bootstrap the report used before (each group resampled over its own seeds) covers
    about 80%: with 3 runs its interval is little more than the runs' range."""
    from scipy import stats

    rng = np.random.default_rng(0)
    a, b = rng.normal(0.0, 1.0, (4000, 3)), rng.normal(0.0, 1.0, (4000, 3))
    low, high = welch_interval(a, b)
    assert ((low <= 0) & (0 <= high)).mean() >= 0.9
    a, b = rng.normal(1.0, 3.0, (4000, 3)), rng.normal(0.0, 0.5, (4000, 3))  # unequal spreads: Welch's case
    low, high = welch_interval(a, b)
    assert ((low <= 1) & (1 <= high)).mean() >= 0.9

    def difference(x, y, axis=-1):
        return x.mean(axis) - y.mean(axis)

    covered, draws = 0, 600
    for i in range(draws):  # the call the report made, with fewer resamples (2 000, not 5 000)
        ci = stats.bootstrap(
            (a[i] - 1.0, b[i]), difference, n_resamples=2000, method="percentile", vectorized=True, rng=np.random.default_rng(i)
        ).confidence_interval
        covered += ci.low <= 0 <= ci.high
    assert covered / draws < 0.85


def test_the_permutation_p_is_exact_and_the_rule_says_where_the_seeds_cannot_reach_it():
    from sb3_teampref.experiments.report import compare_runs, decide, permutation_p

    # Complete separation of 3 against 3 is 1 of C(6, 3) = 20 relabellings; of 2 against 3, 1 of 10.
    assert permutation_p([4.0, 5.0, 6.0], [1.0, 2.0, 3.0]) == pytest.approx(0.05)
    assert permutation_p([4.0, 5.0], [1.0, 2.0, 3.0]) == pytest.approx(0.1)
    assert permutation_p([1.0, 2.0, 3.0]) == pytest.approx(0.125)  # one sample: 1 of 2^3 sign flips
    effect = compare_runs([4.0, 5.0, 6.0], [1.0, 2.0, 3.0])
    assert effect.design == "Welch" and effect.min_p == pytest.approx(0.05) and decide(effect) == ("holds", False)
    # The CI apart from 0 but the runs overlap: p = 2/35 > 0.05 (the seeds allow 1/35), inconclusive.
    effect = compare_runs([2.1, 3.7, 3.4], [2.3, 0.5, -0.3, -0.1])
    assert effect.low > 0 and effect.p_greater == pytest.approx(2 / 35) and decide(effect) == ("inconclusive", False)
    # 2 against 3 cannot reach 0.05: the CI alone decides, and says so.
    effect = compare_runs([4.0, 4.1], [1.0, 1.1, 1.2])
    assert effect.min_p == pytest.approx(0.1) and decide(effect) == ("holds", True)
    assert decide(compare_runs([1.0, 1.1, 1.2], offset=2.0)) == ("does not hold", True)  # 3 seeds one-sample: min 0.125
    assert decide(compare_runs([1.0], [0.0]))[0] == "inconclusive (one seed: no CI)"


def test_runs_paired_by_common_random_numbers_get_the_paired_statistic(tmp_path):
    """Simulated: a seed effect shared by both conditions (one run up to the budget step). The
    paired interval covers at least 90% and is far tighter than Welch's, which ignores the pairs.
    In a report, pairing is read from the data: equal evaluations up to the budget step."""
    from sb3_teampref.experiments.report import bc_gap_closed, collect_results, paired_interval, runs_are_paired

    rng = np.random.default_rng(1)
    seed_effect = rng.normal(0.0, 1.0, (4000, 3))
    a, b = seed_effect + 0.2 + rng.normal(0.0, 0.1, (4000, 3)), seed_effect + rng.normal(0.0, 0.1, (4000, 3))
    low, high = paired_interval(a, b)
    assert ((low <= 0.2) & (0.2 <= high)).mean() >= 0.9
    welch_low, welch_high = welch_interval(a, b)
    assert np.median(high - low) < np.median(welch_high - welch_low) / 3

    conditions = ["specified", "no_access", "partial_access", "partial_access_bc"]
    spec = load_spec(tiny_spec(tmp_path, conditions=conditions, seeds=[0, 1, 2], n_timesteps=1000, references=[]))
    out, steps = tmp_path / "out", [100, 400, 700, 1000]  # the budget (0.1) ends at step 100
    for seed, base in enumerate([200.0, 500.0, 800.0]):  # a large seed effect
        at_budget = base + 0.123456789  # the same run up to step 100: equal to the last digit
        curves = {
            "specified": [at_budget, base + 500, base + 510, base + 505 + seed],
            "partial_access": [at_budget, base + 400, base + 405, base + 402 - seed],
            "partial_access_bc": [base + 1.0, base + 450, base + 455, base + 452],  # its own run: not paired
            "no_access": [base - 100, base - 50, base - 40, base - 45],
        }
        for condition, curve in curves.items():
            _fake_cell(out, f"MAHopper-v0/{condition}/pebble/seed_{seed}", curve, steps)
    df = collect_results(spec, out)
    assert runs_are_paired(spec, df, "MAHopper-v0", "pebble", "specified", "partial_access")
    assert not runs_are_paired(spec, df, "MAHopper-v0", "pebble", "partial_access", "partial_access_bc")
    assert not runs_are_paired(spec, df, "MAHopper-v0", "pebble", "specified", "no_access")  # differ from the start
    band = {"MAHopper-v0": {"random_ai": {"mean": 0.0, "std": 1.0}, "expert_ai": {"mean": 1000.0, "std": 1.0}}}
    (claim,) = [c for c in evaluate_claims(spec, df, band) if c.number == 3]
    late = {r.comparison.split(": ", 1)[1]: r.effect for r in claim.rows if r.reading == "late" and r.protocol == "evaluation"}
    paired, independent = late["specified - partial_access"], late["partial_access - no_access"]
    assert paired.design == "paired" and independent.design == "Welch"
    assert paired.high - paired.low < 0.1 and paired.low > 0  # about 0.10 apart in every seed, despite 0.3 between seeds
    assert paired.min_p == 0.125  # 3 pairs: 2^3 sign flips
    (row,) = bc_gap_closed(spec, df)
    assert row["paired"] == {
        "partial_access-partial_access_bc": False,
        "partial_access_bc-specified": False,
        "partial_access-specified": True,
    }
    assert row["readings"]["evaluation"]["late"]["differences"]["full_minus_random"]["design"] == "paired"
    # One digit off at the budget step, and the runs are independent again.
    folder = out / "MAHopper-v0/partial_access/pebble/seed_1"
    rows = json.loads((folder / CELL_FILES["evaluations"]).read_text())
    rows[0]["return_mean"] += 1e-9
    (folder / CELL_FILES["evaluations"]).write_text(json.dumps(rows))
    assert not runs_are_paired(spec, collect_results(spec, out), "MAHopper-v0", "pebble", "specified", "partial_access")


def test_the_verdict_reads_the_last_three_evaluations_with_the_final_and_the_curve_beside(tmp_path):
    """Specified ahead of flexible only at the final evaluation (a lucky last one): the verdict,
    on each cell's last 3 evaluations, is inconclusive; the final reading alone would hold."""
    spec = load_spec(
        tiny_spec(tmp_path, envs=["MAHalfCheetah-v0"], conditions=["specified", "flexible"], seeds=[0, 1, 2], references=[])
    )
    out, steps = tmp_path / "out", [100, 200, 300, 400, 500]
    for seed in range(3):
        spread = [0, 90, -90][seed]
        _fake_cell(out, f"MAHalfCheetah-v0/specified/pebble/seed_{seed}", [300, 600, 800 + spread, 700, 950 + seed], steps)
        _fake_cell(out, f"MAHalfCheetah-v0/flexible/pebble/seed_{seed}", [400, 700, 800 - spread, 760, 850 + seed], steps)
    from sb3_teampref.experiments.report import collect_results

    band = {"MAHalfCheetah-v0": {"random_ai": {"mean": 0.0, "std": 1.0}, "expert_ai": {"mean": 1000.0, "std": 1.0}}}
    (claim,) = [c for c in evaluate_claims(spec, collect_results(spec, out), band) if c.number == 1]
    rows = {r.reading: r for r in claim.rows if r.protocol == "evaluation"}
    assert set(rows) == {"late", "final", "curve"} and [r.decides for r in rows.values()] == [True, False, False]
    assert rows["final"].verdict == "holds" and rows["final"].effect.effect == pytest.approx(0.1)
    assert rows["late"].effect.effect == pytest.approx((2450 - 2410) / 3 / 1000) and rows["late"].effect.low < 0
    assert rows["curve"].effect.effect == pytest.approx((3350 - 3510) / 5 / 1000)
    assert claim.verdict == "inconclusive" and claim.training_verdict == "not recorded"


def test_every_report_normalises_an_env_with_the_one_band_the_package_ships(tmp_path):
    """Two reports whose folders hold other bands for one env (as the shipped reports did:
    1 651.8 and 1 706.7 for MAHalfCheetah's random floor) normalise it alike, with the package's
    band; and every shipped report uses the package's band of each of its envs."""
    from sb3_teampref.experiments.report import normalised_readings, shipped_sanity_bands

    shipped = shipped_sanity_bands()
    assert {"MAHalfCheetah-v0", "MAHighwayRight-v0"} <= set(shipped)
    assert all("computed_on" in band and band["taken_from"] and band["why"] for band in shipped.values())
    spec = load_spec(tiny_spec(tmp_path, envs=["MAHalfCheetah-v0"], seeds=[0, 1], references=[]))
    out = tmp_path / "out"
    for seed in range(2):
        _fake_cell(out, f"MAHalfCheetah-v0/specified/pebble/seed_{seed}", [3000.0, 5000.0 + seed], [250, 500])
    scores = []
    for name, floor in (("a", 1651.8), ("b", 1706.7)):
        report_dir = tmp_path / name
        report_dir.mkdir()
        stale = {"MAHalfCheetah-v0": {"random_ai": {"mean": floor, "std": 1.0}, "expert_ai": {"mean": 5600.0, "std": 1.0}}}
        (report_dir / "sanity_band.json").write_text(json.dumps(stale))
        write_report(spec, out, report_dir)
        used = json.loads((report_dir / "sanity_band.json").read_text())
        assert used["MAHalfCheetah-v0"]["source"] == "package"
        assert used["MAHalfCheetah-v0"]["random_ai"] == shipped["MAHalfCheetah-v0"]["random_ai"]
        scores.append(normalised_readings(load_results(report_dir / "results.csv"), used).late.tolist())
        assert "the package's band" in (report_dir / "claims.md").read_text()
    assert scores[0] == scores[1]
    experiments = Path(__file__).parents[1] / "benchmarks" / "results" / "experiments"
    reports = sorted(p.parent for p in experiments.glob("*/sanity_band.json"))  # every rendered report
    assert {p.name for p in reports} >= set(SHIPPED_REPORTS)
    seen: dict[str, tuple[str, dict]] = {}
    for folder in reports:
        for env_id, band in json.loads((folder / "sanity_band.json").read_text()).items():
            values = {k: band.get(k) for k in ("random_ai", "expert_ai")}
            if env_id in shipped:
                assert values == {k: shipped[env_id].get(k) for k in values}, (folder.name, env_id)
            else:  # an env the package has no band for (its report computed one): the same in every report
                assert "computed_on" in band, (folder.name, env_id)
            first = seen.setdefault(env_id, (folder.name, values))
            assert values == first[1], f"{folder.name} and {first[0]} normalise {env_id} differently"


SHIPPED_REPORTS = ["bc_cheetah_cpu", "bc_highway_cpu", "fastsac_cheetah_cpu", "figure4_cheetah_cpu", "methods_cheetah_cpu"]


@pytest.mark.parametrize("name", SHIPPED_REPORTS)
def test_a_shipped_report_is_what_the_report_renders_from_its_cells(name):
    """Every shipped claims.md states its rule and both protocols, and is the one the report
    code renders from the report's own cells/ (re-rendered, not left behind by a code change);
    its results.csv has every column, training_return_mean included."""
    from sb3_teampref.experiments.report import claims_markdown, collect_results, shipped_sanity_bands

    folder = Path(__file__).parents[1] / "benchmarks" / "results" / "experiments" / name
    spec = load_spec(name)
    bands = {env_id: {**band, "source": "package"} for env_id, band in shipped_sanity_bands().items()}
    text = (folder / "claims.md").read_text()
    assert "**Verdict.**" in text and "**Two protocols, two verdicts.**" in text
    assert "| # | claim | with the real human (evaluation) | as the team trained (the paper's curves) |" in text
    assert text == claims_markdown(spec, collect_results(spec, folder / "cells"), bands)
    columns = pd.read_csv(folder / "results.csv", nrows=1).columns.tolist()
    assert columns[: len(RESULT_COLUMNS)] == list(RESULT_COLUMNS)


def test_an_iqm_appears_only_where_a_group_pools_ten_runs_over_several_envs(tmp_path):
    """Figure 5's four envs, 3 seeds each: 12 runs a method, so claim 4 gets a pooled IQM row
    (rliable, stratified bootstrap; not the verdict) beside the per-env verdicts, and the
    aggregate draws IQMs; one env of 3 runs gets means."""
    from sb3_teampref.experiments.report import collect_results, plot_aggregate

    envs = ["MAWalker-v0", "MAHopper-v0", "MAAnt-v0", "MASwimmer-v0"]
    spec = load_spec(tiny_spec(tmp_path, envs=envs, methods=["pebble", "rune"], seeds=[0, 1, 2], references=[]))
    out = tmp_path / "out"
    for env_id in envs:
        for seed in range(3):
            for method, final in (("pebble", 700.0), ("rune", 800.0)):
                returns = [final - 100 + seed, final - 50 + seed, final + seed, final + 5 * seed]
                _fake_cell(out, f"{env_id}/specified/{method}/seed_{seed}", returns, [125, 250, 375, 500])
    band = {e: {"random_ai": {"mean": 0.0, "std": 1.0}, "expert_ai": {"mean": 1000.0, "std": 1.0}} for e in envs}
    df = collect_results(spec, out)
    (claim,) = [c for c in evaluate_claims(spec, df, band) if c.number == 4]
    (pooled,) = [r for r in claim.rows if r.reading == "pooled"]
    assert pooled.effect is None and "rune IQM" in pooled.text and "(12 runs)" in pooled.text
    assert claim.verdict == "holds" and len([r for r in claim.rows if r.decides]) == 4 + 4  # 4 envs x 2 protocols
    assert plot_aggregate(spec, df, band, tmp_path / "aggregate")
    one = load_spec(tiny_spec(tmp_path, envs=envs[:1], methods=["pebble", "rune"], seeds=[0, 1, 2], references=[]))
    (claim,) = [c for c in evaluate_claims(one, collect_results(one, out), band) if c.number == 4]
    assert not [r for r in claim.rows if r.reading == "pooled"]
