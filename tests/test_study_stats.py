"""study/stats: the Chapter 6 claims a study's rows can speak to."""

from jaxmrta.study.stats import claims


def _row(method, trial, **kw):
    return {"roadmap": "grid:10x10", "n_robots": 10, "rcom": None, "method": method, "trial": trial,
            "status": "ok", **kw}


def test_the_mcta_collision_free_claim_counts_the_exact_mcta_methods_only():
    rows = [_row("mcta", 0, collisions=0), _row("mcta", 1, collisions=2),
            _row("mcta+gm", 0, initial_collisions=0, collisions=0, loss=0,
                 collision_free=True),
            _row("mcta+gm", 1, initial_collisions=0, collisions=0, loss=0,
                 collision_free=True),
            _row("rmcta+gm", 0, initial_collisions=3, collisions=0, loss=0,
                 collision_free=True),
            _row("mdta", 0, collisions=1)]
    found = [our for claim, our in claims(rows) if claim.startswith("MCTA collision-free")]
    # one claim per exact-MCTA group (mcta, mcta+gm); relaxed MCTA and MDTA make none
    assert sorted(found) == ["1 of 2 trials (50.0%); max 2 colliding pairs",
                             "2 of 2 trials (100.0%); max 0 colliding pairs"]


def test_the_histogram_table_has_a_column_per_count_up_to_its_limit_then_percentiles():
    from jaxmrta.study.report import HISTOGRAM_COLUMNS, histogram_table

    few = [_row("mdta", t, mdta_collisions=c) for t, c in enumerate([0, 0, 1, 3])]
    head = histogram_table(few).splitlines()[0]
    assert head.endswith("| 0 | 1 | 2 | 3 |")
    many = [_row("mdta", t, mdta_collisions=c)
            for t, c in enumerate([0, 10, 20, 30, 40, HISTOGRAM_COLUMNS + 1000])]
    lines = histogram_table(many).splitlines()
    assert lines[0].endswith("| max | MDTA colliding pairs median [P10, P90] |")
    assert len(lines[2].split("|")) == len(lines[0].split("|"))
    assert lines[2].endswith(f"| {HISTOGRAM_COLUMNS + 1000} | 25 [5, 530] |")
