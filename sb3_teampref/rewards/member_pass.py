"""One ensemble member's forward and backward on chosen rows, written out by hand.

The reward model's members are plain MLPs: :class:`~sb3_teampref.rewards.reward_model.EnsembleLinear`
layers, each followed by a LeakyReLU or a Tanh (or by nothing). Autograd's backward runs two
matmuls per layer for every row of its forward. :class:`MemberPass` keeps each layer's output
of its forward in a workspace reused from call to call, and runs the backward on the rows whose
reward has a non-zero gradient only (SURF: the steps inside a pair's crop, of the unlabeled pairs
only those with a confident pseudo-label). It adds each parameter's gradient to its ``.grad``
as autograd does, so the optimiser's step is the same, up to float rounding:

* an ``EnsembleLinear`` ``y = x W + b``: ``dW += x^T g``, ``db += sum(g)``, ``g <- g W^T``
  (not for the first layer, whose input needs no gradient);
* a LeakyReLU of slope ``a >= 0``: ``g <- g`` where its output is positive, ``a g`` elsewhere
  (PyTorch's ``leaky_relu_backward`` on the result, as autograd runs it);
* a Tanh with output ``y``: ``g <- g (1 - y^2)`` (PyTorch's ``tanh_backward``).
"""

from __future__ import annotations

import itertools
from typing import TYPE_CHECKING

import torch as th
from torch import nn

if TYPE_CHECKING:
    from sb3_teampref.rewards.reward_model import RewardEnsemble

__all__ = ["MemberPass"]


class MemberPass:
    """Forward and backward of one member of ``model`` on rows of ``concat(obs, joint_action)``.

    :param model: the reward ensemble; its net must pass :meth:`supports`.
    :param chunk_rows: rows per matmul, so that a chunk's activations stay in the cache.
    """

    def __init__(self, model: RewardEnsemble, chunk_rows: int = 4096):
        from sb3_teampref.rewards.reward_model import EnsembleLinear

        if not self.supports(model):
            raise ValueError(
                f"MemberPass needs EnsembleLinear layers each followed by LeakyReLU(slope >= 0) or Tanh, got {model.net}"
            )
        if not (isinstance(chunk_rows, int) and chunk_rows >= 1):
            raise ValueError(f"chunk_rows must be a positive number of rows, got {chunk_rows!r}")
        self.layers = list(model.net)
        self.chunk_rows = chunk_rows
        self.device = model.device
        # the workspace: one buffer per EnsembleLinear (its activation overwrites it in place)
        self._linear = [isinstance(layer, EnsembleLinear) for layer in self.layers]
        self._buffers: list[th.Tensor] = [
            th.empty((0, layer.weight.shape[-1]), dtype=layer.weight.dtype, device=self.device)
            for layer, linear in zip(self.layers, self._linear, strict=True)
            if linear
        ]
        self._x: th.Tensor | None = None
        self._outputs: list[th.Tensor] = []

    @staticmethod
    def supports(model: RewardEnsemble) -> bool:
        """Whether ``model.net`` is made of layers this pass writes out: ``EnsembleLinear`` layers,
        the last with one output, each followed by at most one LeakyReLU (slope ``>= 0``, so its
        output tells its input's sign) or Tanh.

        :param model: the reward ensemble.
        """
        from sb3_teampref.rewards.reward_model import EnsembleLinear

        layers = list(getattr(model, "net", []))
        linears = [layer for layer in layers if isinstance(layer, EnsembleLinear)]
        if not linears or not isinstance(layers[0], EnsembleLinear) or linears[-1].weight.shape[-1] != 1:
            return False
        for before, layer in itertools.pairwise(layers):
            if isinstance(layer, EnsembleLinear):
                continue
            activation = isinstance(layer, nn.Tanh) or (isinstance(layer, nn.LeakyReLU) and layer.negative_slope >= 0)
            if not (activation and isinstance(before, EnsembleLinear)):
                return False
        return True

    def forward(self, member: int, x: th.Tensor) -> th.Tensor:
        """The member's reward of every row, keeping what :meth:`backward` needs.

        :param member: the member's index.
        :param x: ``(n, obs_dim + action_dim)`` rows.
        :return: ``(n,)`` rewards (a view of the workspace: valid until the next forward).
        """
        n = x.shape[0]
        for k, buffer in enumerate(self._buffers):
            if buffer.shape[0] < n:
                self._buffers[k] = buffer.new_empty((n + n // 4, buffer.shape[1]))  # room to grow
        buffers = iter(buffer[:n] for buffer in self._buffers)
        outputs = []
        for linear in self._linear:
            outputs.append(next(buffers) if linear else outputs[-1])
        with th.no_grad():
            for start in range(0, n, self.chunk_rows):
                rows = slice(start, start + self.chunk_rows)
                h = x[rows]
                for layer, linear, out in zip(self.layers, self._linear, outputs, strict=True):
                    if linear:
                        h = th.addmm(layer.bias[member], h, layer.weight[member], out=out[rows])
                    elif isinstance(layer, nn.LeakyReLU):
                        h = nn.functional.leaky_relu_(h, layer.negative_slope)
                    else:
                        h = h.tanh_()
        self._x, self._outputs = x, outputs
        return outputs[-1][:, 0]

    def backward(self, member: int, rows: th.Tensor | None, grad: th.Tensor) -> None:
        """Add the member's parameter gradients of ``sum(grad * reward[rows])`` to their ``.grad``.

        :param member: the member of the last :meth:`forward`.
        :param rows: ``(k,)`` indices of the rows of the last forward that have a gradient, or
            ``None`` for all of them.
        :param grad: ``(k,)`` the loss's gradient with respect to each of those rows' reward.
        """
        if self._x is None:
            raise RuntimeError("MemberPass.backward before a forward")
        for layer, linear in zip(self.layers, self._linear, strict=True):
            if linear:
                for p in (layer.weight, layer.bias):
                    if p.grad is None:
                        p.grad = th.zeros_like(p)
        with th.no_grad():
            for start in range(0, grad.shape[0], self.chunk_rows):
                part = slice(start, start + self.chunk_rows)
                pick = part if rows is None else rows[part]
                gathered: dict[int, th.Tensor] = {}

                def rows_of(k: int, pick: slice | th.Tensor = pick, gathered: dict[int, th.Tensor] = gathered) -> th.Tensor:
                    """Layer ``k``'s output (``-1``: the input) on this chunk's rows, gathered once."""
                    if k not in gathered:
                        source = self._x if k < 0 else self._outputs[k]
                        gathered[k] = source[pick] if isinstance(pick, slice) else source.index_select(0, pick)
                    return gathered[k]

                g = grad[part, None]
                for k in range(len(self.layers) - 1, -1, -1):
                    layer = self.layers[k]
                    if self._linear[k]:
                        inputs = rows_of(k - 1)
                        layer.weight.grad[member].addmm_(inputs.T, g)
                        layer.bias.grad[member].add_(g.sum(dim=0, keepdim=True))
                        if k > 0:
                            g = g @ layer.weight[member].T
                    elif isinstance(layer, nn.LeakyReLU):  # autograd's own kernels, one pass each
                        g = th.ops.aten.leaky_relu_backward(g, rows_of(k), layer.negative_slope, True)
                    else:
                        g = th.ops.aten.tanh_backward(g, rows_of(k))
