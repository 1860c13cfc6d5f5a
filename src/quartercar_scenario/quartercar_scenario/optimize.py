"""A multi-objective search over a scenario's settings on the batched engine (`quartercar optimize`).

Space-filling samples first (pymoo's Latin hypercube: the first generation), then NSGA-II (pymoo's ask and tell)
refines; every generation is one batch of designs, split into whole batches per worker (in this process, or as
Dask tasks on a local cluster or an existing scheduler, as sweeps are). The front is taken at the end over every
design evaluated: the feasible ones that no other feasible design dominates.
"""
from __future__ import annotations

import csv
import json
import math
import os
import re
import time
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from quartercar_scenario import scenario as scenarios
from quartercar_scenario.scenario import Scenario, ScenarioError

CONSTRAINT = re.compile(r"^\s*([A-Za-z_][A-Za-z0-9_]*)\s*(<=|>=)\s*(\S+)\s*$")
INFEASIBLE = 1e30  # a design whose objective or constraint metric is undefined (a diverged run): worse than any
FRONT_PLOT = "pareto.png"


class OptimizeError(ScenarioError):
    """A --vary, --objective or --constraint that cannot be searched; the message names it."""


@dataclass(frozen=True)
class Variable:
    name: str
    low: float
    high: float
    integer: bool = False  # an int setting (a road's seed): rounded

    def value(self, x: float):
        return int(round(x)) if self.integer else float(x)


@dataclass(frozen=True)
class Constraint:
    metric: str
    sense: str  # "<=" or ">="
    bound: float

    def violation(self, value) -> float:
        """<= 0 where the design meets it."""
        if value is None or not math.isfinite(value):
            return INFEASIBLE
        return value - self.bound if self.sense == "<=" else self.bound - value

    def __str__(self) -> str:
        return f"{self.metric}{self.sense}{self.bound:g}"


def parse_vary(text: str, scenario: Scenario) -> Variable:
    """NAME=LO:HI for a setting a node of the scenario's run declares."""
    name, sep, span = text.partition("=")
    low, colon, high = span.partition(":")
    try:
        low_value, high_value = float(low), float(high)
    except ValueError:
        low_value = high_value = math.nan
    if not (sep and colon and math.isfinite(low_value) and math.isfinite(high_value) and low_value < high_value):
        raise OptimizeError(f"--vary {text!r} must be NAME=LO:HI with LO < HI", "vary")
    spec = _spec(name.strip(), scenario)
    if spec.type not in (int, float):
        raise OptimizeError(f"--vary {name}: a {spec.type.__name__} setting cannot be varied over a range", "vary")
    for value in (low_value, high_value):
        try:
            spec.check(int(round(value)) if spec.type is int else value)
        except ValueError as error:
            raise OptimizeError(f"--vary {text}: {error}", "vary") from None
    return Variable(spec.name, low_value, high_value, spec.type is int)


def _spec(name: str, scenario: Scenario):
    specs = scenarios.node_specs()
    for node in scenario.run_nodes():
        if name in specs.get(node, {}):
            return specs[node][name]
    raise OptimizeError(f"--vary {name}: no node of this run declares it ({', '.join(scenario.run_nodes())})", "vary")


def parse_constraint(text: str) -> Constraint:
    match = CONSTRAINT.match(text)
    bound = _number(match.group(3)) if match else math.nan
    if not match or not math.isfinite(bound):
        raise OptimizeError(f"--constraint {text!r} must be METRIC<=VALUE or METRIC>=VALUE", "constraint")
    return Constraint(match.group(1), match.group(2), bound)


def _number(text: str) -> float:
    try:
        return float(text)
    except ValueError:
        return math.nan


def check_metrics(names: list[str], option: str) -> None:
    """Each name a registered metric's key (quartercar_analysis.run.metric_keys)."""
    from quartercar_analysis.run import metric_keys

    known = {k for keys in metric_keys().values() for k in keys}
    for name in names:
        if name not in known:
            raise OptimizeError(f"{option} {name}: not a metric; metrics: {', '.join(sorted(known))}", option)


