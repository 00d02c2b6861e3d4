"""Assignment objectives (jaxmrta.assign.objectives): the lexicographic bottleneck assignment
against brute force, the plans' stated makespan bound against an independent computation,
plans valid under both semantics with each objective, and bad input."""

import itertools
import json

import networkx as nx
import numpy as np
import pytest

from jaxmrta import SolverError, make_instance, solve
from jaxmrta.assign.objectives import (
    DEFAULT_SLACK,
    OBJECTIVES,
    assign,
    bottleneck,
    bottleneck_assignment,
    check_objective,
    restrict,
    threshold_matching,
)
from jaxmrta.check import check_plan
from jaxmrta.cli import main
from jaxmrta.constants import UNREACHABLE
from jaxmrta.inputs.roadmap import grid
from jaxmrta.plan import Plan


def brute(D):
    """(sum optimum, b, {slack: least sum within b + slack}) over every permutation."""
    N = len(D)
    rows = np.arange(N)
    perms = [np.array(p) for p in itertools.permutations(range(N))]
    sums = np.array([D[rows, p].sum() for p in perms])
    maxes = np.array([D[rows, p].max() if N else 0 for p in perms])
    b = int(maxes.min())
    return int(sums.min()), b, {s: int(sums[maxes <= b + s].min()) for s in (0, 1, 2, 5)}


@pytest.mark.parametrize("seed", range(40))
def test_bottleneck_assignment_matches_brute_force(seed):
    rng = np.random.default_rng(seed)
    N = int(rng.integers(1, 7))
    D = rng.integers(0, int(rng.integers(1, 30)), (N, N)).astype(np.int32)
    if seed % 4 == 0:  # unreachable entries, leaving the identity reachable
        D[rng.random((N, N)) < 0.3] = UNREACHABLE
        D[np.arange(N), np.arange(N)] = rng.integers(0, 30, N)
    total, b, within = brute(D)
    assert bottleneck(D) == b
    for slack, best in within.items():
        phi = bottleneck_assignment(D, slack)
        assert sorted(phi.tolist()) == list(range(N))
        assert D[np.arange(N), phi].max() <= b + slack
        assert D[np.arange(N), phi].sum() == best
        a = assign(D, "makespan", slack)
        assert (a.lower_bound, a.makespan_lower_bound) == (total, b)
        assert D[np.arange(N), a.phi].sum() == best
    a = assign(D)
    assert D[np.arange(N), a.phi].sum() == total == a.lower_bound
    assert a.makespan_lower_bound == b


def test_threshold_matching_exists_exactly_from_b():
    rng = np.random.default_rng(7)
    D = rng.integers(0, 50, (30, 30)).astype(np.int32)
    b = bottleneck(D)
    assert threshold_matching(D, b - 1) is None
    phi = threshold_matching(D, b)
    assert sorted(phi.tolist()) == list(range(30)) and D[np.arange(30), phi].max() <= b


def test_restrict_forbids_entries_above_the_threshold():
    D = np.array([[1, 9], [9, 1]], dtype=np.int32)  # b = 1
    assert restrict(D) is D or np.array_equal(restrict(D), D)
    R = restrict(D, "makespan")
    assert R[0, 1] == UNREACHABLE and R[0, 0] == 1
    assert restrict(D, "makespan", 8)[0, 1] == 9


def test_bad_objective_and_slack_are_refused_with_one_line():
    with pytest.raises(SolverError, match="unknown objective 'max': use one of sum, makespan"):
        check_objective("max")
    for slack in (-1, 1.5, True, "2"):
        with pytest.raises(SolverError, match="slack must be an integer >= 0"):
            check_objective("makespan", slack)
    with pytest.raises(SolverError, match="slack applies to the objective 'makespan' only"):
        check_objective("sum", 2)
    assert check_objective("makespan") == ("makespan", DEFAULT_SLACK) == ("makespan", 1)
    assert OBJECTIVES == ("sum", "makespan")


def distances(inst):
    """``D`` by networkx's breadth-first search (independent of the package's)."""
    G = nx.Graph([tuple(e) for e in inst.roadmap.edges.tolist()])
    rows = [nx.single_source_shortest_path_length(G, int(s)) for s in inst.starts]
    return np.array([[r[int(g)] for g in inst.goals] for r in rows], dtype=np.int32)


