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
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import torch as th

from sb3_teampref.data.preferences import PreferenceDataset
from sb3_teampref.rewards.surf import SurfConfig, crop_masks, surf_unlabeled_loss

if TYPE_CHECKING:
    from sb3_teampref.rewards.reward_model import RewardEnsemble

__all__ = ["MICRO_BATCH_PAIRS", "bradley_terry_loss", "train_reward_model"]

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


def train_reward_model(
    model: RewardEnsemble,
    preferences: PreferenceDataset,
    max_epochs: int = 50,
    early_stop_accuracy: float = 0.97,
    surf: SurfConfig | None = None,
    unlabeled: PreferenceDataset | None = None,
    micro_batch: int = MICRO_BATCH_PAIRS,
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
        (``>= model.batch_size``: one pass per batch).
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
    device, members, batch_size = model.device, model.ensemble_size, model.batch_size
    if n == len(preferences):
        obs_np, acts_np, labels_np = preferences.observations, preferences.joint_actions, preferences.labels
    else:
        obs_np, acts_np, labels_np = (
            a[labelled] for a in (preferences.observations, preferences.joint_actions, preferences.labels)
        )
    obs = th.as_tensor(obs_np, device=device)
    acts = th.as_tensor(acts_np, device=device)
    labels = th.as_tensor(labels_np, device=device)
    semi = surf is not None and unlabeled is not None and len(unlabeled) > 0
    if semi:
        u_obs = th.as_tensor(unlabeled.observations, device=device)
        u_acts = th.as_tensor(unlabeled.joint_actions, device=device)
    centre = obs.shape[-2] - 2 * preferences.margin
    loss_value, accuracy, epochs_run = float("nan"), 0.0, 0
    kept = seen = th.zeros((), device=device)
    model.train()
    for epoch in range(1, max_epochs + 1):
        epochs_run = epoch
        perms = th.stack([th.randperm(n, device=device) for _ in range(members)])
        if semi:
            u_batch = surf.mu * batch_size
            u_order = _cycled_permutations(members, len(unlabeled), u_batch * -(-n // batch_size), device)
        # accumulated on the device: one host sync per epoch, for the early stop
        total_loss, correct, counted = (th.zeros((), device=device) for _ in range(3))
        for b, start in enumerate(range(0, n, batch_size)):
            idx = perms[:, start : start + batch_size]  # (E, B)
            n_pairs = idx.shape[1]
            # temporal crops, one length per pair, drawn for the whole batch in SURF's order
            masks = None if surf is None else crop_masks((members, n_pairs, 2), centre, surf.crop, device=device)
            if semi:
                u_idx = u_order[:, b * u_batch : (b + 1) * u_batch]
                u_masks = crop_masks((members, u_idx.shape[1], 2), centre, surf.crop, device=device)
            model.optimizer.zero_grad()
            batch_loss = th.zeros((), device=device)
            for c in range(0, n_pairs, micro_batch):
                part = slice(c, c + micro_batch)
                i = idx[:, part]
                y = labels[i]  # (E, m), 0 = first segment preferred, 1 = second, 0.5 = equal
                steps = model.step_rewards(obs[i], acts[i])
                if masks is not None:
                    steps = steps * masks[:, part]
                logits = steps.sum(dim=-1)
                loss = bradley_terry_loss(logits, y) * (i.shape[1] / n_pairs)
                loss.backward()
                with th.no_grad():
                    batch_loss += loss
                    hard = y != 0.5
                    correct += (((logits[..., 1] > logits[..., 0]).float() == y) & hard).sum()
                    counted += hard.sum()
            if semi:
                n_u = u_idx.shape[1]
                for c in range(0, n_u, micro_batch):
                    part = slice(c, c + micro_batch)
                    i = u_idx[:, part]
                    u_loss, u_keep = surf_unlabeled_loss(
                        model.step_rewards(u_obs[i], u_acts[i]), centre, surf, masks=u_masks[:, part]
                    )
                    u_loss = u_loss * (i.shape[1] / n_u)
                    u_loss.backward()
                    with th.no_grad():
                        batch_loss += u_loss
                        kept, seen = kept + u_keep.sum(), seen + u_keep.numel()
            model.optimizer.step()
            total_loss += batch_loss * n_pairs
        loss_value = total_loss.item() / n / members
        accuracy = correct.item() / max(counted.item(), 1.0)
        if accuracy > early_stop_accuracy:
            break
    model.eval()
    stats = {"loss": loss_value, "accuracy": accuracy, "epochs": epochs_run}
    if semi:
        stats["pseudo_label_share"] = kept.item() / max(seen.item(), 1)
    return stats
