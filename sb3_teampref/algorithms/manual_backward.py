"""SAC's gradient step with a hand-written backward: autograd's kernels, no autograd graph.

:class:`ManualBackward` runs one of :class:`~sb3_teampref.FastSAC`'s gradient steps: the same
losses in SB3's order, from the same replay batch and the same ``normal_`` draws, with every
gradient written out by hand instead of recorded by autograd. Each gradient is computed with
the kernel and the operand layout autograd uses for SB3's expression, so the rounding is
autograd's too (a different summation order would change gradients near zero, which Adam's
first steps turn into parameter changes of up to ``lr``):

* a ``Linear`` ``y = x W^T + b`` (``addmm``): ``dW = g^T x``, ``db = sum(g)``,
  ``dx = g W``; a ReLU: ``threshold_backward(g, y, 0)``;
* the critic loss ``0.5 sum_i mean((Q_i - y)^2)``: ``dQ_i = (Q_i - y) (2 / batch) 0.5``;
* the actor loss ``mean(alpha log_pi - min_i Q_i(s, a))``: ``-1 / batch`` to the minimal critic
  of each row (``torch.min``'s choice), back through the critics' updated weights to their
  input, of which the action columns are kept;
* ``log_pi`` of the squashed Gaussian ``a = tanh(mu + eps std)``: each term of SB3's expression
  (``-(gaussian - mu)^2 / (2 std^2) - log std - log sqrt(2 pi) - log(1 - a^2 + epsilon)``)
  differentiated as autograd does, ``clamp``'s gradient zero outside ``[LOG_STD_MIN, LOG_STD_MAX]``;
* the entropy coefficient: ``d loss / d log_alpha = -mean(log_pi + target_entropy)``.

The optimisers' ``step()`` (fused Adam) then reads these gradients from each parameter's
``.grad``. ``tests/test_fast_sac.py`` checks SB3's losses and parameters to 1e-5.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import torch as th
from stable_baselines3.sac.policies import LOG_STD_MAX, LOG_STD_MIN

if TYPE_CHECKING:
    from sb3_teampref.algorithms.fast_sac import _FastNetworks, _Layer

__all__ = ["ManualBackward"]

#: ``log(sqrt(2 pi))``, as in ``torch.distributions.Normal.log_prob``.
_LOG_SQRT_2PI = 0.9189385332046727

Params = list[tuple[th.Tensor, th.Tensor]]


def _relu_mlp(layers: list[_Layer]) -> bool:
    """Whether ``layers`` are ``Linear`` layers with biases, each but the last followed by a ReLU."""
    *hidden, last = layers
    return (
        all(layer.linear.bias is not None for layer in layers)
        and all(layer.activation is th.relu_ for layer in hidden)
        and last.activation is None
    )


def _params(layers: list[_Layer]) -> Params:
    return [(layer.linear.weight, layer.linear.bias) for layer in layers]


def _forward(params: Params, x: th.Tensor, keep: bool) -> tuple[th.Tensor, list[th.Tensor]]:
    """A ReLU MLP on ``x``; with ``keep``, each hidden layer's output (after its ReLU)."""
    hidden = []
    for depth, (weight, bias) in enumerate(params):
        x = th.addmm(bias, x, weight.t())
        if depth < len(params) - 1:
            x = x.relu_()
            if keep:
                hidden.append(x)
    return x, hidden


def _backward(
    params: Params, x: th.Tensor, hidden: list[th.Tensor], g: th.Tensor, weights: bool, input_grad: bool
) -> tuple[list[th.Tensor], th.Tensor | None]:
    """Backpropagate ``g``, the loss's gradient of the MLP's output, through its last forward on ``x``.

    :return: with ``weights`` the gradients ``[dW_0, db_0, dW_1, ...]`` (else ``[]``), and with
        ``input_grad`` the gradient of ``x``.
    """
    grads: list[th.Tensor] = []
    inputs = [x, *hidden]
    for depth in range(len(params) - 1, -1, -1):
        weight, _ = params[depth]
        if weights:
            grads = [g.t().mm(inputs[depth]), g.sum(dim=0), *grads]
        if depth > 0 or input_grad:
            g = g.mm(weight)
        if depth > 0:
            g = th.ops.aten.threshold_backward(g, hidden[depth - 1], 0)
    return grads, g if input_grad else None


def _set_grads(params: Params, grads: list[th.Tensor]) -> None:
    for (weight, bias), d_weight, d_bias in zip(params, grads[::2], grads[1::2], strict=True):
        weight.grad, bias.grad = d_weight, d_bias


