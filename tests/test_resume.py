"""Resumable training (issue 17, items 2 to 4): whole checkpoints, ``kill -9`` at random moments,
resumes through the Python API and ``sb3-teampref train -i``, and the same seed through the CLI.

Every training here runs in a real subprocess with one torch thread, on MAHalfCheetah with tiny
networks and a tiny schedule: sessions every 100 steps from step 200, 4 queries each, 24 labels.
"""

import os
import random
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import numpy as np
import pytest
import yaml
from conftest import TINY_GRID_PARAMS
from stable_baselines3.common.save_util import load_from_pkl, load_from_zip_file

import sb3_teampref.experiments.cell as cell_module
from sb3_teampref import PreferenceDataset, TeamPbrlSAC
from sb3_teampref.algorithms.checkpoint import TeamCheckpointCallback, checkpoint_files, latest_checkpoint, load_checkpoint
from sb3_teampref.data.buffers import TeamReplayBuffer
from sb3_teampref.experiments.cell import CELL_FILES, run_cell
from sb3_teampref.experiments.spec import load_spec

CLI = str(Path(sys.executable).parent / "sb3-teampref")
SCHEDULE = dict(
    learning_starts=100,
    unsupervised_steps=100,
    feedback_freq=100,
    queries_per_session=4,
    max_labels=24,
    segment_length=10,
    reset_critic_updates=5,
    batch_size=32,
    buffer_size=20_000,  # a buffer file that takes a few milliseconds to write: kills land inside saves
    ensemble_size=1,
    reward_epochs=10,
    policy_kwargs=dict(net_arch=[32, 32]),
)
SESSIONS = SCHEDULE["max_labels"] // SCHEDULE["queries_per_session"]  # 6: at steps 200, 300, ..., 700
ZOO_PARAMS = [f"{key}:{value!r}".replace(" ", "") for key, value in SCHEDULE.items()]

#: One training of ``total`` steps in ``folder``, resumed from its latest checkpoint if any.
TRAIN = textwrap.dedent(
    """
    import sys
    from pathlib import Path
    import torch as th
    th.set_num_threads(1)
    from sb3_teampref import TeamPbrlSAC
    from sb3_teampref.algorithms.checkpoint import TeamCheckpointCallback, latest_checkpoint, load_checkpoint
    from sb3_teampref.data.atomic import atomic_save
    folder, total, schedule = Path(sys.argv[1]), int(sys.argv[2]), eval(sys.argv[3])
    labels, checkpoints = folder / "labels.npz", folder / "checkpoints"
    last = latest_checkpoint(checkpoints)
    if last is None:
        assert not labels.exists(), "labels on disk but no checkpoint: the first checkpoint comes too late"
        model = TeamPbrlSAC("MAHalfCheetah", seed=0, preferences_path=str(labels), verbose=1, **schedule)
    else:
        model = load_checkpoint(last)
    print("TRAINING", model.num_timesteps, flush=True)
    callback = TeamCheckpointCallback(150, checkpoints)
    model.learn(total - model.num_timesteps, callback=callback, reset_num_timesteps=last is None)
    atomic_save(folder / "final.zip", model.save)
    print("DONE", flush=True)
    """
)


def start_training(folder: Path, total: int) -> subprocess.Popen:
    folder.mkdir(exist_ok=True)
    return subprocess.Popen(
        [sys.executable, "-c", TRAIN, str(folder), str(total), repr(SCHEDULE)],
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
        bufsize=1,
    )


def partial_files(folder: Path) -> set[str]:
    """The temporary files of saves under way (or cut short by a kill) in ``folder``."""
    return {p.name for p in os.scandir(folder) if p.name.endswith(".tmp")} if folder.is_dir() else set()


