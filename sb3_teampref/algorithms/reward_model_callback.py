"""The reward-model callback: PEBBLE's feedback schedule on top of SB3's SAC loop.

This module is the one place where the whole data flow of preference learning can be read:

    env (TeamEnv) -> replay buffer -> queries -> teacher -> reward model -> relabel -> SAC

Schedule (paper, appendix A, Algorithm 1; B-Pref's PEBBLE):

1. ``learning_starts`` random seed steps (SB3's own warm-up);
2. ``unsupervised_steps`` of SAC on the k-NN state-entropy reward (PEBBLE's pre-training);
3. the first feedback session (uniform queries), relabeling of the whole buffer, a reset of the
   critic, its target and its optimiser (the actor is kept), and ``reset_critic_updates``
   gradient steps;
4. then one feedback session every ``feedback_freq`` steps until ``max_labels`` are spent.

SURF (``semi_supervised=True``): segments are cut ``2w`` longer than ``segment_length``; the
sampler scores and the teacher labels their centre; every session also keeps
``unlabeled_per_query`` uniformly drawn pairs per query for the reward model's
semi-supervised loss.

The reward SAC sees is the buffer's :class:`~sb3_teampref.rewards.reward_source.RewardSource`,
switched here only: the k-NN state entropy during pre-training, then the learned reward ``r_hat``
(no learned reward is computed before the first label; the first session relabels the whole
buffer). RUNE (``exploration_bonus=True``): the buffer keeps the ensemble's mean and std of every
transition (both relabeled after each session) and SAC's target uses ``mean + beta_t * std``
with ``beta_t = rune_beta0 * (1 - rune_decay) ** t``, set before each gradient phase, the
updates right after the critic reset included.

Sessions run in ``_on_rollout_end``, after SB3 stored the step's transitions and before it
trains, so every new label is used by the very next gradient step.

``human_after_budget="bc"``: the model's :class:`~sb3_teampref.humans.human_model.HumanModel` is
refitted on the buffer's oracle-sourced (observation, human action) pairs at every session while
access lasts, and a last time in ``_on_step`` of the last step before the first one without
access (with that step's own pairs, which SB3 stores only after the callback), whatever
``train_freq``; the envs act with it from the next step on. Each fit logs its held-out error
``pref/human_model_mse``.
"""

from __future__ import annotations

import time
import warnings
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, Protocol

import numpy as np
from stable_baselines3.common.callbacks import BaseCallback

from sb3_teampref.data.buffers import NoSegmentError
from sb3_teampref.envs.team_env import HUMAN_SOURCE_ORACLE
from sb3_teampref.feedback.query_samplers import UniformSampler
from sb3_teampref.humans.human_model import HumanModelFit
from sb3_teampref.rewards.reward_source import RewardSource
from sb3_teampref.rewards.state_entropy import StateEntropyReward

if TYPE_CHECKING:
    from sb3_teampref.algorithms.pbrl_config import PbrlConfig
    from sb3_teampref.data.buffers import TeamReplayBuffer
    from sb3_teampref.data.preferences import PreferenceDataset
    from sb3_teampref.feedback.query_samplers import QuerySampler
    from sb3_teampref.feedback.teachers import Teacher
    from sb3_teampref.humans.human_model import HumanModel
    from sb3_teampref.rewards.reward_model import RewardEnsemble

__all__ = [
    "QUERY_WINDOW_EPISODES",
    "SCHEDULE_VIEWS",
    "FeedbackSchedule",
    "PreferenceLearner",
    "RewardModelCallback",
    "warn_if_no_session",
]

#: Default query window, in episodes (per env): B-Pref's buffer of the last 100 episodes.
QUERY_WINDOW_EPISODES = 100


@dataclass
class FeedbackSchedule:
    """Where the feedback schedule stands: ``model.schedule``, saved with the model.

    :param started: the first session (the end of PEBBLE's pre-training) has taken place.
    :param sessions: sessions so far.
    :param labels_queried: queries asked so far, skipped ones included: what the label budget
        has spent.
    :param next_step: the global env step of the next session.
    :param seconds: wall seconds spent in sessions (queries, reward training, relabeling).
    :param last_session: the last session's statistics (loss, accuracy, epochs, timings, ...).
    :param reward_scale: the factor on SAC's learned reward, set at each relabeling with
        ``normalize_learned_reward`` (else 1.0); kept here so that a resumed run scales as the
        uninterrupted one does.
    """

    started: bool = False
    sessions: int = 0
    labels_queried: int = 0
    next_step: int = 0
    seconds: float = 0.0
    last_session: dict[str, Any] = field(default_factory=dict)
    reward_scale: float = 1.0


