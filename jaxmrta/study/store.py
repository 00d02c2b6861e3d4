"""The result store: SQLite (stdlib ``sqlite3``), one row per (study, config hash, method, trial).

Durability.  The database runs in WAL mode; each finished trial's rows are written in one
transaction, so an interrupted run (Ctrl-C, ``kill -9``, a dying worker) loses only the
trials still in flight, and the primary key makes a resumed run skip, never duplicate, a
finished trial.  ``synchronous=NORMAL``: in WAL mode a committed transaction survives the
process being killed; only an operating-system crash or power loss could drop the last ones.

Columns: the keys, the group (roadmap spec, ``n_robots``, ``rcom``), the deployment (starts,
goals as JSON, ``resamples`` drawn before a connected one, ``scenario``: the file name of a
scenario trial, else ``NULL``), the trial-level ``mdta_collisions``,
then :data:`MEASURES` from the plan and its stats, the rest of the stats as JSON in
``stats``, and ``status``/``reason``/``error``: the plan's status and reason, or, for a trial
that raised, ``status = 'error'`` and its exception in ``error``.  ``collisions`` is the number
of colliding robot pairs of the final plan.  ``solve_time`` is the solve's wall time in the
worker; ``evaluation_time`` the worker's time computing what the run's method read (D,
trajectories, conflict graph; shared by the trial's methods that read the same, ``0`` for a
method that needs nothing; rows of older stores hold their batch's share of the kernels);
stores written before that column existed read ``NULL`` there, and so do they in
``sum_of_costs``, ``makespan`` (the plan's arrival-time figures) and ``makespan_lower_bound``.
Every row of a trial carries its ``lower_bound`` and ``makespan_lower_bound``, a failed run's
included (:func:`jaxmrta.study.plans.fill_bounds`).  ``plan``: with ``keep_plans``, the run's
plan, compressed (:func:`jaxmrta.study.plans.pack`; ``NULL`` otherwise), left out of the
CSV export.
"""

from __future__ import annotations

import json
import os
import socket
import sqlite3
import threading
import time
import urllib.parse
import uuid

from ..errors import JaxmrtaError
from ..status import Status

#: Plan fields and stats that get a column of their own, with their SQL type.
MEASURES: tuple[tuple[str, str], ...] = (
    ("total_distance", "INTEGER"),
    ("collision_free", "INTEGER"),
    ("collisions", "INTEGER"),
    ("lower_bound", "INTEGER"),
    ("loss", "INTEGER"),
    ("wall_time", "REAL"),
    ("execution_time", "REAL"),
    ("assign_time", "REAL"),
    ("gm_time", "REAL"),
    ("ilp_build_time", "REAL"),
    ("ilp_solve_time", "REAL"),
    ("edge_removals", "INTEGER"),
    ("goal_exchanges", "INTEGER"),
    ("gm_iterations", "INTEGER"),
    ("initial_total_distance", "INTEGER"),
    ("initial_collisions", "INTEGER"),
    ("messages", "INTEGER"),
    ("steps", "INTEGER"),
    ("sum_of_costs", "INTEGER"),
    ("makespan", "INTEGER"),
    ("makespan_lower_bound", "INTEGER"),
)

KEY = ("study", "config_hash", "method", "trial")

COLUMNS: tuple[tuple[str, str], ...] = (
    ("study", "TEXT NOT NULL"),
    ("config_hash", "TEXT NOT NULL"),
    ("method", "TEXT NOT NULL"),
    ("trial", "INTEGER NOT NULL"),
    ("roadmap", "TEXT"),
    ("n_robots", "INTEGER"),
    ("rcom", "REAL"),
    ("semantics", "TEXT"),
    ("seed", "INTEGER"),
    ("resamples", "INTEGER"),
    ("starts", "TEXT"),
    ("goals", "TEXT"),
    ("scenario", "TEXT"),
    ("mdta_collisions", "INTEGER"),
    ("status", "TEXT"),
    ("reason", "TEXT"),
    ("error", "TEXT"),
    *MEASURES,
    ("solve_time", "REAL"),
    ("evaluation_time", "REAL"),
    ("stats", "TEXT"),
    ("plan", "BLOB"),
    ("host", "TEXT"),
    ("pid", "INTEGER"),
    ("finished_at", "REAL"),
)
COLUMN_NAMES = tuple(c for c, _ in COLUMNS)

#: Columns that depend on the machine or the clock, not on the seed (left out when two runs'
#: rows are compared).
NONDETERMINISTIC = frozenset({"wall_time", "execution_time", "assign_time", "gm_time",
                              "ilp_build_time", "ilp_solve_time", "solve_time", "evaluation_time", "stats",
                              "host", "pid", "finished_at"})