def _instance(seed, n=5, size=4):
    rng = np.random.default_rng(seed)
    R = grid(size, size)
    cells = rng.permutation(R.n_vertices)
    return make_instance(R, cells[:n], cells[n:2 * n])


METHODS = [("mdta", {}), ("mdta+gm", {}), ("mdta+gm", {"allow_wait": True}),
           ("mcta+gm", {}), ("mdta+st", {})]


@pytest.mark.parametrize("semantics", ["vanish", "stay"])
@pytest.mark.parametrize("objective", ["sum", "makespan"])
def test_plans_state_both_bounds_right_and_check_valid(semantics, objective):
    for seed in range(4):
        inst = _instance(seed)
        D = distances(inst)
        total, b, _ = brute(D)
        for method, kw in METHODS:
            if method == "mdta+st" and semantics == "vanish":
                continue
            plan = solve(inst, method, semantics=semantics, objective=objective, **kw)
            assert (plan.lower_bound, plan.makespan_lower_bound) == (total, b), method
            assert plan.to_json()["makespan_lower_bound"] == b
            assert plan.extras["makespan"] >= b
            ok, problem = check_plan(inst, plan.to_json())
            if plan.status == "ok":
                assert ok, (method, problem)
            else:
                assert "collide" in problem, (method, problem)


def test_makespan_objective_bounds_the_initial_longest_trajectory():
    for seed in range(6):
        inst = _instance(seed, n=8, size=6)
        D = distances(inst)
        _, b, within = brute(D) if len(D) <= 7 else (None, bottleneck(D), None)
        for slack in (0, 2):
            plan = solve(inst, "mdta", objective="makespan", slack=slack)
            phi = np.array(plan.assignment)
            assert D[np.arange(len(phi)), phi].max() <= b + slack
            assert max(len(p) - 1 for p in plan.paths) <= b + slack
            mcta = solve(inst, "mcta", objective="makespan", slack=slack)
            phi = np.array(mcta.assignment)
            assert D[np.arange(len(phi)), phi].max() <= b + slack
        mdta = solve(inst, "mdta")
        assert mdta.total_distance == mdta.lower_bound  # "sum" stays the Hungarian


def test_dec_methods_take_sum_and_refuse_makespan():
    inst = _instance(1)
    plan = solve(inst, "dec-mdta+gm", rcom=10.0, objective="sum")
    assert plan.makespan_lower_bound == brute(distances(inst))[1]
    with pytest.raises(SolverError, match="objective 'makespan' is not available for "
                                          "dec-mdta\\+gm: its assignment is CBAA"):
        solve(inst, "dec-mdta+gm", rcom=10.0, objective="makespan")


def test_methods_without_objective_say_so():
    inst = _instance(2, n=3, size=3)
    for method in ("brute-force", "rmcta"):
        with pytest.raises(SolverError, match=f"method '{method}' does not take option.s. "
                                              "objective"):
            solve(inst, method, objective="makespan")
    solve(inst, "brute-force", objective="sum")  # the default is accepted everywhere
    with pytest.raises(SolverError, match="unknown objective 'fast'"):
        solve(inst, "mdta", objective="fast")
    with pytest.raises(SolverError, match="does not take option.s. slack"):
        solve(inst, "dec-mdta+gm", rcom=10.0, objective="makespan", slack=1)


def test_check_catches_a_wrong_makespan_bound_and_reads_old_plans():
    inst = _instance(3)
    plan = solve(inst, "mdta+gm", semantics="stay", allow_wait=True, objective="makespan")
    data = plan.to_json()
    b = data["makespan_lower_bound"]
    assert check_plan(inst, data) == (True, "")
    for wrong, says in ((b + 1, "an assignment has every distance"),
                        (b - 1, "no assignment has every distance")):
        ok, problem = check_plan(inst, dict(data, makespan_lower_bound=wrong))
        assert not ok and says in problem
    old = {k: v for k, v in data.items() if k != "makespan_lower_bound"}
    assert Plan.from_json(old).makespan_lower_bound is None
    assert check_plan(inst, old) == (True, "")
    assert Plan.from_json(data).to_json() == data


