"""Kept plans: each run's plan in its store row, and the instance and plan files written back.

With ``keep_plans = true`` a trial's row holds its run's plan (:func:`pack`): the plan JSON
(:meth:`Plan.to_json <jaxmrta.plan.Plan.to_json>`) without ``stats``, whose timings the row's
own columns carry, and the digest of the roadmap it was planned on; the paths apart, as each
path's first vertex and then its steps (vertex differences, int32), which zlib compresses
about 7 times better than the plan JSON (1,000 robots on warehouse-10-20-10-2-1: 14 KB against
105 KB; ``experiments/bench_kept_plans.py``).  No timing is in it, so two runs of one study store the same bytes.

``jaxmrta report DB --plans DIR`` (:func:`write_plans`) writes, for every kept run of each
study's latest config, two files that ``jaxmrta check`` (and any checker of the instance and
plan JSON formats) reads::

    DIR/STUDY__ROADMAP__N__TRIAL__METHOD.instance.json
    DIR/STUDY__ROADMAP__N__TRIAL__METHOD.plan.json

``ROADMAP`` is the map's file name without its extension for ``movingai:`` and ``json:``
roadmaps (``warehouse-10-20-10-2-1``), the spec with ``:`` as ``-`` otherwise (``grid-10x10``);
``N`` the number of robots; ``TRIAL`` the trial index from 0; ``METHOD`` the method's name,
or its label ``METHOD@TAG`` for a variant (:mod:`jaxmrta.study.variants`), with ``-rcomR``
appended for a decentralized run at radius ``R``.  Characters other than letters, digits and
``.+@_-`` become ``-``.  The plan file's ``stats`` are the row's stored
timings and counters.  ``jaxmrta check DIR/X.instance.json DIR/X.plan.json`` verifies one.

Files of its own.  The command records every file it writes, with the SHA-256 of its content,
in ``DIR/jaxmrta-plans.json`` (:data:`MANIFEST`).  A file it is about to write that already
exists is overwritten only when that record lists it with the digest the file still has (it
wrote the file, and nobody changed it since); any other existing file (a symbolic link
included), or a record that is not one of its own, is refused before anything is written,
with one line naming it.  A study without kept plans writes nothing, not even the folder.
"""

from __future__ import annotations

import hashlib
import json
import os
import re
import zlib
from collections.abc import Callable

from ..errors import JaxmrtaError
from .store import MEASURES, Store

#: The record of the files ``report --plans`` wrote into a folder, and its format marker.
MANIFEST = "jaxmrta-plans.json"
_MARK = "jaxmrta report --plans"

#: Row columns that are plan figures, not statistics.
_FIGURES = {"total_distance", "collision_free", "collisions", "lower_bound", "loss",
            "sum_of_costs", "makespan", "makespan_lower_bound"}


#: The first bytes of a stored plan (the format's version).
MAGIC = b"jMP1"


def pack(plan, roadmap) -> bytes:
    """A plan as a row stores it: :data:`MAGIC`, the byte length of the header (uint32,
    little-endian), the header (zlib-compressed JSON ``{"roadmap": digest, "plan": plan JSON
    without stats and paths}``), then the paths (zlib-compressed int32, little-endian:
    ``N``, the ``N`` path lengths, and per path its first vertex and its steps)."""
    import dataclasses
    import itertools

    import numpy as np

    from .config import roadmap_digest

    data = dataclasses.replace(plan, paths=()).to_json()  # the paths apart, below
    data.pop("stats", None)
    data.pop("paths")
    head = zlib.compress(json.dumps({"roadmap": roadmap_digest(roadmap), "plan": data},
                                    separators=(",", ":")).encode(), 6)
    lengths = np.fromiter((len(p) for p in plan.paths), np.int64, len(plan.paths))
    vertices = np.fromiter(itertools.chain.from_iterable(plan.paths), np.int64, int(lengths.sum()))
    steps = np.diff(vertices, prepend=0)
    firsts = np.cumsum(lengths) - lengths
    firsts = firsts[lengths > 0]
    steps[firsts] = vertices[firsts]
    flat = np.concatenate([[len(lengths)], lengths, steps]).astype("<i4")
    return MAGIC + len(head).to_bytes(4, "little") + head + zlib.compress(flat.tobytes(), 6)