class ManualBackward:
    """One SAC gradient step of ``nets`` with hand-written gradients (see the module docstring).

    :param nets: FastSAC's view of the policy; it must pass :meth:`supports`.
    :param target_entropy: the entropy coefficient's target (SAC's ``target_entropy``).
    :param compile: run the two pure-tensor parts of the step through ``torch.compile``.
    """

    def __init__(self, nets: _FastNetworks, target_entropy: float = 0.0, compile: bool = False):
        if not self.supports(nets):
            raise ValueError("ManualBackward needs ReLU MLPs with biases for the actor's trunk, its heads and the critics")
        self.nets = nets
        self.critics = [_params(q) for q in nets.critics]
        self.targets = [_params(q) for q in nets.targets]
        self.trunk = _params(nets.trunk)
        self.heads = [(nets.mu.weight, nets.mu.bias), (nets.log_std.weight, nets.log_std.bias)]
        self.obs_dim = nets.obs_dim
        self.epsilon = float(nets.actor.action_dist.epsilon)
        self.target_entropy = float(target_entropy)
        self._critic_part, self._actor_part = self.critic_part, self.actor_part
        if compile:
            self._critic_part = th.compile(self.critic_part, fullgraph=True, dynamic=False)
            self._actor_part = th.compile(self.actor_part, fullgraph=True, dynamic=False)

    @staticmethod
    def supports(nets: _FastNetworks) -> bool:
        """Whether ``nets``' actor trunk and critics are ReLU MLPs with biases, and the heads have biases.

        :param nets: FastSAC's view of the policy.
        """
        if nets.mu.bias is None or nets.log_std.bias is None:
            return False
        if not all(layer.linear.bias is not None and layer.activation is th.relu_ for layer in nets.trunk):
            return False
        return all(_relu_mlp(q) for q in (*nets.critics, *nets.targets))

    def is_current(self, nets: _FastNetworks) -> bool:
        """Whether this pass was built on ``nets``.

        :param nets: FastSAC's current view of the policy.
        """
        return self.nets is nets

    def actor_forward(self, obs: th.Tensor, noise: th.Tensor) -> tuple[th.Tensor, th.Tensor, tuple]:
        """``Actor.action_log_prob`` with ``noise`` (SB3's one ``normal_`` draw), in SB3's operations.

        :return: the actions, their log probabilities ``(batch, 1)``, and what the backward needs.
        """
        hidden = []
        latent = obs
        for weight, bias in self.trunk:
            latent = th.addmm(bias, latent, weight.t()).relu_()
            hidden.append(latent)
        mean = th.addmm(self.heads[0][1], latent, self.heads[0][0].t())
        raw_log_std = th.addmm(self.heads[1][1], latent, self.heads[1][0].t())
        std = th.clamp(raw_log_std, LOG_STD_MIN, LOG_STD_MAX).exp()
        gaussian = mean + noise * std
        actions = th.tanh(gaussian)
        offset = gaussian - mean
        log_prob = (-(offset**2) / (2 * std**2) - std.log() - _LOG_SQRT_2PI).sum(dim=1, keepdim=True)
        log_prob = log_prob - th.log(1 - actions**2 + self.epsilon).sum(dim=1, keepdim=True)
        return actions, log_prob, (hidden, std, raw_log_std, offset)

    def critic_part(self, obs, next_obs, actions, rewards, dones, discounts, noise, next_noise, ent_coef, log_ent_coef):
        """Everything before the critics' optimiser step: the actor on ``obs`` (kept for
        :meth:`actor_part`), the entropy coefficient's loss and gradient (``log_ent_coef``:
        ``None`` when it is fixed), the TD target, the critic loss and its gradients.

        :return: ``(ent_coef_loss, ent_grad, critic_loss, [each critic's gradients], kept)``.
        """
        batch = obs.shape[0]
        actions_pi, log_prob, kept = self.actor_forward(obs, noise)
        ent_coef_loss = ent_grad = None
        if log_ent_coef is not None:
            shifted = log_prob + self.target_entropy
            ent_coef_loss = -(log_ent_coef * shifted).mean()
            ent_grad = -shifted.mean().reshape(log_ent_coef.shape)

        next_actions, next_log_prob, _ = self.actor_forward(next_obs, next_noise)
        next_x = th.cat([next_obs, next_actions], dim=1)
        next_q = th.cat([_forward(q, next_x, keep=False)[0] for q in self.targets], dim=1)
        next_q, _ = th.min(next_q, dim=1, keepdim=True)
        next_q = next_q - ent_coef * next_log_prob
        target_q = rewards + (1 - dones) * discounts * next_q

        x = th.cat([obs, actions], dim=1)
        critic_loss = 0.0
        grads = []
        for q in self.critics:
            out, hidden = _forward(q, x, keep=True)
            error = out - target_q
            critic_loss = critic_loss + error.square().mean()
            d_out = error * (2 / batch) * 0.5  # mse_loss's backward, times the loss's 0.5
            grads.append(_backward(q, x, hidden, d_out, weights=True, input_grad=False)[0])
        return ent_coef_loss, ent_grad, 0.5 * critic_loss, grads, (actions_pi, log_prob, *kept)

    def actor_part(self, obs, noise, ent_coef, actions_pi, log_prob, hidden_pi, std, raw_log_std, offset):
        """The actor loss through the critics' updated weights, and the actor's gradients.

        :return: ``(actor_loss, [trunk's dW_0, db_0, ...], [mu's dW, db, log_std's dW, db])``.
        """
        batch = obs.shape[0]
        x_pi = th.cat([obs, actions_pi], dim=1)
        passes = [_forward(q, x_pi, keep=True) for q in self.critics]
        q_pi = th.cat([out for out, _ in passes], dim=1)
        min_q, argmin = th.min(q_pi, dim=1, keepdim=True)
        actor_loss = (ent_coef * log_prob - min_q).mean()
        d_q = th.zeros_like(q_pi).scatter_(1, argmin, -1.0 / batch)  # mean's and min's backward
        d_actions = None
        for i, (q, (_, hidden)) in enumerate(zip(self.critics, passes, strict=True)):
            _, d_x = _backward(q, x_pi, hidden, d_q[:, i : i + 1], weights=False, input_grad=True)
            d_actions = d_x[:, self.obs_dim :] if d_actions is None else d_actions + d_x[:, self.obs_dim :]
        assert d_actions is not None
        # log_pi's gradients term by term, as autograd runs SB3's expression (the offset's two
        # paths to the mean cancel, its two paths to the std nearly).
        d_log_prob = (ent_coef * (1.0 / batch)).expand_as(actions_pi)
        d_actions = d_actions + (d_log_prob / (1 - actions_pi**2 + self.epsilon)) * (2 * actions_pi)
        d_gaussian = th.ops.aten.tanh_backward(d_actions, actions_pi)
        variance2 = 2 * std**2
        d_offset = -(d_log_prob / variance2) * (2 * offset)  # div's and pow's backward
        d_variance2 = -d_log_prob * ((-(offset**2) / variance2) / variance2)
        d_gaussian = d_gaussian + d_offset
        d_mean = d_gaussian - d_offset
        d_std = d_gaussian * noise + (d_variance2 * 2) * (2 * std) + (-d_log_prob) / std
        d_raw = (d_std * std) * ((raw_log_std >= LOG_STD_MIN) & (raw_log_std <= LOG_STD_MAX))
        latent = hidden_pi[-1] if hidden_pi else obs
        d_heads = [d_mean.t().mm(latent), d_mean.sum(dim=0), d_raw.t().mm(latent), d_raw.sum(dim=0)]
        d_trunk: list[th.Tensor] = []
        if self.trunk:
            g = d_mean.mm(self.heads[0][0]) + d_raw.mm(self.heads[1][0])
            g = th.ops.aten.threshold_backward(g, hidden_pi[-1], 0)
            d_trunk, _ = _backward(self.trunk, obs, hidden_pi[:-1], g, weights=True, input_grad=False)
        return actor_loss, d_trunk, d_heads

    def step(self, model, obs, next_obs, actions, rewards, dones, discounts):
        """One gradient step of ``model`` (a FastSAC), optimisers included.

        :return: ``(ent_coef_loss or None, ent_coef, critic_loss, actor_loss)``, as tensors.
        """
        with th.no_grad():
            shape = (obs.shape[0], self.heads[0][0].shape[0])
            noise = th.empty(shape, dtype=obs.dtype, device=obs.device).normal_()  # SB3's draws, in its order
            next_noise = th.empty(shape, dtype=obs.dtype, device=obs.device).normal_()
            log_ent_coef = model.log_ent_coef if model.ent_coef_optimizer is not None else None
            ent_coef = th.exp(log_ent_coef) if log_ent_coef is not None else model.ent_coef_tensor
            ent_coef_loss, ent_grad, critic_loss, grads, kept = self._critic_part(
                obs, next_obs, actions, rewards, dones, discounts, noise, next_noise, ent_coef, log_ent_coef
            )
            if log_ent_coef is not None:
                log_ent_coef.grad = ent_grad
                model.ent_coef_optimizer.step()
            for q, q_grads in zip(self.critics, grads, strict=True):
                _set_grads(q, q_grads)
            model.critic.optimizer.step()
            actor_loss, d_trunk, d_heads = self._actor_part(obs, noise, ent_coef, *kept)
            _set_grads(self.heads, d_heads)
            _set_grads(self.trunk, d_trunk)
            model.actor.optimizer.step()
        return ent_coef_loss, ent_coef, critic_loss, actor_loss
