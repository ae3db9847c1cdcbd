from pathlib import Path

import numpy as np
import pytest
import torch as th

import sb3_teampref  # noqa: F401  (registers the team envs)

# Tiny networks: one thread is faster and keeps parallel test runs from oversubscribing.
th.set_num_threads(1)

#: About the seconds of the heaviest test files in a fresh-clone CI on 2 cores (their slowest
#: tests' ``--durations``, the rest estimated): only their order matters. ``--dist loadfile`` hands
#: these out first, heaviest first, so that both workers end on small files; xdist's own order
#: (most tests first) left the few-test heavy files (``test_resume.py``, ``test_fork.py``,
#: ``test_notebook.py``) for the end. A file not named here comes after them, in xdist's order.
HEAVY_FILES = {
    "test_zoo.py": 270,
    "test_experiments.py": 230,
    "test_resume.py": 175,
    "test_fork.py": 160,
    "test_labelling_study.py": 80,
    "test_notebook.py": 75,
    "test_human_model.py": 60,
    "test_zoo_postgres.py": 60,
    "test_team_pbrl_sac.py": 60,
    "test_web_teacher.py": 55,
    "test_label_recovery.py": 50,
    "test_study.py": 45,
    "test_single_agent.py": 40,
}


def heaviest_files_first(workqueue: dict[str, dict]) -> dict[str, dict]:
    """``workqueue`` (xdist's test file -> its tests, in xdist's order) with :data:`HEAVY_FILES`
    first, heaviest first; the other files after them, in their order.

    :param workqueue: xdist's work units, keyed by the test file's node id.
    :return: the same work units, reordered.
    """
    ranked = sorted(workqueue.items(), key=lambda unit: -HEAVY_FILES.get(Path(unit[0]).name, 0))  # stable
    return dict(ranked)


@pytest.hookimpl(tryfirst=True, optionalhook=True)
def pytest_xdist_make_scheduler(config, log):
    """``--dist loadfile`` with :func:`heaviest_files_first`; other modes: xdist's own."""
    if config.getvalue("dist") != "loadfile":
        return None
    from xdist.scheduler import LoadFileScheduling

    class HeaviestFilesFirst(LoadFileScheduling):
        def _assign_work_unit(self, node):
            if not getattr(self, "_reordered", False):  # the first call: xdist has just filled the queue
                ordered = heaviest_files_first(self.workqueue)
                self.workqueue.clear()
                self.workqueue.update(ordered)
                self._reordered = True
            super()._assign_work_unit(node)

    return HeaviestFilesFirst(config, log)


def load_benchmark(name: str):
    """The script ``benchmarks/<name>.py`` imported as a module, its ``main`` not run.

    :param name: the script's file name without ``.py``.
    """
    import importlib.util
    import sys

    spec = importlib.util.spec_from_file_location(name, Path(__file__).resolve().parents[1] / "benchmarks" / f"{name}.py")
    module = importlib.util.module_from_spec(spec)
    sys.modules[name] = module  # as importlib's recipe: dataclasses look their module up there
    spec.loader.exec_module(module)
    return module


@pytest.fixture
def tiny_schedule():
    """A PEBBLE schedule small enough for a test: sessions every 300 steps, on SAC networks of
    2 x 32 (learn(900) on MAHalfCheetah: 10 CPU s against 18 with SB3's 2 x 256)."""
    return dict(
        policy_kwargs=dict(net_arch=[32, 32]),
        learning_starts=100,
        unsupervised_steps=200,
        feedback_freq=300,
        queries_per_session=8,
        max_labels=32,
        segment_length=20,
        reset_critic_updates=10,
        batch_size=64,
        buffer_size=5000,
    )


#: A grid cell's PbRL schedule for tests: MAHopper teams fall within tens of steps, so
#: evaluations are short; sessions every 100 steps from step 200, 12 labels; SAC networks of
#: 2 x 32 (a zoo string, as in a spec).
TINY_GRID_PARAMS = dict(
    policy_kwargs="dict(net_arch=[32, 32])",
    learning_starts=100,
    unsupervised_steps=100,
    feedback_freq=100,
    queries_per_session=4,
    max_labels=12,
    segment_length=10,
    reset_critic_updates=5,
    batch_size=32,
)


@pytest.fixture
def refused_before_any_server(tmp_path, capsys):
    """``check(path, message)``: the study protocol file ``path`` is refused with ``message`` (and
    its path) by :func:`~sb3_teampref.study.load_protocol`, and by ``sb3-teampref study run``
    before anything: nobody enrolled under ``tmp_path / "studies"``, no page's URL printed."""
    from sb3_teampref.study import ProtocolError, load_protocol
    from sb3_teampref.zoo.cli import main as cli_main

    def check(path, message):
        with pytest.raises(ProtocolError) as error:
            load_protocol(path)
        assert message in str(error.value) and str(path) in str(error.value)
        root = tmp_path / "studies"
        with pytest.raises(SystemExit) as exit_:
            cli_main(["study", "run", str(path), "--participant", "P01", "--root", str(root)])
        assert message in str(exit_.value)
        assert not root.exists() and "open http" not in capsys.readouterr().out  # nobody enrolled, nothing served

    return check


@pytest.fixture
def sampled_and_stored():
    """``f(model, n=512)``: a batch's rewards as SAC samples them from the model's buffer, and the
    stored learned rewards and stds of the same transitions (the same ``np.random`` draws)."""

    def sample_and_stored(model, n=512):
        """A batch as SAC samples it, and the stored learned rewards of the same transitions."""
        buffer = model.replay_buffer
        np.random.seed(0)
        batch = buffer.sample(n)
        np.random.seed(0)
        upper = buffer.buffer_size if buffer.full else buffer.pos
        inds = np.random.randint(0, upper, size=n)
        stored = buffer.rewards[inds, np.random.randint(0, buffer.n_envs, size=n)]
        stds = buffer.reward_stds[inds, 0]
        return batch.rewards.numpy().ravel(), stored, stds

    return sample_and_stored


@pytest.fixture
def run_notebook(monkeypatch):
    """``f(name, timeout=120, in_folder=True)``: run ``notebooks/<name>`` (headless matplotlib),
    from its own folder unless ``in_folder=False`` (then from the working directory); assert no
    cell raised; return its code cells' outputs in order."""
    import nbformat
    from nbclient import NotebookClient

    def run(name: str, timeout: int = 120, in_folder: bool = True) -> list:
        notebook = Path(__file__).parents[1] / "notebooks" / name
        monkeypatch.setenv("MPLBACKEND", "Agg")
        nb = nbformat.read(notebook, as_version=4)
        resources = {"metadata": {"path": str(notebook.parent)}} if in_folder else {}
        NotebookClient(nb, timeout=timeout, kernel_name="python3", resources=resources).execute()
        outputs = [o for cell in nb.cells if cell.cell_type == "code" for o in cell.outputs]
        assert not [o for o in outputs if o.output_type == "error"], name
        return outputs

    return run
