"""Parameter studies in parallel: a study file's runs as Dask tasks, then the results table and plots.

The runs the batched engine can take (quarter car, lockstep, a generated road, one controller) go to it in whole
batches, one Dask task per worker (batched.run_sweep_batch), with the same metrics and no recording. Any other run
is one task (sweep_task.run_task: composed in the worker, each worker on a ROS domain of its own, or with
--processes a simulate child with its own process group and domain), recorded; so is every run with --record. Locally a
LocalCluster of worker processes runs them; `scheduler` joins an existing Dask cluster instead, whose
workers need the same sourced workspace. Dask only places and tracks the tasks: nothing here schedules.
"""
from __future__ import annotations

import contextlib
import logging
import math
import os
import signal
import time
from dataclasses import dataclass

from quartercar_analysis.report import write_tables
from quartercar_analysis.run import added_metric_keys
from quartercar_analysis.sweep_plot import plot_sweep
from quartercar_common import contract
from quartercar_scenario.study_file import PROFILE_AXIS, Study, StudyRun
from quartercar_scenario.sweep_task import run_budget_s, run_task, simulate_arguments
from quartercar_scenario.tables import markdown_table, text_table

STUDIES_SHARE = "studies"  # share/quartercar_scenario/studies/*.yaml: the shipped examples
# Besides the study's own metrics, the table always has these, and the keys of every other registered metric
# (quartercar_analysis.run.added_metric_keys; the json has every metric).
# A diverged run is a result (an unstable loop, §4.5); a lost road, a timeout or an error is not.
RESULT_STATUSES = (contract.FINISHED, contract.DIVERGED)
TABLE_METRICS = ("rise_time_s", "settling_time_s", "overshoot_pct", "peak_body_displacement_m",
                 "rms_body_accel_mps2", "max_suspension_travel_m", "max_dynamic_tire_force_n", "rms_force_n")


def shipped_studies() -> dict[str, str]:
    from ament_index_python.packages import get_package_share_directory

    directory = os.path.join(get_package_share_directory("quartercar_scenario"), STUDIES_SHARE)
    if not os.path.isdir(directory):
        return {}
    return {os.path.splitext(f)[0]: os.path.join(directory, f) for f in sorted(os.listdir(directory))
            if f.endswith(".yaml")}


def find_study(name_or_path: str) -> str:
    """A study file's path: the path itself if it exists, else a shipped study by name."""
    if os.path.exists(name_or_path):
        return name_or_path
    shipped = shipped_studies()
    if name_or_path in shipped:
        return shipped[name_or_path]
    raise FileNotFoundError(f"no study file {name_or_path!r}; shipped studies: {', '.join(shipped) or 'none'}")


def run_tasks(study: Study, runs_dir: str, engine: str = "inprocess", verbose: bool = False
              ) -> list[tuple[StudyRun, dict]]:
    """One task per run: composed in the Dask worker itself ("inprocess"), or ("processes") a simulate child per run.
    verbose: a composed run's node info lines on the worker's stderr too (else its warnings and errors only)."""
    out = []
    for run in study.runs():
        output = os.path.abspath(os.path.join(runs_dir, f"{run.label}.mcap"))
        out.append((run, {"label": run.label, "scenario": run.scenario, "output": output, "engine": engine,
                          "arguments": simulate_arguments(run.scenario, output),
                          "timeout_s": run_budget_s(run.scenario), "node_log_level": "info" if verbose else "warn"}))
    return out


@contextlib.contextmanager
def dask_client(workers: int = 1, scheduler: str | None = None, tls: dict | None = None,
                dashboard: str | None = None):
    """A Client of an existing scheduler, or of a local cluster of `workers` single-threaded worker processes.

    The local cluster listens on loopback with temporary TLS credentials (mutual: only this process holds the
    client's key), so no other local user can submit tasks to it, and serves no HTTP at all unless `dashboard`
    (an address such as 127.0.0.1:8787) asks for the scheduler's dashboard, which has no authentication.
    `tls` (ca_file, cert, key: paths) are the credentials for an existing tls:// scheduler."""
    from distributed import Client
    from distributed.security import Security

    if scheduler:
        security = None if not tls else Security(tls_ca_file=tls["ca_file"], tls_client_cert=tls["cert"],
                                                 tls_client_key=tls["key"], require_encryption=True)
        with Client(scheduler, timeout="15s", security=security) as client:
            yield client
        return
    security = Security.temporary()
    # The workers inherit SIGINT ignored: a terminal's Ctrl-C reaches the whole process group, and the
    # sweep stops them through this process instead of every worker printing a KeyboardInterrupt.
    # (Each run's simulate gets SIGINT back by default: sweep_task's preexec.)
    previous = signal.signal(signal.SIGINT, signal.SIG_IGN)
    try:
        cluster = local_cluster(workers, security, dashboard)
    finally:
        signal.signal(signal.SIGINT, previous)
    with cluster, Client(cluster, security=security) as client:
        yield client


