"""quartercar optimize (quartercar_scenario.optimize): the front is the non-dominated feasible designs among all
evaluated, a front design run alone gives its objectives, the files are written, and bad options are one-line errors
(its Dask workers: tests/test_batched_sweep.py, on that module's cluster)."""
import csv
import json
import os

import numpy as np
import pytest

import quartercar
from quartercar_cli.main import main
from quartercar_scenario import optimize
from quartercar_scenario.scenario import Scenario

OBJECTIVES = ["weighted_rms_body_accel_mps2", "rms_dynamic_tire_load_pct"]
TRAVEL = "max_suspension_travel_m"
SETS = {"road_class": "D"}


def search(bound: float = 0.03) -> optimize.Search:
    scenario = Scenario(profile="iso8608", controller="passive", duration=1.5, sets=SETS)
    variables = [optimize.parse_vary("suspension_stiffness=10000:40000", scenario),
                 optimize.parse_vary("suspension_damping=500:4000", scenario)]
    return optimize.Search(scenario, variables, OBJECTIVES, [optimize.parse_constraint(f"{TRAVEL}<={bound}")])


def dominates(a: np.ndarray, b: np.ndarray) -> bool:
    return bool(np.all(a <= b) and np.any(a < b))


def test_the_front_is_every_non_dominated_feasible_design_and_reruns_alone(tmp_path):
    wanted = search()
    outcome = optimize.run_search(wanted, 30, optimize.local_evaluator(wanted.scenario), seed=1, population=10)
    assert len(outcome.rows) == 30 and outcome.generations == 3
    objectives = np.array([[row[k] for k in OBJECTIVES] for row in outcome.rows])
    feasible = [i for i, row in enumerate(outcome.rows) if row[TRAVEL] <= 0.03]
    assert outcome.front and 0 < len(feasible) < 30  # the bound cuts some designs out
    assert set(outcome.front) <= set(feasible)
    for i in feasible:  # independent of pymoo: a plain pairwise check
        dominated = any(dominates(objectives[j], objectives[i]) for j in feasible)
        assert dominated == (i not in outcome.front), i
    best = outcome.rows[outcome.front[0]]
    alone = quartercar.simulate(profile="iso8608", controller="passive", duration=1.5, output=str(tmp_path / "a.mcap"),
                                set={**SETS, "suspension_stiffness": best["suspension_stiffness"],
                                     "suspension_damping": best["suspension_damping"]})
    for key in [*OBJECTIVES, TRAVEL]:
        assert alone.metrics[key] == pytest.approx(best[key], rel=1e-9)
    baseline = quartercar.simulate(profile="iso8608", controller="passive", duration=1.5, set=SETS)
    assert outcome.baseline["suspension_stiffness"] == 18000.0
    assert outcome.baseline[OBJECTIVES[0]] == pytest.approx(baseline.metrics[OBJECTIVES[0]], rel=1e-9)


def test_the_cli_writes_the_designs_the_front_and_the_plot(tmp_path, capsys):
    out = tmp_path / "opt"
    code = main(["optimize", "--profile", "iso8608", "--set", "road_class=D", "--duration", "1.5",
                 "--vary", "suspension_stiffness=10000:40000", "--vary", "suspension_damping=500:4000",
                 "--objective", OBJECTIVES[0], "--objective", OBJECTIVES[1], "--constraint", f"{TRAVEL}<=0.03",
                 "--designs", "20", "--population", "10", "--output-dir", str(out)])
    assert code == 0
    printed = capsys.readouterr().out
    assert "Pareto front:" in printed and "baseline" in printed
    with open(out / "designs.csv", encoding="utf-8") as stream:
        designs = list(csv.DictReader(stream))
    with open(out / "pareto.csv", encoding="utf-8") as stream:
        front = list(csv.DictReader(stream))
    with open(out / "pareto.json", encoding="utf-8") as stream:
        document = json.load(stream)
    assert len(designs) == 20 and {"suspension_stiffness", *OBJECTIVES, TRAVEL, "status"} <= set(designs[0])
    assert [int(row["design"]) for row in front] == [row["design"] for row in document["front"]]
    assert all(float(row[TRAVEL]) <= 0.03 for row in front)
    assert document["constraints"] == [f"{TRAVEL}<=0.03"] and document["baseline"]["design"] == "baseline"
    assert os.path.getsize(out / "pareto.png") > 10_000


@pytest.mark.parametrize("arguments,words", [
    (["--vary", "suspension_stiffness=4:1"], "--vary 'suspension_stiffness=4:1' must be NAME=LO:HI with LO < HI"),
    (["--vary", "kp=1:2"], "--vary kp: no node of this run declares it"),
    (["--vary", "suspension_stiffness=1:2", "--objective", "comfort"], "--objective comfort: not a metric"),
    (["--vary", "suspension_stiffness=1:2", "--constraint", "rms_force_n<big"], "must be METRIC<=VALUE"),
    (["--vary", "suspension_stiffness=1:2", "--set", "model=half"], "model: the offline engine runs the quarter car"),
])
def test_bad_options_are_one_line_errors(arguments, words, capsys):
    base = ["optimize", "--designs", "4", "--duration", "0.1"]
    code = main([*base, *arguments, *([] if "--objective" in arguments else ["--objective", OBJECTIVES[0]])])
    error = capsys.readouterr().err
    assert code == 2 and words in error and len(error.strip().splitlines()) == 1
