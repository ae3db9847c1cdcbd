"""SURF (Park et al. 2022): semi-supervised reward learning with temporal cropping.

Stored segments are ``L + 2w`` steps long and the teacher labels their centre ``L`` steps.
Each reward-model batch of labelled pairs comes with ``mu`` times as many unlabeled pairs
(drawn uniformly at every feedback session, ``unlabeled_per_query`` per labelled query).
Every member pseudo-labels an unlabeled pair by its own prediction on the uncropped centre
and keeps the label where its confidence is at least ``tau``; that loss enters with weight
``lam``. Both losses are computed on *temporal crops*, as SURF's code draws them: each pair,
labelled or not, gets one crop length uniform in ``[L - w, L + w]``, shared by its two
segments, and each segment its own uniform start. A shared length keeps the comparison fair:
summed rewards over crops of different lengths would favour the longer one.
"""

from __future__ import annotations

from dataclasses import dataclass

import torch as th

__all__ = ["SurfConfig", "crop_masks", "pseudo_labels", "surf_unlabeled_loss"]


@dataclass(frozen=True)
class SurfConfig:
    """SURF's settings (paper, Table 7).

    :param mu: unlabeled pairs per labelled pair in a batch (4).
    :param tau: confidence threshold of a pseudo-label (0.95).
    :param lam: weight of the unlabeled loss (1).
    :param crop: the crop half-range ``w``: segments are stored ``2w`` longer and crops have
        length ``L - w .. L + w`` (5).
    :param unlabeled_per_query: unlabeled pairs stored per labelled query (10).
    """

    mu: int = 4
    tau: float = 0.95
    lam: float = 1.0
    crop: int = 5
    unlabeled_per_query: int = 10

    def __post_init__(self) -> None:
        if not (isinstance(self.mu, int) and self.mu >= 1):
            raise ValueError(f"surf_mu must be an integer >= 1, got {self.mu!r}")
        if not 0.5 <= self.tau <= 1.0:
            raise ValueError(f"surf_tau must be in [0.5, 1], got {self.tau!r}")
        if self.lam < 0:
            raise ValueError(f"surf_lambda must be >= 0, got {self.lam!r}")
        if not (isinstance(self.crop, int) and self.crop >= 0):
            raise ValueError(f"surf_crop must be an integer >= 0, got {self.crop!r}")
        if not (isinstance(self.unlabeled_per_query, int) and self.unlabeled_per_query >= 1):
            raise ValueError(f"surf_unlabeled_per_query must be an integer >= 1, got {self.unlabeled_per_query!r}")


def crop_masks(
    shape: tuple[int, ...], centre_length: int, crop: int, generator: th.Generator | None = None, device=None
) -> th.Tensor:
    """0/1 masks of temporal crops over stored segment pairs.

    :param shape: leading shape of the segments, the pair's two segments last, e.g. ``(E, B, 2)``.
    :param centre_length: ``L``; stored segments have ``L + 2 * crop`` steps.
    :param crop: ``w``.
    :return: ``(*shape, L + 2w)`` float masks; each row is one contiguous run of ones starting
        uniformly where it fits, of a length uniform in ``[L - w, L + w]`` that the two
        segments of a pair share (SURF's code).
    """
    if len(shape) == 0 or shape[-1] != 2:
        raise ValueError(f"crop_masks needs the pair's two segments as the last axis of shape, got {tuple(shape)}")
    stored = centre_length + 2 * crop
    pair_shape = (*shape[:-1], 1)
    lengths = th.randint(centre_length - crop, centre_length + crop + 1, pair_shape, generator=generator, device=device)
    lengths = lengths.expand(*shape)
    starts = (th.rand(shape, generator=generator, device=device) * (stored - lengths + 1)).long()
    steps = th.arange(stored, device=device)
    return ((steps >= starts[..., None]) & (steps < (starts + lengths)[..., None])).float()


def pseudo_labels(step_rewards: th.Tensor, crop: int, tau: float) -> tuple[th.Tensor, th.Tensor]:
    """Each member's pseudo-label of unlabeled pairs from its prediction on the uncropped centre.

    :param step_rewards: ``(E, B, 2, L + 2w)`` per-step rewards of each member.
    :param crop: ``w``.
    :param tau: confidence threshold.
    :return: ``(labels, keep)``, both ``(E, B)``: the index of the segment the member prefers,
        and whether its softmax probability is at least ``tau``.
    """
    with th.no_grad():
        centre = step_rewards[..., crop : step_rewards.shape[-1] - crop].sum(dim=-1)
        confidence, labels = th.softmax(centre, dim=-1).max(dim=-1)
    return labels, (confidence >= tau).float()


def surf_unlabeled_loss(
    step_rewards: th.Tensor, centre_length: int, surf: SurfConfig, masks: th.Tensor | None = None
) -> tuple[th.Tensor, th.Tensor]:
    """SURF's semi-supervised term on a batch of unlabeled pairs.

    Each member pseudo-labels every pair on its uncropped centre (:func:`pseudo_labels`), then
    is trained on a temporal crop of the pair towards its confident labels.

    :param step_rewards: ``(E, B, 2, L + 2w)`` per-step rewards of each member (with gradients).
    :param centre_length: ``L``.
    :param surf: SURF's settings.
    :param masks: the pairs' crops (:func:`crop_masks`, ``(E, B, 2, L + 2w)``); ``None``: drawn here.
    :return: ``(loss, keep)``: ``lambda`` times the cross-entropy on the kept pseudo-labels,
        averaged over pairs and summed over members, and the ``(E, B)`` 0/1 mask of kept labels.
    """
    labels, keep = pseudo_labels(step_rewards, surf.crop, surf.tau)
    if masks is None:
        masks = crop_masks(step_rewards.shape[:3], centre_length, surf.crop, device=step_rewards.device)
    cropped = step_rewards * masks
    log_p = th.log_softmax(cropped.sum(dim=-1), dim=-1)
    cross_entropy = -log_p.gather(-1, labels[..., None]).squeeze(-1)
    return surf.lam * (cross_entropy * keep).mean(dim=1).sum(), keep
