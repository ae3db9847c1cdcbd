"""Segment pairs (queries) and the labelled preference dataset.

A *segment* is ``segment_length`` consecutive transitions of one episode: observations, joint
actions (human + AI) and the true team rewards, which only the teacher looks at. A *query* is
a pair of segments; the teacher's *label* is the index of the preferred one (0 or 1), 0.5 for
"equally good", ``NaN`` for a skipped query ("no label").

The dataset keeps every query asked, skipped ones included (label ``NaN``), in the order they
were asked: a person's skip is an answer too, and keeping it makes the label file a complete
record of the sessions (and of the label budget they spent). The reward model trains on the
labelled ones only (:attr:`PreferenceDataset.labelled`), as B-Pref, which drops skipped queries
before they reach its label buffer.
"""

from __future__ import annotations

import zipfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from sb3_teampref.data.atomic import atomic_write

__all__ = ["LABEL_VALUES", "PreferenceDataset", "SegmentPairs", "check_labels"]


@dataclass
class SegmentPairs:
    """A batch of segment pairs.

    :param observations: ``(n_pairs, 2, segment_length, obs_dim)``.
    :param joint_actions: ``(n_pairs, 2, segment_length, action_dim)``.
    :param true_rewards: ``(n_pairs, 2, segment_length)``: for the scripted teacher only.
    :param buffer_indices: ``(n_pairs, 2, 2)``: (buffer position of the first step, env index)
        of each segment, so a person-facing teacher can replay them.
    :param margin: steps stored at each end beyond the labelled centre (SURF's crop range
        ``w``; 0 for PEBBLE and RUNE): ``segment_length = centre + 2 * margin``.
    :param render_states: ``(n_pairs, 2, segment_length, k + obs_dim)`` float64, only when the
        env recorded its scenes (a web teacher): each step's recorded scene then its raw
        observation, what :mod:`sb3_teampref.envs.replay` draws a frame from; else ``None``.
    """

    observations: np.ndarray
    joint_actions: np.ndarray
    true_rewards: np.ndarray
    buffer_indices: np.ndarray
    margin: int = 0
    render_states: np.ndarray | None = None

    def __len__(self) -> int:
        return len(self.observations)

    def __getitem__(self, idx: np.ndarray | slice) -> SegmentPairs:
        scenes = None if self.render_states is None else self.render_states[idx]
        return SegmentPairs(
            self.observations[idx], self.joint_actions[idx], self.true_rewards[idx], self.buffer_indices[idx], self.margin, scenes
        )

    def centre(self) -> SegmentPairs:
        """The pairs without their ``margin`` steps at each end (SURF: what the teacher labels).

        ``buffer_indices`` keep pointing at the first stored step.
        """
        if self.margin == 0:
            return self
        cut = slice(self.margin, self.observations.shape[2] - self.margin)
        return SegmentPairs(
            self.observations[:, :, cut],
            self.joint_actions[:, :, cut],
            self.true_rewards[:, :, cut],
            self.buffer_indices,
            render_states=None if self.render_states is None else self.render_states[:, :, cut],
        )


