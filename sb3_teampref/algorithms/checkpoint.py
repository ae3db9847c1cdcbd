"""Resumable training: SB3's ``CheckpointCallback``, crash-safe and whole, and its loader.

A checkpoint of a :class:`~sb3_teampref.TeamPbrlSAC` run is SB3's pair of files, named as
SB3's :class:`~stable_baselines3.common.callbacks.CheckpointCallback` names them::

    rl_model_<N>_steps.zip                  # model, reward model, labels, schedule, RNG streams
    rl_model_replay_buffer_<N>_steps.pkl    # the buffer: human actions, true rewards, sources
    rl_model_vecnormalize_<N>_steps.pkl     # only with VecNormalize

:class:`TeamCheckpointCallback` writes each file atomically (:func:`~sb3_teampref.data.atomic.atomic_save`)
and the zip last, so a zip on disk means a whole checkpoint: a run killed at any moment, mid-save
included, leaves the previous checkpoint loadable. The zip also holds the global random streams
(``random``, NumPy, PyTorch) and the action space's. :func:`load_checkpoint` loads the lot, ends
the buffer's unfinished episodes at the cut (so that no queried segment spans it), and takes back
the labels given after the checkpoint from the run's label file
(:meth:`~sb3_teampref.TeamPbrlSAC.recover_labels`), then a web teacher's answers that only its
journal holds (:meth:`~sb3_teampref.TeamPbrlSAC.recover_answers`: the session training died in
is re-opened with its own segments, and the page asks only its unanswered queries). Then::

    model = load_checkpoint(latest_checkpoint("checkpoints"))
    model.learn(total_timesteps - model.num_timesteps, callback=TeamCheckpointCallback(5000, "checkpoints"),
                reset_num_timesteps=False)

goes on with the same schedule: no session repeated or skipped, the label budget kept.
``sb3-teampref train --save-freq N`` and ``-i CHECKPOINT`` do this (see
:mod:`sb3_teampref.zoo.exp_manager`). The env is built anew and restarts its episodes from its
seed, so a resumed run is not bit-identical to one never stopped.

A reference learner (SB3's SAC, :class:`~sb3_teampref.algorithms.fast_sac.FastSAC`) resumes the
same way, with ``learner=`` its class and the env to train on; it has no labels to take back.
The cut changes none of its updates: SB3's buffer samples an episode end marked as a time-out
as no terminal (``dones * (1 - timeouts)``), so the last transition before the cut still
bootstraps, as it did unmarked; what the mark adds is a buffer whose episodes end where the
resumed env reset.
"""

from __future__ import annotations

import os
import random
import re
from pathlib import Path
from typing import Any, TypeVar

import numpy as np
import torch as th
from stable_baselines3.common.callbacks import CheckpointCallback
from stable_baselines3.common.off_policy_algorithm import OffPolicyAlgorithm

from sb3_teampref.algorithms.team_pbrl_sac import TeamPbrlSAC
from sb3_teampref.data.atomic import atomic_save
from sb3_teampref.rewards.reward_model import RewardEnsemble

__all__ = ["TeamCheckpointCallback", "checkpoint_files", "latest_checkpoint", "load_checkpoint", "load_learned_reward"]

#: The learner class :func:`load_checkpoint` loads: TeamPbrlSAC or a reference learner.
_Learner = TypeVar("_Learner", bound=OffPolicyAlgorithm)
#: The model attribute that carries the random streams inside a checkpoint's zip.
_RNG_ATTR = "_checkpoint_rng_state"


def _rng_state(model: OffPolicyAlgorithm) -> dict[str, Any]:
    """The random streams a checkpoint keeps besides the model's own (query, teacher)."""
    return {
        "python": random.getstate(),
        "numpy": np.random.get_state(),
        "torch": th.get_rng_state(),
        "action_space": model.action_space.np_random.bit_generator.state,
    }


def _set_rng_state(model: OffPolicyAlgorithm, state: dict[str, Any]) -> None:
    random.setstate(state["python"])
    np.random.set_state(state["numpy"])
    th.set_rng_state(state["torch"])
    model.action_space.np_random.bit_generator.state = state["action_space"]


def checkpoint_files(path: str | Path) -> dict[str, Path]:
    """The files of the checkpoint whose model zip is ``path``.

    :param path: ``<prefix>_<N>_steps.zip`` (:class:`TeamCheckpointCallback`, SB3's
        ``CheckpointCallback``) or any other model zip, e.g. rl_zoo3's final ``<env>.zip``, whose
        buffer is ``replay_buffer.pkl`` beside it (rl_zoo3's ``--save-replay-buffer``).
    :return: ``{"model", "replay_buffer", "vecnormalize"}`` -> path (which may not exist).
    """
    path = Path(path)
    match = re.fullmatch(r"(.*)_(\d+)_steps\.zip", path.name)
    if match is None:
        return {
            "model": path,
            "replay_buffer": path.with_name("replay_buffer.pkl"),
            "vecnormalize": path.with_name("vecnormalize.pkl"),
        }
    prefix, steps = match.groups()
    return {
        "model": path,
        "replay_buffer": path.with_name(f"{prefix}_replay_buffer_{steps}_steps.pkl"),
        "vecnormalize": path.with_name(f"{prefix}_vecnormalize_{steps}_steps.pkl"),
    }


