"""Optuna studies shared by workers on several machines: an RDB storage with a heartbeat.

``sb3-teampref train -optimize --storage URL`` opens a database URL (PostgreSQL, MySQL,
SQLite: anything but rl_zoo3's ``*.log`` journal file) through :func:`open_storage`:

* with Optuna's heartbeat (:class:`Heartbeat`, the ``--heartbeat-interval``,
  ``--grace-period`` and ``--max-retry`` flags): a running trial whose worker stops beating for
  the grace period (killed, pre-empted, out of memory) is marked FAILED by the next worker that
  looks, and :class:`~optuna.storages.RetryHeartbeatStaleTrialCallback` queues its parameters again;
* a URL that cannot be opened (no server, a wrong password, a missing driver) is one line
  naming the host, the password masked, before any env is built (:class:`StorageError`);
* workers that start together on a fresh database all get its tables (Optuna's
  ``create_all`` races on PostgreSQL: the losers retry).

:func:`optimize_until` then runs trials of a :class:`CappedStudy` until it holds exactly
``--max-total-trials`` complete or pruned trials (on PostgreSQL: the count and the new trial
are made under a lock): a dead worker's trial stops counting once it is failed, and its retry
is run by a surviving worker, which leaves only when no trial is left running.

A journal file (``*.log``) has no heartbeat in Optuna 5: its trials of killed workers stay
RUNNING; the heartbeat flags are refused for it.
"""

from __future__ import annotations

import argparse
import random
import time
import warnings
from collections.abc import Callable, Iterator, Sequence
from contextlib import contextmanager
from dataclasses import dataclass

import optuna
import sqlalchemy.exc
from optuna.trial import TrialState
from sqlalchemy.engine import make_url

from sb3_teampref.zoo.config import ZooConfigError

__all__ = [
    "COUNTED_STATES",
    "HEARTBEAT_PARSER",
    "CappedStudy",
    "Heartbeat",
    "StorageError",
    "StudyFull",
    "is_database_url",
    "open_storage",
    "optimize_until",
    "parse_heartbeat_flags",
    "redact_url",
    "storage_for_run",
]

#: Trials that count towards ``--max-total-trials``, as rl_zoo3 counts them: running ones too,
#: or each worker would start one more than the cap.
COUNTED_STATES = (TrialState.COMPLETE, TrialState.PRUNED, TrialState.RUNNING)
#: Seconds a PostgreSQL connection attempt may take (libpq waits for the OS otherwise, ~2 min);
#: ``?connect_timeout=N`` in the URL wins.
CONNECT_TIMEOUT = 10
#: Seconds between a waiting worker's looks at the other workers' running trials (at most the
#: heartbeat interval).
POLL_SECONDS = 2
#: Attempts to create Optuna's tables when workers start together on a fresh database.
SCHEMA_ATTEMPTS = 5
# The first key of the advisory lock on a study (the second is its id): "sb3t".
_LOCK_SPACE = int.from_bytes(b"sb3t", "big")
# SQLSTATEs of a lost race to create a table or type: duplicate_table, duplicate_object.
_DUPLICATE_SQLSTATES = ("42P07", "42710")


class StorageError(ZooConfigError):
    """A ``--storage`` value or heartbeat flag that cannot be used; the message is one line."""


