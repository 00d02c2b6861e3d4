"""``jaxmrta study``, ``jaxmrta report`` and ``jaxmrta demo``: Monte-Carlo studies."""

from __future__ import annotations

import os
import sys

from ..errors import JaxmrtaError
from ..limits import MAX_WORKERS_PER_CPU
from .common import add_force, check_not_input, check_writable, store_files, write_text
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
    """The options of ``study`` and ``demo``: ``--trials`` (default ``default_trials``),
    ``--workers``, ``--executor``, ``--scheduler``, ``--db``, ``--out``, ``--no-progress``,
    ``--no-figures``, ``--figure-time``, ``--retry-errors`` and ``--force``."""
    p.add_argument("--trials", type=_positive_int, help=f"trials per group (default: {default_trials})")
    p.add_argument("--workers", type=_positive_int,
                   help=f"worker processes (default: the number of CPUs; at most {MAX_WORKERS_PER_CPU} per CPU, "
                        "and no more than the runs missing)")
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
    add_force(p, "the report and figures beside the store")


def _add_figure_time(p) -> None:
    p.add_argument("--figure-time", choices=("solve", "solve+evaluation"), default="solve",
                   help="time panels: the solve alone (default) or with the trial's share of "
                        "the kernels' evaluation")


def register(sub) -> None:
    """Add the ``study``, ``report`` and ``demo`` commands to the subparsers ``sub``."""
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
    p.add_argument("--plans", metavar="DIR",
                   help="also write every kept run's instance and plan JSON into DIR, as "
                        "STUDY__ROADMAP__N__TRIAL__METHOD.instance.json and .plan.json "
                        "(studies run with keep_plans = true)")
    _add_figure_time(p)
    add_force(p, "the figures in --figures DIR")
    p.set_defaults(func=cmd_report)

    p = sub.add_parser("demo", help="a small study (Figure 6.3, 50 trials): table and figure")
    _add_run_options(p, default_trials="50")
    p.set_defaults(func=cmd_demo, config=None)


def _check_outputs_apart(config, args, out: str, db: str) -> None:
    """Refuse a store that is the config file, the report or one of the figures, before
    anything is written: the report and figures must never be written over the store."""
    from ..study.figures import figure_paths

    if os.path.isdir(db):
        raise JaxmrtaError(f"--db {db!r} is a directory, not a study database file")
    db_abs = os.path.realpath(db)
    if os.path.commonpath([os.path.realpath(out), db_abs]) == db_abs:
        raise JaxmrtaError(f"--out {out!r} is the --db {db!r} or inside it: the report and "
                           "figures go into a folder, the store is a file")
    store = store_files(db)
    config_file = {"study config": getattr(args, "config", None) or ()}
    check_not_input(db, "--db", config_file)
    outputs = [("the report", os.path.join(out, "report.md"))]
    if not args.no_figures:
        outputs += [("a figure", p) for p in figure_paths(config.to_json(), out)]
    from ..outputs import claim

    for what, path in outputs:
        check_not_input(path, what, {"study database (--db)": store, **config_file})
        claim(path, f"{what} beside the store", force=args.force)


def _remove_unused(created: list[str], db: str) -> None:
    """Remove what this run created (``created``: the store, the output folder) when the
    study failed before storing a row: the store without rows and the files SQLite keeps
    beside it, then the folder if it is empty."""
    from ..study.store import Store

    if db in created:
        try:
            with Store(db, readonly=True) as store:
                empty = store.count() == 0
        except JaxmrtaError:
            empty = True  # not even the tables
        for path in store_files(db) if empty else ():
            try:
                os.remove(path)
            except OSError:
                pass
    for folder in created:
        if folder != db and os.path.isdir(folder) and not os.listdir(folder):
            os.rmdir(folder)


def run_and_show(config, args) -> int:
    """Run the study, then print its table and write the report and figures; a SIGTERM or
    SIGINT at any moment of it ends with the one "interrupted" line
    (:class:`jaxmrta.study.interrupts.Guard`)."""
    from ..study.interrupts import Guard  # JAX-free, as is the package's __init__

    db = args.db or os.path.join(args.out or os.path.join("results", config.name),
                                 f"{config.name}.sqlite")
    with Guard() as interrupt:
        try:
            code = _run_and_show(config, args)
        except BaseException:
            if not interrupt.caught:
                raise
        else:
            if not interrupt.caught:
                return code
    print(f"jaxmrta: interrupted; finished trials are stored in {db}: run the same "
          "command to resume", file=sys.stderr)
    return 130


