"""benchmarks/frozen_reward_sac.py: the class-means mode runs from a committed cell folder where the
run's model.zip is not, and bad input is refused by name before anything trains."""

import json
from pathlib import Path

import pytest
from conftest import load_benchmark

ROOT = Path(__file__).resolve().parents[1]
PROBE = ROOT / "benchmarks" / "results" / "highway_reward_probe_rl_rune_seed0.json"
CELLS = (
    ROOT / "benchmarks" / "results" / "experiments" / "highway_rune_cpu" / "cells" / "MAHighwayRight-v0" / "specified" / "rune"
)
CELL = CELLS / "seed_0"


@pytest.fixture(scope="module")
def bench():
    return load_benchmark("frozen_reward_sac")


def test_the_class_means_come_from_the_committed_cell_folder_without_the_model(bench, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)  # no runs/ here: the model is absent
    args, cell, means, out = bench.setup(["--cell", str(CELL), "--class-means", str(PROBE)])
    assert args.model is None
    assert cell == {
        "spec": "highway_rune_cpu",
        "env_id": "MAHighwayRight-v0",
        "condition": "specified",
        "method": "rune",
        "seed": 0,
        "env_kwargs": {"access_budget": 1.0},
    }
    (scored,) = json.loads(PROBE.read_text())["candidates"].values()
    assert means == {float(k): v for k, v in scored["class_means"].items()} and len(means) == 6
    assert args.probed_model == scored["model"]
    # the same name as the committed run's JSON, which was made with --model
    assert out.name == "frozen_reward_sac_highway_rune_cpu_rune_seed0_class_means_sac_seed0"
    assert out.with_suffix(".json").is_file()


@pytest.mark.parametrize(
    "argv, message",
    [
        (
            ["--cell", str(CELLS / "seed_1"), "--class-means", str(PROBE)],
            "scores no run at 'highway_rune_cpu/MAHighwayRight-v0/specified/rune/seed_1/model.zip'",
        ),
        (["--cell", "no_such_folder", "--class-means", str(PROBE)], "--cell 'no_such_folder' is no folder"),
        (["--cell", ".", "--class-means", str(PROBE)], "no config.json at 'config.json'"),
        (["--cell", str(CELL)], "goes with --class-means"),
        (["--cell", str(CELL), "--class-means", "no_probe.json"], "--class-means 'no_probe.json' is no file"),
        (
            ["--model", "runs/highway_rune_cpu/MAHighwayRight-v0/specified/rune/seed_0/model.zip", "--class-means", str(PROBE)],
            f"is no file; its class means need no model: --cell {str(CELL)!r}",
        ),
        (["--model", "runs/x/model.zip"], "--model 'runs/x/model.zip' is no file"),
        (["--model", "m.zip", "--cell", str(CELL)], "not allowed with argument"),
        (["--class-means", str(PROBE)], "one of the arguments --model --cell is required"),
        (["--cell", str(CELL), "--class-means", str(PROBE), "--steps", "0"], "--steps must be positive, got 0"),
    ],
)
def test_bad_input_is_refused_by_name_before_anything_trains(bench, tmp_path, monkeypatch, capsys, argv, message):
    monkeypatch.chdir(tmp_path)
    with pytest.raises(SystemExit):
        bench.main(argv)
    assert message in capsys.readouterr().err
    assert not any(tmp_path.iterdir())


def test_a_probe_json_is_matched_to_a_model_here_by_its_path(bench, tmp_path):
    model = tmp_path / "run" / "model.zip"
    model.parent.mkdir()
    model.write_bytes(b"")
    probe = tmp_path / "probe.json"
    probe.write_text(json.dumps({"candidates": {"a": {"model": str(model), "class_means": {"-1": -0.5, "1": 0.5}}}}))
    cell = {"spec": "s", "env_id": "MAHighwayRight-v0", "condition": "specified", "method": "rune", "seed": 0}
    assert bench.class_means_of(probe, cell, model) == ({-1.0: -0.5, 1.0: 0.5}, str(model))
    with pytest.raises(ValueError, match=r"scores no run at .*other\.zip"):
        bench.class_means_of(probe, cell, tmp_path / "other.zip")
    probe.write_text("[]")
    with pytest.raises(ValueError, match="is no probe JSON with 'candidates'"):
        bench.class_means_of(probe, cell, model)