@dataclass
class Search:
    """What to search: the scenario, its varied settings, the metrics to minimize, the constraints."""

    scenario: Scenario
    variables: list[Variable]
    objectives: list[str]
    constraints: list[Constraint] = field(default_factory=list)

    def __post_init__(self):
        from quartercar_scenario.engines import ENGINES, RunOptions

        ENGINES["batched"].check(self.scenario, RunOptions())  # what it cannot run, refused before any design
        if not self.variables or not self.objectives:
            raise OptimizeError("give at least one --vary and one --objective", "vary")
        check_metrics(self.objectives, "--objective")
        check_metrics([c.metric for c in self.constraints], "--constraint")

    def designs(self, x: np.ndarray) -> list[dict]:
        return [{v.name: v.value(value) for v, value in zip(self.variables, row)} for row in x]

    def scores(self, metrics: list[dict]) -> tuple[np.ndarray, np.ndarray]:
        """(objectives F, constraint violations G) per design, pymoo's convention (minimize F, G <= 0)."""
        f = np.array([[_objective(m.get(name)) for name in self.objectives] for m in metrics])
        g = np.array([[c.violation(m.get(c.metric)) for c in self.constraints] +
                      [0.0 if all(_finite(m.get(name)) for name in self.objectives) else INFEASIBLE]
                      for m in metrics])
        return f, g


def _finite(value) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value)


def _objective(value) -> float:
    return float(value) if _finite(value) else INFEASIBLE


def evaluate_batch(scenario: Scenario, designs: list[dict]) -> list[dict]:
    """A worker's task: the batch's metrics (every registered one) on the batched engine."""
    from quartercar_scenario.engines import ENGINES

    return [result.metrics for result in ENGINES["batched"].run_batch(scenario, designs)]


def local_evaluator(scenario: Scenario) -> Callable[[list[dict]], list[dict]]:
    return lambda designs: evaluate_batch(scenario, designs)


def dask_evaluator(client, scenario: Scenario, workers: int) -> Callable[[list[dict]], list[dict]]:
    """Each generation as `workers` whole batches, one Dask task each; results in the designs' order."""
    scattered = client.scatter(scenario, broadcast=True)

    def evaluate(designs: list[dict]) -> list[dict]:
        size = math.ceil(len(designs) / workers)
        futures = [client.submit(evaluate_batch, scattered, designs[i:i + size], pure=False)
                   for i in range(0, len(designs), size)]
        return [metrics for future in futures for metrics in future.result()]
    return evaluate


@dataclass
class Outcome:
    search: Search
    rows: list[dict]          # every design: index, generation, its settings, status and metrics
    front: list[int]          # the rows on the Pareto front, sorted by the first objective
    baseline: dict            # the scenario itself (no setting varied): its metrics
    wall_s: float
    generations: int

    def front_rows(self, most: int | None = None) -> list[dict]:
        """The front's rows; at most `most` of them, spread evenly along it (both ends kept)."""
        front = self.front
        if most is not None and len(front) > most:
            front = [front[i] for i in sorted(set(np.linspace(0, len(front) - 1, most).round().astype(int)))]
        return [self.rows[i] for i in front]


