"""Labelled method variants in a study config (jaxmrta.study.variants): one registered
method under several option sets, each label kept apart in the rows, the report, the
figures and the plan files."""

import glob
import json
import os

import pytest

from jaxmrta import ConfigError
from jaxmrta.cli import main
from jaxmrta.study import Store, config_from_dict, load_config, run_study, stats, variants
from jaxmrta.study.figures import _methods, label, line_colours
from jaxmrta.study.plans import MANIFEST, stem

EXPERIMENTS = os.path.join(os.path.dirname(__file__), "..", "experiments")

#: MDTA+GM with waits under both objectives, and MDTA+ST.
BOTH = dict(name="v", trials=3, seed=1, semantics="stay", roadmaps=["grid:7x7"],
            robots=[12], methods=["mdta+gm", "mdta+gm@makespan", "mdta+st"],
            options={"mdta+gm": {"allow_wait": True},
                     "mdta+gm@makespan": {"allow_wait": True, "objective": "makespan"}})

#: Columns a run's plan fixes (its timings apart).
PLAN_COLUMNS = ("status", "total_distance", "sum_of_costs", "makespan", "collisions",
                "collision_free", "loss", "lower_bound", "makespan_lower_bound", "starts",
                "goals", "edge_removals", "goal_exchanges", "initial_total_distance")


def _hashes(cfg) -> dict:
    return {(g.roadmap_spec, g.n_robots, r.method, r.rcom): r.config_hash
            for g in cfg.groups() for r in g.runs}


def test_a_label_splits_into_its_method_and_tag():
    assert variants.split("mdta+gm@makespan") == ("mdta+gm", "makespan")
    assert variants.split("mdta+gm") == ("mdta+gm", "")
    assert variants.registered("dec-mdta+gm@r8") == "dec-mdta+gm"
    assert variants.is_decentralized("dec-mdta+gm@r8") and not variants.is_decentralized("mdta@x")
    assert variants.method_label("mdta+gm@makespan") == "MDTA+GM (makespan)"
    assert variants.method_label("mdta+gm") == "MDTA+GM"


def test_variants_run_their_method_with_their_own_options():
    cfg = config_from_dict(BOTH)
    runs = {r.method: r for r in cfg.groups()[0].runs}
    assert list(runs) == ["mdta+gm", "mdta+gm@makespan", "mdta+st"]
    assert runs["mdta+gm@makespan"].base == "mdta+gm" and runs["mdta+st"].base == "mdta+st"
    assert dict(runs["mdta+gm@makespan"].options) == {"allow_wait": True, "objective": "makespan",
                                                      "slack": 1}
    assert dict(runs["mdta+gm"].options) == {"allow_wait": True}  # nothing inherited either way
    # The hash does not name the label: a variant hashes as its method with those options,
    # and listing a variant leaves the other runs' hashes as they were.
    plain = config_from_dict(dict(BOTH, methods=["mdta+gm", "mdta+st"],
                                  options={"mdta+gm": {"allow_wait": True}}))
    alone = config_from_dict(dict(BOTH, methods=["mdta+gm"],
                                  options={"mdta+gm": BOTH["options"]["mdta+gm@makespan"]}))
    h = _hashes(cfg)
    assert {k: v for k, v in h.items() if k[2] != "mdta+gm@makespan"} == _hashes(plain)
    assert h[("grid:7x7", 12, "mdta+gm@makespan", None)] == _hashes(alone)[("grid:7x7", 12,
                                                                          "mdta+gm", None)]
    # A variant needs no base method beside it; a decentralized one runs at every radius.
    dec = config_from_dict(dict(BOTH, methods=["dec-mdta+gm@wait", "mdta+gm@sum"], rcom=[3, 5],
                                options={"dec-mdta+gm@wait": {"allow_wait": True}}))
    assert [(r.method, r.rcom) for r in dec.groups()[0].runs] == [
        ("dec-mdta+gm@wait", 3.0), ("dec-mdta+gm@wait", 5.0), ("mdta+gm@sum", None)]
    assert dec.decentralized and dec.resample_rcom == 3.0


@pytest.mark.parametrize("change, message", [
    (dict(methods=["mdta+gm", "teleport@fast"]),
     "unknown method 'teleport' in variant 'teleport@fast' (known: "),
    (dict(methods=["mdta+gm", "@fast"]), "unknown method '' in variant '@fast'"),
    (dict(methods=["mdta+gm@x", "mdta+gm@x"]), "'methods' lists a method twice"),
    (dict(methods=["mdta+gm@a/b"]), "variant 'mdta+gm@a/b': the tag after '@' must be letters"),
    (dict(methods=["mdta+gm@"]), "variant 'mdta+gm@': the tag after '@'"),
    (dict(methods=["mdta+gm@a b"]), "variant 'mdta+gm@a b': the tag"),
    (dict(methods=["mdta+gm@a@b"]), "variant 'mdta+gm@a@b': the tag"),
    (dict(methods=["mdta@wait"], options={"mdta@wait": {"allow_wait": True}}),
     "[options.\"mdta@wait\"] 'allow_wait': unknown option of 'mdta' (accepted: "),
    (dict(methods=["mdta+gm@x"], options={"mdta+gm@x": {"objective": "max"}}),
     "unknown objective 'max'"),
    (dict(methods=["mdta+gm@x"], options={"mdta+gm@y": {}}),
     "options given for 'mdta+gm@y', which 'methods' does not list"),
    (dict(methods=["mdta+gm@x"], options={"mdta+gm": {"allow_wait": True}}),
     "options given for 'mdta+gm', which 'methods' does not list"),
    (dict(methods=["dec-mdta+gm@x"]), "decentralized methods need 'rcom'"),
])
def test_bad_variants_are_one_line_errors(change, message):
    with pytest.raises(ConfigError) as err:
        config_from_dict(dict(BOTH, **change))
    assert message in str(err.value) and "\n" not in str(err.value)