def unpack(blob: bytes) -> tuple[str, dict]:
    """``(roadmap digest, plan JSON without stats)`` of a stored plan (:func:`pack`)."""
    import numpy as np

    try:
        if blob[:4] != MAGIC:
            raise JaxmrtaError("not a stored plan")
        n = int.from_bytes(blob[4:8], "little")
        data = json.loads(zlib.decompress(blob[8:8 + n]))
        flat = np.frombuffer(zlib.decompress(blob[8 + n:]), "<i4").astype(np.int64)
        N = int(flat[0])
        lengths = flat[1:1 + N]
        if N < 0 or lengths.size != N or 1 + N + int(lengths.sum()) != flat.size:
            raise JaxmrtaError("path lengths do not match the paths")
        ends = np.cumsum(lengths)
        body = flat[1 + N:]
        plan = data["plan"]
        plan["paths"] = [np.cumsum(body[e - k:e]).tolist() for k, e in zip(lengths.tolist(),
                                                                              ends.tolist(),
                                                                              strict=True)]
        return data["roadmap"], plan
    except (zlib.error, ValueError, KeyError, TypeError, IndexError) as err:
        raise JaxmrtaError(f"a stored plan is unreadable: {err}") from None


def fill_bounds(rows: list[dict], evaluation=None) -> list[dict]:
    """Give every row of one trial its ``lower_bound`` and ``makespan_lower_bound``: both
    depend on the deployment only, so a run without a plan (an error) takes them from another
    run's plan, or, when no run has one, from ``evaluation.D``
    (:func:`jaxmrta.assign.objectives.bounds`) where the evaluation has distances."""
    keys = ("lower_bound", "makespan_lower_bound")
    if all(r.get(k) is not None for r in rows for k in keys):
        return rows
    known = next((r for r in rows if all(r.get(k) is not None for k in keys)), None)
    if known is not None:
        bounds = tuple(known[k] for k in keys)
    elif getattr(evaluation, "D", None) is not None:
        import numpy as np

        from ..assign.objectives import bounds as bounds_of

        bounds = tuple(int(v) for v in bounds_of(np.asarray(evaluation.D)))
    else:
        return rows
    for r in rows:
        for k, v in zip(keys, bounds, strict=True):
            if r.get(k) is None:
                r[k] = v
    return rows


def _part(text: str) -> str:
    return re.sub(r"[^A-Za-z0-9.+@_-]", "-", text)


def roadmap_name(spec: str) -> str:
    """``ROADMAP`` of the file names (module docstring)."""
    kind, _, arg = spec.partition(":")
    if kind in ("movingai", "json") and arg:
        return _part(os.path.splitext(os.path.basename(arg))[0])
    return _part(spec.replace(":", "-"))


def stem(row: dict) -> str:
    """``STUDY__ROADMAP__N__TRIAL__METHOD`` of a row (module docstring)."""
    method = row["method"] + (f"-rcom{row['rcom']:g}" if row.get("rcom") is not None else "")
    return "__".join((_part(row["study"]), roadmap_name(row["roadmap"]), str(row["n_robots"]),
                      str(row["trial"]), _part(method)))


def _sha(path: str) -> str | None:
    try:
        with open(path, "rb") as f:
            return hashlib.sha256(f.read()).hexdigest()
    except OSError:
        return None


def _read_manifest(folder: str) -> dict[str, str]:
    """``{file name: sha256}`` that ``folder``'s record lists (empty when it has none)."""
    path = os.path.join(folder, MANIFEST)
    if not os.path.lexists(path):
        return {}
    try:
        with open(path, encoding="utf-8") as f:
            data = json.load(f)
        if data.get("written_by") != _MARK or not isinstance(data.get("files"), dict):
            raise JaxmrtaError("not its record")
        return {str(k): str(v) for k, v in data["files"].items()}
    except (OSError, ValueError, AttributeError):
        raise JaxmrtaError(f"--plans {path!r} exists and is not the record 'jaxmrta report "
                           "--plans' keeps: refusing to write into that folder") from None


def _write_manifest(folder: str, files: dict[str, str]) -> None:
    path = os.path.join(folder, MANIFEST)
    tmp = f"{path}.tmp-{os.getpid()}"
    with open(tmp, "w", encoding="utf-8") as f:
        json.dump({"written_by": _MARK, "files": dict(sorted(files.items()))}, f, indent=0)
        f.write("\n")
    os.replace(tmp, path)


def _kept(store: Store, study: str, hashes):
    """The rows of ``study`` (of ``hashes`` when given) that hold a kept plan, one by one."""
    keep = set(hashes) if hashes else None
    cur = store.conn.execute("SELECT * FROM rows WHERE study = ? AND plan IS NOT NULL "
                             "ORDER BY roadmap, n_robots, rcom, method, trial", (study,))
    for r in cur:
        if keep is None or r["config_hash"] in keep:
            yield dict(r)


