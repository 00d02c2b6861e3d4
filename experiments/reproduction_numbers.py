"""The numbers quoted in experiments/REPRODUCTION.md, from the Chapter 6 study stores.

    python experiments/reproduction_numbers.py [--results results]

Reads results/<study>/<study>.sqlite for the studies that exist (fig6_2, fig6_2_full, fig6_3,
fig6_3_full, fig6_4_5, fig6_6_7) and prints, per claim, the medians (solve time and solve +
evaluation time side by side, in ms), counts and shares that the document quotes.  Messages are
given as counted now (one per (sender, receiver, round) send, ``messages``) and in the older
convention that counted each part of a send (the sum of the ``messages_<kind>`` stats).
"""

from __future__ import annotations

import argparse
import collections
import json
import os
import sqlite3

import numpy as np

from jaxmrta.study.stats import quartiles


def _load(path: str) -> list[dict]:
    conn = sqlite3.connect(f"file:{path}?mode=ro", uri=True)
    conn.row_factory = sqlite3.Row
    rows = []
    for r in conn.execute("SELECT * FROM rows"):
        d = dict(r)
        d.update({f"s_{k}": v for k, v in json.loads(d.get("stats") or "{}").items()})
        rows.append(d)
    conn.close()
    return rows


def _time(r: dict) -> float:
    t = r.get("execution_time")
    return r["wall_time"] if t is None else t


def _teval(r: dict) -> float:
    return _time(r) + (r.get("evaluation_time") or 0.0)


def _parts(r: dict) -> int:
    return sum(v for k, v in r.items() if k.startswith("s_messages_") and isinstance(v, int))


_MEASURES = {"time": _time, "teval": _teval, "parts": _parts}


def _med(rows, measure) -> float:
    f = _MEASURES.get(measure, lambda r: r[measure])
    x = [f(r) for r in rows if r.get("status") != "error"]
    x = [v for v in x if v is not None]
    return float(np.median(x)) if x else float("nan")


def _q(rows, measure) -> str:
    f = _MEASURES.get(measure, lambda r: r[measure])
    q1, q2, q3 = quartiles([f(r) for r in rows if r.get("status") != "error"])
    return f"{q2:g} [{q1:g}, {q3:g}]"


def _ms(rows) -> str:
    return f"{1e3 * _med(rows, 'time'):.3g}/{1e3 * _med(rows, 'teval'):.3g}"


def _sel(rows, **kw):
    return [r for r in rows if all(r.get(k) == v for k, v in kw.items())]


