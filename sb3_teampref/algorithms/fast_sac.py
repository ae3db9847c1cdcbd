"""``FastSAC``: SB3's SAC with the same update, computed with less work.

:class:`FastSAC` is a :class:`stable_baselines3.SAC` whose ``train()`` computes the same
losses, targets and entropy-coefficient update, in the same order and from the same replay
samples and random draws, as SB3's ``SAC.train()``; only the way it computes them differs:

* the actor and the critics run as plain ``addmm`` chains over SB3's own parameters, with no
  ``nn.Module`` calls and no ``torch.distributions`` objects;
* the actor loss backpropagates through the critics' *detached* weights: SB3 also computes the
  critics' weight gradients there and throws them away at the next ``zero_grad``;
* the first critic layer of the actor-loss pass is split into its observation and action
  columns, so only the action part is differentiated;
* Adam runs ``fused`` (one kernel per parameter list) where torch supports it;
* the Polyak update is two ``torch._foreach_*`` calls;
* losses are kept as tensors and read back once per ``train()`` call, not once per step.

The policy is SB3's own :class:`~stable_baselines3.sac.policies.SACPolicy` (``"MlpPolicy"``),
its parameters and state dict untouched: a FastSAC zip loads with ``stable_baselines3.SAC.load``
and predicts the same actions. The fast path covers SAC policies whose actor and critics are
plain MLPs on flat observations (``Linear`` layers with parameter-free activations, SB3's
``FlattenExtractor``, no gSDE); any other policy, or ``fast_update = False``, runs SB3's
``SAC.train()`` unchanged.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np
import torch as th
from gymnasium import spaces
from stable_baselines3 import SAC
from stable_baselines3.common.distributions import SquashedDiagGaussianDistribution
from stable_baselines3.common.policies import ContinuousCritic
from stable_baselines3.common.preprocessing import is_image_space
from stable_baselines3.common.torch_layers import FlattenExtractor
from stable_baselines3.common.type_aliases import GymEnv
from stable_baselines3.sac.policies import LOG_STD_MAX, LOG_STD_MIN, Actor, SACPolicy
from torch import nn
from torch.nn import functional as F

from sb3_teampref.algorithms.manual_backward import ManualBackward

__all__ = ["MANUAL_BACKWARD", "FastSAC", "check_manual_backward"]

#: ``log(sqrt(2 pi))``, as in ``torch.distributions.Normal.log_prob``.
_LOG_SQRT_2PI = math.log(math.sqrt(2 * math.pi))

#: Devices with a fused Adam kernel in every torch this package supports.
_FUSED_ADAM_DEVICES = ("cpu", "cuda")

#: The values of :attr:`FastSAC.manual_backward`: autograd, the hand-written backward, and the
#: hand-written backward through ``torch.compile``.
MANUAL_BACKWARD: tuple[bool | str, ...] = (False, True, "compile")

Activation = Callable[[th.Tensor], th.Tensor] | None


def check_manual_backward(value: Any) -> bool | str:
    """Return ``value`` when it is a value of ``manual_backward`` (:data:`MANUAL_BACKWARD`).

    :param value: ``False``, ``True`` or ``"compile"``; a YAML ``true`` is ``True``, but ``1``,
        ``None`` or ``"true"`` are refused.
    :raises ValueError: naming ``value``.
    """
    if not isinstance(value, bool | str) or value not in MANUAL_BACKWARD:
        raise ValueError(f"manual_backward must be False, True or 'compile', got {value!r}")
    return value


@dataclass(frozen=True)
class _Layer:
    """One ``Linear`` layer of an MLP and the activation after it (``None``: none)."""

    linear: nn.Linear
    activation: Activation


def _parse_mlp(net: nn.Module) -> list[_Layer] | None:
    """The layers of ``net`` if it is a ``Sequential`` of ``Linear`` layers, each followed by at
    most one parameter-free activation; else ``None``.

    ReLU runs in place on the layer's fresh output (the same values, one allocation less).
    Dropout, normalisation layers and anything with parameters or buffers make it ``None``.
    """
    if not isinstance(net, nn.Sequential):
        return None
    layers: list[_Layer] = []
    for module in net:
        if isinstance(module, nn.Linear):
            layers.append(_Layer(module, None))
            continue
        stateless = next(module.parameters(), None) is None and next(module.buffers(), None) is None
        if not layers or layers[-1].activation is not None or not stateless or isinstance(module, nn.Dropout):
            return None
        activation = th.relu_ if type(module) is nn.ReLU else module
        layers[-1] = _Layer(layers[-1].linear, activation)
    return layers


def _run_mlp(layers: Sequence[_Layer], x: th.Tensor, detach: bool = False) -> th.Tensor:
    """Apply ``layers`` to ``x``; ``detach``: no gradient reaches the layers' parameters."""
    for layer in layers:
        weight, bias = layer.linear.weight, layer.linear.bias
        if detach:
            weight, bias = weight.detach(), None if bias is None else bias.detach()
        x = F.linear(x, weight, bias)
        if layer.activation is not None:
            x = layer.activation(x)
    return x