def wait_for_moment(process: subprocess.Popen, folder: Path, moment: str, rng: random.Random) -> bool:
    """Block until ``moment`` comes in the run, then return True; False if the run ends first.

    ``session``: the label file was just rewritten (inside a session: reward training and
    relabeling follow); ``save``: a checkpoint file is being written; ``sac``: a random time
    into training (mostly SAC updates and env steps).
    """
    line = process.stdout.readline()
    while line and not line.startswith("TRAINING"):
        line = process.stdout.readline()
    if not line:
        return False
    labels, checkpoints = folder / "labels.npz", folder / "checkpoints"
    before = labels.stat().st_mtime_ns if labels.exists() else None
    stale = partial_files(checkpoints)  # left by an earlier kill mid-save
    deadline = time.perf_counter() + (rng.uniform(0.3, 2.0) if moment == "sac" else 120)
    while process.poll() is None:
        if moment == "sac" and time.perf_counter() > deadline:
            return True
        if moment == "session" and labels.exists() and labels.stat().st_mtime_ns != before:
            return True
        if moment == "save" and partial_files(checkpoints) - stale:
            return True
        time.sleep(0.002)
    return False


def test_kill_9_at_random_moments_loses_no_label_and_keeps_the_schedule(tmp_path):
    seed = random.randrange(10**6)
    rng = random.Random(seed)
    total = 750  # sessions at 200, 300, ..., 700
    reference = start_training(tmp_path / "reference", total)  # never killed, alongside
    plan = ["session", "save", "sac", "save", "sac"]
    rng.shuffle(plan)
    plan = ["session", *plan]  # a kill inside the first session, then five at random
    run, kills, given = tmp_path / "killed", [], []
    start = time.perf_counter()
    for moment in plan:
        stale = partial_files(run / "checkpoints")
        process = start_training(run, total)
        if wait_for_moment(process, run, moment, rng):
            process.send_signal(signal.SIGKILL)
            process.wait()
            if moment == "save" and not partial_files(run / "checkpoints") - stale:
                moment = "just after a save"  # the save had finished when the signal came
            kills.append(moment)
        process.wait()
        if (run / "labels.npz").exists():  # every label given so far; the file is always whole
            given.append(PreferenceDataset.load(run / "labels.npz"))
    process = start_training(run, total)
    output, _ = process.communicate(timeout=300)
    assert process.returncode == 0 and "DONE" in output, output[-3000:]
    ref_output, _ = reference.communicate(timeout=300)
    assert reference.returncode == 0, ref_output[-3000:]
    elapsed = time.perf_counter() - start
    why = f"(random seed {seed}, kills {kills}, {elapsed:.0f} s)"
    assert len(kills) >= 5 and {"session", "save", "sac"} <= set(kills), why  # "save": a .tmp file was left

    final = PreferenceDataset.load(run / "labels.npz")
    for before in given:  # every label that had been given is still there, in its place
        n = len(before)
        np.testing.assert_array_equal(final.labels[:n], before.labels, err_msg=why)
        np.testing.assert_array_equal(final.observations[:n], before.observations, err_msg=why)
    # none twice: each session once, with its 4 queries, and no pair asked twice
    np.testing.assert_array_equal(final.session, np.repeat(np.arange(SESSIONS), SCHEDULE["queries_per_session"]), err_msg=why)
    assert len(np.unique(final.observations.reshape(len(final), -1), axis=0)) == len(final), why
    killed, unkilled = TeamPbrlSAC.load(run / "final.zip"), TeamPbrlSAC.load(tmp_path / "reference" / "final.zip")
    assert killed.num_timesteps == unkilled.num_timesteps == total
    assert killed.feedback_sessions == unkilled.feedback_sessions == SESSIONS, why
    assert killed.labels_queried == unkilled.labels_queried == len(killed.preferences) == SCHEDULE["max_labels"], why
    np.testing.assert_array_equal(killed.preferences.labels, final.labels)
    print(why)