#: The model attributes that read the schedule (``model.feedback_sessions`` is
#: ``model.schedule.sessions``, ...) -> the :class:`FeedbackSchedule` field each reads.
SCHEDULE_VIEWS: dict[str, str] = {
    "feedback_started": "started",
    "feedback_sessions": "sessions",
    "labels_queried": "labels_queried",
    "next_feedback_step": "next_step",
    "feedback_seconds": "seconds",
    "last_session_stats": "last_session",
}


def warn_if_no_session(model: Any, total_timesteps: int, reset_num_timesteps: bool = True) -> None:
    """Warn when ``model.learn(total_timesteps)`` ends before the first feedback session (at
    ``learning_starts + unsupervised_steps``): it would query no labels.

    :param model: a TeamPbrlSAC about to learn.
    :param total_timesteps: ``learn()``'s steps.
    :param reset_num_timesteps: ``learn()``'s argument (``False``: the steps add to the model's).
    """
    end = total_timesteps + (0 if reset_num_timesteps else model.num_timesteps)
    first_session = model.learning_starts + model.unsupervised_steps
    if not model.feedback_started and end < first_session:
        warnings.warn(
            f"{type(model).__name__}.learn({total_timesteps}) ends at step {end}, before the first feedback "
            f"session at step {first_session} (learning_starts={model.learning_starts} + "
            f"unsupervised_steps={model.unsupervised_steps}): no labels will be queried and the reward "
            f"model stays untrained; learn for at least {first_session} steps or lower those two",
            UserWarning,
            stacklevel=3,
        )


class PreferenceLearner(Protocol):
    """What :class:`RewardModelCallback` uses of its model, beside SB3's off-policy algorithm
    (``num_timesteps``, ``learning_starts``, ``batch_size``, ``get_env()``, ``train()``, ...).

    :class:`~sb3_teampref.TeamPbrlSAC` is one. The callback reads the settings from
    ``config`` only, and writes only ``schedule``, the datasets, the buffer (through
    :meth:`learn_reward`), the critic (through :meth:`reset_critic`) and the human model's fit.
    """

    #: The preference-learning settings (read only).
    config: PbrlConfig
    #: Where the schedule stands (the callback advances it).
    schedule: FeedbackSchedule
    replay_buffer: TeamReplayBuffer
    reward_model: RewardEnsemble
    #: The labelled queries, and SURF's unlabeled pairs (``None`` without SURF).
    preferences: PreferenceDataset
    unlabeled: PreferenceDataset | None
    #: Where the labels are written after every session (``None``: nowhere).
    preferences_path: str | None
    query_sampler: QuerySampler
    query_rng: np.random.Generator
    teacher: Teacher
    #: With ``human_after_budget="bc"``: the behaviour-cloned human, and its last fit.
    human_model: HumanModel | None
    last_human_model_fit: HumanModelFit | None

    def learn_reward(self) -> dict[str, Any]:
        """Train the reward model on every label so far and relabel the buffer (steps 3-4)."""

    def reset_critic(self) -> None:
        """Re-initialise the critic, its target and its optimiser (the end of pre-training)."""