def local_cluster(workers: int, security, dashboard: str | None = None):
    """LocalCluster's processes (a scheduler here, a nanny and a worker process per worker) as a SpecCluster, for
    its servers' classes: distributed starts an HTTP server on the dashboard port whatever dashboard_address says
    (None turns off only the Bokeh pages; prometheus, /json and /info stay, dask/distributed#7207), so without
    `dashboard` the scheduler and the workers are dask_servers', which never start one."""
    from distributed import Nanny, Scheduler, SpecCluster
    from distributed.worker_memory import parse_memory_limit

    from quartercar_scenario.dask_servers import HttpFreeScheduler, HttpFreeWorker

    common = {"host": "127.0.0.1", "protocol": "tls://", "security": security}
    scheduler = {"cls": HttpFreeScheduler if dashboard is None else Scheduler,
                 "options": {**common, "dashboard": dashboard is not None, "dashboard_address": dashboard}}
    # One thread per worker: a worker then holds one run at a time, so --workers is the parallelism; each its share
    # of the memory, as LocalCluster gives it.
    memory = parse_memory_limit("auto", 1, workers, logger=logging.getLogger(__name__))
    worker = {"cls": Nanny, "options": {**common, "nthreads": 1, "worker_class": HttpFreeWorker, "dashboard": False,
                                        "silence_logs": logging.ERROR, "memory_limit": memory}}
    return SpecCluster(scheduler=scheduler, workers={i: worker for i in range(workers)}, worker=worker,
                       security=security, silence_logs=logging.ERROR)


def result_row(run: StudyRun, outcome: dict) -> dict:
    metrics = dict(outcome.get("metrics", {}))
    start, end = outcome.get("start_time"), outcome.get("end_time")
    return {"run": run.label, "case": run.case, "profile": run.profile, "controller": run.controller,
            **run.values, "status": outcome["status"], "message": outcome.get("message", ""), **metrics,
            "run_wall_s": None if start is None or end is None else end - start,
            "domain_id": outcome.get("domain_id"), "host": outcome.get("host"), "worker_pid": outcome.get("worker_pid"),
            "start_time": start, "end_time": end, "recording": metrics.get("recording")}


@dataclass
class SweepOutcome:
    rows: list[dict]
    batch_wall_s: float     # first submission to last result
    workers: int

    @property
    def runs_per_minute(self) -> float:
        return 60.0 * len(self.rows) / self.batch_wall_s if self.batch_wall_s > 0 else float("nan")

    @property
    def failed(self) -> list[dict]:
        return [r for r in self.rows if r["status"] not in RESULT_STATUSES]


def execute(study: Study, client, runs_dir: str, on_result=lambda row: None, retries: int = 0,
            engine: str = "inprocess", verbose: bool = False, batched: bool = True) -> SweepOutcome:
    """Every run of the study as one task; rows in the study's order, whatever order they finish in. With
    `batched`, the runs the batched engine can take go to it instead, in whole batches, unrecorded (batched_runs).

    retries: how often a run that gave no result (lost road, timeout, error: a starved machine's
    failures, not the physics') is submitted again; 0 keeps the first outcome."""
    from distributed import as_completed

    workers = len(client.scheduler_info().get("workers", {}))
    start = time.monotonic()
    rows = batched_runs(study, client, workers, on_result) if batched else []
    done = {row["run"] for row in rows}

    def submit(run, task, attempt):
        key = f"quartercar-{study.name}-{run.label}-{os.getpid()}-{attempt}"
        future = client.submit(run_task, task, key=key, pure=False)
        futures[future] = (run, task, attempt)
        return future

    futures: dict = {}
    pending = as_completed([submit(run, task, 0) for run, task in run_tasks(study, runs_dir, engine, verbose)
                            if run.label not in done])
    for future in pending:
        run, task, attempt = futures.pop(future)
        try:
            outcome = future.result()
        except Exception as error:
            outcome = {"status": "error", "message": f"task failed: {type(error).__name__}: {error}"}
        if outcome["status"] not in RESULT_STATUSES and attempt < retries:
            pending.add(submit(run, task, attempt + 1))
            continue
        row = {**result_row(run, outcome), "attempts": attempt + 1}
        rows.append(row)
        on_result(row)
    rows.sort(key=lambda r: r["run"])
    return SweepOutcome(rows, time.monotonic() - start, workers)