@dataclass(frozen=True)
class _FastNetworks:
    """SB3's SAC networks seen as plain MLPs, for :meth:`FastSAC.train`.

    Holds SB3's own modules (no copies): built once per set of networks and rebuilt when the
    policy's actor or critics are replaced (e.g. by :meth:`FastSAC.reset_critic`).
    """

    actor: Actor
    critic: ContinuousCritic
    critic_target: ContinuousCritic
    trunk: list[_Layer]
    mu: nn.Linear
    log_std: nn.Linear
    critics: list[list[_Layer]]
    targets: list[list[_Layer]]
    obs_dim: int
    critic_params: list[th.Tensor]
    target_params: list[th.Tensor]

    @classmethod
    def build(cls, policy: SACPolicy) -> _FastNetworks | None:
        """The fast view of ``policy``'s networks, or ``None`` when they are not plain MLPs."""
        if not isinstance(policy, SACPolicy):
            return None
        actor, critic, target = policy.actor, policy.critic, policy.critic_target
        space = policy.observation_space
        if not isinstance(space, spaces.Box) or (is_image_space(space) and policy.normalize_images):
            return None
        if not (isinstance(actor, Actor) and isinstance(critic, ContinuousCritic) and isinstance(target, ContinuousCritic)):
            return None
        if any(type(net.features_extractor) is not FlattenExtractor for net in (actor, critic, target)):
            return None
        if actor.use_sde or type(actor.action_dist) is not SquashedDiagGaussianDistribution:
            return None
        if not (isinstance(actor.mu, nn.Linear) and isinstance(actor.log_std, nn.Linear)):
            return None
        trunk = _parse_mlp(actor.latent_pi)
        critics = [_parse_mlp(q) for q in critic.q_networks]
        targets = [_parse_mlp(q) for q in target.q_networks]
        if trunk is None or not critics or any(q is None or not q for q in (*critics, *targets)):
            return None
        return cls(
            actor=actor,
            critic=critic,
            critic_target=target,
            trunk=trunk,
            mu=actor.mu,
            log_std=actor.log_std,
            critics=critics,  # type: ignore[arg-type]
            targets=targets,  # type: ignore[arg-type]
            obs_dim=int(np.prod(space.shape)),
            critic_params=list(critic.parameters()),
            target_params=list(target.parameters()),
        )

    def is_current(self, policy: SACPolicy) -> bool:
        """Whether ``policy`` still holds the networks this view was built on."""
        return self.actor is policy.actor and self.critic is policy.critic and self.critic_target is policy.critic_target

    @staticmethod
    def features(obs: th.Tensor) -> th.Tensor:
        """SB3's ``preprocess_obs`` + ``FlattenExtractor`` on a non-image ``Box``."""
        return obs.float().flatten(1)

    def action_log_prob(self, obs: th.Tensor) -> tuple[th.Tensor, th.Tensor]:
        """``Actor.action_log_prob``: a reparametrised squashed-Gaussian action and its log
        probability, with SB3's operations and its one ``normal_`` draw."""
        latent = _run_mlp(self.trunk, obs)
        mean = F.linear(latent, self.mu.weight, self.mu.bias)
        log_std = th.clamp(F.linear(latent, self.log_std.weight, self.log_std.bias), LOG_STD_MIN, LOG_STD_MAX)
        std = log_std.exp()  # SB3: th.ones_like(mean) * log_std.exp(), the same values
        gaussian = mean + th.empty_like(mean).normal_() * std
        actions = th.tanh(gaussian)
        log_prob = (-((gaussian - mean) ** 2) / (2 * std**2) - std.log() - _LOG_SQRT_2PI).sum(dim=1)
        log_prob = log_prob - th.sum(th.log(1 - actions**2 + self.actor.action_dist.epsilon), dim=1)
        return actions, log_prob

    def q_values(self, obs: th.Tensor, actions: th.Tensor, target: bool = False) -> list[th.Tensor]:
        """Every critic's (or target critic's) ``Q(s, a)``, each ``(batch, 1)``."""
        x = th.cat([obs, actions], dim=1)
        return [_run_mlp(layers, x) for layers in (self.targets if target else self.critics)]

    def q_values_for_actor(self, obs: th.Tensor, actions: th.Tensor) -> list[th.Tensor]:
        """Every critic's ``Q(s, a)`` differentiable in ``actions`` only (the actor loss).

        The first layer runs as its observation columns plus its action columns, so the
        backward pass only multiplies through the action columns.
        """
        out = []
        for first, *rest in self.critics:
            weight = first.linear.weight.detach()
            bias = None if first.linear.bias is None else first.linear.bias.detach()
            x = F.linear(obs, weight[:, : self.obs_dim], bias) + F.linear(actions, weight[:, self.obs_dim :])
            if first.activation is not None:
                x = first.activation(x)
            out.append(_run_mlp(rest, x, detach=True))
        return out