def test_sac_on_the_class_means_trains_and_evaluates_as_a_cell_without_the_model(bench, tmp_path, monkeypatch):
    from stable_baselines3.common.vec_env import DummyVecEnv
    from stable_baselines3.sac.policies import SACPolicy

    import sb3_teampref.algorithms.checkpoint as checkpoint
    from sb3_teampref.envs.registry import make_env
    from sb3_teampref.experiments.cell import EVAL_SEED_OFFSET
    from sb3_teampref.experiments.team_evaluation import evaluate_team

    def no_model(path):
        raise AssertionError(f"the class means need no reward model, yet {path} was loaded")

    monkeypatch.setattr(checkpoint, "load_learned_reward", no_model)
    monkeypatch.chdir(tmp_path)
    monkeypatch.setattr(bench, "RESULTS", tmp_path / "results")
    (tmp_path / "results").mkdir()
    argv = ["--cell", str(CELL), "--class-means", str(PROBE), "--steps", "20", "--eval-freq", "20", "--eval-episodes", "1"]
    bench.main([*argv, "--name", "tiny"])
    result = json.loads((tmp_path / "results" / "frozen_reward_sac_tiny.json").read_text())
    assert (tmp_path / "results" / "frozen_reward_sac_tiny.png").is_file()
    assert result["reward"] == "class means of r_hat" and len(result["class_means"]) == 6
    assert result["reward_model_of"]["cell"] == str(CELL) and result["reward_model_of"]["learned_reward_offset"] is None
    assert result["reward_model_of"]["model"].endswith("highway_rune_cpu/MAHighwayRight-v0/specified/rune/seed_0/model.zip")
    (evaluation,) = result["evaluations"]
    assert evaluation["timestep"] == 20 and evaluation["success_rate"] in (0.0, 1.0)
    # 20 steps, no update (learning_starts 1000): the saved policy is the one evaluated, and the
    # cell's evaluation of it from the cell's reset seed gives the same numbers
    policy = SACPolicy.load(str(tmp_path / result["policy"]), device="cpu")
    env = DummyVecEnv([lambda: make_env("MAHighwayRight-v0")])
    scores = evaluate_team(policy, env, 1, EVAL_SEED_OFFSET + 0)
    assert (scores["return_mean"], scores["return_std"], scores["success_rate"]) == (
        evaluation["return_mean"],
        evaluation["return_std"],
        evaluation["success_rate"],
    )


def test_the_class_means_are_rescaled_to_the_true_span():
    bench = load_benchmark("frozen_reward_sac")
    (scored,) = json.loads(PROBE.read_text())["candidates"].values()
    means = {float(k): v for k, v in scored["class_means"].items()}
    assert bench.rescaled_class_means(means, None) == means
    scaled = bench.rescaled_class_means(means, "scale")
    ratio = 2.0 / (max(means.values()) - min(means.values()))
    assert all(scaled[c] == pytest.approx(means[c] * ratio) for c in means) and ratio > 2
    assert max(scaled.values()) - min(scaled.values()) == pytest.approx(2.0)
    mapped = bench.rescaled_class_means(means, "affine")
    assert (min(mapped.values()), max(mapped.values())) == (pytest.approx(-1.0), pytest.approx(1.0))
    assert sorted(mapped, key=mapped.get) == sorted(means, key=means.get)  # the order is kept
    with pytest.raises(ValueError, match="'shift' is none of"):
        bench.rescaled_class_means(means, "shift")
    with pytest.raises(ValueError, match="all equal"):
        bench.rescaled_class_means({-1.0: 0.2, 1.0: 0.2}, "scale")


def test_rescale_without_class_means_is_refused_by_name(bench, tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "m.zip").write_bytes(b"")
    with pytest.raises(SystemExit):
        bench.main(["--model", "m.zip", "--rescale", "scale"])
    assert "--rescale 'scale' goes with --class-means" in capsys.readouterr().err


def test_the_rescaled_run_has_its_own_name_and_records_what_it_paid(bench, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    monkeypatch.setattr(bench, "RESULTS", tmp_path / "results")
    (tmp_path / "results").mkdir()
    argv = ["--cell", str(CELL), "--class-means", str(PROBE), "--rescale", "scale"]
    _, _, means, out = bench.setup(argv)
    assert out.name == "frozen_reward_sac_highway_rune_cpu_rune_seed0_class_means_scale_sac_seed0"
    bench.main([*argv, "--steps", "20", "--eval-freq", "20", "--eval-episodes", "1", "--name", "tiny"])
    result = json.loads((tmp_path / "results" / "frozen_reward_sac_tiny.json").read_text())
    assert result["rescale"] == "scale" and result["class_means"] == {str(k): v for k, v in means.items()}
    assert result["paid"] == {str(k): v for k, v in bench.rescaled_class_means(means, "scale").items()}
    assert result["reward"] == "class means of r_hat, scaled to the true span"
