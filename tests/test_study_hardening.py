"""Bad study input is refused before any trial runs; reports never modify a file; a killed
study leaves no worker; two studies share one store; a bad Dask address fails fast."""

import hashlib
import os
import shlex
import shutil
import signal
import sqlite3
import subprocess
import sys
import time

import pytest

from jaxmrta import ConfigError
from jaxmrta.study import Store, config_from_dict, load_config, run_study
from jaxmrta.study.store import owner_id

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)
FAKE = "test_study_fake:fake_solve"

BASE = dict(name="h", trials=4, roadmaps=["grid:5x5"], robots=[3], methods=["mdta", "mcta+gm"])


@pytest.fixture(autouse=True)
def _fake_solver(monkeypatch):
    path = os.environ.get("PYTHONPATH", "")
    monkeypatch.setenv("PYTHONPATH", os.pathsep.join(p for p in (HERE, ROOT, path) if p))
    monkeypatch.setenv("JAXMRTA_STUDY_SOLVERS", FAKE)
    if HERE not in sys.path:
        monkeypatch.syspath_prepend(HERE)


def _cli(args, **kw):
    """``python -m jaxmrta ARGS``; as root, without the capabilities that bypass file modes
    (so that a read-only file or folder is read-only to the study too)."""
    cmd = [sys.executable, "-m", "jaxmrta", *args]
    if os.geteuid() == 0:
        assert shutil.which("capsh"), "root needs capsh to drop CAP_DAC_OVERRIDE"
        cmd = ["capsh", "--drop=cap_dac_override,cap_dac_read_search,cap_fowner", "--", "-c",
               shlex.join(cmd)]
    return subprocess.run(cmd, capture_output=True, text=True, timeout=120, **kw)


def _calls(log) -> list[tuple[int, int]]:
    """The fake solver's calls that began, as ``(pid, key)`` (``JAXMRTA_FAKE_LOG``)."""
    try:
        with open(log) as f:
            return [tuple(map(int, line.split())) for line in f if line.endswith("\n")]
    except FileNotFoundError:
        return []


def _wait_for(condition, what: str, within: float = 120.0):
    """Poll ``condition()`` until it holds; fail naming ``what`` after ``within`` seconds (a
    bound on a hang, not a timing assertion)."""
    deadline = time.monotonic() + within
    while not condition():
        assert time.monotonic() < deadline, f"never happened: {what}"
        time.sleep(0.05)


def _one_line_exit_2(done):
    assert done.returncode == 2, (done.stdout, done.stderr)
    lines = done.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("jaxmrta: error:"), done.stderr
    assert "Traceback" not in done.stderr
    return lines[0]


# -- config validation ----------------------------------------------------------------------

@pytest.mark.parametrize("change, key", [
    ({"methods": ["mcta+gm"], "options": {"mcta+gm": {"formulation": "bogus"}}}, "formulation"),
    ({"methods": ["mcta+gm"], "options": {"mcta+gm": {"bogus": 1}}}, "bogus"),
    ({"methods": ["dec-mdta+gm"], "options": {"dec-mdta+gm": {"rcom": 3}}, "rcom": [2]}, "rcom"),
    ({"methods": ["dec-mdta+gm"], "rcom": [float("inf")]}, "rcom"),
    ({"methods": ["dec-mdta+gm"], "rcom": [float("nan")]}, "rcom"),
    ({"methods": ["dec-mdta+gm"], "rcom": [2, 2]}, "rcom"),
    ({"methods": ["dec-mdta+gm"], "rcom": [2], "connect_rcom": -1}, "connect_rcom"),
    ({"methods": ["dec-mdta+gm"], "rcom": [2], "connect_rcom": float("inf")}, "connect_rcom"),
    ({"time_limit": float("nan")}, "time_limit"),
    ({"time_limit": float("inf")}, "time_limit"),
    ({"solver": "os:getcwd"}, "solver"),
    ({"name": ".."}, "name"),
    ({"name": "../x"}, "name"),
    ({"name": ".hidden"}, "name"),
    ({"robots": [3, 3]}, "robots"),
    ({"semantics": "bogus"}, "semantics"),
])
def test_bad_config_values_are_refused_at_load_naming_the_key(change, key):
    with pytest.raises(ConfigError) as err:
        config_from_dict({**BASE, **change})
    message = str(err.value)
    assert "\n" not in message and repr(key) in message, message