def centralized(name: str, rows: list[dict]) -> None:
    print(f"\n## {name} ({len(rows)} rows); times in ms as solve/solve+evaluation")
    statuses = collections.Counter((r["method"], r["status"]) for r in rows)
    print("statuses:", dict(statuses))
    groups = sorted({(r["roadmap"], r["n_robots"]) for r in rows})
    for rm in sorted({r["roadmap"] for r in rows}):
        pairs = [r["mdta_collisions"] for r in _sel(rows, roadmap=rm, method="mdta")]
        print(f"{rm}: mean MDTA colliding pairs over all N {np.mean(pairs):.2f} ({len(pairs)} trials)")
    for rm, n in groups:
        g = _sel(rows, roadmap=rm, n_robots=n)
        mdta = _sel(g, method="mdta")
        hist = collections.Counter(r["mdta_collisions"] for r in mdta)
        col = sum(v for k, v in hist.items() if k > 0)
        mean = np.mean([r["mdta_collisions"] for r in mdta])
        mc = _sel(g, method="mcta+gm")
        init = collections.Counter(r["initial_collisions"] for r in mc)
        cf = {m: sum(bool(r["collision_free"]) for r in _sel(g, method=m)) for m in ("mdta+gm", "mcta+gm")}
        loss = {m: dict(sorted(collections.Counter(r["loss"] for r in _sel(g, method=m)).items()))
                for m in ("mdta+gm", "mcta+gm")}
        print(f"{rm} N={n}: trials {len(mdta)}, MDTA colliding {col} ({100 * col / len(mdta):.1f}%), "
              f"hist {dict(sorted(hist.items()))}, mean pairs {mean:.2f}; MCTA initial collisions "
              f"{dict(init)}; collision-free {cf}; loss {loss}")
        print(f"   time mdta {_ms(mdta)}, mdta+gm {_ms(_sel(g, method='mdta+gm'))}, mcta+gm {_ms(mc)}"
              f"; ratio mcta/mdta+gm solve {_med(mc, 'time') / _med(_sel(g, method='mdta+gm'), 'time'):.1f}x,"
              f" +eval {_med(mc, 'teval') / _med(_sel(g, method='mdta+gm'), 'teval'):.1f}x")
        print(f"   total distance median mdta {_med(mdta, 'total_distance'):g}, mdta+gm "
              f"{_med(_sel(g, method='mdta+gm'), 'total_distance'):g}, mcta+gm {_med(mc, 'total_distance'):g}"
              f"; eval share median {1e3 * _med(mdta, 'evaluation_time'):.3g} ms")
        if len(groups) == 1:
            print("   per MDTA collisions: k, trials, mdta, mdta+gm, mcta+gm (ms solve/+eval), "
                  "mdta+gm lossy, edge removals med, goal exchanges med")
            by = {r["trial"]: r["mdta_collisions"] for r in mdta}
            for k in sorted(hist):
                sub = {m: [r for r in _sel(g, method=m) if by[r["trial"]] == k]
                       for m in ("mdta", "mdta+gm", "mcta+gm")}
                lossy = sum(r["loss"] > 0 for r in sub["mdta+gm"])
                print(f"   {k}: {hist[k]}, {_ms(sub['mdta'])}, {_ms(sub['mdta+gm'])}, "
                      f"{_ms(sub['mcta+gm'])}, lossy {lossy}/{hist[k]}, er "
                      f"{_med(sub['mdta+gm'], 'edge_removals'):g}, ge {_med(sub['mdta+gm'], 'goal_exchanges'):g}")


def decentralized(name: str, rows: list[dict]) -> None:
    print(f"\n## {name} ({len(rows)} rows); times in ms as solve/solve+evaluation")
    print("statuses:", dict(collections.Counter((r["method"], r["status"]) for r in rows)))
    groups = sorted({(r["roadmap"], r["n_robots"]) for r in rows})
    for rm, n in groups:
        g = _sel(rows, roadmap=rm, n_robots=n)
        res = sum(r["resamples"] or 0 for r in _sel(g, method="mdta+gm"))
        cen = _sel(g, method="mdta+gm")
        print(f"{rm} N={n}: draws discarded {res}; centralized mdta+gm time {_ms(cen)}, total "
              f"distance {_med(cen, 'total_distance'):g}, lower bound {_med(cen, 'lower_bound'):g}")
        for rc in sorted({r["rcom"] for r in g if r["rcom"] is not None}):
            for m in ("dec-mdta+gm", "dec-mcta+gm", "dec-random+gm"):
                s = _sel(g, method=m, rcom=rc)
                if not s:
                    continue
                cf = sum(bool(r["collision_free"]) for r in s)
                print(f"   R={rc:g} {m}: time {_ms(s)}, messages {_med(s, 'messages'):g} (parts "
                      f"{_med(s, 'parts'):g}), total distance {_med(s, 'total_distance'):g}, initial "
                      f"distance {_med(s, 'initial_total_distance'):g}, initial collisions "
                      f"{_q(s, 'initial_collisions')} (initial distance "
                      f"{_q(s, 'initial_total_distance')}), edge removals {_med(s, 'edge_removals'):g}, "
                      f"goal exchanges {_med(s, 'goal_exchanges'):g}, collision-free {cf}/{len(s)}")


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--results", default="results")
    args = ap.parse_args(argv)
    for name in ("fig6_3", "fig6_3_full", "fig6_2", "fig6_2_full", "fig6_4_5", "fig6_6_7"):
        path = os.path.join(args.results, name, f"{name}.sqlite")
        if not os.path.isfile(path):
            print(f"\n## {name}: no store at {path}")
            continue
        rows = _load(path)
        (decentralized if any(r["method"].startswith("dec-") for r in rows) else centralized)(name, rows)


if __name__ == "__main__":
    main()