def batched_runs(study: Study, client, workers: int, on_result=lambda row: None) -> list[dict]:
    """The rows of the study's runs that the batched engine can take (engines.BatchedEngine.check), each group of
    runs that differ only in their --set values as one batch split into a whole batch per worker."""
    from quartercar_scenario.batched import run_sweep_batch, sweep_groups

    futures = []
    for scenario, runs in sweep_groups(study.runs()):
        size = math.ceil(len(runs) / max(workers, 1))
        for part in (runs[i:i + size] for i in range(0, len(runs), size)):
            future = client.submit(run_sweep_batch, scenario, [(r.label, dict(r.scenario.sets)) for r in part],
                                   pure=False)
            futures.append((future, part))
    rows = []
    for future, part in futures:
        try:
            outcomes = future.result()
        except Exception as error:  # the batch gave nothing: each of its runs is a row saying why
            failed = {"status": "error", "message": f"batch task failed: {type(error).__name__}: {error}"}
            outcomes = [failed] * len(part)
        for run, outcome in zip(part, outcomes):
            row = {**result_row(run, outcome), "attempts": 1}
            rows.append(row)
            on_result(row)
    return rows


def table_columns(study: Study) -> list[str]:
    keys = ["run", *(["case"] if study.cases else []), "profile", "controller", *study.grid]
    metrics = list(dict.fromkeys([*study.metrics, *TABLE_METRICS, *added_metric_keys()]))
    return [*keys, "status", *metrics, "run_wall_s", "attempts", "domain_id", "host", "recording"]


def _readable(rows: list[dict], keys) -> list[dict]:
    """Parameter values as written (27000, not the tables' 4-digit 2.7e+04)."""
    return [{**row, **{k: f"{row[k]:g}" for k in keys if isinstance(row.get(k), float)}} for row in rows]


def write_report(study: Study, outcome: SweepOutcome, report_dir: str) -> dict:
    """sweep.csv/json/md and one PNG per metric; returns {"tables": [...], "plots": [...], "text": table}."""
    columns = table_columns(study)
    write_tables(outcome.rows, columns, report_dir, "sweep")
    spread = [axis for axis in study.varying if axis != study.plot_x]
    results = [r for r in outcome.rows if r["status"] in RESULT_STATUSES]  # a cut-short run's figures mislead
    plots = [plot_sweep(results, study.plot_x, metric, os.path.join(report_dir, f"{metric}.png"),
                        title=f"{study.name}: {metric}", spread_over=spread) for metric in study.metrics]
    shown = [c for c in columns if c not in ("domain_id", "host", "recording", "run_wall_s", "attempts")]
    lines = [f"# Sweep: {study.name}", "", *([study.description, ""] if study.description else []),
             f"Study file: `{study.path}`. {len(outcome.rows)} runs of {study.duration:g} s ({study.mode}), "
             f"{outcome.workers} worker(s), {outcome.batch_wall_s:.0f} s wall "
             f"({outcome.runs_per_minute:.1f} runs/min). Every metric of every run: sweep.json; "
             "recordings: the `recording` column of sweep.csv.", "",
             markdown_table(_readable(outcome.rows, study.grid), shown), ""]
    for row in outcome.rows:
        if row["message"]:
            lines.append(f"- {row['run']} ({row['status']}): {row['message']}")
    lines += ["", "## Plots", "", *(f"![{os.path.basename(p)}]({os.path.basename(p)})" for p in plots)]
    with open(os.path.join(report_dir, "sweep.md"), "w", encoding="utf-8") as stream:
        stream.write("\n".join(lines) + "\n")
    text_columns = [*columns[:columns.index("status") + 1], *study.metrics]
    return {"tables": [os.path.join(report_dir, f"sweep.{e}") for e in ("csv", "json", "md")], "plots": plots,
            "text": text_table(_readable(outcome.rows, study.grid), text_columns)}


def describe_runs(study: Study) -> str:
    """The run list without running it (`--dry-run`)."""
    rows = [{"run": r.label, "case": r.case, "profile": r.profile, "controller": r.controller, **r.values,
             "sets": " ".join(f"{k}={v}" for k, v in r.scenario.sets.items())} for r in study.runs()]
    keys = ["run", *(["case"] if study.cases else []), *([PROFILE_AXIS] if len(study.profiles) > 1 else []),
            "controller", *study.grid, "sets"]
    return text_table(_readable(rows, study.grid), keys)