#: SQLite ``application_id`` (header bytes 68-71) of a study store: ``b"jMRT"``.  A store
#: written before the id existed is recognised by its tables (:func:`_is_ours`).
APPLICATION_ID: int = int.from_bytes(b"jMRT", "big")

#: Seconds after its owner's last heartbeat that a claim on a trial lapses.
CLAIM_TTL = 120.0
#: Seconds between the heartbeats of a running study's claims.
CLAIM_HEARTBEAT = 15.0


def owner_id() -> str:
    """``host:pid:token`` naming this process as the owner of claims."""
    return f"{socket.gethostname()}:{os.getpid()}:{uuid.uuid4().hex[:8]}"


def _owner_alive(owner: str) -> bool:
    """False for an owner on this host whose process is gone; True otherwise."""
    host, _, rest = owner.partition(":")
    pid = rest.partition(":")[0]
    if host != socket.gethostname() or not pid.isdigit():
        return True
    try:
        os.kill(int(pid), 0)
    except ProcessLookupError:
        return False
    except OSError:
        return True
    return True


def _wal_at_rest(path: str) -> bool:
    """Whether ``path`` is an SQLite file in WAL mode (header bytes 18-19 = 2) without a
    ``-wal`` file, i.e. no connection is writing it."""
    try:
        with open(path, "rb") as f:
            head = f.read(20)
    except OSError:
        return False
    return (head[:16] == b"SQLite format 3\x00" and head[18:20] == b"\x02\x02"
            and not os.path.exists(path + "-wal"))


def _read_uri(path: str) -> str:
    """A read-only URI for ``path`` (``immutable`` for a WAL database at rest, so that SQLite
    creates no ``-wal`` or ``-shm`` file beside it)."""
    uri = "file:" + urllib.parse.quote(os.path.abspath(path)) + "?mode=ro"
    return uri + "&immutable=1" if _wal_at_rest(path) else uri


def _is_ours(conn: sqlite3.Connection) -> tuple[bool, list[str]]:
    """``(ours, tables)`` of an open database: ours when it carries :data:`APPLICATION_ID`,
    or when its application id is unset and it has no table (a new database) or a study
    store's ``rows`` and ``studies`` tables with their key columns (a store written before
    the id existed)."""
    app_id = conn.execute("PRAGMA application_id").fetchone()[0]
    tables = sorted(r[0] for r in conn.execute(
        "SELECT name FROM sqlite_master WHERE type = 'table'"))
    if app_id == APPLICATION_ID:
        return True, tables
    if app_id != 0:
        return False, tables

    def columns(table):
        return {r[1] for r in conn.execute(f"PRAGMA table_info({table})")}

    old_store = ({"rows", "studies"} <= set(tables) and set(KEY) <= columns("rows")
                 and {"study", "config", "config_hashes", "updated_at"} <= columns("studies"))
    return not tables or old_store, tables


def _fail(path: str, err: BaseException, doing: str) -> JaxmrtaError:
    text = " ".join(str(getattr(err, "strerror", None) or err).split()) or type(err).__name__
    return JaxmrtaError(f"cannot {doing} the study database {path!r}: {text}")


