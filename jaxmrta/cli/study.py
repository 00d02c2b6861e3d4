"""``jaxmrta study``, ``jaxmrta report`` and ``jaxmrta demo``: Monte-Carlo studies."""

from __future__ import annotations

import os
import signal
import sys

from ..errors import JaxmrtaError
from .common import check_writable, write_text
from .common import positive_int as _positive_int

#: The demo: Figure 6.3's study (N = 30 on the 10x10 grid, MDTA, MDTA+GM, MCTA+GM), 50 trials.
DEMO = {
    "name": "demo",
    "description": "Figure 6.3's study, shortened:",
    "figures": ["fig6_3"],
    "trials": 50,
    "seed": 0,
    "semantics": "vanish",
    "roadmaps": ["grid:10x10"],
    "robots": [30],
    "methods": ["mdta", "mdta+gm", "mcta+gm"],
}


def _add_run_options(p, default_trials: str = "the config's") -> None:
    p.add_argument("--trials", type=_positive_int, help=f"trials per group (default: {default_trials})")
    p.add_argument("--workers", type=_positive_int,
                   help="worker processes (default: the number of CPUs)")
    p.add_argument("--executor", choices=("auto", "local", "dask", "inline"), default="auto",
                   help="auto (default: inline when at most 24 runs are missing and --workers "
                        "is not given, else local), "
                        "a local process pool, a Dask cluster, or inline (this process)")
    p.add_argument("--scheduler", metavar="ADDRESS",
                   help="Dask scheduler address (default with --executor dask: a local cluster)")
    p.add_argument("--db", help="SQLite result store (default: OUT/NAME.sqlite)")
    p.add_argument("--out", help="folder for the figures and report (default: the --db's folder, "
                                 "else results/NAME, which then also holds the store)")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.add_argument("--no-figures", action="store_true", help="do not draw the figures")
    _add_figure_time(p)
    p.add_argument("--retry-errors", action="store_true",
                   help="run again the trials stored with an error")


def _add_figure_time(p) -> None:
    p.add_argument("--figure-time", choices=("solve", "solve+evaluation"), default="solve",
                   help="time panels: the solve alone (default) or with the trial's share of "
                        "the kernels' evaluation")


def register(sub) -> None:
    p = sub.add_parser("study", help="run (or resume) a Monte-Carlo study from a TOML config")
    p.add_argument("config", help="study TOML, e.g. experiments/fig6_3.toml")
    _add_run_options(p)
    p.set_defaults(func=cmd_study)

    p = sub.add_parser("report", help="markdown summary of a study database")
    p.add_argument("db", help="SQLite result store written by 'jaxmrta study'")
    p.add_argument("-o", "--output", help="markdown file (default: stdout)")
    p.add_argument("--study", help="only this study")
    p.add_argument("--csv", help="also export the rows to this CSV file")
    p.add_argument("--parquet", help="also export the rows to this Parquet file")
    p.add_argument("--figures", metavar="DIR", help="also draw the studies' figures into DIR")
    _add_figure_time(p)
    p.set_defaults(func=cmd_report)

    p = sub.add_parser("demo", help="a small study (Figure 6.3, 50 trials): table and figure")
    _add_run_options(p, default_trials="50")
    p.set_defaults(func=cmd_demo, config=None)


def _sigterm(signum, frame):
    raise KeyboardInterrupt


def run_and_show(config, args) -> int:
    from ..study import check_outputs, figures, report, run_study
    from ..study.store import Store

    if args.trials:
        config = config.with_trials(args.trials)
    if args.scheduler and args.executor != "dask":
        raise JaxmrtaError("--scheduler needs --executor dask")
    out = args.out or (os.path.dirname(os.path.abspath(args.db)) if args.db
                       else os.path.join("results", config.name))
    db = args.db or os.path.join(out, f"{config.name}.sqlite")
    check_outputs(out, db)
    previous = signal.signal(signal.SIGTERM, _sigterm)
    try:
        result = run_study(config, db, workers=args.workers, executor=args.executor,
                           scheduler=args.scheduler, progress=not args.no_progress,
                           retry_errors=args.retry_errors)
    except KeyboardInterrupt:
        print(f"jaxmrta: interrupted; finished trials are stored in {db}: run the same "
              "command to resume", file=sys.stderr)
        return 130
    finally:
        signal.signal(signal.SIGTERM, previous)
    with Store(db) as store:
        rows = store.rows(config.name, config_hashes=result.config_hashes)
    skipped = (f", {result.trials_skipped} left to another study on this store"
               if result.trials_skipped else "")
    print(f"study {config.name}: {result.trials_run} trials run, {result.trials_done_before} "
          f"already stored{skipped}, {result.errors} rows with errors, {result.elapsed:.1f} s; "
          f"store {db}")
    resampled = {k: v for k, v in result.resamples.items() if v}
    if resampled:
        print("deployments re-drawn for a connected communication graph: "
              + ", ".join(f"{k}: {v}" for k, v in resampled.items()))
    print()
    print(report.summary_table(rows))
    hist = report.histogram_table(rows)
    if hist:
        print()
        print(hist)
    os.makedirs(out, exist_ok=True)
    report_path = os.path.join(out, "report.md")
    with open(report_path, "w", encoding="utf-8") as f:
        f.write(report.report(db, config.name) + "\n")
    print()
    print(f"report: {report_path}")
    if not args.no_figures:
        try:
            paths = figures.draw_study(rows, config.to_json(), out, time=args.figure_time)
        except JaxmrtaError as err:  # no matplotlib: the study itself is done and stored
            print(f"jaxmrta: no figures: {err}", file=sys.stderr)
            paths = []
        if paths:
            print()
            print("figures: " + ", ".join(paths))
    return 0


def cmd_study(args) -> int:
    from ..study import load_config

    return run_and_show(load_config(args.config), args)


def cmd_demo(args) -> int:
    from ..study import config_from_dict

    return run_and_show(config_from_dict(DEMO, "demo"), args)


def cmd_report(args) -> int:
    if not os.path.exists(args.db):
        raise JaxmrtaError(f"no study database at {args.db!r}")
    for option, path in (("-o", args.output), ("--csv", args.csv), ("--parquet", args.parquet)):
        if path:
            check_writable(path, option)
    from ..study import figures
    from ..study.report import report
    from ..study.store import Store

    text = report(args.db, args.study)
    try:
        if args.output:
            write_text(args.output, text)
        else:
            print(text)
        with Store(args.db, readonly=True) as store:
            if args.csv:
                store.export_csv(args.csv, args.study)
            if args.parquet:
                store.export_parquet(args.parquet, args.study)
            if args.figures:
                for name, config in store.studies().items():
                    if args.study and name != args.study:
                        continue
                    rows = store.rows(name, config_hashes=config.get("config_hashes") or None)
                    figures.draw_study(rows, config, os.path.join(args.figures, name),
                                       time=args.figure_time)
    except OSError as err:
        raise JaxmrtaError(f"cannot write {err.filename!r}: {err.strerror}") from None
    return 0