class PreferenceDataset:
    """The preference dataset ``D_h``: every query asked, in order, with its label.

    ``len()`` is the number of queries stored, skipped ones (label ``NaN``) included;
    :attr:`n_labelled` counts those with a label, the ones the reward model trains on.
    Arrays grow as labels arrive; everything is plain numpy, so the dataset pickles into
    ``model.save()`` and can be written on its own with :meth:`save` after every session.
    """

    #: stored steps at each end beyond the labelled centre (SURF); datasets pickled before it
    #: was kept read 0 here until their model sets it on load
    margin: int = 0

    def __init__(self, segment_length: int, obs_dim: int, action_dim: int, margin: int = 0):
        self.segment_length, self.obs_dim, self.action_dim = int(segment_length), int(obs_dim), int(action_dim)
        #: stored steps at each end beyond the labelled centre (SURF), as :class:`SegmentPairs`
        self.margin = int(margin)
        self.observations = np.zeros((0, 2, self.segment_length, self.obs_dim), dtype=np.float32)
        self.joint_actions = np.zeros((0, 2, self.segment_length, self.action_dim), dtype=np.float32)
        self.true_rewards = np.zeros((0, 2, self.segment_length), dtype=np.float32)
        self.labels = np.zeros((0,), dtype=np.float32)
        self.session = np.zeros((0,), dtype=np.int64)

    def __len__(self) -> int:
        return len(self.labels)

    @property
    def labelled(self) -> np.ndarray:
        """``(len(self),)`` bool: which stored queries have a label (``False``: skipped, ``NaN``)."""
        return ~np.isnan(self.labels)

    @property
    def n_labelled(self) -> int:
        """The number of stored queries with a label: what the reward model trains on."""
        return int(np.count_nonzero(self.labelled))

    def add(self, queries: SegmentPairs, labels: np.ndarray | None, session: int) -> None:
        """Append queries with their labels, in order; a skipped one keeps its label ``NaN``.

        ``labels=None`` stores the pairs unlabeled (label ``NaN``): SURF's unlabeled set.
        """
        if queries.margin != self.margin:
            raise ValueError(f"queries with margin {queries.margin} for a dataset with margin {self.margin}")
        if labels is None:
            labels = np.full(len(queries), np.nan, dtype=np.float32)
        else:
            labels = check_labels(labels, len(queries))
        self.observations = np.concatenate([self.observations, queries.observations.astype(np.float32)])
        self.joint_actions = np.concatenate([self.joint_actions, queries.joint_actions.astype(np.float32)])
        self.true_rewards = np.concatenate([self.true_rewards, queries.true_rewards.astype(np.float32)])
        self.labels = np.concatenate([self.labels, labels])
        self.session = np.concatenate([self.session, np.full(len(labels), session, dtype=np.int64)])

    def save(self, path: str | Path) -> None:
        """Write the queries and labels to an ``.npz`` (they stand for a person's time: keep them).

        Skipped queries are written with label ``NaN``, where they were asked.

        The write is atomic (:func:`~sb3_teampref.data.atomic.atomic_write`): a process killed
        during it leaves the previous file whole.
        """
        arrays = dict(
            observations=self.observations,
            joint_actions=self.joint_actions,
            true_rewards=self.true_rewards,
            labels=self.labels,
            session=self.session,
            margin=np.array(self.margin),
        )
        path = Path(path)
        if path.suffix != ".npz":  # as np.savez_compressed names it
            path = path.with_name(path.name + ".npz")
        atomic_write(path, lambda file: np.savez_compressed(file, **arrays))

    @classmethod
    def load(cls, path: str | Path) -> PreferenceDataset:
        """Read a dataset written by :meth:`save`.

        Files written before skipped queries were kept hold no ``NaN`` label and load as they are.

        :raises ValueError: naming the file, when it is truncated, foreign or inconsistent.
        """
        keys = ("observations", "joint_actions", "true_rewards", "labels", "session")
        try:
            with np.load(path, allow_pickle=False) as data:
                arrays = {key: data[key] for key in keys}
        except FileNotFoundError:
            raise
        except (OSError, ValueError, KeyError, EOFError, zipfile.BadZipFile) as error:
            raise ValueError(f"{path}: not a whole preference dataset written by PreferenceDataset.save ({error})") from None
        n = len(arrays["labels"])
        obs, acts = arrays["observations"], arrays["joint_actions"]
        if obs.ndim != 4 or acts.ndim != 4 or any(len(arrays[k]) != n for k in keys):
            raise ValueError(f"{path}: inconsistent preference dataset (array lengths {[len(arrays[k]) for k in keys]})")
        with np.load(path, allow_pickle=False) as data:
            margin = int(data["margin"]) if "margin" in data else 0  # files from before the margin was kept
        ds = cls(obs.shape[2], obs.shape[3], acts.shape[3], margin=margin)
        for key in keys:
            setattr(ds, key, arrays[key])
        return ds


#: What a label may be: the first segment (0), the second (1), equally good (0.5), no label (NaN).
LABEL_VALUES = (0.0, 0.5, 1.0)


def check_labels(labels: np.ndarray, n_queries: int) -> np.ndarray:
    """A teacher's labels as a float32 array, checked before any is stored.

    :raises ValueError: for a wrong shape or a value other than 0, 0.5, 1 or NaN, naming it.
    """
    labels = np.asarray(labels, dtype=np.float32)
    if labels.shape != (n_queries,):
        raise ValueError(f"the teacher returned labels of shape {labels.shape} for {n_queries} queries; expected ({n_queries},)")
    bad = ~(np.isnan(labels) | np.isin(labels, LABEL_VALUES))
    if bad.any():
        i = int(np.argmax(bad))
        raise ValueError(
            f"the teacher returned label {float(labels[i]):g} for query {i}: a label is 0 (first segment preferred), "
            "1 (second), 0.5 (equally good) or NaN (no label)"
        )
    return labels