def test_good_options_load_and_custom_solvers_must_be_registered(monkeypatch):
    cfg = config_from_dict({**BASE, "options": {"mcta+gm": {"formulation": "adjacency",
                                                            "max_iterations": 50}}})
    assert cfg.options["mcta+gm"]["formulation"] == "adjacency"
    assert config_from_dict({**BASE, "solver": FAKE}).solver == FAKE
    monkeypatch.delenv("JAXMRTA_STUDY_SOLVERS")
    with pytest.raises(ConfigError, match="not a registered solve function"):
        config_from_dict({**BASE, "solver": FAKE})


def test_cli_refuses_a_bad_config_before_anything_is_written(tmp_path):
    config = tmp_path / "bad.toml"
    config.write_text('name = "bad"\nroadmaps = ["grid:5x5"]\nrobots = [3]\n'
                      'methods = ["dec-mdta+gm"]\nrcom = [inf]\n')
    done = _cli(["study", str(config), "--no-progress"], cwd=tmp_path)
    assert "'rcom'" in _one_line_exit_2(done)
    assert not (tmp_path / "results").exists()


# -- read-only places, checked before any trial -----------------------------------------------

def _tiny_config(tmp_path):
    config = tmp_path / "tiny.toml"
    config.write_text(f'name = "tiny"\ntrials = 2\nroadmaps = ["grid:4x4"]\nrobots = [2]\n'
                      f'methods = ["mdta"]\nsolver = "{FAKE}"\n[options.mdta]\nsleep = 5.0\n')
    return config


def test_read_only_db_folder_db_file_and_out_are_refused_before_any_trial(tmp_path, monkeypatch):
    config = _tiny_config(tmp_path)
    ro = tmp_path / "ro"
    ro.mkdir()
    ro.chmod(0o555)
    tmp_path.chmod(0o755)
    log = tmp_path / "calls.log"
    monkeypatch.setenv("JAXMRTA_FAKE_LOG", str(log))
    # --db in a read-only folder
    done = _cli(["study", str(config), "--db", str(ro / "x.sqlite"), "--out", str(tmp_path / "o1"),
                 "--executor", "inline", "--no-progress"], cwd=tmp_path)
    assert "x.sqlite" in _one_line_exit_2(done)
    # a read-only database file
    db = tmp_path / "ro.sqlite"
    Store(db).close()
    before = db.read_bytes()
    db.chmod(0o444)
    done = _cli(["study", str(config), "--db", str(db), "--out", str(tmp_path / "o2"),
                 "--executor", "inline", "--no-progress"], cwd=tmp_path)
    assert "ro.sqlite" in _one_line_exit_2(done)
    assert db.read_bytes() == before
    # --out read-only
    done = _cli(["study", str(config), "--db", str(tmp_path / "w.sqlite"), "--out", str(ro),
                 "--executor", "inline", "--no-progress"], cwd=tmp_path)
    assert "output folder" in _one_line_exit_2(done)
    assert _calls(log) == []  # no trial began
    with Store(tmp_path / "w.sqlite") as store:
        assert store.count() == 0


def test_db_elsewhere_puts_report_beside_it_and_report_reads_that_path(tmp_path):
    from jaxmrta.cli import main

    config = tmp_path / "c.toml"
    config.write_text(f'name = "c"\ntrials = 2\nroadmaps = ["grid:4x4"]\nrobots = [2]\n'
                      f'methods = ["mdta"]\nsolver = "{FAKE}"\n')
    where = tmp_path / "elsewhere"
    db = where / "mine.sqlite"
    cwd = os.getcwd()
    os.chdir(tmp_path)
    try:
        assert main(["study", str(config), "--db", str(db), "--executor", "inline",
                     "--no-progress", "--no-figures"]) == 0
    finally:
        os.chdir(cwd)
    assert (where / "report.md").exists() and not (tmp_path / "results").exists()
    assert main(["report", str(db), "-o", str(tmp_path / "r.md")]) == 0
    assert "## Study `c`" in (tmp_path / "r.md").read_text()


# -- report never modifies a file ------------------------------------------------------------

def _digest(path):
    return hashlib.sha256(open(path, "rb").read()).hexdigest()


def test_report_leaves_foreign_files_byte_identical_and_writes_nothing_beside(tmp_path):
    foreign = tmp_path / "other.sqlite"
    conn = sqlite3.connect(foreign)
    conn.execute("CREATE TABLE t (x)")
    conn.execute("INSERT INTO t VALUES (1)")
    conn.commit()
    conn.close()
    inst = tmp_path / "inst.json"
    inst.write_text('{"roadmap": {"coords": [[0, 0]], "edges": []}, "starts": [0], "goals": [0]}')
    before = {p: _digest(p) for p in (foreign, inst)}
    listing = sorted(os.listdir(tmp_path))
    for path, says in ((foreign, "not a jaxmrta study database"), (inst, "not a database"),
                       (tmp_path / "none.sqlite", "no study database")):
        done = _cli(["report", str(path)])
        assert says in _one_line_exit_2(done)
    assert {p: _digest(p) for p in before} == before
    assert sorted(os.listdir(tmp_path)) == listing
    assert sqlite3.connect(foreign).execute("PRAGMA journal_mode").fetchone()[0] == "delete"
    done = _cli(["report", "/dev/null"])
    _one_line_exit_2(done)
    assert not os.path.exists("/dev/null-journal")