def _run_and_show(config, args) -> int:
    """:func:`run_and_show` inside its guard: check the options and every output against the
    store, run the study (:func:`jaxmrta.study.run_study`), print its summary, scaling and
    histogram tables, write ``report.md`` and the figures into ``--out``; returns 0.  Bad input
    found only once the study runs removes what this run created (:func:`_remove_unused`)."""
    from ..limits import check_workers

    if args.workers is not None:
        check_workers(args.workers)
    if args.trials:
        config = config.with_trials(args.trials, "--trials")
    if args.scheduler and args.executor != "dask":
        raise JaxmrtaError("--scheduler needs --executor dask")
    out = args.out or (os.path.dirname(os.path.abspath(args.db)) if args.db
                       else os.path.join("results", config.name))
    db = args.db or os.path.join(out, f"{config.name}.sqlite")
    _check_outputs_apart(config, args, out, db)
    from ..study import check_outputs, figures, report, run_study
    from ..study.store import Store

    created = [p for p in (out, db) if not os.path.lexists(p)]
    check_outputs(out, db)
    try:
        result = run_study(config, db, workers=args.workers, executor=args.executor,
                           scheduler=args.scheduler, progress=not args.no_progress,
                           retry_errors=args.retry_errors)
    except JaxmrtaError:  # bad input found late (80 robots on 100 vertices): leave nothing
        _remove_unused(created, db)
        raise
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
    if report.shows_scaling(rows, config.to_json()):
        print()
        print(report.scaling_table(rows))
    hist = report.histogram_table(rows)
    if hist:
        print()
        print(hist)
    os.makedirs(out, exist_ok=True)
    report_path = os.path.join(out, "report.md")
    from ..outputs import REPORT_MARKER

    write_text(report_path, report.report(db, config.name) + "\n\n" + REPORT_MARKER, "report")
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
    """``jaxmrta study``: load a study config and run (or resume) it, then show its table, report
    and figures (:func:`run_and_show`), under an interrupt guard from the first moment; returns
    the exit code (130 when interrupted)."""
    from ..study.interrupts import Guard

    with Guard() as interrupt:  # from the first moment: loading the config included
        from ..study.config import load_config

        config = load_config(args.config)
        if interrupt.caught:
            print("jaxmrta: interrupted", file=sys.stderr)
            return 130
        return run_and_show(config, args)  # its own guard, inside this one: no gap


def cmd_demo(args) -> int:
    """``jaxmrta demo``: run the small built-in study :data:`DEMO` (Figure 6.3's, shortened) and
    show it like ``study``; returns the exit code."""
    from ..study.config import config_from_dict

    return run_and_show(config_from_dict(DEMO, "demo"), args)


def _report_outputs(args) -> dict:
    """``{what: path}`` of the files ``report`` writes besides the figures (checked and
    refused, before anything is written, when one is the store, a file SQLite keeps beside
    it, or another of them), and the store's files under ``"study database"``."""
    protected: dict = {"study database": store_files(args.db)}
    for option, path in (("-o", args.output), ("--csv", args.csv), ("--parquet", args.parquet)):
        if path:
            check_writable(path, option, inputs=protected)
            protected[f"{option} output"] = path
    return protected


def cmd_report(args) -> int:
    """``jaxmrta report``: the markdown summary of a study store (to ``-o`` or standard output),
    and on request its rows as CSV or Parquet, its figures (``--figures``) and its kept plans
    (``--plans``), every output checked against the store before anything is written; returns
    the exit code."""
    protected = _report_outputs(args)
    if args.figures and os.path.lexists(args.figures) and not os.path.isdir(args.figures):
        raise JaxmrtaError(f"--figures {args.figures!r} is a file: it names the folder the "
                           "figures go into")
    from ..study.figures import figure_paths
    from ..study.report import report
    from ..study.store import Store

    text = report(args.db, args.study)  # a file that is no study store, an unknown study fail
    with Store(args.db, readonly=True) as store:
        studies = {k: v for k, v in store.studies().items() if args.study in (None, k)}
    from ..outputs import claim

    for name, config in studies.items() if args.figures else ():
        for path in figure_paths(config, os.path.join(args.figures, name)):
            check_not_input(path, "--figures", protected)
            claim(path, "a figure in --figures", force=args.force)
    from ..study import figures
    if args.plans:
        from ..study.plans import write_plans

        plans = write_plans(args.db, args.plans, args.study,
                            lambda path: check_not_input(path, "--plans", protected))
        print(f"plans: {len(plans) // 2} kept runs written to {args.plans} as instance and "
              "plan JSON" if plans else "plans: no kept plans (a study keeps them with "
              "keep_plans = true)", file=sys.stderr)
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
                for name, config in studies.items():
                    rows = store.rows(name, config_hashes=config.get("config_hashes") or None)
                    figures.draw_study(rows, config, os.path.join(args.figures, name),
                                       time=args.figure_time)
    except BrokenPipeError:
        raise
    except OSError as err:
        if err.filename is None:
            raise  # standard output: the command line's own message
        raise JaxmrtaError(f"cannot write {err.filename!r}: {err.strerror}") from None
    return 0