class RewardModelCallback(BaseCallback):
    """Runs the feedback sessions of a :class:`~sb3_teampref.TeamPbrlSAC`.

    ``TeamPbrlSAC.learn()`` attaches it in front of the user's callbacks. Its contract with the
    model is :class:`PreferenceLearner`: it *reads* the settings from ``model.config`` (and
    SAC's ``learning_starts``), the sampler and the teacher; it *writes* only ``model.schedule``
    (:class:`FeedbackSchedule`), the labelled (and SURF's unlabeled) datasets, the reward
    model's weights and the buffer's rewards (``model.learn_reward()``), the buffer's reward
    source, the critic (``model.reset_critic()``) and, with ``human_after_budget="bc"``, the
    human model. Everything it writes is saved with the model, so a loaded model resumes the
    schedule where it stopped.
    """

    model: PreferenceLearner

    def _on_training_start(self) -> None:
        model = self.model
        normalizer = model.get_vec_normalize_env()
        if normalizer is not None and normalizer.norm_reward:
            raise ValueError(
                "TeamPbrlSAC: VecNormalize(norm_reward=True) would scale the learned reward by statistics "
                "of the true env reward, which the AI agent must never see; use norm_reward=False"
            )
        model.teacher.attach(model)  # e.g. a web teacher has the envs record the scenes to replay
        n_envs = model.get_env().num_envs
        for i in range(n_envs):
            model.get_env().env_method("set_access_schedule", model._total_timesteps, model.num_timesteps, i, n_envs, indices=[i])
        buffer = model.replay_buffer
        self._learned_phase = "learned_with_bonus" if model.config.exploration_bonus else "learned"
        offset = model.config.learned_reward_offset or 0.0  # None: a model saved before the setting existed
        if not model.schedule.started and model.config.unsupervised_steps > 0:
            entropy = StateEntropyReward(buffer, k=model.config.state_entropy_k)
            phase = "state_entropy"
        else:  # before the first label no learned reward is computed: the first session relabels
            entropy, phase = None, self._learned_phase if model.schedule.started else "before_labels"
        scale = getattr(model.schedule, "reward_scale", 1.0)  # a schedule saved before the setting existed
        buffer.reward_source = RewardSource(model.reward_model.predict_mean_std, entropy, phase=phase, offset=offset, scale=scale)
        self._oracle_steps = 0
        self._steps = 0
        spec = model.get_env().get_attr("spec")[0]
        self._episode_length = spec.max_episode_steps if spec is not None and spec.max_episode_steps else 1000
        # Queries come from the most recent transitions: B-Pref keeps the last 100 episodes.
        self.query_window = model.config.query_window or QUERY_WINDOW_EPISODES * self._episode_length * n_envs
        # QPA's hybrid experience replay: a share of SAC's batches from the recent transitions
        # (by default the query window's); a config saved before the setting existed reads 0.0.
        buffer.set_recent_batches(model.config.recent_batch_share, model.config.recent_batch_window or self.query_window)
        self._n_envs = n_envs
        self._human_model_pending = False  # a final behaviour-cloning fit is still to come
        if model.human_model is not None:
            self._start_human_model()

    def _start_human_model(self) -> None:
        """Check that the human model will have data before it acts; give it to the envs."""
        model, env = self.model, self.model.get_env()
        self._access_steps = int(env.get_attr("access_steps")[0])
        if not self._human_model_acts_next_step():
            self._human_model_pending = True
        elif not model.human_model.fitted:
            raise ValueError(
                f"human_after_budget='bc': access_budget={env.get_attr('access_budget')[0]} of "
                f"{model._total_timesteps} steps gives {self._access_steps} step(s) with the human policy, so the "
                f"human model would act in the first step (n_envs={self._n_envs}) with nothing to clone; "
                "raise access_budget or total_timesteps"
            )
        env.env_method("set_human_model", model.human_model)

    def _human_model_acts_next_step(self) -> bool:
        """Whether the next vec step has a global step past the budget (sub-env i steps t + i)."""
        return self.model.num_timesteps + self._n_envs - 1 >= self._access_steps

    def fit_human_model(self, with_current_step: bool = False) -> HumanModelFit:
        """Behaviour cloning: fit the human model on the oracle-sourced pairs; log the errors.

        :param with_current_step: add the pairs of the step SB3 has not stored yet (``_on_step``).
        """
        model = self.model
        obs, actions, time_index = model.replay_buffer.oracle_human_pairs()
        if with_current_step:
            infos = self.locals["infos"]
            acted = np.array([info.get("human_source") == HUMAN_SOURCE_ORACLE for info in infos])
            last = model._last_original_obs if model.get_vec_normalize_env() is not None else model._last_obs
            new_obs = np.asarray(last, dtype=np.float32).reshape(len(infos), -1)[acted]
            new_actions = np.array([info["human_action"] for info in infos], dtype=np.float32)[acted]
            obs, actions = np.concatenate([obs, new_obs]), np.concatenate([actions, new_actions])
            time_index = np.concatenate([time_index, np.full(int(acted.sum()), model.replay_buffer.n_stored)])
        fit = model.human_model.fit(obs, actions, time_index)
        model.last_human_model_fit = fit
        self.logger.record("pref/human_model_mse", fit.holdout_mse)
        self.logger.record("pref/human_model_train_mse", fit.train_mse)
        self.logger.record("pref/human_model_pairs", fit.n_train + fit.n_holdout)
        if self.verbose >= 1:
            print(
                f"[pref] step {model.num_timesteps}: human model fit {int(model.human_model.n_fits)} on "
                f"{fit.n_train} + {fit.n_holdout} held-out pairs, held-out MSE {fit.holdout_mse:.4f}"
            )
        return fit

    def _on_step(self) -> bool:
        infos = self.locals["infos"]
        self._oracle_steps += sum(info.get("human_source") == HUMAN_SOURCE_ORACLE for info in infos)
        self._steps += len(infos)
        if self._human_model_pending and self._human_model_acts_next_step():
            # Access ends with the next step: the last fit, on every pair the human policy gave.
            self.fit_human_model(with_current_step=True)
            self._human_model_pending = False
            self.model.get_env().env_method("set_human_model", self.model.human_model)  # a copy per subprocess
            self.logger.record("time/total_timesteps", self.model.num_timesteps, exclude="tensorboard")
            self.logger.dump(step=self.model.num_timesteps)
        return True

    def _on_rollout_end(self) -> None:
        model = self.model
        t = model.num_timesteps
        if not model.schedule.started:
            if t >= model.learning_starts + model.config.unsupervised_steps and t >= model.schedule.next_step:
                if self.feedback_session(first=True):
                    model.replay_buffer.reward_source.switch(self._learned_phase)  # pre-training ends
                    self._warn_if_falling_pays()
                    model.reset_critic()
                    self._set_exploration_beta(t)  # RUNE's bonus holds in the reset updates too
                    if model.config.reset_critic_updates > 0:
                        model.train(gradient_steps=model.config.reset_critic_updates, batch_size=model.batch_size)
        elif self._labels_left() > 0 and t >= model.schedule.next_step:
            self.feedback_session(first=False)
        self._set_exploration_beta(t)
        self._record_progress()

    def _warn_if_falling_pays(self) -> None:
        """Warn when episodes end by termination while SAC's learned reward is negative on average.

        Such an env (one that :func:`~sb3_teampref.algorithms.builders.ends_on_fall` does not
        recognise, with ``learned_reward_offset=0``) pays SAC to end its episodes early: no
        segment crosses an episode's end, so no label prices it.
        """
        buffer = self.model.replay_buffer
        n = buffer.n_stored
        terminations = int((buffer.dones[:n] * (1 - buffer.timeouts[:n])).sum())
        mean_reward = float(buffer.rewards[:n].mean()) + buffer.reward_source.offset
        if terminations and mean_reward < 0:
            warnings.warn(
                f"TeamPbrlSAC: {terminations} episode(s) in the buffer ended by termination and the learned reward "
                f"SAC trains on averages {mean_reward:.3f} < 0 there, so ending an episode early pays; "
                "learned_reward_offset=1.0 makes it non-negative (docs/guide/deviations.md)",
                stacklevel=2,
            )

    def _labels_left(self) -> int:
        """Labels that may still be queried (``model.labels_left``)."""
        return self.model.config.max_labels - self.model.schedule.labels_queried

    def _record_progress(self) -> None:
        """Record the running counters, so that every log row has them."""
        model = self.model
        self.logger.record("pref/labels", model.preferences.n_labelled)
        self.logger.record("pref/labels_queried", model.schedule.labels_queried)
        self.logger.record("pref/sessions", model.schedule.sessions)
        if self._steps:
            self.logger.record("pref/oracle_share", self._oracle_steps / self._steps)

    def _set_exploration_beta(self, t: int) -> None:
        """RUNE: the critic's reward is ``r_hat_mean + beta_t * r_hat_std``, ``t`` the global env step."""
        model, source = self.model, self.model.replay_buffer.reward_source
        if model.config.exploration_bonus and model.schedule.started:
            source.set_beta(model.config.rune_beta0 * (1.0 - model.config.rune_decay) ** t)
            self.logger.record("pref/rune_beta", source.beta)
            self.logger.record("pref/rune_bonus_mean", source.last_bonus)

    def feedback_session(self, first: bool) -> bool:
        """One feedback session: query, label, train the reward model, relabel the buffer.

        :param first: the first session always samples uniformly.
        :return: whether a session trained the reward model (there may not be a full segment
            yet, or, before the first label, every query may have been skipped).
        """
        model, buffer, reward_model = self.model, self.model.replay_buffer, self.model.reward_model
        config, schedule = model.config, model.schedule
        n_queries = min(config.queries_per_session, self._labels_left())
        sampler = UniformSampler() if first else model.query_sampler
        if n_queries <= 0:
            return False

        clock = time.perf_counter()
        # 1. queries: candidate segment pairs from the replay buffer, chosen by the sampler; or
        #    the queries of the session a crash interrupted, which the teacher re-opens
        #    (TeamPbrlSAC.recover_answers: no new draw, the answers given are kept)
        queries = model.teacher.pending_queries(schedule.sessions)
        if queries is not None:
            n_queries = len(queries)
        else:
            try:
                candidates = buffer.sample_segment_pairs(
                    n_queries * sampler.candidates_per_query,
                    config.segment_length,
                    model.query_rng,
                    window=self.query_window,
                    margin=config.margin,
                    skip_absorbing_pairs=config.skip_absorbing_pairs,
                )
            except NoSegmentError:
                return False  # no episode is long enough yet: try again after the next step
            picked = sampler.select(candidates.centre(), n_queries, reward_model, model.query_rng, model.preferences)
            queries = candidates[picked]
        # 2. teacher: labels (of the centre) from the (simulated) human, stored at once and in
        #    order; a skipped query is stored with label NaN and counts against the label budget
        #    (B-Pref's total_feedback), but no loss sees it
        if model.ep_info_buffer:
            recent = [episode["r"] for episode in list(model.ep_info_buffer)[-10:]]
            model.teacher.set_return_scale(float(np.mean(recent)), config.segment_length, self._episode_length)
        labels = model.teacher.label(queries.centre())
        model.preferences.add(queries, labels, session=schedule.sessions)
        if config.semi_supervised:
            unlabeled = buffer.sample_segment_pairs(
                n_queries * config.surf.unlabeled_per_query,
                config.segment_length,
                model.query_rng,
                window=self.query_window,
                margin=config.margin,
            )
            model.unlabeled.add(unlabeled, None, session=schedule.sessions)
        schedule.sessions += 1
        schedule.labels_queried += n_queries
        if model.preferences_path is not None:
            model.preferences.save(model.preferences_path)
        if model.preferences.n_labelled == 0:
            # Every query so far was skipped (a person who did not answer, a web teacher's timeout):
            # nothing to train on yet, so pre-training goes on until a later session brings a label.
            schedule.seconds += time.perf_counter() - clock
            schedule.next_step = model.num_timesteps + config.feedback_freq
            self._record_progress()
            if self.verbose >= 1:
                print(f"[pref] step {model.num_timesteps}: session {schedule.sessions}, every query skipped: no label yet")
            return False
        query_seconds = time.perf_counter() - clock
        # 3. reward model: Bradley-Terry training on all labels so far, and
        # 4. relabel: every transition in the buffer gets the new learned reward (mean and std:
        #    RUNE's bonus is relabeled too); the label recovery runs these steps with it too
        stats = model.learn_reward()
        train_seconds, relabel_seconds = stats.pop("reward_train_seconds"), stats.pop("relabel_seconds")
        schedule.seconds += time.perf_counter() - clock
        schedule.started = True
        schedule.next_step = model.num_timesteps + config.feedback_freq

        n = buffer.n_stored
        predicted, true = buffer.rewards[:n].ravel(), buffer.true_rewards[:n].ravel()
        corr = float(np.corrcoef(predicted, true)[0, 1]) if predicted.std() > 0 and true.std() > 0 else float("nan")
        if self._human_model_pending:  # behaviour cloning: refit while access lasts
            self.fit_human_model()
        self._record_progress()
        self.logger.record("pref/reward_loss", stats["loss"])
        self.logger.record("pref/reward_accuracy", stats["accuracy"])
        self.logger.record("pref/reward_epochs", stats["epochs"])
        if "pseudo_label_share" in stats:
            self.logger.record("pref/pseudo_label_share", stats["pseudo_label_share"])
        self.logger.record("pref/true_reward_corr", corr)
        if config.normalize_learned_reward:
            self.logger.record("pref/reward_scale", schedule.reward_scale)
        self.logger.record("pref/session_seconds", query_seconds + train_seconds + relabel_seconds)
        # Every session reaches the logs (progress.csv, TensorBoard), whatever learn()'s
        # log_interval: SB3 dumps only every log_interval episodes.
        self.logger.record("time/total_timesteps", model.num_timesteps, exclude="tensorboard")
        self.logger.dump(step=model.num_timesteps)
        schedule.last_session = {
            **stats,
            "true_reward_corr": corr,
            "labels": model.preferences.n_labelled,
            "timestep": model.num_timesteps,
            "query_seconds": query_seconds,
            "reward_train_seconds": train_seconds,
            "relabel_seconds": relabel_seconds,
        }
        if self.verbose >= 1:
            print(
                f"[pref] step {model.num_timesteps}: session {schedule.sessions}, {model.preferences.n_labelled} labels, "
                f"reward acc {stats['accuracy']:.3f} ({stats['epochs']} epochs), corr(r_hat, r) {corr:.3f}"
            )
        return True