def _stats(row: dict) -> dict:
    """A plan file's ``stats``: the row's timings and counters, and its other stats."""
    out = {m: row[m] for m, _ in MEASURES if m not in _FIGURES and row.get(m) is not None}
    out.update(json.loads(row.get("stats") or "null") or {})
    return out


def write_plans(db: str, folder: str, study: str | None = None,
                check_path: Callable[[str], None] | None = None) -> list[str]:
    """Write the instance and plan files of every kept run (module docstring) into
    ``folder`` (created if needed); returns the paths written, instance before plan.

    ``check_path(path)``: raises for a path that must not be written (the store, the
    command's other outputs).  Every refusal comes before the first file is written.

    Raises:
      JaxmrtaError: one line: a file in the way that is not this command's own (module
        docstring), two runs that would share a name, a roadmap whose file no longer holds
        the roadmap the plans were made on, an unwritable folder.
    """
    from ..inputs.instance import make_instance
    from ..inputs.specs import parse_spec
    from .config import roadmap_digest

    if os.path.exists(folder) and not os.path.isdir(folder):
        raise JaxmrtaError(f"--plans {folder!r} is a file, not a folder")
    with Store(db, readonly=True) as store:
        configs = store.studies()
        names = [study] if study else sorted(set(configs) | set(store.names()))
        jobs = []  # (study, config hashes)
        seen: dict[str, tuple] = {}
        for name in names:
            hashes = (configs.get(name) or {}).get("config_hashes") or None
            jobs.append((name, hashes))
            for r in store.conn.execute(
                    "SELECT study, config_hash, method, trial, roadmap, n_robots, rcom FROM rows "
                    "WHERE study = ? AND plan IS NOT NULL", (name,)):
                if hashes and r["config_hash"] not in hashes:
                    continue
                s = stem(dict(r))
                key = (r["config_hash"], r["method"], r["trial"])
                if seen.setdefault(s, key) != key:
                    raise JaxmrtaError(f"two kept runs of study {name!r} would both be written "
                                       f"as {s}.*.json: refusing to write either")
        if not seen:
            return []
        own = _read_manifest(folder) if os.path.isdir(folder) else {}
        if check_path is not None:
            check_path(os.path.join(folder, MANIFEST))
        for s in seen:
            for suffix in (".instance.json", ".plan.json"):
                path = os.path.join(folder, s + suffix)
                if check_path is not None:
                    check_path(path)
                if os.path.lexists(path) and (os.path.islink(path) or not os.path.isfile(path)
                                              or own.get(s + suffix) != _sha(path)):
                    raise JaxmrtaError(f"--plans {path!r} exists and is not a file 'jaxmrta "
                                       f"report --plans' wrote there (or it changed since): "
                                       "refusing to overwrite it")
        try:
            os.makedirs(folder, exist_ok=True)
        except OSError as err:
            raise JaxmrtaError(f"cannot create the --plans folder {folder!r}: {err.strerror}") from None
        written: list[str] = []
        roadmaps: dict[str, tuple] = {}
        try:
            for name, hashes in jobs:
                for row in _kept(store, name, hashes):
                    spec = row["roadmap"]
                    if spec not in roadmaps:
                        rm = parse_spec(spec)
                        roadmaps[spec] = (rm, roadmap_digest(rm))
                    rm, rm_digest = roadmaps[spec]
                    digest, plan = unpack(row["plan"])
                    if digest != rm_digest:
                        raise JaxmrtaError(f"{spec}: not the roadmap study {name!r} planned on "
                                           "(its file changed since): no files written for it")
                    instance = make_instance(rm, json.loads(row["starts"]), json.loads(row["goals"]))
                    plan["stats"] = _stats(row)
                    s = stem(row)
                    for suffix, data in ((".instance.json", instance.to_json()),
                                         (".plan.json", plan)):
                        path = os.path.join(folder, s + suffix)
                        text = json.dumps(data) + "\n"
                        with open(path, "w", encoding="utf-8") as f:
                            f.write(text)
                        own[s + suffix] = hashlib.sha256(text.encode()).hexdigest()
                        written.append(path)
        except OSError as err:
            raise JaxmrtaError(f"cannot write {err.filename!r}: {err.strerror}") from None
        finally:
            if written:
                _write_manifest(folder, own)
    return written