def test_a_checkpoint_holds_the_whole_run_and_resumes_the_schedule(tmp_path):
    model = TeamPbrlSAC("MAHalfCheetah", seed=0, preferences_path=str(tmp_path / "labels.npz"), **SCHEDULE)
    (tmp_path / ".rl_model_150_steps.zip.cut.tmp").write_bytes(b"PK")  # what a kill mid-save leaves
    model.learn(450, callback=TeamCheckpointCallback(150, tmp_path))
    last = latest_checkpoint(tmp_path)
    assert last == tmp_path / "rl_model_450_steps.zip" and checkpoint_files(last)["replay_buffer"].exists()
    assert not list(tmp_path.glob(".*.tmp"))  # removed at the start, none left by the saves
    resumed = load_checkpoint(last)
    buffer, original = resumed.replay_buffer, model.replay_buffer
    n = buffer.n_stored
    assert n == 449  # the checkpoint of step 450 comes before SB3 stores that step
    for name in ("human_actions", "true_rewards", "human_from_oracle", "reward_stds", "observations", "rewards"):
        np.testing.assert_array_equal(getattr(buffer, name)[:n], getattr(original, name)[:n], err_msg=name)
    assert buffer.dones[n - 1].all() and buffer.timeouts[n - 1].all()  # the cut ends an episode: no segment spans it
    assert resumed.schedule.sessions == 3 and resumed.next_feedback_step == 500
    np.testing.assert_array_equal(resumed.preferences.labels, model.preferences.labels)
    assert resumed.query_rng.bit_generator.state == model.query_rng.bit_generator.state
    assert "_checkpoint_rng_state" not in vars(resumed) and "_checkpoint_rng_state" not in vars(model)
    resumed.learn(900 - resumed.num_timesteps, reset_num_timesteps=False)
    assert (resumed.num_timesteps, resumed.feedback_sessions, resumed.labels_queried) == (900, SESSIONS, 24)
    with pytest.raises(FileNotFoundError, match=r"replay buffer file .*rl_model_replay_buffer_150_steps\.pkl does not exist"):
        checkpoint_files(tmp_path / "rl_model_150_steps.zip")["replay_buffer"].unlink()
        load_checkpoint(tmp_path / "rl_model_150_steps.zip")


# ---------------------------------------------------------------------- a grid cell
def _one_cell_spec(tmp_path: Path, **fields):
    """A spec of one cell (seed 0, one evaluation episode, the cpu profile) and that cell."""
    spec_file = tmp_path / "spec.yml"
    spec_file.write_text(yaml.safe_dump(dict(seeds=[0], eval_episodes=1, profile="cpu", **fields)))
    spec = load_spec(spec_file)
    (cell,) = spec.cells()
    return spec, cell


def test_a_grid_cell_resumed_mid_episode_queries_no_segment_across_the_cut(tmp_path, monkeypatch):
    # MAHopper's teams fall within tens of steps; the cell dies right after the checkpoint of its
    # first session that lies inside an episode, then resumes through load_checkpoint.
    spec, cell = _one_cell_spec(
        tmp_path,
        envs=["MAHopper-v0"],
        conditions=["specified"],
        methods=["pebble"],
        n_timesteps=500,
        eval_freq=500,
        params=TINY_GRID_PARAMS,
        references=[],
    )
    out, save = tmp_path / "out", cell_module.save_checkpoint
    cuts = []

    def save_then_die(model, folder, state):
        save(model, folder, state)
        buffer = model.replay_buffer
        last = (buffer.pos - 1) % buffer.buffer_size
        if model.feedback_sessions >= 1 and not buffer.dones[last].any():  # inside an episode
            cuts.append((last, model.num_timesteps))
            raise RuntimeError("killed after a checkpoint")

    monkeypatch.setattr(cell_module, "save_checkpoint", save_then_die)
    assert run_cell(spec, cell, out) == "failed"
    assert "killed after a checkpoint" in (out / cell.key / CELL_FILES["error"]).read_text()
    monkeypatch.setattr(cell_module, "save_checkpoint", save)
    ((cut, step),) = cuts
    drawn = []
    sample = TeamReplayBuffer.sample_segment_pairs

    def recording(self, n_pairs, segment_length, rng, window=None, margin=0, **kwargs):
        pairs = sample(self, n_pairs, segment_length, rng, window=window, margin=margin, **kwargs)
        drawn.append((pairs.buffer_indices[..., 0].ravel(), segment_length + 2 * margin, self.buffer_size))
        return pairs

    monkeypatch.setattr(TeamReplayBuffer, "sample_segment_pairs", recording)
    assert run_cell(spec, cell, out) == "done"
    result = yaml.safe_load((out / cell.key / CELL_FILES["result"]).read_text())
    assert result["timestep"] == 500 and result["feedback_sessions"] == 3 and result["labels"] == 12
    assert len(drawn) >= 2  # the sessions after the resume, at steps 300 and 400
    for starts, length, size in drawn:
        offset = (cut - starts) % size  # where the cut lies in each segment drawn
        assert not np.any(offset < length - 1), f"a segment spans the cut at step {step} (buffer position {cut})"


