"""Compare the deterministic columns of two study stores row for row.

    python experiments/compare_stores.py OLD.sqlite NEW.sqlite [--ignore COL ...]

Rows are keyed by (method, roadmap, n_robots, rcom, trial): the study name and config hash may
differ between code versions (a config that gained an option, a store written under another
name).  Every column is compared except the timings, the bookkeeping (host, pid, finish time)
and the keys; the ``stats`` JSON is compared key by key, leaving out every key that names a
time; a kept plan (stored without its stats) is compared as stored.  Prints, per column, how
many rows differ and by which (old -> new) values, and the rows present on one side only;
exits 1 when anything differs that ``--ignore`` does not name.
"""

from __future__ import annotations

import argparse
import collections
import hashlib
import json
import sqlite3
import sys

_KEY = ("method", "roadmap", "n_robots", "rcom", "trial")
_SKIP = {"study", "config_hash", "host", "pid", "finished_at", "wall_time", "solve_time",
         "evaluation_time", "execution_time", "assign_time", "gm_time", "ilp_build_time",
         "ilp_solve_time", "stats"}


def _rows(path: str) -> dict[tuple, dict]:
    conn = sqlite3.connect(f"file:{path}?mode=ro", uri=True)
    conn.row_factory = sqlite3.Row
    out = {}
    for r in conn.execute("SELECT * FROM rows"):
        d = dict(r)
        out[tuple(d.get(k) for k in _KEY)] = d
    conn.close()
    return out


def _stats(row: dict) -> dict:
    s = json.loads(row.get("stats") or "{}")
    return {k: v for k, v in s.items() if "time" not in k}


def _short(v) -> str:
    if isinstance(v, bytes):  # a kept plan (compressed JSON)
        return f"<plan of {len(v)} bytes, sha256 {hashlib.sha256(v).hexdigest()[:12]}>"
    s = json.dumps(v) if not isinstance(v, str) else v
    return s if len(s) <= 40 else s[:37] + "..."


def compare(old: dict, new: dict) -> tuple[dict, list, list]:
    """Per column (``stats.<key>`` for the stats), a Counter of (method, old, new) differences."""
    diffs: dict[str, collections.Counter] = collections.defaultdict(collections.Counter)
    for key in sorted(set(old) & set(new), key=str):
        a, b = old[key], new[key]
        method = key[0]
        for col in sorted((set(a) | set(b)) - _SKIP):
            if col in a and col in b and a[col] != b[col]:
                diffs[col][(method, _short(a[col]), _short(b[col]))] += 1
        sa, sb = _stats(a), _stats(b)
        for k in sorted(set(sa) | set(sb)):
            if sa.get(k, "<absent>") != sb.get(k, "<absent>"):
                diffs["stats." + k][(method, _short(sa.get(k, "<absent>")),
                                     _short(sb.get(k, "<absent>")))] += 1
    only_old = sorted(set(old) - set(new), key=str)
    only_new = sorted(set(new) - set(old), key=str)
    return diffs, only_old, only_new


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("old")
    ap.add_argument("new")
    ap.add_argument("--ignore", nargs="*", default=[],
                    help="columns whose differences are expected (e.g. status stats.messages)")
    ap.add_argument("--examples", type=int, default=6, help="differing values shown per column")
    args = ap.parse_args(argv)
    old, new = _rows(args.old), _rows(args.new)
    diffs, only_old, only_new = compare(old, new)
    common = len(set(old) & set(new))
    print(f"{len(old)} old rows, {len(new)} new rows, {common} in both; "
          f"{len(only_old)} only old, {len(only_new)} only new")
    bad = bool(only_old or only_new)
    for col in sorted(diffs):
        n = sum(diffs[col].values())
        tag = "expected" if col in args.ignore else "DIFFERS"
        bad |= col not in args.ignore
        print(f"{tag} {col}: {n} of {common} rows")
        for (method, a, b), c in diffs[col].most_common(args.examples):
            print(f"    {c:6d}  {method}: {a} -> {b}")
    if not diffs:
        print("every compared column identical in every common row")
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
