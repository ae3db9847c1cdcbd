"""Optuna search on a real PostgreSQL server: several workers, a killed worker, bad URLs.

A throw-away cluster (Debian's ``postgresql``: initdb + pg_ctl, run as the ``postgres`` user
when the tests run as root) listens on a free local port for the module; each test gets a
fresh database. The workers are real ``sb3-teampref train -optimize`` processes on MAHopper,
whose team episodes end within tens of steps, so a trial (120 steps, 20 of them with updates,
one evaluation) takes seconds.
"""

import glob
import json
import os
import shutil
import signal
import subprocess
import sys
import tempfile
import threading
import time
import urllib.request
from pathlib import Path

import optuna
import pytest
from optuna.trial import TrialState

from sb3_teampref.study import free_port
from sb3_teampref.zoo.distributed import (
    CappedStudy,
    Heartbeat,
    StorageError,
    StudyFull,
    open_storage,
    parse_heartbeat_flags,
    storage_for_run,
)

CLI = str(Path(sys.executable).parent / "sb3-teampref")
INITDB = sorted(glob.glob("/usr/lib/postgresql/*/bin/initdb"))
SEARCH = (
    "--env MAHopper-v0 -n 120 -optimize --n-startup-trials 10 --n-evaluations 1 --eval-episodes 1 --pruner none "
    "--no-optim-plots --num-threads 1 -params learning_starts:100 unsupervised_steps:10 max_labels:100"
).split()
PASSWORD = "s3cret-pw"


class Cluster:
    """A PostgreSQL cluster in a temporary folder, listening on 127.0.0.1 only."""

    def __init__(self):
        bin_dir = Path(INITDB[-1]).parent
        self.root = Path(tempfile.mkdtemp(prefix="sb3_teampref_pg_"))  # not pytest's tmp: postgres must enter it
        self.port = free_port()
        as_user = ["runuser", "-u", "postgres", "--"] if os.geteuid() == 0 else []  # initdb refuses root
        if as_user:
            shutil.chown(self.root, "postgres")
        (self.root / "pw").write_text(PASSWORD)
        if as_user:
            shutil.chown(self.root / "pw", "postgres")
        run = dict(check=True, capture_output=True, timeout=120)
        subprocess.run([*as_user, bin_dir / "initdb", "-D", self.root / "data", "-U", "admin", f"--pwfile={self.root / 'pw'}",
                        "-A", "scram-sha-256", "-E", "UTF8", "--no-sync"], **run)  # fmt: skip
        options = f"-c listen_addresses=127.0.0.1 -p {self.port} -c unix_socket_directories='' -c fsync=off"
        self.ctl = [*as_user, bin_dir / "pg_ctl", "-D", self.root / "data", "-l", self.root / "log"]
        subprocess.run([*self.ctl, "-w", "-t", "60", "-o", options, "start"], **run)
        self.databases = 0

    def sql(self, statement):
        import psycopg

        with psycopg.connect(host="127.0.0.1", port=self.port, user="admin", password=PASSWORD, dbname="postgres",
                             autocommit=True) as connection:  # fmt: skip
            connection.execute(statement)

    def new_database(self):
        """A fresh database owned by a fresh user: its ``postgresql://`` URL."""
        self.databases += 1
        name = f"study{self.databases}"
        self.sql(f"CREATE USER {name} PASSWORD '{PASSWORD}'")
        self.sql(f"CREATE DATABASE {name} OWNER {name}")
        return f"postgresql://{name}:{PASSWORD}@127.0.0.1:{self.port}/{name}"

    def stop(self):
        subprocess.run([*self.ctl, "-m", "immediate", "stop"], capture_output=True, timeout=60)
        shutil.rmtree(self.root, ignore_errors=True)


@pytest.fixture(scope="module")
def cluster():
    if not INITDB:
        pytest.skip("PostgreSQL's server binaries (/usr/lib/postgresql/*/bin) are absent: apt-get install postgresql")
    server = Cluster()
    yield server
    server.stop()


@pytest.fixture
def url(cluster):
    return cluster.new_database()


def worker(url, seed, cwd, *flags):
    """One ``sb3-teampref train -optimize`` worker on the study ``team``."""
    args = [CLI, "train", *SEARCH, "--storage", url, "--study-name", "team", "--seed", str(seed), "-f", f"logs{seed}", *flags]
    return subprocess.Popen(args, cwd=cwd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)


def finish(*workers, timeout=240):
    return [w.communicate(timeout=timeout)[0] for w in workers]


def params_key(trial):
    return json.dumps(trial.params, sort_keys=True)