@dataclass(frozen=True)
class Heartbeat:
    """Optuna's heartbeat on an RDB storage, and the retry of the trials of dead workers.

    :param interval: seconds between a running trial's heartbeats; ``0`` turns the heartbeat,
        and so the failing and retrying of stale trials and the :class:`CappedStudy`, off: the
        search is rl_zoo3's.
    :param grace_period: seconds without a heartbeat after which a running trial is failed;
        ``None``: Optuna's default, twice the interval.
    :param max_retry: how many times a failed trial's parameters are queued again; ``None``:
        without end.
    """

    interval: int = 60
    grace_period: int | None = None
    max_retry: int | None = 3

    def __post_init__(self) -> None:
        if self.interval < 0:
            raise StorageError(f"--heartbeat-interval {self.interval}: expected seconds >= 0 (0 turns the heartbeat off)")
        if self.interval == 0 and self.grace_period is not None:
            raise StorageError(f"--grace-period {self.grace_period} needs a heartbeat; --heartbeat-interval is 0")
        if self.grace_period is not None and self.grace_period <= self.interval:
            raise StorageError(
                f"--grace-period {self.grace_period} must be longer than --heartbeat-interval {self.interval}, "
                "or the trials of live workers are failed"
            )
        if self.max_retry is not None and self.max_retry < 0:
            raise StorageError(f"--max-retry {self.max_retry}: expected a count >= 0")

    @property
    def enabled(self) -> bool:
        """Whether trials beat (``interval > 0``)."""
        return self.interval > 0

    def describe(self) -> str:
        """The settings in words, as ``train`` prints them."""
        if not self.enabled:
            return "no heartbeat: trials of killed workers stay RUNNING"
        grace = 2 * self.interval if self.grace_period is None else self.grace_period
        retries = "without end" if self.max_retry is None else f"up to {self.max_retry} times"
        return f"heartbeat every {self.interval} s; a trial silent for {grace} s is failed and retried {retries}"


def _seconds(text: str) -> int:
    try:
        return int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected whole seconds, got {text!r}") from None


HEARTBEAT_PARSER = argparse.ArgumentParser(prog="sb3-teampref train", add_help=False, allow_abbrev=False)
_group = HEARTBEAT_PARSER.add_argument_group(
    "sb3-teampref's Optuna heartbeat (with -optimize and a database --storage URL; not for *.log journal files)"
)
_group.add_argument(
    "--heartbeat-interval",
    type=_seconds,
    metavar="SECONDS",
    help=f"seconds between a running trial's heartbeats (default {Heartbeat.interval}; 0: off)",
)
_group.add_argument(
    "--grace-period",
    type=_seconds,
    metavar="SECONDS",
    help="seconds without a heartbeat before a running trial is failed and retried (default: twice the interval)",
)
_group.add_argument(
    "--max-retry",
    type=_seconds,
    metavar="N",
    help=f"how many times a failed trial's parameters run again (default {Heartbeat.max_retry})",
)


def parse_heartbeat_flags(flags: Sequence[str]) -> tuple[Heartbeat | None, list[str]]:
    """Take the heartbeat flags out of ``train``'s flags.

    :param flags: the flags after ``sb3-teampref train``.
    :return: ``(the heartbeat asked for, or None when no flag was given; the other flags)``.
    :raises StorageError: for a value :class:`Heartbeat` refuses.
    """
    given, rest = HEARTBEAT_PARSER.parse_known_args(list(flags))
    values = {key: value for key, value in vars(given).items() if value is not None}
    if not values:
        return None, rest
    renamed = {"heartbeat_interval": "interval", "grace_period": "grace_period", "max_retry": "max_retry"}
    return Heartbeat(**{renamed[key]: value for key, value in values.items()}), rest


def is_database_url(storage: str | None) -> bool:
    """Whether rl_zoo3 hands ``storage`` to Optuna as a database URL (not a ``*.log`` journal file)."""
    return storage is not None and not storage.endswith(".log")


def redact_url(url: str) -> str:
    """``url`` with its password masked, as SQLAlchemy renders it.

    :raises StorageError: when ``url`` is not a database URL.
    """
    try:
        return make_url(url).render_as_string(hide_password=True)
    except sqlalchemy.exc.ArgumentError:
        raise StorageError(
            f"--storage {url!r} is neither a journal file (*.log) nor a database URL "
            "(e.g. postgresql://user:password@host:5432/database, sqlite:///study.db)"
        ) from None


def _where(url: sqlalchemy.engine.URL) -> str:
    if url.host is None:
        return "" if url.database is None else f" (database {url.database})"
    port = "" if url.port is None else f", port {url.port}"
    return f" (host {url.host}{port})"


def _one_line(error: BaseException, password: str | None) -> str:
    text = " ".join(str(error).split())
    return text.replace(password, "***") if password and len(password) >= 4 else text  # drivers do not echo it