def test_cli_objective(tmp_path, capsys):
    inst = tmp_path / "i.json"
    assert main(["instance", "--roadmap", "grid:5x5", "--robots", "6", "--seed", "1",
                 "-o", str(inst)]) == 0
    out = tmp_path / "p.json"
    assert main(["solve", str(inst), "--method", "mdta+gm", "--semantics", "stay",
                 "--allow-wait", "--objective", "makespan", "--slack", "1", "-o",
                 str(out)]) == 0
    data = json.loads(out.read_text())
    assert "makespan_lower_bound" in data
    assert main(["check", str(inst), str(out)]) == 0
    capsys.readouterr()
    assert main(["solve", str(inst), "--method", "mdta", "--objective", "fastest"]) == 2
    err = capsys.readouterr().err.strip()
    assert err.endswith("unknown objective 'fastest': use one of sum, makespan")
    assert "\n" not in err
    assert main(["solve", str(inst), "--method", "brute-force", "--objective",
                 "makespan"]) == 2
    assert "--objective is not an option of brute-force" in capsys.readouterr().err
    assert main(["solve", str(inst), "--method", "mdta", "--slack", "2"]) == 2
    assert "slack applies to the objective 'makespan' only" in capsys.readouterr().err


def test_study_configs_take_the_objective_and_keep_default_hashes(tmp_path):
    from jaxmrta.errors import ConfigError
    from jaxmrta.study.config import load_config

    base = ('name = "o"\ntrials = 1\nroadmaps = ["grid:4x4"]\nrobots = [3]\n'
            'methods = ["mdta+gm"]\n')
    paths = {}
    for tag, extra in (("plain", ""),
                       ("makespan", '[options."mdta+gm"]\nobjective = "makespan"\nslack = 1\n'),
                       ("default", '[options."mdta+gm"]\nobjective = "makespan"\n'),
                       ("slack0", '[options."mdta+gm"]\nobjective = "makespan"\nslack = 0\n'),
                       ("bad", '[options."mdta+gm"]\nobjective = "max"\n')):
        paths[tag] = tmp_path / f"{tag}.toml"
        paths[tag].write_text(base + extra)
    with pytest.raises(ConfigError, match="unknown objective 'max': use one of sum, makespan"):
        load_config(paths["bad"])
    hashes = {t: {r.config_hash for g in load_config(paths[t]).groups() for r in g.runs}
              for t in ("plain", "makespan", "default", "slack0")}
    assert hashes["plain"] != hashes["makespan"]
    # the hash names the slack the trials run with, the default's too
    assert hashes["default"] == hashes["makespan"] != hashes["slack0"]
    run = load_config(paths["default"]).groups()[0].runs[0]
    assert dict(run.options) == {"objective": "makespan", "slack": DEFAULT_SLACK}


def test_assign_is_computed_once_per_distance_table_and_objective(monkeypatch):
    """The methods of a trial share :func:`assign`'s answer: the same ``D`` (another array
    with the same entries included) and objective are computed once; another ``D`` or
    objective again; the answer's ``phi`` is the caller's own copy."""
    import jaxmrta.assign.objectives as objectives

    calls = []
    real = objectives._assign

    def counted(*args):
        calls.append(args[1:3])
        return real(*args)

    monkeypatch.setattr(objectives, "_assign", counted)
    monkeypatch.setattr(objectives, "_MEMO", {})
    D = np.random.default_rng(0).integers(1, 9, size=(7, 7)).astype(np.int32)
    first = objectives.assign(D)
    first.phi[:] = 0
    again = objectives.assign(D.copy())
    assert calls == [("sum", 1)] and again.phi.tolist() != [0] * 7
    fresh = real(D, "sum", 1, None)
    assert np.array_equal(again.phi, fresh.phi) and again[1:] == fresh[1:]
    objectives.assign(D, "makespan")
    objectives.assign(D + 1)
    assert calls == [("sum", 1), ("makespan", 1), ("sum", 1)]
    for k in range(objectives.MEMO_SIZE + 1):
        objectives.assign(D + 2 + k)
    assert len(objectives._MEMO) == objectives.MEMO_SIZE