def test_report_of_a_study_store_is_read_only(tmp_path):
    db = tmp_path / "s.sqlite"
    run_study(config_from_dict({**BASE, "solver": FAKE}), db, executor="inline", progress=False)
    before = _digest(db)
    listing = sorted(os.listdir(tmp_path))
    done = _cli(["report", str(db), "--csv", str(tmp_path / "s.csv")])
    assert done.returncode == 0, done.stderr
    assert "## Study `h`" in done.stdout
    assert _digest(db) == before
    assert sorted(os.listdir(tmp_path)) == sorted(listing + ["s.csv"])


# -- kill -9 leaves no worker ----------------------------------------------------------------

def _children(pid):
    out = []
    for entry in os.listdir("/proc"):
        if entry.isdigit():
            try:
                with open(f"/proc/{entry}/stat") as f:
                    fields = f.read().rsplit(")", 1)[1].split()
            except OSError:
                continue
            if int(fields[1]) == pid:
                out.append(int(entry))
    return out


def _alive(pid):
    try:
        with open(f"/proc/{pid}/stat") as f:
            return f.read().rsplit(")", 1)[1].split()[0] != "Z"
    except OSError:
        return False


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="reads /proc")
def test_kill_9_of_the_main_process_leaves_no_worker(tmp_path, monkeypatch):
    log = tmp_path / "calls.log"
    monkeypatch.setenv("JAXMRTA_FAKE_LOG", str(log))
    config = tmp_path / "slow.toml"
    config.write_text(f'name = "slow"\nchunk = 2\ntrials = 8\nroadmaps = ["grid:5x5"]\n'
                      f'robots = [3]\nmethods = ["mdta"]\nsolver = "{FAKE}"\n'
                      '[options.mdta]\nsleep = 30.0\n')
    proc = subprocess.Popen([sys.executable, "-m", "jaxmrta", "study", str(config), "--db",
                             str(tmp_path / "s.sqlite"), "--workers", "2", "--no-progress",
                             "--no-figures"], cwd=tmp_path, stdout=subprocess.DEVNULL,
                            stderr=subprocess.DEVNULL)
    workers = []
    try:
        deadline = time.time() + 90
        while time.time() < deadline:
            workers = [c for c in _children(proc.pid) if "multiprocessing" in
                       open(f"/proc/{c}/cmdline").read().replace("\0", " ")]
            claimed = 0
            if (tmp_path / "s.sqlite").exists():
                try:
                    claimed = sqlite3.connect(tmp_path / "s.sqlite").execute(
                        "SELECT COUNT(*) FROM claims").fetchone()[0]
                except sqlite3.OperationalError:
                    pass
            if len(workers) >= 3 and claimed:  # 2 pool workers and the resource tracker
                break
            time.sleep(0.2)
        assert len(workers) >= 3, "the pool never started"
        _wait_for(lambda: len({pid for pid, _ in _calls(log)}) == 2,
                  "both workers inside their 30 s trials")
        proc.send_signal(signal.SIGKILL)
        proc.wait()
        t0 = time.time()
        while time.time() - t0 < 10 and any(_alive(w) for w in workers):
            time.sleep(0.2)
        left = [w for w in workers if _alive(w)]
        assert not left, f"orphans after {time.time() - t0:.1f} s: {left}"
    finally:
        for w in workers:
            if _alive(w):
                os.kill(w, signal.SIGKILL)


# -- two studies on one store ----------------------------------------------------------------