def test_a_reference_cell_resumes_through_load_checkpoint_and_its_updates_still_bootstrap(tmp_path, monkeypatch):
    # SAC's cell dies after its checkpoint at step 100, inside MAHalfCheetah's first 1000-step
    # episode; it resumes through load_checkpoint, whose cut ends that episode as a time-out.
    spec, cell = _one_cell_spec(
        tmp_path,
        envs=["MAHalfCheetah-v0"],
        conditions=[],
        methods=[],
        n_timesteps=200,
        eval_freq=100,
        params=dict(policy_kwargs="dict(net_arch=[32, 32])", learning_starts=50, batch_size=32),
        references=["sac"],
    )
    out, save, load = tmp_path / "out", cell_module.save_checkpoint, cell_module._load_model
    saved = {}

    def save_then_die(model, folder, state):
        save(model, folder, state)
        saved["dones"] = model.replay_buffer.dones.copy()
        raise RuntimeError("killed after a checkpoint")

    monkeypatch.setattr(cell_module, "save_checkpoint", save_then_die)
    assert run_cell(spec, cell, out) == "failed"
    monkeypatch.setattr(cell_module, "save_checkpoint", save)
    resumed = []
    monkeypatch.setattr(cell_module, "_load_model", lambda *args: resumed.append(load(*args)) or resumed[-1])
    assert run_cell(spec, cell, out) == "done"
    (model,) = resumed
    assert type(model).__name__ == "SAC" and model.num_timesteps == 200
    cut = 98  # the checkpoint of step 100 comes before SB3 stores that step
    assert not saved["dones"][cut].any() and not saved["dones"][cut + 1].any()  # mid-episode when it died
    buffer = model.replay_buffer
    assert buffer.dones[cut].all() and buffer.timeouts[cut].all()  # the cut: an episode end, a time-out
    assert not buffer.timeouts[:cut].any() and not buffer.timeouts[cut + 1 : buffer.pos].any()
    assert buffer._get_samples(np.array([cut])).dones.item() == 0.0  # SAC's target still bootstraps there
    result = yaml.safe_load((out / cell.key / CELL_FILES["result"]).read_text())
    assert result["timestep"] == 200 and result["final"]["timestep"] == 200


# ---------------------------------------------------------------------- the zoo CLI
def zoo_train(cwd: Path, *flags: str) -> subprocess.Popen:
    command = [CLI, "train", "--env", "MAHalfCheetah-v0", "-f", "logs", "--eval-freq", "-1", "--num-threads", "1", *flags]
    return subprocess.Popen(command, cwd=cwd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)


