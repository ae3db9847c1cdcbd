"""``PbrlConfig``: TeamPbrlSAC's preference-learning settings, resolved and checked once.

:class:`~sb3_teampref.TeamPbrlSAC` takes its settings as keyword arguments, as every SB3
algorithm does (RL Zoo's YAML and ``-params`` pass them so). It resolves them once, with the
method's presets and the domain family's Table 6 schedule, into one frozen
:class:`PbrlConfig`, ``model.config``, saved with the model. The model's attributes of the same
names (``model.segment_length``, ``model.feedback_freq``, ...) read it. To change a setting of
a built model, replace the config: ``model.config = dataclasses.replace(model.config, ...)``.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, fields, replace
from typing import Any

import numpy as np

from sb3_teampref.common.validation import check_choice
from sb3_teampref.rewards.surf import SurfConfig

__all__ = [
    "ARGUMENTS",
    "INTEGER_FIELDS",
    "METHODS",
    "METHOD_SEGMENT_LENGTH",
    "OPTIONAL_INTEGER_FIELDS",
    "PBRL_DEFAULTS",
    "SURF_ARGUMENTS",
    "TABLE6_SCHEDULE",
    "TEACHER_DEFAULTS",
    "PbrlConfig",
    "check_method",
    "check_positive_int",
    "method_preset",
]

#: PbRL methods as switches on PEBBLE's backbone (paper section 6.4): RUNE adds the ensemble's
#: reward std as an exploration bonus, SURF semi-supervised learning with temporal cropping.
#: The switches can also be set one by one, e.g. both for RUNE + SURF.
METHODS: dict[str, dict[str, bool]] = {
    "pebble": {"exploration_bonus": False, "semi_supervised": False},
    "rune": {"exploration_bonus": True, "semi_supervised": False},
    "surf": {"exploration_bonus": False, "semi_supervised": True},
}
#: Method-specific segment lengths (paper, Tables 7 and 8, MA Highway); else Table 6's.
METHOD_SEGMENT_LENGTH: dict[tuple[str, str], int] = {("surf", "highway"): 15, ("rune", "highway"): 20}

#: The paper's Table 6 PEBBLE schedule, per domain family, as its text gives it.
TABLE6_SCHEDULE: dict[str, dict[str, int]] = {
    "mujoco": {
        "segment_length": 50,
        "feedback_freq": 10_000,
        "queries_per_session": 14,
        "max_labels": 1400,
        "unsupervised_steps": 5000,
    },
    "highway": {
        "segment_length": 30,
        "feedback_freq": 500,
        "queries_per_session": 25,
        "max_labels": 800,
        "unsupervised_steps": 1000,
    },
}
#: The default PEBBLE schedule per domain family: Table 6's, but on MA Highway its 800 labels
#: are spread over training (25 queries every 3 000 steps: 32 sessions from step 2 000 to
#: 95 000) instead of every 500 steps, which spends them by step 17 500 while the random AI car
#: crashes in 93 % of steps (issue 33; docs/guide/deviations.md). Table 6's: ``feedback_freq=500``
#: or the ``paper`` profile.
PBRL_DEFAULTS: dict[str, dict[str, int]] = {**TABLE6_SCHEDULE, "highway": {**TABLE6_SCHEDULE["highway"], "feedback_freq": 3000}}
#: The default settings of a scripted teacher per domain family: on MA Highway exact ties are
#: labelled 0.5 ("equally good"), not by the paper's coin flip, since this package's absorbing
#: crash state makes most early segment pairs tie (issue 33). ``teacher_kwargs={"ties": "random"}``
#: or the ``paper`` profile gives the paper's rule.
TEACHER_DEFAULTS: dict[str, dict[str, str]] = {"mujoco": {}, "highway": {"ties": "equal"}}


def method_preset(method: str, family: str) -> dict[str, Any]:
    """What choosing ``method`` sets on a domain ``family``: the method, and its segment length
    where Tables 7-8 give one (:data:`METHOD_SEGMENT_LENGTH`).

    The one place a method's presets are resolved: :meth:`PbrlConfig.resolve` puts them over the
    family's schedule, the zoo's method keys (``team_surf``, ...) and the grid cells over a
    profile's entry (where a setting given explicitly still wins).

    :param method: a key of :data:`METHODS`.
    :param family: ``"mujoco"`` or ``"highway"``.
    """
    preset: dict[str, Any] = {"method": method}
    if (method, family) in METHOD_SEGMENT_LENGTH:
        preset["segment_length"] = METHOD_SEGMENT_LENGTH[(method, family)]
    return preset


def check_positive_int(name: str, value: Any, allow_zero: bool = False) -> None:
    """Raise a ``ValueError`` naming ``name`` unless ``value`` is a positive (or, with
    ``allow_zero``, non-negative) integer."""
    ok = isinstance(value, (int, np.integer)) and not isinstance(value, bool) and (value >= 0 if allow_zero else value > 0)
    if not ok:
        raise ValueError(f"{name} must be a {'non-negative' if allow_zero else 'positive'} integer, got {value!r}")


def _is_number(value: Any) -> bool:
    """Whether ``value`` is a real number (a Python or numpy int or float, not a bool)."""
    return isinstance(value, (int, float, np.integer, np.floating)) and not isinstance(value, (bool, np.bool_))


def check_method(method: Any) -> str:
    """Return ``method`` if it is one of :data:`METHODS`; else raise a ``ValueError`` naming it
    and the closest method (the message every entry point gives)."""
    return check_choice("method", method, METHODS)


#: The config's integer fields and the lowest value each may take (1: a positive integer, 0: a
#: non-negative one), in the order :class:`PbrlConfig` checks them. ``query_window`` and
#: ``recent_batch_window`` may also be ``None``.
INTEGER_FIELDS: dict[str, int] = {
    "segment_length": 1,
    "feedback_freq": 1,
    "queries_per_session": 1,
    "max_labels": 1,
    "unsupervised_steps": 0,
    "ensemble_size": 1,
    "reward_batch_size": 1,
    "reward_epochs": 1,
    "state_entropy_k": 1,
    "reset_critic_updates": 0,
    "query_window": 1,
    "recent_batch_window": 1,
}
#: The integer fields that may be ``None`` (resolved later: by the callback, with the env).
OPTIONAL_INTEGER_FIELDS: tuple[str, ...] = ("query_window", "recent_batch_window")
#: TeamPbrlSAC's keyword arguments for SURF's settings, and the :class:`SurfConfig` field each sets.
SURF_ARGUMENTS: dict[str, str] = {
    "surf_mu": "mu",
    "surf_tau": "tau",
    "surf_lambda": "lam",
    "surf_crop": "crop",
    "surf_unlabeled_per_query": "unlabeled_per_query",
}


@dataclass(frozen=True)
class PbrlConfig:
    """TeamPbrlSAC's preference-learning settings (the arguments of the same names).

    The one settings object of a model (``model.config``); :class:`~sb3_teampref.TeamPbrlSAC`'s
    keyword arguments of these names make it (:meth:`resolve`, :meth:`from_arguments`). The
    defaults in parentheses are Table 6's (MA MuJoCo / MA Highway) and Tables 7-8's.

    :param method: ``"pebble"``, ``"surf"`` or ``"rune"`` (:data:`METHODS`): presets of the
        switches below and of the segment length (Tables 7, 8: SURF 15, RUNE 20 on MA Highway).
    :param exploration_bonus: RUNE's bonus on or off (default: from ``method``).
    :param semi_supervised: SURF's semi-supervised learning with temporal cropping on or off
        (default: from ``method``).
    :param surf: SURF's settings, which TeamPbrlSAC's arguments ``surf_mu`` (the
        unlabeled-to-labelled batch ratio, Table 7: 4), ``surf_tau`` (the pseudo-label
        confidence threshold, 0.95), ``surf_lambda`` (the unlabeled loss weight, 1),
        ``surf_crop`` (the crop half-range ``w``, 5: segments are stored ``2w`` longer) and
        ``surf_unlabeled_per_query`` (unlabeled pairs kept per labelled query, 10) set
        (:data:`SURF_ARGUMENTS`).
    :param rune_beta0: RUNE's initial bonus weight ``beta_0`` (Table 8: 0.05).
    :param rune_decay: RUNE's decay ``rho``: ``beta_t = beta_0 (1 - rho)^t`` (1e-5).
    :param segment_length: steps per queried segment (Table 6: 50 MuJoCo, 30 Highway).
    :param feedback_freq: env steps between feedback sessions, ``K`` (10 000 / 500 in Table 6;
        the MA Highway default is 3 000, which spreads the 800 labels over 100k steps:
        :data:`PBRL_DEFAULTS`).
    :param queries_per_session: queries per session, ``M`` (14 / 25).
    :param max_labels: total label budget (1 400 / 800).
    :param unsupervised_steps: PEBBLE pre-training steps after the seed phase (5 000 / 1 000).
    :param ensemble_size: reward-model ensemble members (3).
    :param reward_learning_rate: reward-model Adam learning rate (3e-4).
    :param reward_batch_size: labelled pairs per reward-model step (128).
    :param reward_epochs: max reward-model epochs per session; training stops early once
        training accuracy exceeds 0.97 (B-Pref's scripts: 50).
    :param query_window: queries come from the most recent ``query_window`` transitions, over
        all envs (``None``, the default: 100 episodes of the env's time limit per env, as B-Pref
        keeps; resolved by the callback).
    :param state_entropy_k: the k of the k-NN state entropy (5).
    :param reset_critic_updates: gradient steps right after the critic reset (B-Pref: 100).
    :param skip_absorbing_pairs: never query a pair of two segments that both lie wholly in an
        absorbing state (MA Highway's crash, ``info["absorbing"]``; the pair ties exactly, and a
        person shown two crashed cars would say "equal"); the candidates are drawn uniformly
        among the other pairs. Off by default (the paper, B-Pref).
    :param learned_reward_offset: a constant added to the learned reward SAC trains on (after
        the first label; not to the stored ``r_hat``, so the labels' Bradley-Terry likelihood,
        which a constant leaves unchanged, and the reward diagnostics are PEBBLE's). ``None``,
        the default: 1.0, the bound of the members' tanh, so that the reward is never negative,
        on an env whose episodes end when the body falls (Gymnasium MuJoCo's
        ``terminate_when_unhealthy``: MAHopper, MAWalker, MAAnt, Hopper-v5, ...), and 0.0 on any
        other (PEBBLE). The preferences fix ``r_hat`` only up to a constant and no segment
        crosses an episode's end, so where ``r_hat < 0`` SAC learns to fall on purpose
        (issue 35; docs/guide/deviations.md). Resolved with the env, when the model is built.
    :param normalize_learned_reward: scale the reward SAC trains on (in both learned phases,
        ``learned_reward_offset`` and RUNE's bonus included) by ``1 / std(r_hat)``, the standard
        deviation of the stored learned reward over the replay buffer, computed at each
        relabeling (Christiano et al. 2017 normalise ``r_hat``; imitation's
        ``NormalizedRewardNet`` does it with running statistics). Scale only, no centring, so the
        offset's sign is kept; the std is floored at
        :data:`~sb3_teampref.rewards.reward_source.MIN_REWARD_STD`. The stored ``r_hat``
        and the labels are PEBBLE's. Off by default (PEBBLE); issue 33 tries it on MA Highway,
        where the learned reward spans a tenth of the true reward's range.
    :param state_only_reward: the reward model reads the observation only, ``r_hat(s)``, not
        ``r_hat(s, a_joint)`` (PEBBLE, B-Pref). Off by default. For a reward that is a function
        of the state (MA Highway's Table 5), an action input lets ``r_hat`` vary with the action
        at a fixed state, which SAC's actor can chase; issue 33 measured that spread.
    :param recent_batch_share: the share of each SAC gradient batch drawn uniformly from the most
        recent ``recent_batch_window`` transitions, the rest uniformly from the whole replay
        buffer: QPA's hybrid experience replay (Hu et al., ICLR 2024, "Query-Policy Misalignment
        in Preference-Based Reinforcement Learning": ``her_ratio=0.5``), which with its
        policy-aligned queries (``query_window``) keeps SAC's updates on the data the queries
        are about. ``round(share * batch_size)`` samples come from the recent part
        (:meth:`~sb3_teampref.data.buffers.TeamReplayBuffer.sample`). In [0, 1); 0.0, the
        default, is PEBBLE's (SB3's) uniform sampling, with the same random draws as before the
        option existed. It applies to every gradient step from ``learning_starts`` on, where
        QPA's uses it only after the first session while labels are left.
    :param recent_batch_window: how many of the most recent transitions (over all envs) form
        the recent part of a batch; ``None``, the default: the resolved ``query_window`` (QPA
        keeps one buffer of its last 10 trajectories for both).
    """

    method: str
    exploration_bonus: bool
    semi_supervised: bool
    surf: SurfConfig
    segment_length: int
    feedback_freq: int
    queries_per_session: int
    max_labels: int
    unsupervised_steps: int
    rune_beta0: float = 0.05
    rune_decay: float = 1e-5
    ensemble_size: int = 3
    reward_learning_rate: float = 3e-4
    reward_batch_size: int = 128
    reward_epochs: int = 50
    query_window: int | None = None
    state_entropy_k: int = 5
    reset_critic_updates: int = 100
    skip_absorbing_pairs: bool = False
    learned_reward_offset: float | None = None
    normalize_learned_reward: bool = False
    state_only_reward: bool = False
    recent_batch_share: float = 0.0
    recent_batch_window: int | None = None

    def __post_init__(self) -> None:
        check_method(self.method)
        if not (isinstance(self.rune_beta0, (int, float)) and self.rune_beta0 >= 0):
            raise ValueError(f"rune_beta0 must be a number >= 0, got {self.rune_beta0!r}")
        if not (isinstance(self.rune_decay, (int, float)) and 0 <= self.rune_decay < 1):
            raise ValueError(f"rune_decay must be in [0, 1), got {self.rune_decay!r}")
        for name, low in INTEGER_FIELDS.items():
            if name not in OPTIONAL_INTEGER_FIELDS or getattr(self, name) is not None:
                check_positive_int(name, getattr(self, name), allow_zero=low == 0)
        for flag in ("skip_absorbing_pairs", "normalize_learned_reward", "state_only_reward"):
            if not isinstance(getattr(self, flag), (bool, np.bool_)):
                raise ValueError(f"{flag} must be True or False, got {getattr(self, flag)!r}")
        offset = self.learned_reward_offset
        if offset is not None and not (_is_number(offset) and np.isfinite(offset)):
            raise ValueError(f"learned_reward_offset must be a finite number or None (auto), got {offset!r}")
        share = self.recent_batch_share
        if not (_is_number(share) and 0 <= share < 1):
            raise ValueError(f"recent_batch_share must be a number in [0, 1), got {share!r}")
        if self.semi_supervised and self.segment_length <= self.surf.crop:
            raise ValueError(f"segment_length={self.segment_length} must exceed surf_crop={self.surf.crop} for SURF's crops")
        if self.queries_per_session > self.max_labels:
            raise ValueError(
                f"queries_per_session={self.queries_per_session} is more than the max_labels={self.max_labels} labels left"
            )
        if not (isinstance(self.reward_learning_rate, (int, float)) and self.reward_learning_rate > 0):
            raise ValueError(f"reward_learning_rate must be a number > 0, got {self.reward_learning_rate!r}")
        # Checked: store plain Python numbers (Optuna and numpy hand over numpy scalars).
        for f in fields(self):
            value = getattr(self, f.name)
            if isinstance(value, (bool, np.bool_)):
                object.__setattr__(self, f.name, bool(value))
            elif isinstance(value, (int, np.integer)):
                object.__setattr__(self, f.name, int(value))
            elif isinstance(value, (float, np.floating)):
                object.__setattr__(self, f.name, float(value))

    @classmethod
    def resolve(
        cls,
        method: str,
        family: str,
        *,
        exploration_bonus: bool | None = None,
        semi_supervised: bool | None = None,
        surf: SurfConfig | None = None,
        segment_length: int | None = None,
        feedback_freq: int | None = None,
        queries_per_session: int | None = None,
        max_labels: int | None = None,
        unsupervised_steps: int | None = None,
        **settings: Any,
    ) -> PbrlConfig:
        """The config of ``method`` on a domain ``family`` (``"mujoco"`` or ``"highway"``).

        :param exploration_bonus: ``None``: the method's preset (:data:`METHODS`).
        :param semi_supervised: ``None``: the method's preset.
        :param surf: SURF's settings (default: Table 7's).
        :param segment_length: ``None``: the method's segment length on that family
            (:data:`METHOD_SEGMENT_LENGTH`), else the family's (:data:`PBRL_DEFAULTS`); likewise
            ``feedback_freq``, ``queries_per_session``, ``max_labels`` and ``unsupervised_steps``.
        :param settings: the other fields, as given.
        """
        check_method(method)
        schedule = dict(PBRL_DEFAULTS[family])
        schedule.update({k: v for k, v in method_preset(method, family).items() if k != "method"})
        given = dict(
            segment_length=segment_length,
            feedback_freq=feedback_freq,
            queries_per_session=queries_per_session,
            max_labels=max_labels,
            unsupervised_steps=unsupervised_steps,
        )
        schedule.update({k: v for k, v in given.items() if v is not None})
        preset = METHODS[method]
        return cls(
            method=method,
            exploration_bonus=bool(preset["exploration_bonus"] if exploration_bonus is None else exploration_bonus),
            semi_supervised=bool(preset["semi_supervised"] if semi_supervised is None else semi_supervised),
            surf=surf or SurfConfig(),
            **schedule,
            **settings,
        )

    @classmethod
    def from_arguments(cls, arguments: Mapping[str, Any], family: str) -> PbrlConfig:
        """The config that ``TeamPbrlSAC(env, **arguments)`` resolves on a domain ``family``.

        The one check of a hyperparameter entry's preference-learning settings: the zoo's files
        (:func:`~sb3_teampref.zoo.config.check_entry`) and the grid specs' ``params`` call it, so
        they refuse what this config refuses, with its message, before anything is built.

        :param arguments: TeamPbrlSAC keyword arguments; those not in :data:`ARGUMENTS` (SAC's,
            the teacher's, the env's) are ignored, the missing ones take TeamPbrlSAC's defaults.
        :param family: ``"mujoco"`` or ``"highway"``.
        :raises ValueError: naming the first bad setting and its value.
        """
        given = {k: v for k, v in arguments.items() if k in ARGUMENTS}
        surf = SurfConfig(**{field: given.pop(arg) for arg, field in SURF_ARGUMENTS.items() if arg in given})
        return cls.resolve(given.pop("method", "pebble"), family, surf=surf, **given)

    def for_env(self, ends_on_fall: bool) -> PbrlConfig:
        """This config with its ``learned_reward_offset`` resolved for an env (``None``: 1.0 if
        the env's episodes end when the body falls, else 0.0; a number given is kept).

        :param ends_on_fall: what :func:`~sb3_teampref.algorithms.builders.ends_on_fall` says of the env.
        """
        if self.learned_reward_offset is not None:
            return self
        return replace(self, learned_reward_offset=1.0 if ends_on_fall else 0.0)

    @property
    def margin(self) -> int:
        """Steps stored at each end of a segment beyond the labelled centre: SURF's ``w``, else 0."""
        return self.surf.crop if self.semi_supervised else 0

    @property
    def stored_segment_length(self) -> int:
        """Steps per stored segment: ``segment_length + 2 * margin``."""
        return self.segment_length + 2 * self.margin


#: The config's field names: the model attributes that read ``model.config``.
CONFIG_FIELDS: tuple[str, ...] = tuple(f.name for f in fields(PbrlConfig))
#: The TeamPbrlSAC keyword arguments that make its config (:meth:`PbrlConfig.from_arguments`):
#: the fields but ``surf``, and SURF's settings (:data:`SURF_ARGUMENTS`).
ARGUMENTS: tuple[str, ...] = (*(name for name in CONFIG_FIELDS if name != "surf"), *SURF_ARGUMENTS)