def test_claims_skip_live_owners_and_lapse_with_dead_ones(tmp_path, monkeypatch):
    from jaxmrta.study import store as store_mod

    db = tmp_path / "c.sqlite"
    keys = [("h", "mdta", t) for t in range(4)]
    with Store(db) as a, Store(db) as b:
        me, other = owner_id(), owner_id()
        assert a.claim("s", keys[:3], me) == set(keys[:3])
        assert b.claim("s", keys, other) == {keys[3]}  # the live owner keeps its three
        a.write([dict(study="s", config_hash="h", method="mdta", trial=0, status="ok")])
        assert b.claim("s", keys, other) == {keys[3]}  # stored: never claimed again
        # An owner whose process is gone: its claims lapse at once.
        dead = subprocess.run([sys.executable, "-c", "import os; print(os.getpid())"],
                              capture_output=True, text=True).stdout.strip()
        ghost = f"{os.uname().nodename}:{dead}:x"
        b.release(other)
        assert a.claim("s", [("g", "mdta", 9)], ghost) == {("g", "mdta", 9)}
        assert b.claim("s", [("g", "mdta", 9)], other) == {("g", "mdta", 9)}
        # A silent owner elsewhere: its claims lapse after CLAIM_TTL without heartbeat.
        far = "another-host:1:y"
        assert a.claim("s", [("f", "mdta", 1)], far) == {("f", "mdta", 1)}
        assert b.claim("s", [("f", "mdta", 1)], other) == set()
        monkeypatch.setattr(store_mod, "CLAIM_TTL", -1.0)
        assert b.claim("s", [("f", "mdta", 1)], other) == {("f", "mdta", 1)}


def test_two_studies_on_one_store_run_each_trial_once(tmp_path):
    config = tmp_path / "two.toml"
    config.write_text(f'name = "two"\nchunk = 1\ntrials = 16\nroadmaps = ["grid:5x5"]\n'
                      f'robots = [3]\nmethods = ["mdta"]\nsolver = "{FAKE}"\n'
                      '[options.mdta]\nsleep = 1.2\n')
    db = tmp_path / "two.sqlite"
    cmd = [sys.executable, "-m", "jaxmrta", "study", str(config), "--db", str(db),
           "--executor", "inline", "--no-progress", "--no-figures"]
    first = subprocess.Popen(cmd, cwd=tmp_path, stdout=subprocess.PIPE, text=True)
    deadline = time.time() + 60
    while time.time() < deadline:  # the first study is under way
        try:
            if sqlite3.connect(db).execute("SELECT COUNT(*) FROM rows").fetchone()[0]:
                break
        except sqlite3.OperationalError:
            pass
        time.sleep(0.1)
    second = subprocess.run(cmd, cwd=tmp_path, capture_output=True, text=True, timeout=120)
    out1, _ = first.communicate(timeout=120)
    assert first.returncode == 0 and second.returncode == 0, second.stderr
    ran = [int(o.split("study two: ")[1].split(" trials run")[0]) for o in (out1, second.stdout)]
    assert sum(ran) == 16 and 0 < ran[1] < 16, (out1, second.stdout)
    assert "left to another study on this store" in second.stdout
    with Store(db) as store:
        rows = store.rows("two")
        assert len(rows) == 16 and len({r["pid"] for r in rows}) == 2
        assert store.conn.execute("SELECT COUNT(*) FROM claims").fetchone()[0] == 0


def _count(db, table: str) -> int:
    """Rows in ``table`` of the study's store, 0 before the study made it (opened read-only,
    so that looking never creates the file)."""
    try:
        with sqlite3.connect(f"file:{db}?mode=ro", uri=True) as conn:
            return conn.execute(f"SELECT COUNT(*) FROM {table}").fetchone()[0]
    except sqlite3.OperationalError:
        return 0


def _stored(db) -> int:
    return _count(db, "rows")


@pytest.mark.parametrize("executor", [["--executor", "inline"], []])
def test_a_study_takes_over_the_claims_of_a_killed_one(tmp_path, executor):
    """Another process holds four trials' claims (fresh heartbeat, live pid); the study runs
    the rest, then waits; once the holder is killed (SIGKILL: its claims stay) the study
    takes them over and stores every trial (with the executor asked for, or the default
    ``auto``'s choice)."""
    import socket

    text = ('name = "dead"\nchunk = 1\ntrials = 12\nroadmaps = ["grid:5x5"]\nrobots = [3]\n'
            f'methods = ["mdta"]\nsolver = "{FAKE}"\n[options.mdta]\nsleep = 0.2\n')
    config = tmp_path / "dead.toml"
    config.write_text(text)
    db = tmp_path / "dead.sqlite"
    (run,) = load_config(config).groups()[0].runs
    holder = subprocess.Popen([sys.executable, "-c", "import time; time.sleep(600)"])
    try:
        with Store(db) as store:
            owner = f"{socket.gethostname()}:{holder.pid}:holder"
            assert len(store.claim("dead", [(run.config_hash, "mdta", t) for t in range(4)],
                                   owner)) == 4
        study = subprocess.Popen([sys.executable, "-m", "jaxmrta", "study", str(config), "--db",
                                  str(db), *executor, "--no-progress", "--no-figures"],
                                 cwd=tmp_path, stdout=subprocess.PIPE, text=True)
        deadline = time.time() + 120
        while _stored(db) < 8 and time.time() < deadline:  # all but the held four
            time.sleep(0.1)
        time.sleep(1.0)
        assert study.poll() is None and _stored(db) == 8  # it waits for the holder
    finally:
        holder.kill()
        holder.wait()
    out, _ = study.communicate(timeout=120)
    assert study.returncode == 0, out
    assert "left to another study" not in out and "12 trials run" in out
    with Store(db) as store:
        assert sorted(r["trial"] for r in store.rows("dead")) == list(range(12))
        assert store.conn.execute("SELECT COUNT(*) FROM claims").fetchone()[0] == 0