def _lost_schema_race(error: sqlalchemy.exc.DBAPIError) -> bool:
    code = getattr(error.orig, "sqlstate", None) or getattr(error.orig, "pgcode", None)
    return isinstance(error, sqlalchemy.exc.IntegrityError) or code in _DUPLICATE_SQLSTATES


def open_storage(url: str, heartbeat: Heartbeat | None = None) -> optuna.storages.RDBStorage:
    """Open an Optuna RDB storage, connecting once, with one-line errors.

    :param url: a SQLAlchemy database URL, e.g. ``postgresql://user:password@host:5432/db``.
    :param heartbeat: the heartbeat and retry settings; ``None`` or a disabled one: none.
    :return: the storage, its tables created when the database had none.
    :raises StorageError: when the URL is malformed, its driver is not installed, or the
        server cannot be reached or refuses the login; the message names the host and masks the
        password.
    """
    redacted, parsed = redact_url(url), make_url(url)
    engine_kwargs = {}
    if parsed.get_backend_name() == "postgresql" and "connect_timeout" not in parsed.query:
        engine_kwargs["connect_args"] = {"connect_timeout": CONNECT_TIMEOUT}
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", optuna.exceptions.ExperimentalWarning)  # the heartbeat is "experimental"
        kwargs: dict = {}
        if heartbeat is not None and heartbeat.enabled:
            kwargs = dict(
                heartbeat_interval=heartbeat.interval,
                grace_period=heartbeat.grace_period,
                heartbeat_stale_trial_callback=optuna.storages.RetryHeartbeatStaleTrialCallback(max_retry=heartbeat.max_retry),
            )
    for attempt in range(SCHEMA_ATTEMPTS):
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", optuna.exceptions.ExperimentalWarning)
                return optuna.storages.RDBStorage(url, engine_kwargs=engine_kwargs, **kwargs)
        except ImportError as error:  # Optuna's "Failed to import DB access module"
            module = getattr(error.__cause__, "name", None) or "its DB-API module"
            hint = "pip install 'sb3_teampref[distributed]'" if module == "psycopg" else f"install the package of {module}"
            raise StorageError(
                f"--storage {redacted}: SQLAlchemy's driver for {parsed.drivername} URLs ({module}) is not installed; {hint}"
            ) from None
        except sqlalchemy.exc.ArgumentError as error:  # e.g. an unknown dialect
            hint = " (PostgreSQL URLs begin with postgresql://)" if parsed.drivername == "postgres" else ""
            raise StorageError(f"--storage {redacted}: {_one_line(error, parsed.password)}{hint}") from None
        except sqlalchemy.exc.DBAPIError as error:
            if _lost_schema_race(error) and attempt + 1 < SCHEMA_ATTEMPTS:
                time.sleep(random.uniform(0.1, 0.5) * (attempt + 1))  # another worker is creating the tables
                continue
            verb = "cannot connect to" if isinstance(error, sqlalchemy.exc.OperationalError) else "cannot open"
            reason = _one_line(error.orig if error.orig is not None else error, parsed.password)
            raise StorageError(f"{verb} the Optuna storage {redacted}{_where(parsed)}: {reason}") from None
    raise AssertionError("unreachable")  # the last attempt returns or raises


def storage_for_run(
    storage: str | None, optimize: bool, load_trial: bool, heartbeat: Heartbeat | None
) -> optuna.storages.RDBStorage | None:
    """The database storage a zoo run works on, opened before any work.

    :param storage: rl_zoo3's ``--storage``: ``None``, a journal file (``*.log``) or a database URL.
    :param optimize: the run searches (``-optimize``): the storage gets a heartbeat.
    :param load_trial: the run reads a trial's values (``--trial-id``).
    :param heartbeat: the heartbeat flags given; ``None``: none, so a search gets
        :class:`Heartbeat`'s defaults.
    :return: the storage; ``None`` when the run opens no database (rl_zoo3 then handles a
        journal file as before).
    :raises StorageError: for heartbeat flags without a database URL, and as :func:`open_storage`.
    """
    if heartbeat is not None and optimize and not is_database_url(storage):
        where = f"the journal file {storage}" if storage else "no --storage"
        raise StorageError(
            f"--heartbeat-interval, --grace-period and --max-retry need a database --storage URL, got {where} "
            "(Optuna's journal storage has no heartbeat)"
        )
    if not is_database_url(storage) or not (optimize or load_trial):
        return None
    return open_storage(storage, (heartbeat or Heartbeat()) if optimize else None)