def test_two_workers_fill_one_study_to_max_total_trials(url, tmp_path):
    workers = [worker(url, seed, tmp_path, "--max-total-trials", "4") for seed in (1, 2)]
    logs = finish(*workers)
    assert [w.returncode for w in workers] == [0, 0], "\n".join(log[-2500:] for log in logs)
    study = optuna.load_study(study_name="team", storage=url)
    assert [t.state for t in study.trials] == [TrialState.COMPLETE] * 4  # exactly the cap, none left running
    assert len({params_key(t) for t in study.trials}) == 4  # the two seeds suggest apart
    assert sum(log.count("finished with value") for log in logs) == 4
    assert {t.user_attrs["worker"].split(":")[1] for t in study.trials} <= {str(w.pid) for w in workers}
    assert "heartbeat every 60 s; a trial silent for 120 s is failed and retried up to 3 times" in logs[0]  # the defaults


def test_killed_worker_trial_is_failed_and_retried_by_the_survivor(url, tmp_path):
    heartbeat = ["--heartbeat-interval", "1", "--grace-period", "4", "--max-retry", "2", "--max-total-trials", "3"]
    victim, survivor = worker(url, 1, tmp_path, *heartbeat), worker(url, 2, tmp_path, *heartbeat)
    storage = optuna.storages.RDBStorage(url)
    deadline, killed = time.monotonic() + 180, None
    while killed is None and time.monotonic() < deadline and victim.poll() is None:
        try:
            trials = optuna.load_study(study_name="team", storage=storage).get_trials(states=[TrialState.RUNNING])
        except KeyError:  # the study is not created yet
            trials = []
        mine = [t for t in trials if t.user_attrs.get("worker", "").endswith(f":{victim.pid}")]
        if mine:
            time.sleep(0.5)  # into its training
            victim.send_signal(signal.SIGKILL)
            killed = mine[0].number
        time.sleep(0.1)
    victim_log, survivor_log = finish(victim, survivor)
    assert killed is not None, f"the victim never ran a trial:\n{victim_log[-2500:]}"
    assert victim.returncode == -signal.SIGKILL and survivor.returncode == 0, survivor_log[-2500:]

    study = optuna.load_study(study_name="team", storage=storage)
    states = {t.number: t.state for t in study.trials}
    assert states[killed] == TrialState.FAIL  # marked by the survivor, after the grace period
    assert sorted(s.name for s in states.values()) == ["COMPLETE"] * 3 + ["FAIL"]  # the cap still reached
    failed = study.trials[killed]
    (retry,) = [t for t in study.trials if t.system_attrs.get("failed_trial") == killed]
    assert retry.state == TrialState.COMPLETE and retry.params == failed.params
    assert retry.user_attrs["worker"].endswith(f":{survivor.pid}")
    complete = study.get_trials(states=[TrialState.COMPLETE])
    assert len({params_key(t) for t in complete}) == 3


@pytest.fixture(scope="module")
def refused(cluster, tmp_path_factory):
    """``train``'s answers to bad ``--storage`` values, run side by side (each starts rl_zoo3)."""
    good, closed_port = cluster.new_database(), free_port()
    cases = {
        "password": ([good.replace(f":{PASSWORD}@", ":wrong-pw@")], "password authentication failed"),
        "port": ([good.replace(f":{cluster.port}/", f":{closed_port}/")], "Connection refused"),
    }
    runs = {}
    for name, (storage, reason) in cases.items():
        cwd = tmp_path_factory.mktemp(name)
        args = [CLI, "train", *SEARCH, "--study-name", "team", "-f", "logs", "--storage", *storage]
        runs[name] = (
            storage[0],
            reason,
            cwd,
            subprocess.Popen(args, cwd=cwd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True),
        )
    return {
        name: (url, reason, cwd, *proc.communicate(timeout=180), proc.returncode)
        for name, (url, reason, cwd, proc) in runs.items()
    }


@pytest.mark.parametrize("bad", ["password", "port"])
def test_bad_url_fails_in_one_line_naming_the_host(refused, bad):
    bad_url, reason, cwd, stdout, stderr, returncode = refused[bad]
    assert returncode != 0
    (line,) = stderr.strip().splitlines()
    shown = bad_url.replace(":wrong-pw@" if bad == "password" else f":{PASSWORD}@", ":***@")
    assert line.startswith(f"sb3-teampref train: cannot connect to the Optuna storage {shown} (host 127.0.0.1, port ")
    assert reason in line
    assert PASSWORD not in stderr + stdout and "wrong-pw" not in stderr + stdout
    assert not (cwd / "logs").exists()  # stopped before any run folder, env or model


@pytest.mark.parametrize(
    "url, message",
    [
        ("postgres://u:pw12@db:5432/x", "--storage postgres://u:***@db:5432/x: Can't load plugin: sqlalchemy.dialects:postgres "
         "(PostgreSQL URLs begin with postgresql://)"),
        ("db-host:5432", "--storage 'db-host:5432' is neither a journal file (*.log) nor a database URL"),
        ("postgresql+psycopg2://u:pw12@db/x", "--storage postgresql+psycopg2://u:***@db/x: SQLAlchemy's driver for "
         "postgresql+psycopg2 URLs (psycopg2) is not installed; install the package of psycopg2"),
    ],
)  # fmt: skip
def test_malformed_url_or_missing_driver_fails_in_one_line(url, message):
    if "psycopg2" in url:
        try:
            import psycopg2  # noqa: F401
        except ImportError:
            pass
        else:
            pytest.skip("psycopg2 is installed here; the [distributed] extra installs psycopg 3 only")
    with pytest.raises(StorageError) as error:
        open_storage(url)
    assert str(error.value).startswith(message) and "\n" not in str(error.value)