def latest_checkpoint(folder: str | Path, name_prefix: str = "rl_model") -> Path | None:
    """The model zip of the latest whole checkpoint in ``folder`` (``None`` if there is none).

    :param folder: the callback's ``save_path``.
    :param name_prefix: the callback's ``name_prefix``.
    """
    found = []
    for zip_path in Path(folder).glob(f"{name_prefix}_*_steps.zip"):
        match = re.fullmatch(rf"{re.escape(name_prefix)}_(\d+)_steps\.zip", zip_path.name)
        if match is not None and checkpoint_files(zip_path)["replay_buffer"].exists():
            found.append((int(match.group(1)), zip_path))
    return max(found)[1] if found else None


class TeamCheckpointCallback(CheckpointCallback):
    """SB3's ``CheckpointCallback`` for a :class:`~sb3_teampref.TeamPbrlSAC`: whole, crash-safe checkpoints.

    Every ``save_freq`` calls (``env.step()`` calls, as SB3's), it writes the replay buffer, the
    ``VecNormalize`` statistics if any, then the model zip, each atomically; the zip holds the
    model, the reward model, the labels, ``model.schedule`` and the random streams. A resumed
    model (``num_timesteps > 0`` at the start of ``learn()``) is saved at once, so that a new
    ``save_path`` holds a whole checkpoint before its first session. The temporary files of
    saves that a kill cut short are removed when training starts.

    :param save_freq: save every ``save_freq`` calls of the callback.
    :param save_path: the folder of the checkpoints (made if needed).
    :param name_prefix: the files' common prefix.
    :param save_replay_buffer: also save the replay buffer (default ``True``: a checkpoint
        without it cannot resume the schedule).
    :param save_vecnormalize: also save the ``VecNormalize`` statistics.
    :param verbose: 2: print each file saved.
    """

    def __init__(
        self,
        save_freq: int,
        save_path: str | Path,
        name_prefix: str = "rl_model",
        save_replay_buffer: bool = True,
        save_vecnormalize: bool = True,
        verbose: int = 0,
    ):
        if not isinstance(save_freq, (int, np.integer)) or isinstance(save_freq, bool) or save_freq <= 0:
            raise ValueError(f"save_freq must be a positive integer (env.step() calls), got {save_freq!r}")
        super().__init__(save_freq, str(save_path), name_prefix, save_replay_buffer, save_vecnormalize, verbose)

    def _init_callback(self) -> None:
        super()._init_callback()
        for partial in Path(self.save_path).glob(f".{self.name_prefix}_*.tmp"):  # a save a kill cut short
            partial.unlink(missing_ok=True)

    def _on_training_start(self) -> None:
        if self.num_timesteps > 0 and not Path(self._checkpoint_path(extension="zip")).exists():
            self.save()

    def _on_step(self) -> bool:
        if self.n_calls % self.save_freq == 0:
            self.save()
        return True

    def save(self) -> Path:
        """Write a whole checkpoint at the current step; return its model zip's path."""
        model = self.model
        if self.save_replay_buffer and getattr(model, "replay_buffer", None) is not None:
            path = self._checkpoint_path("replay_buffer_", extension="pkl")
            atomic_save(path, model.save_replay_buffer)
            if self.verbose >= 2:
                print(f"Saving model replay buffer checkpoint to {path}")
        normalizer = model.get_vec_normalize_env()
        if self.save_vecnormalize and normalizer is not None:
            path = self._checkpoint_path("vecnormalize_", extension="pkl")
            atomic_save(path, normalizer.save)
            if self.verbose >= 2:
                print(f"Saving model VecNormalize to {path}")
        path = self._checkpoint_path(extension="zip")
        setattr(model, _RNG_ATTR, _rng_state(model))
        try:
            atomic_save(path, model.save)  # last: a zip on disk means a whole checkpoint
        finally:
            delattr(model, _RNG_ATTR)
        if self.verbose >= 2:
            print(f"Saving model checkpoint to {path}")
        return Path(path)


def _end_episodes_at_the_cut(model: OffPolicyAlgorithm) -> None:
    """Mark the buffer's last transitions as truncated episode ends (the resumed env resets)."""
    buffer = model.replay_buffer
    if buffer.size() == 0:  # SB3 buffer: stored steps per env
        return
    last = (buffer.pos - 1) % buffer.buffer_size
    buffer.timeouts[last] = np.where(buffer.dones[last], buffer.timeouts[last], 1.0)
    buffer.dones[last] = 1.0