# -- a bad Dask scheduler fails fast ---------------------------------------------------------

def test_a_bad_scheduler_address_fails_within_seconds(tmp_path, monkeypatch):
    """The client is asked to give up after SCHEDULER_TIMEOUT seconds (a few), and the
    refusal is one ConfigError; no wall clock is read."""
    import distributed

    from jaxmrta.study.executors import SCHEDULER_TIMEOUT

    asked = []
    real = distributed.Client

    def client(*args, **kwargs):
        asked.append(kwargs.get("timeout"))
        return real(*args, **kwargs)

    monkeypatch.setattr(distributed, "Client", client)
    cfg = config_from_dict({**BASE, "solver": FAKE})
    with pytest.raises(ConfigError, match="cannot reach the Dask scheduler"):
        run_study(cfg, tmp_path / "d.sqlite", executor="dask", scheduler="tcp://127.0.0.1:9",
                  progress=False)
    assert asked == [SCHEDULER_TIMEOUT] and 0 < SCHEDULER_TIMEOUT <= 10


@pytest.mark.parametrize("quiet", [False, True])
def test_the_command_lines_resource_tracker_does_not_warn_after_the_last_line(quiet):
    """A semaphore whose release the resource tracker was not told of (a process ended at once,
    as an interrupted study ends) makes it warn on stderr after the process's last line,
    unless the command line started it quiet (``cli._quiet_resource_tracker``)."""
    child = ("import multiprocessing, os, sys\n"
             "from jaxmrta import cli\n"
             f"if {quiet}: cli._quiet_resource_tracker()\n"
             "lock = multiprocessing.get_context('spawn').Lock()\n"
             "print('jaxmrta: interrupted', file=sys.stderr)\n"
             "sys.stderr.flush()\n"
             "os._exit(130)\n")
    done = subprocess.run([sys.executable, "-c", child], capture_output=True, text=True,
                          timeout=60)
    assert done.returncode == 130
    lines = done.stderr.strip().splitlines()
    assert (lines == ["jaxmrta: interrupted"]) == quiet, done.stderr
    assert quiet or "leaked semaphore" in done.stderr


def test_sigterm_always_ends_with_the_interrupted_line(tmp_path):
    """SIGTERM at varied moments (loading, claiming, solving): one line, exit 130, never a
    traceback; the store resumes."""
    config = tmp_path / "term.toml"
    config.write_text('name = "term"\nchunk = 2\ntrials = 40\nroadmaps = ["grid:5x5"]\n'
                      f'robots = [3]\nmethods = ["mdta"]\nsolver = "{FAKE}"\n'
                      '[options.mdta]\nsleep = 0.1\n')
    db = tmp_path / "term.sqlite"
    cmd = [sys.executable, "-m", "jaxmrta", "study", str(config), "--db", str(db),
           "--workers", "2", "--no-progress", "--no-figures"]
    for rows_before_term in (0, 1, 4, 9, 16):
        proc = subprocess.Popen(cmd, cwd=tmp_path, stdout=subprocess.DEVNULL,
                                stderr=subprocess.PIPE, text=True)
        deadline = time.time() + 60
        start = _stored(db)
        while time.time() < deadline and _stored(db) < start + rows_before_term:
            time.sleep(0.05)
        if rows_before_term == 0:  # the first claims are made: before any trial is stored
            _wait_for(lambda: _count(db, "claims") or _stored(db), "the study's first claims")
        proc.send_signal(signal.SIGTERM)
        _, err = proc.communicate(timeout=120)
        if proc.returncode == 0:
            break  # finished before the signal
        assert proc.returncode == 130 and "Traceback" not in err, err
        assert err.strip().splitlines()[-1].startswith("jaxmrta: interrupted"), err
    done = subprocess.run(cmd, cwd=tmp_path, capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    with Store(db) as store:
        assert sorted(r["trial"] for r in store.rows("term")) == list(range(40))