def run_search(search: Search, designs: int, evaluate: Callable[[list[dict]], list[dict]], seed: int = 0,
               population: int | None = None, on_batch: Callable[[int], None] = lambda _n: None) -> Outcome:
    """`designs` evaluations: a Latin hypercube of `population` designs, then NSGA-II generations of as many."""
    from pymoo.algorithms.moo.nsga2 import NSGA2
    from pymoo.core.evaluator import Evaluator
    from pymoo.core.problem import Problem
    from pymoo.core.termination import NoTermination
    from pymoo.operators.sampling.lhs import LHS
    from pymoo.problems.static import StaticProblem

    if designs < 2:
        raise OptimizeError(f"--designs must be at least 2, got {designs}", "designs")
    population = population or min(max(designs // 8, 10), designs)
    started = time.monotonic()
    low = np.array([v.low for v in search.variables])
    high = np.array([v.high for v in search.variables])
    problem = Problem(n_var=len(low), n_obj=len(search.objectives), n_ieq_constr=len(search.constraints) + 1,
                      xl=low, xu=high)
    algorithm = NSGA2(pop_size=population, sampling=LHS(), eliminate_duplicates=True)
    algorithm.setup(problem, termination=NoTermination(), seed=seed, verbose=False)
    rows: list[dict] = []
    generation = 0
    while len(rows) < designs:
        offspring = algorithm.ask()
        x = offspring.get("X")[:designs - len(rows)]
        batch = search.designs(x)
        metrics = evaluate(batch)
        for design, values in zip(batch, metrics):
            rows.append({"design": len(rows), "generation": generation, **design, **values})
        on_batch(len(batch))
        if len(x) < len(offspring):
            break
        f, g = search.scores(metrics)
        Evaluator().eval(StaticProblem(problem, F=f, G=g), offspring)
        algorithm.tell(infills=offspring)
        generation += 1
    baseline = {"design": "baseline", **{v.name: _setting(search.scenario, v.name) for v in search.variables},
                **evaluate([{}])[0]}
    return Outcome(search, rows, pareto_front(search, rows), baseline, time.monotonic() - started,
                   rows[-1]["generation"] + 1)


def _setting(scenario: Scenario, name: str):
    values = scenario.node_values()
    return values[name] if name in values else _spec(name, scenario).default


def pareto_front(search: Search, rows: list[dict]) -> list[int]:
    """The feasible rows that no other feasible row dominates (pymoo's non-dominated sorting), by the first
    objective."""
    from pymoo.util.nds.non_dominated_sorting import NonDominatedSorting

    f, g = search.scores(rows)
    feasible = np.flatnonzero(np.all(g <= 0.0, axis=1))
    if not feasible.size:
        return []
    front = feasible[NonDominatedSorting().do(f[feasible], only_non_dominated_front=True)]
    return sorted(front.tolist(), key=lambda i: tuple(f[i]))


def columns(outcome: Outcome, rows: list[dict]) -> list[str]:
    search = outcome.search
    first = ["design", "generation", *(v.name for v in search.variables), "status", *search.objectives,
             *dict.fromkeys(c.metric for c in search.constraints if c.metric not in search.objectives)]
    rest = [k for k in dict.fromkeys(k for row in rows[:1] for k in row) if k not in first
            and not isinstance(rows[0].get(k), dict)]
    return [*first, *rest]


def write_outputs(outcome: Outcome, directory: str) -> list[str]:
    """designs.csv (every design), pareto.csv and pareto.json (the front, and the baseline in the json) and
    pareto.png; returns their paths."""
    os.makedirs(directory, exist_ok=True)
    names = columns(outcome, outcome.rows)
    paths = [os.path.join(directory, name) for name in ("designs.csv", "pareto.csv", "pareto.json", FRONT_PLOT)]
    for path, rows in zip(paths, (outcome.rows, outcome.front_rows())):
        with open(path, "w", encoding="utf-8", newline="") as stream:
            writer = csv.DictWriter(stream, fieldnames=names, extrasaction="ignore")
            writer.writeheader()
            writer.writerows([{k: "" if row.get(k) is None else row.get(k) for k in names} for row in rows])
    search = outcome.search
    with open(paths[2], "w", encoding="utf-8") as stream:
        json.dump({"scenario": search.scenario.describe(),
                   "vary": [{"name": v.name, "low": v.low, "high": v.high} for v in search.variables],
                   "objectives": search.objectives, "constraints": [str(c) for c in search.constraints],
                   "designs": len(outcome.rows), "generations": outcome.generations, "wall_s": outcome.wall_s,
                   "baseline": {k: outcome.baseline.get(k) for k in names if k != "generation"},
                   "front": [{k: row.get(k) for k in names} for row in outcome.front_rows()]}, stream, indent=2)
    plot_front(outcome, paths[3])
    return paths


def plot_front(outcome: Outcome, path: str) -> None:
    """Every design, the feasible ones, the front and the baseline, on the first two objectives (one objective:
    against the first varied setting)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    search = outcome.search
    x_key = search.objectives[0] if len(search.objectives) > 1 else search.variables[0].name
    y_key = search.objectives[1] if len(search.objectives) > 1 else search.objectives[0]
    f, g = search.scores(outcome.rows)
    feasible = np.all(g <= 0.0, axis=1)

    def points(rows):
        return [r.get(x_key) for r in rows], [r.get(y_key) for r in rows]
    figure, axes = plt.subplots(figsize=(7, 5), dpi=110)
    others = [r for r, ok in zip(outcome.rows, feasible) if not ok and _finite(r.get(x_key)) and _finite(r.get(y_key))]
    axes.scatter(*points(others), s=4, color="#cccccc", label="infeasible")
    axes.scatter(*points([r for r, ok in zip(outcome.rows, feasible) if ok]), s=4, color="#9ecae1", label="feasible")
    axes.plot(*points(outcome.front_rows()), "o-", color="#d62728", markersize=4, label="Pareto front")
    if _finite(outcome.baseline.get(x_key)) and _finite(outcome.baseline.get(y_key)):
        axes.plot(*points([outcome.baseline]), "k*", markersize=14, label="baseline (default design)")
    axes.set_xlabel(x_key)
    axes.set_ylabel(y_key)
    constraints = ", ".join(map(str, search.constraints))
    axes.set_title(f"{search.scenario.profile} road, {search.scenario.controller}: {len(outcome.rows)} designs"
                   + (f", {constraints}" if constraints else ""), fontsize=9)
    axes.legend(fontsize=8)
    axes.grid(alpha=0.3)
    figure.tight_layout()
    figure.savefig(path)
    plt.close(figure)