def load_checkpoint(
    path: str | Path,
    env: Any = None,
    preferences_path: str | Path | None = None,
    recover_from: str | Path | None = None,
    *,
    learner: type[_Learner] = TeamPbrlSAC,  # type: ignore[assignment]
    **kwargs: Any,
) -> _Learner:
    """Load a checkpoint to resume its training: model, buffer, random streams, late labels.

    The one resume path of the package: ``sb3-teampref train -i`` and the grid cells
    (:mod:`sb3_teampref.experiments.cell`: the PbRL cells and the reference cells) resume
    through it.

    :param path: the checkpoint's model zip (:func:`checkpoint_files`); its replay buffer must
        be beside it.
    :param env: the env to train on (default: a TeamPbrlSAC's own, rebuilt from its id; another
        learner needs one).
    :param preferences_path: where the resumed run writes its labels (default: the run's own
        label file). The labels are written there at once. A TeamPbrlSAC's only.
    :param recover_from: the label file to take the labels given after the checkpoint from
        (default: the run's own label file, as saved in the checkpoint). A TeamPbrlSAC's only.
    :param learner: the checkpoint's learner class: :class:`~sb3_teampref.TeamPbrlSAC` (or a
        subclass), or a reference learner (SB3's ``SAC``,
        :class:`~sb3_teampref.algorithms.fast_sac.FastSAC`), which has no labels.
    :param kwargs: passed on to the learner's ``load`` (``device``, ``seed``, ...).
    :return: the model, ready for ``learn(..., reset_num_timesteps=False)``.
    :raises FileNotFoundError: when the zip or its replay buffer is missing.
    :raises ValueError: when a learner without labels is given label files, or no env.
    """
    if not isinstance(learner, type) or not issubclass(learner, OffPolicyAlgorithm):
        raise ValueError(f"learner={learner!r}: expected an off-policy learner class such as TeamPbrlSAC or SAC")
    team = issubclass(learner, TeamPbrlSAC)
    if not team:
        given = {"preferences_path": preferences_path, "recover_from": recover_from}
        label_files = {name: value for name, value in given.items() if value is not None}
        if label_files:
            raise ValueError(f"{label_files}: a {learner.__name__} checkpoint has no labels; leave these out")
        if env is None:
            raise ValueError(f"env=None: a {learner.__name__} checkpoint resumes on an env given here")
    files = checkpoint_files(path)
    for name in ("model", "replay_buffer"):
        if not files[name].is_file():
            raise FileNotFoundError(f"checkpoint {path}: its {name.replace('_', ' ')} file {files[name]} does not exist")
    model = learner.load(files["model"], env=env, **kwargs)
    if not isinstance(model, learner):
        raise TypeError(f"checkpoint {path} holds a {type(model).__name__}, expected a {learner.__name__}")
    model.load_replay_buffer(files["replay_buffer"])
    _end_episodes_at_the_cut(model)
    state = model.__dict__.pop(_RNG_ATTR, None)
    if state is not None:
        _set_rng_state(model, state)
    if team:
        _take_back_labels(model, preferences_path, recover_from)
    return model


def _take_back_labels(model: TeamPbrlSAC, preferences_path: str | Path | None, recover_from: str | Path | None) -> None:
    """The labels given after the checkpoint, a web teacher's journaled answers, the label file."""
    labels_file = model.preferences_path if recover_from is None else str(recover_from)
    if labels_file is not None and os.path.exists(labels_file):
        recovered = model.recover_labels(labels_file)
        if recovered and model.verbose >= 1:
            print(f"Recovered {recovered} labels given after the checkpoint from {labels_file}")
    recovered = model.recover_answers()  # a web teacher's journal: the answers of sessions a crash cut short
    if recovered and model.verbose >= 1:
        print(f"Recovered {recovered} answers from the web teacher's journal")
    if preferences_path is not None:
        model.preferences_path = str(preferences_path)
    if model.preferences_path is not None and len(model.preferences):
        model.preferences.save(model.preferences_path)


def load_learned_reward(path: str | Path, device: str = "cpu") -> tuple[RewardEnsemble, float]:
    """The reward SAC saw at the end of a saved :class:`~sb3_teampref.TeamPbrlSAC` run
    (``model.zip``): its reward ensemble and its resolved ``learned_reward_offset``.

    :param path: the saved model (a grid cell's ``model.zip``; a ``policy.zip`` holds no reward
        model and is refused).
    :param device: where the ensemble runs.
    """
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"no saved TeamPbrlSAC at {str(path)!r}")
    try:
        model = TeamPbrlSAC.load(path, device=device)
    except Exception as error:  # a policy.zip or another learner's save
        raise ValueError(f"{str(path)!r} is not a saved TeamPbrlSAC (a policy.zip holds no reward model): {error}") from error
    if model.reward_model is None:
        raise ValueError(f"{str(path)!r} has no reward model")
    return model.reward_model, float(model.learned_reward_offset or 0.0)