def test_capped_study_counts_and_asks_under_the_study_lock(url):
    """A worker asking while another holds the lock waits, then counts the trial made meanwhile."""
    optuna.create_study(storage=url, study_name="race")
    holder, asker = (CappedStudy("race", open_storage(url), max_total_trials=1) for _ in range(2))
    outcome = []

    def ask():
        try:
            outcome.append(asker.ask())
        except StudyFull as full:
            outcome.append(full)

    with holder.lock():
        thread = threading.Thread(target=ask)
        thread.start()
        thread.join(timeout=1.5)
        assert thread.is_alive() and not outcome  # blocked on the lock, not counting yet
        optuna.load_study(study_name="race", storage=url).ask()  # the trial that fills the study
    thread.join(timeout=30)
    assert len(outcome) == 1 and isinstance(outcome[0], StudyFull)
    assert len(optuna.load_study(study_name="race", storage=url).trials) == 1


def test_workers_starting_together_on_a_fresh_database_all_open_it(url):
    """Optuna's create_all races on PostgreSQL (a duplicate pg_type row); open_storage retries."""
    errors, opened = [], []

    def open_one():
        try:
            opened.append(open_storage(url))
        except Exception as error:  # collected for the assertion
            errors.append(error)

    threads = [threading.Thread(target=open_one) for _ in range(4)]
    for thread in threads:
        thread.start()
    for thread in threads:
        thread.join(timeout=60)
    assert not errors and len(opened) == 4
    assert optuna.create_study(storage=opened[0], study_name="x").study_name == "x"


def test_heartbeat_flags_are_refused_for_a_journal_file():
    with pytest.raises(StorageError) as error:
        storage_for_run("logs/study.log", optimize=True, load_trial=False, heartbeat=Heartbeat(interval=5))
    assert str(error.value) == (
        "--heartbeat-interval, --grace-period and --max-retry need a database --storage URL, "
        "got the journal file logs/study.log (Optuna's journal storage has no heartbeat)"
    )
    assert storage_for_run("logs/study.log", optimize=True, load_trial=False, heartbeat=None) is None  # rl_zoo3's journal


@pytest.mark.parametrize(
    "flags, expected",
    [
        (["--n-trials", "5"], (None, ["--n-trials", "5"])),
        (["--heartbeat-interval", "10", "--seed", "1"], (Heartbeat(interval=10), ["--seed", "1"])),
        (["--grace-period", "300", "--max-retry", "0"], (Heartbeat(grace_period=300, max_retry=0), [])),
        (["--heartbeat-interval", "10", "--grace-period", "10"], "--grace-period 10 must be longer than --heartbeat-interval 10"),
        (["--heartbeat-interval", "0", "--grace-period", "20"], "--grace-period 20 needs a heartbeat; --heartbeat-interval is 0"),
        (["--max-retry", "-1"], "--max-retry -1: expected a count >= 0"),
    ],
)
def test_heartbeat_flags(flags, expected):
    if isinstance(expected, str):
        with pytest.raises(StorageError, match=expected):
            parse_heartbeat_flags(flags)
    else:
        assert parse_heartbeat_flags(flags) == expected


def test_optuna_dashboard_serves_the_study_from_the_same_url(url):
    pytest.importorskip("optuna_dashboard", reason="the [dashboard] extra is not installed")
    study = optuna.create_study(storage=url, study_name="team", direction="maximize")
    study.optimize(lambda trial: trial.suggest_float("x", 0, 1), n_trials=2)
    port = free_port()
    dashboard = subprocess.Popen([str(Path(sys.executable).parent / "optuna-dashboard"), url, "--host", "127.0.0.1",
                                  "--port", str(port)], stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)  # fmt: skip
    try:
        deadline = time.monotonic() + 60
        while True:
            try:
                with urllib.request.urlopen(f"http://127.0.0.1:{port}/api/studies", timeout=5) as response:
                    payload = json.load(response)
                studies = payload.get("studies", payload.get("study_summaries"))  # 0.21: study_summaries
                break
            except OSError:
                assert dashboard.poll() is None and time.monotonic() < deadline, dashboard.stderr.read().decode()[-2000:]
                time.sleep(0.3)
    finally:
        dashboard.terminate()
        dashboard.wait(timeout=30)
    assert [(s["study_name"], s["directions"]) for s in studies] == [("team", ["maximize"])]