class StudyFull(Exception):
    """Raised by :meth:`CappedStudy.ask` when the study holds its trials; ends ``optimize``."""


class CappedStudy(optuna.Study):
    """A study whose :meth:`ask` refuses a trial beyond ``max_total_trials``, atomically.

    rl_zoo3's :class:`~optuna.study.MaxTrialsCallback` counts after each trial and then asks
    without a lock, so two workers finishing together both start one more (a study of 4 ended
    with 5 here). On PostgreSQL the count and the new trial are made under an advisory lock on
    the study, so every worker sees the trials of the others; on other databases without one.

    :param study_name: the study (created beforehand, e.g. by :func:`optuna.create_study`).
    :param storage: its storage.
    :param max_total_trials: complete, pruned and running trials (:data:`COUNTED_STATES`).
    :param sampler: the study's sampler.
    :param pruner: the study's pruner.
    """

    def __init__(
        self,
        study_name: str,
        storage: optuna.storages.RDBStorage,
        max_total_trials: int,
        sampler: optuna.samplers.BaseSampler | None = None,
        pruner: optuna.pruners.BasePruner | None = None,
    ) -> None:
        super().__init__(study_name=study_name, storage=storage, sampler=sampler, pruner=pruner)
        self.max_total_trials = max_total_trials
        self._rdb = storage

    @contextmanager
    def lock(self) -> Iterator[None]:
        """Hold the study's lock across workers (PostgreSQL's advisory lock; nothing elsewhere)."""
        if self._rdb.engine.dialect.name != "postgresql":
            yield
            return
        with self._rdb.engine.begin() as connection:  # released at commit, or when a killed worker's connection drops
            connection.execute(sqlalchemy.text("SELECT pg_advisory_xact_lock(:space, :study)"),
                               {"space": _LOCK_SPACE, "study": self._study_id})  # fmt: skip
            yield

    def counted_trials(self) -> int:
        """Complete, pruned and running trials, read from the database."""
        return len(self._rdb.get_all_trials(self._study_id, deepcopy=False, states=COUNTED_STATES))

    def ask(self, fixed_distributions: dict | None = None) -> optuna.Trial:
        """Optuna's ``ask``, under the study's lock, while the study holds fewer trials than its cap.

        :param fixed_distributions: as Optuna's.
        :raises StudyFull: when it holds ``max_total_trials`` complete, pruned or running ones.
        """
        with self.lock():
            if self.counted_trials() >= self.max_total_trials:
                raise StudyFull
            return super().ask(fixed_distributions)


def optimize_until(study: CappedStudy, objective: Callable[[optuna.Trial], float], poll_seconds: float, n_jobs: int = 1) -> None:
    """Run trials until the study holds ``study.max_total_trials`` and none is running.

    A dead worker's trial counts as running until a worker fails it (Optuna does so before
    each ask, once the grace period is over; the storage's callback queues its retry). So a
    worker whose study is full does not leave while other workers' trials run: it polls, and
    should their worker die, fails the trial and runs its retry.

    :param study: the capped study, on a storage with a heartbeat (:func:`open_storage`).
    :param objective: the trial's objective.
    :param poll_seconds: seconds between looks at the other workers' trials.
    :param n_jobs: Optuna's threads in this worker.
    """
    while True:
        try:
            study.optimize(objective, n_jobs=n_jobs, gc_after_trial=True)  # fails stale trials before each ask
        except StudyFull:
            pass
        if not study.get_trials(deepcopy=False, states=(TrialState.RUNNING,)):
            return
        time.sleep(poll_seconds)