def test_the_study_command_refuses_a_bad_variant_before_any_work(tmp_path, capsys):
    path = tmp_path / "bad.toml"
    path.write_text('name = "bad"\ntrials = 2\nroadmaps = ["grid:5x5"]\nrobots = [4]\n'
                    'methods = ["mdta+gm", "mdta+gm@a/b"]\n')
    assert main(["study", str(path), "--out", str(tmp_path / "out"), "--no-progress"]) == 2
    err = capsys.readouterr().err.strip()
    assert "variant 'mdta+gm@a/b'" in err and "\n" not in err
    assert not (tmp_path / "out").exists()


def test_a_study_keeps_variants_apart_in_rows_report_figure_and_plan_files(tmp_path, capsys):
    db = tmp_path / "v.sqlite"
    cfg = config_from_dict(dict(BOTH, keep_plans=True))
    result = run_study(cfg, db, executor="inline", progress=False)
    assert result.errors == 0 and result.rows_written == 3 * 3
    with Store(db, readonly=True) as store:
        rows = store.rows("v")
    by = {(r["method"], r["trial"]): r for r in rows}
    assert {m for m, _ in by} == {"mdta+gm", "mdta+gm@makespan", "mdta+st"}

    # Each label's rows are those of a study of its registered method with its options alone.
    for method, opts in (("mdta+gm", BOTH["options"]["mdta+gm"]),
                         ("mdta+gm@makespan", BOTH["options"]["mdta+gm@makespan"])):
        alone = config_from_dict(dict(BOTH, name=f"alone{len(opts)}", methods=["mdta+gm"],
                                      options={"mdta+gm": opts}))
        run_study(alone, tmp_path / "alone.sqlite", executor="inline", progress=False)
        with Store(tmp_path / "alone.sqlite", readonly=True) as store:
            solo = store.rows(alone.name)
        assert len(solo) == 3
        for r in solo:
            mine = by[(method, r["trial"])]
            assert {c: mine.get(c) for c in PLAN_COLUMNS} == {c: r.get(c) for c in PLAN_COLUMNS}
            assert mine["config_hash"] == r["config_hash"]
    # The options reached the solver: the two objectives plan differently on these trials.
    assert any({c: by[("mdta+gm@makespan", t)][c] for c in PLAN_COLUMNS}
               != {c: by[("mdta+gm", t)][c] for c in PLAN_COLUMNS} for t in range(3))

    # The statistics and the report: one entry per label.
    entries = stats.summary(rows)
    assert [e["method"] for e in entries] == ["mdta+gm", "mdta+gm@makespan", "mdta+st"]
    assert all(e["trials"] == 3 for e in entries)
    out = tmp_path / "plans"
    md = tmp_path / "report.md"
    assert main(["report", str(db), "--plans", str(out), "-o", str(md),
                 "--figures", str(tmp_path / "fig")]) == 0
    capsys.readouterr()
    report = md.read_text()
    assert "| grid:7x7 | 12 | - | mdta+gm@makespan | 3 |" in report
    assert "| grid:7x7 | 12 | - | mdta+gm | 3 |" in report
    assert "mdta+gm@makespan time [ms]" in report  # the table per MDTA collision count
    assert glob.glob(str(tmp_path / "fig" / "v" / "*.png"))

    # The plan files: the label in the name, each passing check.
    names = sorted(p for p in os.listdir(out) if p != MANIFEST)
    assert len(names) == 2 * 9
    assert "v__grid-7x7__12__2__mdta+gm@makespan.plan.json" in names
    for r in rows:
        s = stem(r)
        inst, plan = out / f"{s}.instance.json", out / f"{s}.plan.json"
        assert main(["check", str(inst), str(plan)]) == 0
        data = json.loads(plan.read_text())
        assert data["method"] == variants.registered(r["method"])
        assert data["sum_of_costs"] == r["sum_of_costs"]


def test_figures_give_each_variant_its_own_legend_entry_and_colour():
    rows = [{"method": m} for m in ("mdta+st", "mdta+gm@sum", "mdta+gm@makespan", "mdta")]
    order = _methods(rows)
    assert order == ["mdta", "mdta+gm@makespan", "mdta+gm@sum", "mdta+st"]
    assert [label(m) for m in order] == ["MDTA", "MDTA+GM (makespan)", "MDTA+GM (sum)", "MDTA+ST"]
    colours = line_colours(order)
    assert len(set(colours.values())) == 4
    # The first line of a method takes the registry's colour, as the method alone would.
    assert colours["mdta+gm@makespan"] == line_colours(["mdta+gm"])["mdta+gm"]
    assert colours["mdta+st"] == line_colours(["mdta+st"])["mdta+st"]


def test_the_field_config_lists_mdta_gm_under_both_objectives_and_keeps_its_hashes():
    cfg = load_config(os.path.join(EXPERIMENTS, "field.toml"))
    runs = {r.method: r for r in cfg.groups()[0].runs}
    assert dict(runs["mdta+gm"].options)["objective"] == "makespan"
    assert dict(runs["mdta+gm@sum"].options) == {"allow_wait": True}
    # The hashes of the runs it listed before the variant (BENCHMARKS.md, "Field study").
    assert runs["mdta+gm"].config_hash == "6f212952063c77c0"
    assert runs["mdta+st"].config_hash == "4ded64be14f17feb"