class FastSAC(SAC):
    """SB3's Soft Actor-Critic with a faster ``train()``: the same update, less work.

    Takes :class:`stable_baselines3.SAC`'s arguments and ``manual_backward``, and computes the
    same losses, targets and entropy-coefficient update, in the same order and from the same
    replay samples and random draws (see the module docstring for what it does differently). Replay
    batches are drawn through ``replay_buffer.sample()``, so buffers that rewrite sampled
    rewards (RUNE's bonus, PEBBLE's state-entropy pre-training) work unchanged.

    Its policy is SB3's ``SACPolicy``, with SB3's state dict: a FastSAC zip loads with
    ``stable_baselines3.SAC.load``. With the default ``torch.optim.Adam`` and no
    ``optimizer_kwargs`` choosing otherwise, Adam runs ``fused`` where torch supports it.

    Policies that are not plain MLPs on flat observations (CNN or dict observations, gSDE,
    dropout or normalisation layers) fall back to SB3's ``SAC.train()``, as does
    ``fast_update = False``.

    :param policy: SB3 ``SAC``'s policy (``"MlpPolicy"``).
    :param env: SB3 ``SAC``'s env (an id, an env or a VecEnv).
    :param args: SB3 ``SAC``'s further positional arguments (``learning_rate``, ...).
    :param manual_backward: ``True``: each gradient step computes its gradients by hand
        (:class:`~sb3_teampref.algorithms.manual_backward.ManualBackward`, no autograd graph)
        where the networks allow it; ``"compile"``: the same through ``torch.compile``;
        ``False`` (the default): autograd. Checked before anything is built, saved with the
        model, and settable later as ``model.manual_backward``.
    :param kwargs: SB3 ``SAC``'s keyword arguments (``learning_rate``, ``buffer_size``, ...).
    """

    #: ``False``: ``train()`` is SB3's ``SAC.train()`` and Adam keeps SB3's default kernels.
    fast_update: bool = True
    _manual_backward: bool | str = False

    policy_aliases: ClassVar = SAC.policy_aliases
    _fast_networks: _FastNetworks | None = None
    _manual_pass: ManualBackward | None = None

    def __init__(
        self,
        policy: str | type[SACPolicy],
        env: GymEnv | str | None,
        *args: Any,
        manual_backward: bool | str = False,
        **kwargs: Any,
    ) -> None:
        self.manual_backward = manual_backward  # refused before SAC builds the env
        super().__init__(policy, env, *args, **kwargs)

    def _setup_model(self) -> None:
        if "manual_backward" in vars(self):
            # SB3's load(..., manual_backward=...) writes its keywords into __dict__, where the
            # property never reads them: through the setter instead.
            self.manual_backward = vars(self).pop("manual_backward")
        fused = self.fast_update and self.device.type in _FUSED_ADAM_DEVICES
        if fused:
            self._default_to_fused_adam()
        super()._setup_model()
        if fused and self.ent_coef_optimizer is not None:
            # SB3's optimiser of the entropy coefficient, with the fused kernel.
            self.ent_coef_optimizer = th.optim.Adam([self.log_ent_coef], lr=self.lr_schedule(1), fused=True)
        self._fast_networks = None
        self._manual_pass = None

    def _default_to_fused_adam(self) -> None:
        """Ask for fused Adam in ``policy_kwargs``, unless the user chose the optimiser or its kernels."""
        kwargs = self.policy_kwargs
        chosen = dict(kwargs.get("optimizer_kwargs") or {})
        if kwargs.get("optimizer_class", th.optim.Adam) is not th.optim.Adam or {"fused", "foreach"} & set(chosen):
            return
        # A new dict: SB3 keeps the caller's policy_kwargs object, which must not change.
        self.policy_kwargs = {**kwargs, "optimizer_kwargs": {**chosen, "fused": True}}

    def _fast_view(self) -> _FastNetworks | None:
        """The fast view of the current networks (rebuilt when they were replaced), or ``None``."""
        view = self._fast_networks
        if view is None or not view.is_current(self.policy):
            view = _FastNetworks.build(self.policy)
            self._fast_networks = view
        return view

    @property
    def manual_backward(self) -> bool | str:
        """``True``: each gradient step runs :class:`~sb3_teampref.algorithms.manual_backward.ManualBackward`
        (hand-written gradients, no autograd graph) where the networks allow it; ``"compile"``: the
        same through ``torch.compile`` (compiled at the first step); ``False`` (the default):
        autograd. A constructor argument (``FastSAC(..., manual_backward=True)``), settable on
        the model too (checked by :func:`check_manual_backward` either way); it is saved with it."""
        return self._manual_backward

    @manual_backward.setter
    def manual_backward(self, value: bool | str) -> None:
        self._manual_backward = check_manual_backward(value)

    def _manual_view(self, nets: _FastNetworks) -> ManualBackward | None:
        """The hand-written pass on ``nets`` (rebuilt when they were rebuilt), or ``None`` when
        ``manual_backward`` is off or the networks do not allow it."""
        if not self.manual_backward:
            return None
        manual = self._manual_pass
        if manual is None or not manual.is_current(nets):
            compile_ = self.manual_backward == "compile"
            supported = ManualBackward.supports(nets)
            manual = ManualBackward(nets, float(self.target_entropy), compile=compile_) if supported else None
            self._manual_pass = manual
        return manual

    def _excluded_save_params(self) -> list[str]:
        return [*super()._excluded_save_params(), "_fast_networks", "_manual_pass"]

    def reset_critic(self) -> None:
        """Re-initialise the critic, its target and its optimiser; keep the actor (PEBBLE, at the end
        of pre-training: ``TeamPbrlSAC``).

        Built as SB3's ``SACPolicy._build`` builds them: with ``share_features_extractor`` the
        new critic uses the actor's features extractor and does not optimise it.
        """
        policy = self.policy
        if policy.share_features_extractor:
            policy.critic = policy.make_critic(features_extractor=policy.actor.features_extractor)
            parameters = [p for name, p in policy.critic.named_parameters() if "features_extractor" not in name]
        else:
            policy.critic = policy.make_critic(features_extractor=None)
            parameters = list(policy.critic.parameters())
        policy.critic_target = policy.make_critic(features_extractor=None)
        policy.critic_target.load_state_dict(policy.critic.state_dict())
        policy.critic.optimizer = policy.optimizer_class(
            parameters, lr=self.lr_schedule(self._current_progress_remaining), **policy.optimizer_kwargs
        )
        policy.critic_target.set_training_mode(False)
        self._create_aliases()

    def train(self, gradient_steps: int, batch_size: int = 64) -> None:
        """``gradient_steps`` SAC updates on batches of ``batch_size`` from the replay buffer.

        :param gradient_steps: number of gradient steps.
        :param batch_size: transitions per batch.
        """
        nets = self._fast_view() if self.fast_update else None
        if nets is None:
            super().train(gradient_steps, batch_size)
            return
        # From here on, SB3's SAC.train() step by step (same order, same random draws). The
        # networks have no train/eval-dependent layers (checked in _FastNetworks.build), so
        # SB3's policy.set_training_mode(True) is skipped.
        optimizers = [self.actor.optimizer, self.critic.optimizer]
        if self.ent_coef_optimizer is not None:
            optimizers += [self.ent_coef_optimizer]
        self._update_learning_rate(optimizers)

        ent_coef_losses: list[th.Tensor] = []
        ent_coefs: list[th.Tensor] = []
        actor_losses: list[th.Tensor] = []
        critic_losses: list[th.Tensor] = []
        manual = self._manual_view(nets)
        for gradient_step in range(gradient_steps):
            replay_data = self.replay_buffer.sample(batch_size, env=self._vec_normalize_env)  # type: ignore[union-attr]
            discounts = replay_data.discounts if replay_data.discounts is not None else self.gamma
            obs = nets.features(replay_data.observations)
            next_obs = nets.features(replay_data.next_observations)
            if manual is not None:  # the same step, its gradients written out (ManualBackward)
                ent_coef_loss, ent_coef, critic_loss, actor_loss = manual.step(
                    self, obs, next_obs, replay_data.actions, replay_data.rewards, replay_data.dones, discounts
                )
                ent_coef_losses += [] if ent_coef_loss is None else [ent_coef_loss]
                ent_coefs.append(ent_coef)
                critic_losses.append(critic_loss)
                actor_losses.append(actor_loss)
                if gradient_step % self.target_update_interval == 0:
                    with th.no_grad():
                        th._foreach_mul_(nets.target_params, 1 - self.tau)
                        th._foreach_add_(nets.target_params, nets.critic_params, alpha=self.tau)
                continue

            actions_pi, log_prob = nets.action_log_prob(obs)
            log_prob = log_prob.reshape(-1, 1)

            ent_coef_loss = None
            if self.ent_coef_optimizer is not None and self.log_ent_coef is not None:
                ent_coef = th.exp(self.log_ent_coef.detach())
                assert isinstance(self.target_entropy, float)
                ent_coef_loss = -(self.log_ent_coef * (log_prob + self.target_entropy).detach()).mean()
                ent_coef_losses.append(ent_coef_loss.detach())
                self.ent_coef_optimizer.zero_grad()
                ent_coef_loss.backward()
                self.ent_coef_optimizer.step()
            else:
                ent_coef = self.ent_coef_tensor
            ent_coefs.append(ent_coef)

            with th.no_grad():
                next_actions, next_log_prob = nets.action_log_prob(next_obs)
                next_q_values = th.cat(nets.q_values(next_obs, next_actions, target=True), dim=1)
                next_q_values, _ = th.min(next_q_values, dim=1, keepdim=True)
                next_q_values = next_q_values - ent_coef * next_log_prob.reshape(-1, 1)
                target_q_values = replay_data.rewards + (1 - replay_data.dones) * discounts * next_q_values

            current_q_values = nets.q_values(obs, replay_data.actions)
            critic_loss = 0.5 * sum(F.mse_loss(current_q, target_q_values) for current_q in current_q_values)
            assert isinstance(critic_loss, th.Tensor)
            critic_losses.append(critic_loss.detach())
            self.critic.optimizer.zero_grad()
            critic_loss.backward()
            self.critic.optimizer.step()

            q_values_pi = th.cat(nets.q_values_for_actor(obs, actions_pi), dim=1)
            min_qf_pi, _ = th.min(q_values_pi, dim=1, keepdim=True)
            actor_loss = (ent_coef * log_prob - min_qf_pi).mean()
            actor_losses.append(actor_loss.detach())
            self.actor.optimizer.zero_grad()
            actor_loss.backward()
            self.actor.optimizer.step()

            if gradient_step % self.target_update_interval == 0:
                with th.no_grad():
                    th._foreach_mul_(nets.target_params, 1 - self.tau)
                    th._foreach_add_(nets.target_params, nets.critic_params, alpha=self.tau)

        self._n_updates += gradient_steps
        self.logger.record("train/n_updates", self._n_updates, exclude="tensorboard")
        self.logger.record("train/ent_coef", _mean(ent_coefs))
        self.logger.record("train/actor_loss", _mean(actor_losses))
        self.logger.record("train/critic_loss", _mean(critic_losses))
        if ent_coef_losses:
            self.logger.record("train/ent_coef_loss", _mean(ent_coef_losses))


def _mean(values: list[th.Tensor]) -> float:
    """Mean of scalar tensors, read back from the device once (SB3 logs ``np.mean`` of floats)."""
    return float(np.mean(th.stack([v.reshape(()) for v in values]).tolist()))