class Store:
    """A study database.  Open it in the process that writes (the runner's main process).

    ``readonly=True`` opens an existing file as ``file:PATH?mode=ro`` (``&immutable=1`` for a
    WAL database that no connection is writing): nothing is created or changed, not even a
    journal; a file that is not a study store (no ``rows`` table) is
    refused with a one-line :class:`~jaxmrta.errors.JaxmrtaError`.  A store is opened for
    writing only when it is ours: new, empty, or marked with :data:`APPLICATION_ID` (or, written
    before the marker, holding our ``rows`` and ``studies`` tables); any other file is refused
    before anything is written to it.  A writable store gets the marker, the columns of
    :data:`COLUMNS` that an older store lacks (``ALTER TABLE ... ADD COLUMN``: their old rows
    read ``NULL``) and a ``claims`` table.

    Claims.  Two studies may share one database: before a trial is evaluated its runner
    claims the trial's missing runs (:meth:`claim`, one transaction), skipping those another
    live owner holds or that are stored; a claim lapses :data:`CLAIM_TTL` seconds after its
    owner's last :meth:`heartbeat`, or at once when its owner was a process on this host
    that no longer exists, and a stored row releases its claim.
    """

    def __init__(self, path: str | os.PathLike, *, timeout: float = 60.0, readonly: bool = False):
        self.path = os.fspath(path)
        self.readonly = readonly
        if readonly:
            self.conn = self._open_readonly()
            return
        beside = [self.path + suffix for suffix in ("-wal", "-shm", "-journal")]
        there = {p for p in beside if os.path.lexists(p)}
        try:
            folder = os.path.dirname(os.path.abspath(self.path))
            os.makedirs(folder, exist_ok=True)
            self.conn = sqlite3.connect(self.path, timeout=timeout, isolation_level=None)
            self.conn.row_factory = sqlite3.Row
            # Judged through this connection, before any write: a file that is no database
            # fails here, another program's database is refused (never read with a file
            # descriptor of our own, whose closing would drop this process's SQLite locks).
            ours, tables = _is_ours(self.conn)
            if not ours:
                self.conn.close()
                shown = ", ".join(tables[:5]) + (", ..." if len(tables) > 5 else "")
                raise JaxmrtaError(f"{self.path!r} is not a jaxmrta study database (an SQLite "
                                   f"database with tables {shown} and no jaxmrta marker): "
                                   "refusing to write to it; name a new file")
            self.conn.execute(f"PRAGMA application_id = {APPLICATION_ID}")
            self.conn.execute("PRAGMA journal_mode=WAL")
            self.conn.execute("PRAGMA synchronous=NORMAL")
            cols = ", ".join(f"{c} {t}" for c, t in COLUMNS)
            with self._transaction():
                self.conn.execute(f"CREATE TABLE IF NOT EXISTS rows ({cols}, "
                                  f"PRIMARY KEY ({', '.join(KEY)}))")
                self.conn.execute("CREATE TABLE IF NOT EXISTS studies (study TEXT PRIMARY KEY, "
                                  "config TEXT, config_hashes TEXT, updated_at REAL)")
                self.conn.execute("CREATE TABLE IF NOT EXISTS claims (study TEXT, config_hash "
                                  "TEXT, method TEXT, trial INTEGER, owner TEXT, heartbeat REAL, "
                                  f"PRIMARY KEY ({', '.join(KEY)}))")
                have = self._columns_of("rows")
                for c, t in COLUMNS:
                    if c not in have:
                        self.conn.execute(f"ALTER TABLE rows ADD COLUMN {c} {t.replace(' NOT NULL', '')}")
            # A file opened read-only fails only when written: write, then roll back.
            self.conn.execute("BEGIN IMMEDIATE")
            try:
                self.conn.execute("INSERT INTO claims VALUES ('', '', '', -1, '', 0)")
            finally:
                self.conn.execute("ROLLBACK")
        except (sqlite3.Error, OSError) as err:
            self._abandon([p for p in beside if p not in there])
            raise _fail(self.path, err, "write") from None

    def _abandon(self, made: list[str]) -> None:
        """After a failed open for writing: close the connection and remove the files SQLite
        made beside the store for it (``made``; an empty ``-wal`` only: nothing is lost)."""
        conn = getattr(self, "conn", None)
        if conn is not None:
            try:
                conn.close()
            except sqlite3.Error:
                pass
        for p in made:
            try:
                if not p.endswith("-wal") or os.path.getsize(p) == 0:
                    os.remove(p)
            except OSError:
                pass

    def _open_readonly(self) -> sqlite3.Connection:
        """Open the store read-only (SQLite's ``mode=ro``), after checking it is a file holding the
        study rows; :class:`~jaxmrta.errors.JaxmrtaError` with the path otherwise."""
        if not os.path.isfile(self.path):
            raise JaxmrtaError(f"no study database at {self.path!r}")
        try:
            conn = sqlite3.connect(_read_uri(self.path), uri=True, isolation_level=None)
            conn.row_factory = sqlite3.Row
            self.conn = conn
            tables = {r[0] for r in conn.execute("SELECT name FROM sqlite_master WHERE type = 'table'")}
        except sqlite3.Error as err:
            raise _fail(self.path, err, "read") from None
        if "rows" not in tables or not set(KEY) <= self._columns_of("rows"):
            conn.close()
            raise JaxmrtaError(f"{self.path!r} is not a jaxmrta study database (no study rows)")
        self._tables = tables
        return conn

    def _columns_of(self, table: str) -> set[str]:
        """The column names of ``table``."""
        return {r[1] for r in self.conn.execute(f"PRAGMA table_info({table})")}

    # -- writing ---------------------------------------------------------------------------

    def _transaction(self):
        """A context manager around one ``BEGIN IMMEDIATE`` transaction: committed when its block
        ends, rolled back when it raises."""
        conn = self.conn

        class _Tx:
            def __enter__(self):
                conn.execute("BEGIN IMMEDIATE")

            def __exit__(self, kind, value, tb):
                conn.execute("COMMIT" if kind is None else "ROLLBACK")

        return _Tx()

    def register_study(self, name: str, config: dict, config_hashes=()) -> None:
        """Remember a study's latest config and the config hashes of its runs."""
        with self._transaction():
            self.conn.execute(
                "INSERT INTO studies VALUES (?, ?, ?, ?) ON CONFLICT(study) DO UPDATE SET "
                "config = excluded.config, config_hashes = excluded.config_hashes, "
                "updated_at = excluded.updated_at",
                (name, json.dumps(config, sort_keys=True), json.dumps(sorted(set(config_hashes))),
                 time.time()),
            )

    def write(self, rows: list[dict]) -> int:
        """Insert one trial's rows in one transaction; rows already stored are skipped.

        Returns the number of rows inserted.
        """
        if not rows:
            return 0
        names = ", ".join(COLUMN_NAMES)
        marks = ", ".join("?" for _ in COLUMN_NAMES)
        values = [tuple(_sql(row.get(c)) for c in COLUMN_NAMES) for row in rows]
        keys = [tuple(row.get(c) for c in KEY) for row in rows]
        with self._transaction():
            before = self.conn.total_changes
            self.conn.executemany(
                f"INSERT INTO rows ({names}) VALUES ({marks}) ON CONFLICT DO NOTHING", values)
            inserted = self.conn.total_changes - before
            self.conn.executemany("DELETE FROM claims WHERE study = ? AND config_hash = ? AND "
                                  "method = ? AND trial = ?", keys)
            return inserted

    def claim(self, study: str, keys, owner: str) -> set[tuple[str, str, int]]:
        """Claim the runs ``keys = [(config_hash, method, trial)]`` of ``study`` for ``owner``.

        One transaction: lapsed claims are dropped, then every key that is neither stored nor
        held by another owner is claimed.  Returns the keys now held by ``owner``.
        """
        now = time.time()
        keys = [(h, m, int(t)) for h, m, t in keys]
        with self._transaction():
            held = {}
            for h, m, t, o, beat in self.conn.execute(
                    "SELECT config_hash, method, trial, owner, heartbeat FROM claims WHERE study = ?",
                    (study,)):
                held[(h, m, int(t))] = (o, beat)
            lapsed = {o for o, beat in held.values()
                      if o != owner and (beat < now - CLAIM_TTL or not _owner_alive(o))}
            for o in lapsed:
                self.conn.execute("DELETE FROM claims WHERE owner = ?", (o,))
            stored = self.done_keys(study)
            mine = {k for k in keys if k not in stored
                    and (k not in held or held[k][0] == owner or held[k][0] in lapsed)}
            self.conn.executemany(
                "INSERT OR REPLACE INTO claims VALUES (?, ?, ?, ?, ?, ?)",
                [(study, h, m, t, owner, now) for h, m, t in sorted(mine)])
        return mine

    def held_by_others(self, study: str, owner: str | None = None) -> set[tuple[str, str, int]]:
        """``{(config_hash, method, trial)}`` of ``study`` claimed by a live owner other than
        ``owner``: one whose heartbeat is within :data:`CLAIM_TTL` and whose process, on this
        host, still exists."""
        now = time.time()
        return {(h, m, int(t)) for h, m, t, o, beat in self.conn.execute(
                    "SELECT config_hash, method, trial, owner, heartbeat FROM claims "
                    "WHERE study = ?", (study,))
                if o != owner and beat >= now - CLAIM_TTL and _owner_alive(o)}

    def heartbeat(self, owner: str) -> None:
        """Renew every claim of ``owner``."""
        with self._transaction():
            self.conn.execute("UPDATE claims SET heartbeat = ? WHERE owner = ?", (time.time(), owner))

    def release(self, owner: str) -> None:
        """Drop every claim of ``owner`` (its study stopped)."""
        with self._transaction():
            self.conn.execute("DELETE FROM claims WHERE owner = ?", (owner,))

    def delete_errors(self, study: str) -> int:
        """Forget a study's failed rows so that the next run retries them."""
        with self._transaction():
            cur = self.conn.execute("DELETE FROM rows WHERE study = ? AND status = ?",
                                    (study, str(Status.ERROR)))
            return cur.rowcount

    # -- reading ---------------------------------------------------------------------------

    def done_keys(self, study: str) -> set[tuple[str, str, int]]:
        """``{(config_hash, method, trial)}`` already stored for a study (errors included)."""
        cur = self.conn.execute(
            "SELECT config_hash, method, trial FROM rows WHERE study = ?", (study,))
        return {(h, m, int(t)) for h, m, t in cur}

    def studies(self) -> dict[str, dict]:
        """``{study: config}``, each config with ``"config_hashes"``: its runs' hashes."""
        if self.readonly and "studies" not in self._tables:
            return {}
        cur = self.conn.execute("SELECT study, config, config_hashes FROM studies ORDER BY study")
        return {s: dict(json.loads(c), config_hashes=json.loads(h or "[]")) for s, c, h in cur}

    def names(self) -> list[str]:
        """Every study with a stored config or rows, sorted."""
        rows = {r[0] for r in self.conn.execute("SELECT DISTINCT study FROM rows")}
        return sorted(rows | set(self.studies()))

    def rows(self, study: str | None = None, *, config_hashes=None) -> list[dict]:
        """Rows as dicts, ordered by study, group, method, trial."""
        sql, args = "SELECT * FROM rows", []
        if study is not None:
            sql += " WHERE study = ?"
            args.append(study)
        sql += " ORDER BY study, roadmap, n_robots, rcom, method, trial"
        out = [dict(dict.fromkeys(COLUMN_NAMES), **dict(r)) for r in self.conn.execute(sql, args)]
        if config_hashes is not None:
            keep = set(config_hashes)
            out = [r for r in out if r["config_hash"] in keep]
        return out

    def count(self, study: str | None = None) -> int:
        """The number of stored rows, of one study or of all."""
        if study is None:
            return self.conn.execute("SELECT COUNT(*) FROM rows").fetchone()[0]
        return self.conn.execute("SELECT COUNT(*) FROM rows WHERE study = ?", (study,)).fetchone()[0]

    # -- export ----------------------------------------------------------------------------

    def export_csv(self, path: str | os.PathLike, study: str | None = None) -> int:
        """Write the rows (of one study, or all; :meth:`rows`' order) to a CSV file at
        ``path``, every column but ``plan``; returns the number of rows written."""
        import csv

        rows = self.rows(study)
        for r in rows:
            r.pop("plan")
        with open(path, "w", newline="", encoding="utf-8") as f:
            w = csv.DictWriter(f, fieldnames=[c for c in COLUMN_NAMES if c != "plan"])
            w.writeheader()
            w.writerows(rows)
        return len(rows)

    def export_parquet(self, path: str | os.PathLike, study: str | None = None) -> int:
        """Write the rows (of one study, or all) to a Parquet file at ``path``, every column
        with its SQL type (``plan`` as binary); returns the number of rows written.  Needs
        ``pyarrow``."""
        try:
            import pyarrow as pa
            import pyarrow.parquet as pq
        except ImportError:
            from ..errors import JaxmrtaError

            raise JaxmrtaError("Parquet export needs pyarrow: pip install 'jaxmrta[parquet]'") from None
        types = {"INTEGER": pa.int64(), "REAL": pa.float64(), "BLOB": pa.binary()}
        schema = pa.schema([(c, types.get(t.split()[0], pa.string())) for c, t in COLUMNS])
        rows = self.rows(study)
        pq.write_table(pa.Table.from_pylist(rows, schema=schema), path)
        return len(rows)

    def close(self) -> None:
        """Close the connection, after the heartbeat thread (:meth:`keep_claims_alive`) has
        stopped and closed its own: no connection of this store outlives it."""
        beat = getattr(self, "_beat", None)
        if beat is not None:
            beat[0].set()
            beat[1].join()
        self.conn.close()

    def keep_claims_alive(self, owner: str) -> threading.Event:
        """Renew ``owner``'s claims every :data:`CLAIM_HEARTBEAT` seconds from a daemon
        thread with its own connection, until the returned event is set (:meth:`close` sets
        it and waits for the thread)."""
        stop = threading.Event()

        def beat():
            conn = sqlite3.connect(self.path, timeout=60.0, isolation_level=None)
            try:
                while not stop.wait(CLAIM_HEARTBEAT):
                    conn.execute("UPDATE claims SET heartbeat = ? WHERE owner = ?",
                                 (time.time(), owner))
            except sqlite3.Error:
                pass  # the study's own writes report a broken database
            finally:
                conn.close()

        thread = threading.Thread(target=beat, daemon=True, name="jaxmrta-claims")
        thread.start()
        self._beat = (stop, thread)
        return stop

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


def _sql(value):
    if isinstance(value, bool):
        return int(value)
    if hasattr(value, "item") and getattr(value, "ndim", 1) == 0:  # numpy scalars
        return value.item()
    if isinstance(value, list | tuple | dict):
        return json.dumps(value)
    return value