def finish(*processes: subprocess.Popen) -> list[str]:
    outputs = []
    for process in processes:
        output, _ = process.communicate(timeout=300)
        assert process.returncode == 0, output[-3000:]
        outputs.append(output)
    return outputs


def policy_weights(zip_path: Path) -> np.ndarray:
    _, params, _ = load_from_zip_file(zip_path)
    return np.concatenate([p.numpy().ravel() for p in params["policy"].values()])


def test_zoo_cli_same_seed_same_run_and_resume_with_i(tmp_path):
    """``sb3-teampref train``: seed 0 twice gives the same labels and weights, seed 1 others;
    ``-i`` on a checkpoint of a shorter run goes on with its schedule to ``-n``."""
    runs = {name: tmp_path / name for name in ("a", "b", "c")}
    for folder in runs.values():
        folder.mkdir()
    save = ["--save-freq", "150", "-params", *ZOO_PARAMS]
    finish(zoo_train(runs["a"], "-n", "450", "--seed", "0", *save), zoo_train(runs["b"], "-n", "450", "--seed", "0", *save))
    run_b = runs["b"] / "logs" / "team_pbrl_sac" / "MAHalfCheetah-v0_1"
    checkpoint = run_b.relative_to(runs["b"]) / "rl_model_300_steps.zip"
    resume = zoo_train(runs["b"], "-n", "900", "--save-freq", "150", "-i", str(checkpoint))
    other = zoo_train(runs["c"], "-n", "450", "--seed", "1", *save)
    resumed_output, _ = finish(resume, other)

    def run_of(name: str) -> Path:
        return runs[name] / "logs" / "team_pbrl_sac" / "MAHalfCheetah-v0_1"

    labels = {name: PreferenceDataset.load(run_of(name) / "preferences.npz") for name in runs}
    weights = {name: policy_weights(run_of(name) / "MAHalfCheetah-v0.zip") for name in runs}
    assert len(labels["a"]) == 12  # sessions at 200, 300 and 400
    for key in ("labels", "observations", "session"):
        np.testing.assert_array_equal(getattr(labels["a"], key), getattr(labels["b"], key))
    np.testing.assert_array_equal(weights["a"], weights["b"])
    assert not np.array_equal(labels["a"].observations, labels["c"].observations)
    assert not np.array_equal(weights["a"], weights["c"])

    # The resume: a new run folder that starts with a checkpoint at step 300; the labels of the
    # sessions at 300 and 400 (after that checkpoint) are taken back from run 1's label file,
    # and the schedule goes on at 500, 600, 700 until the 24 labels are spent.
    assert "Recovered 8 labels given after the checkpoint" in resumed_output
    assert "Resumed at step 300 of 900: 3 sessions, 12 labels, 12 left" in resumed_output
    run_2 = run_b.with_name("MAHalfCheetah-v0_2")
    assert (run_2 / "rl_model_300_steps.zip").exists() and (run_2 / "rl_model_900_steps.zip").exists()
    # -i goes through load_checkpoint: the episode in progress at step 300 ends at the cut
    before, after = (load_from_pkl(run / "rl_model_replay_buffer_300_steps.pkl") for run in (run_b, run_2))
    assert before.pos == after.pos == 299 and not before.dones[298].any()  # inside a 1000-step episode
    assert after.dones[298].all() and after.timeouts[298].all()
    resumed_labels = PreferenceDataset.load(run_2 / "preferences.npz")
    np.testing.assert_array_equal(resumed_labels.labels[:12], labels["b"].labels)
    np.testing.assert_array_equal(resumed_labels.observations[:12], labels["b"].observations)
    np.testing.assert_array_equal(resumed_labels.session, np.repeat(np.arange(SESSIONS), 4))
    final = TeamPbrlSAC.load(run_2 / "MAHalfCheetah-v0.zip")
    assert (final.num_timesteps, final.feedback_sessions, final.labels_queried) == (900, SESSIONS, 24)
    assert final.last_session_stats["timestep"] == 700
