"""Training the reward model from preferences: the Bradley-Terry loss and the epoch loop.

Kept apart from the model (:mod:`~sb3_teampref.rewards.reward_model`: the ensemble network and
its predictions) and from SURF's own loss (:mod:`~sb3_teampref.rewards.surf`), as imitation
keeps reward networks apart from their trainers.

PEBBLE's recipe (B-Pref's ``train_reward``): each epoch, each member sees its own permutation
of the labels in batches of ``model.batch_size``; the loss is the soft Bradley-Terry
cross-entropy over the sums of predicted rewards on the two segments of a pair, summed over
members, and one Adam steps all of them; training stops once the training accuracy exceeds
``early_stop_accuracy``. SURF adds temporal crops and a semi-supervised term on confident
pseudo-labels of unlabeled pairs. Skipped queries (label ``NaN``) are left out before
anything is drawn, so no loss ever sees them and a dataset with skips trains exactly as the
same dataset without them (B-Pref never stores them).

Each batch's gradient is accumulated over micro-batches of ``micro_batch`` pairs (the loss is
a mean over pairs, so each micro-batch's mean is weighted by its share of the batch): the same
loss, gradient and Adam step up to float rounding, with activations small enough to stay in a
CPU's cache and to be reused by the allocator instead of mapped afresh (about 1.4x faster per
epoch here at PEBBLE's sizes). The random crops are drawn for the whole batch, as before.

SURF's batches run through each batch's distinct rows instead (``distinct``, its default;
:class:`_DistinctRowPasses`): each member's forward once on each distinct step row that reaches
its loss, its backward (:class:`~sb3_teampref.rewards.member_pass.MemberPass`) only on the rows
whose reward has a non-zero gradient. The same losses, gradients and draws, up to float rounding
(``tests/test_surf_distinct_rows.py``); ``benchmarks/surf_session.py`` times it.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np
import torch as th

from sb3_teampref.data.preferences import PreferenceDataset
from sb3_teampref.rewards.member_pass import MemberPass
from sb3_teampref.rewards.surf import SurfConfig, crop_masks, surf_unlabeled_loss

if TYPE_CHECKING:
    from sb3_teampref.rewards.reward_model import RewardEnsemble

__all__ = ["MICRO_BATCH_PAIRS", "bradley_terry_loss", "distinct_rows", "train_reward_model"]

#: Pairs per forward / backward pass inside a batch (labelled and unlabeled alike).
MICRO_BATCH_PAIRS = 32


def bradley_terry_loss(logits: th.Tensor, labels: th.Tensor) -> th.Tensor:
    """Soft Bradley-Terry cross-entropy, averaged over pairs and summed over members (B-Pref).

    :param logits: ``(E, B, 2)`` predicted segment returns of each member.
    :param labels: ``(E, B)``: 0 = first segment preferred, 1 = second, 0.5 = equally good.
    """
    log_p = th.log_softmax(logits, dim=-1)
    return -((1.0 - labels) * log_p[..., 0] + labels * log_p[..., 1]).mean(dim=1).sum()


def _cycled_permutations(n_members: int, n: int, length: int, device: th.device) -> th.Tensor:
    """``(n_members, length)`` indices: each member cycles through fresh permutations of ``range(n)``."""
    reps = -(-length // n)
    return th.stack([th.cat([th.randperm(n, device=device) for _ in range(reps)])[:length] for _ in range(n_members)])


@dataclass
class _Counts:
    """Running counts on the device (one host sync per epoch): labelled pairs judged right and
    counted (ties are not), pseudo-labels kept and seen."""

    correct: th.Tensor
    counted: th.Tensor
    kept: th.Tensor
    seen: th.Tensor

    def judge(self, logits: th.Tensor, labels: th.Tensor) -> None:
        """Count the pairs whose predicted preference is the label's (ties left out).

        :param logits: ``(E, m, 2)`` predicted (cropped) segment returns.
        :param labels: ``(E, m)`` labels.
        """
        hard = labels != 0.5
        self.correct += (((logits[..., 1] > logits[..., 0]).float() == labels) & hard).sum()
        self.counted += hard.sum()

    def pseudo(self, keep: th.Tensor) -> None:
        """Count the kept pseudo-labels of ``keep`` (0/1 per member and pair).

        :param keep: ``(E, m)`` from :func:`~sb3_teampref.rewards.surf.surf_unlabeled_loss`.
        """
        self.kept += keep.sum()
        self.seen += keep.numel()


@dataclass
class _Batch:
    """One batch's draws: each member's labelled and unlabeled pairs and their crops.

    :param idx: ``(E, m)`` labelled pairs of each member.
    :param masks: ``(E, m, 2, T)`` crops of the labelled pairs, ``None`` without SURF.
    :param u_idx: ``(E, u)`` unlabeled pairs of each member, ``None`` without them.
    :param u_masks: ``(E, u, 2, T)`` their crops.
    """

    idx: th.Tensor
    masks: th.Tensor | None
    u_idx: th.Tensor | None
    u_masks: th.Tensor | None


class _AutogradPasses:
    """A batch's gradient through the model's autograd forward, ``micro_batch`` pairs at a time.

    :param model: the reward ensemble.
    :param labelled: observations and joint actions of the labelled pairs (numpy).
    :param unlabeled: those of the unlabeled pairs, or ``None``.
    :param micro_batch: pairs per forward / backward pass.
    """

    def __init__(
        self,
        model: RewardEnsemble,
        labelled: tuple[np.ndarray, np.ndarray],
        unlabeled: tuple[np.ndarray, np.ndarray] | None,
        micro_batch: int,
    ):
        self.model, self.micro_batch = model, micro_batch
        self.obs, self.acts = (th.as_tensor(a, device=model.device) for a in labelled)
        if unlabeled is not None:
            self.u_obs, self.u_acts = (th.as_tensor(a, device=model.device) for a in unlabeled)

    def batch(self, labels: th.Tensor, batch: _Batch, surf: SurfConfig | None, centre: int, counts: _Counts) -> th.Tensor:
        """Add the batch's gradient to the parameters' ``.grad``; return its loss.

        :param labels: every labelled pair's label.
        :param batch: the batch's draws.
        :param surf: SURF's settings, or ``None``.
        :param centre: ``L``, the labelled centre's steps.
        :param counts: running counts, updated.
        """
        model, micro_batch, idx = self.model, self.micro_batch, batch.idx
        n_pairs = idx.shape[1]
        batch_loss = th.zeros((), device=model.device)
        for c in range(0, n_pairs, micro_batch):
            part = slice(c, c + micro_batch)
            i = idx[:, part]
            y = labels[i]  # (E, m), 0 = first segment preferred, 1 = second, 0.5 = equal
            steps = model.step_rewards(self.obs[i], self.acts[i])
            if batch.masks is not None:
                steps = steps * batch.masks[:, part]
            logits = steps.sum(dim=-1)
            loss = bradley_terry_loss(logits, y) * (i.shape[1] / n_pairs)
            loss.backward()
            with th.no_grad():
                batch_loss += loss
                counts.judge(logits, y)
        if batch.u_idx is not None:
            n_u = batch.u_idx.shape[1]
            for c in range(0, n_u, micro_batch):
                part = slice(c, c + micro_batch)
                i = batch.u_idx[:, part]
                u_loss, u_keep = surf_unlabeled_loss(
                    model.step_rewards(self.u_obs[i], self.u_acts[i]), centre, surf, masks=batch.u_masks[:, part]
                )
                u_loss = u_loss * (i.shape[1] / n_u)
                u_loss.backward()
                with th.no_grad():
                    batch_loss += u_loss
                    counts.pseudo(u_keep)
        return batch_loss


def distinct_rows(
    *segments: tuple[np.ndarray, np.ndarray], model: RewardEnsemble | None = None
) -> tuple[np.ndarray, list[np.ndarray]]:
    """The distinct input rows among stored segments, and where each step's is.

    Rows are the same when their bits are (a hash of the bits, checked bit for bit).

    :param segments: ``(observations, joint_actions)`` of sets of pairs, each ``(n, 2, T, dim)``.
    :param model: the reward model whose rows these are (:meth:`RewardEnsemble.input_rows`);
        ``None``: ``concat(obs, joint_action)``.
    :return: ``(table, ids)``: the ``(rows, input width)`` distinct rows and, for each set, the
        ``(n, 2, T)`` index in ``table`` of each step's row.
    """
    rows = [np.concatenate([obs, acts], axis=-1) if model is None else model.input_rows(obs, acts) for obs, acts in segments]
    x = np.concatenate([r.reshape(-1, r.shape[-1]) for r in rows])
    bits = x.view(f"u{x.dtype.itemsize}")
    multipliers = np.random.default_rng(0).integers(1, 2**63, size=bits.shape[1], dtype=np.uint64) | np.uint64(1)
    keys = np.zeros(len(bits), dtype=np.uint64)
    for column, multiplier in zip(bits.T, multipliers, strict=True):
        keys += column.astype(np.uint64) * multiplier  # wraps around 2**64: a hash
    _, first, inverse = np.unique(keys, return_index=True, return_inverse=True)
    if not np.array_equal(bits[first][inverse.reshape(-1)], bits):  # two rows share a hash: compare them whole
        _, first, inverse = np.unique(bits, axis=0, return_index=True, return_inverse=True)
    ends = np.cumsum([r[..., 0].size for r in rows])[:-1]
    return x[first], [ids.reshape(r.shape[:-1]) for ids, r in zip(np.split(inverse.reshape(-1), ends), rows, strict=True)]


class _DistinctRowPasses:
    """A batch's gradient member by member, each distinct row through the member once.

    A member's labelled and unlabeled segments in a batch share many steps (SURF's 10
    unlabeled pairs per query are drawn from the same window), and only some steps reach the
    loss: a labelled pair's crop; an unlabeled pair's crop and its uncropped centre (the
    pseudo-label). The member's forward runs once on each distinct row those steps have, the
    loss's gradient is taken with respect to each step's reward (autograd on the per-step
    rewards only) and summed over the steps that share a row, and the backward
    (:class:`~sb3_teampref.rewards.member_pass.MemberPass`) runs on the rows with a non-zero
    gradient: the same loss and gradient, up to float rounding.

    :param model: the reward ensemble (:meth:`MemberPass.supports` it).
    :param labelled: observations and joint actions of the labelled pairs (numpy).
    :param unlabeled: those of the unlabeled pairs, or ``None``.
    :param chunk_rows: rows per matmul.
    """

    def __init__(
        self,
        model: RewardEnsemble,
        labelled: tuple[np.ndarray, np.ndarray],
        unlabeled: tuple[np.ndarray, np.ndarray] | None,
        chunk_rows: int,
    ):
        self.model = model
        table, ids = distinct_rows(labelled, *([unlabeled] if unlabeled is not None else []), model=model)
        self.table = th.as_tensor(table, device=model.device)
        self.ids = [th.as_tensor(i, device=model.device) for i in ids]
        self.member_pass = MemberPass(model, chunk_rows)

    def batch(self, labels: th.Tensor, batch: _Batch, surf: SurfConfig | None, centre: int, counts: _Counts) -> th.Tensor:
        """:meth:`_AutogradPasses.batch`, with each distinct row through each member once."""
        device = self.model.device
        batch_loss = th.zeros((), device=device)
        if surf is not None:
            stored = self.ids[0].shape[-1]
            uncropped = (th.arange(stored, device=device) >= surf.crop) & (th.arange(stored, device=device) < stored - surf.crop)
        for e in range(self.model.ensemble_size):
            steps_ids = [self.ids[0][batch.idx[e]]]  # (m, 2, T) rows of the labelled steps
            if batch.masks is not None:  # a step outside the crop reaches no loss: row -1
                steps_ids[0] = th.where(batch.masks[e] > 0, steps_ids[0], -1)
            if batch.u_idx is not None:
                steps_ids.append(th.where((batch.u_masks[e] > 0) | uncropped, self.ids[1][batch.u_idx[e]], -1))
            distinct, inverse = th.unique(th.cat([i.flatten() for i in steps_ids]), return_inverse=True)
            rewards = self.member_pass.forward(e, self.table[distinct.clamp(min=0)])  # row -1: any finite reward
            leaves = [
                r.view(1, *i.shape).requires_grad_()
                for r, i in zip(rewards[inverse].split([i.numel() for i in steps_ids]), steps_ids, strict=True)
            ]
            cropped = leaves[0] if batch.masks is None else leaves[0] * batch.masks[e : e + 1]
            logits, y = cropped.sum(dim=-1), labels[batch.idx[e : e + 1]]
            loss = bradley_terry_loss(logits, y)
            if batch.u_idx is not None:
                u_loss, u_keep = surf_unlabeled_loss(leaves[1], centre, surf, masks=batch.u_masks[e : e + 1])
                loss = loss + u_loss
            step_grads = th.autograd.grad(loss, leaves)
            with th.no_grad():
                grad = th.zeros_like(rewards).index_add_(0, inverse, th.cat([g.flatten() for g in step_grads]))
                rows = grad.nonzero().squeeze(1)
                if len(rows) == len(grad):
                    self.member_pass.backward(e, None, grad)
                else:
                    self.member_pass.backward(e, rows, grad[rows])
                batch_loss += loss
                counts.judge(logits, y)
                if batch.u_idx is not None:
                    counts.pseudo(u_keep)
        return batch_loss


def train_reward_model(
    model: RewardEnsemble,
    preferences: PreferenceDataset,
    max_epochs: int = 50,
    early_stop_accuracy: float = 0.97,
    surf: SurfConfig | None = None,
    unlabeled: PreferenceDataset | None = None,
    micro_batch: int = MICRO_BATCH_PAIRS,
    distinct: bool | None = None,
) -> dict[str, Any]:
    """Train every member of ``model`` on the labelled pairs, PEBBLE style (SURF with ``surf``).

    With ``surf``, stored segments are ``2 * surf.crop`` longer than the labelled centre
    (``preferences.margin == surf.crop``): every segment is temporally cropped, and each
    labelled batch comes with ``surf.mu`` times as many pairs of ``unlabeled``, trained on the
    confident pseudo-labels of each member.

    :param model: the reward ensemble (its ``optimizer`` and ``batch_size`` are used).
    :param preferences: the preference dataset; only its labelled queries are trained on
        (:attr:`~sb3_teampref.data.preferences.PreferenceDataset.labelled`).
    :param max_epochs: upper bound on epochs (B-Pref's ``reward_update``).
    :param early_stop_accuracy: stop once training accuracy exceeds this.
    :param surf: SURF's settings, or ``None`` for PEBBLE.
    :param unlabeled: SURF's unlabeled pairs (same stored length as ``preferences``).
    :param micro_batch: pairs per forward / backward pass; the batch's gradient is their sum
        (``>= model.batch_size``: one pass per batch). With ``distinct``, the forward and backward
        run ``micro_batch`` pairs' worth of rows at a time.
    :param distinct: each batch's distinct rows through each member once, the backward on those
        that reach the loss (:class:`_DistinctRowPasses`): the same loss and gradient up to float
        rounding, and the same random draws; ``None``: with SURF on a net that
        :meth:`~sb3_teampref.rewards.member_pass.MemberPass.supports` (PEBBLE keeps its
        computation bit for bit).
    :return: ``{"loss", "accuracy", "epochs"}`` of the last epoch, plus
        ``"pseudo_label_share"`` (share of unlabeled pairs above ``tau``) with SURF.
    """
    labelled = preferences.labelled  # skipped queries (NaN) reach no loss
    n = int(labelled.sum())
    if n == 0:
        skipped = f" (its {len(preferences)} queries were all skipped)" if len(preferences) else ""
        raise ValueError(f"No labelled preferences to train the reward model on{skipped}")
    if surf is not None and preferences.margin != surf.crop:
        raise ValueError(f"SURF crops w={surf.crop} need segments stored with that margin, got margin {preferences.margin}")
    if not (isinstance(micro_batch, int) and micro_batch >= 1):
        raise ValueError(f"micro_batch must be a positive number of pairs, got {micro_batch!r}")
    if distinct and not MemberPass.supports(model):
        raise ValueError(f"distinct=True needs a net of EnsembleLinear, LeakyReLU and Tanh layers, got {model.net}")
    device, members, batch_size = model.device, model.ensemble_size, model.batch_size
    if n == len(preferences):
        obs_np, acts_np, labels_np = preferences.observations, preferences.joint_actions, preferences.labels
    else:
        obs_np, acts_np, labels_np = (
            a[labelled] for a in (preferences.observations, preferences.joint_actions, preferences.labels)
        )
    labels = th.as_tensor(labels_np, device=device)
    semi = surf is not None and unlabeled is not None and len(unlabeled) > 0
    u_arrays = (unlabeled.observations, unlabeled.joint_actions) if semi else None
    if distinct is None:
        distinct = surf is not None and MemberPass.supports(model)
    if distinct:
        passes = _DistinctRowPasses(model, (obs_np, acts_np), u_arrays, micro_batch * 2 * obs_np.shape[-2])
    else:
        passes = _AutogradPasses(model, (obs_np, acts_np), u_arrays, micro_batch)
    centre = obs_np.shape[-2] - 2 * preferences.margin
    loss_value, accuracy, epochs_run = float("nan"), 0.0, 0
    counts = _Counts(*(th.zeros((), device=device) for _ in range(4)))
    model.train()
    for epoch in range(1, max_epochs + 1):
        epochs_run = epoch
        perms = th.stack([th.randperm(n, device=device) for _ in range(members)])
        if semi:
            u_batch = surf.mu * batch_size
            u_order = _cycled_permutations(members, len(unlabeled), u_batch * -(-n // batch_size), device)
        # accumulated on the device: one host sync per epoch, for the early stop
        total_loss = th.zeros((), device=device)
        counts.correct, counts.counted = th.zeros((), device=device), th.zeros((), device=device)
        for b, start in enumerate(range(0, n, batch_size)):
            idx = perms[:, start : start + batch_size]  # (E, B)
            n_pairs = idx.shape[1]
            # temporal crops, one length per pair, drawn for the whole batch in SURF's order
            masks = None if surf is None else crop_masks((members, n_pairs, 2), centre, surf.crop, device=device)
            u_idx = u_masks = None
            if semi:
                u_idx = u_order[:, b * u_batch : (b + 1) * u_batch]
                u_masks = crop_masks((members, u_idx.shape[1], 2), centre, surf.crop, device=device)
            model.optimizer.zero_grad()
            batch_loss = passes.batch(labels, _Batch(idx, masks, u_idx, u_masks), surf, centre, counts)
            model.optimizer.step()
            total_loss += batch_loss * n_pairs
        loss_value = total_loss.item() / n / members
        accuracy = counts.correct.item() / max(counts.counted.item(), 1.0)
        if accuracy > early_stop_accuracy:
            break
    model.eval()
    stats = {"loss": loss_value, "accuracy": accuracy, "epochs": epochs_run}
    if semi:
        stats["pseudo_label_share"] = counts.kept.item() / max(counts.seen.item(), 1)
    return stats
