"""The MPC's QP on two maintained solvers, and the MPC's compute time per step (not part of `make test`).

The QPs are the ones the `mpc` controller meets: every constrained step of the constrained case (ISO 8608 class D
at 20 m/s, output_limit 2 kN, 0.2 s of preview, the nonlinear corner's stops at 50 mm and tire lift-off, offline),
recorded as it solves them. Each is solved
again, in order, by

- DAQP (dual active set), its workspace set up once and warm-started from the previous active set (what mpc.py
  does), and cold (daqp.solve, a new workspace per QP);
- OSQP (ADMM), set up once, bounds updated, warm-started from the previous solution, at its default tolerances
  and at tight ones (1e-7).

Then the controller's own compute time (the host's timing, interface.Hosted) at 1 kHz with 0.2 s of preview on the
issue's class C road at 10 m/s (10 s) and on the constrained case. The load average is printed with the figures:
other processes share the machine.

  python -m bench.mpc_qp_solvers [--osqp-path DIR]     prints one JSON object

OSQP is not a dependency: give the directory it is installed in (pip install --target DIR osqp).
"""
from __future__ import annotations

import argparse
import json
import os
import sys
import time
import types

import daqp
import numpy as np

from quartercar_analysis.offline import run_offline
from quartercar_controller import mpc
from quartercar_controller.interface import host
from quartercar_plant.model import QuarterCarParameters
from road_profile.preview import PreviewSettings
from road_profile.roads import make_road

# The plant's and the MPC's: the nonlinear corner's stops and tire lift-off (the MPC's soft limits).
CORNER = {"tire_lift_off": True, "bump_stop_clearance": 0.05, "rebound_stop_clearance": 0.05}
CONSTRAINED = {"road_class": "D", "vehicle_speed": 20.0, "output_limit": 2000.0, "preview_time": 0.2, **CORNER}
CLASS_C = {"road_class": "C", "vehicle_speed": 10.0, "preview_time": 0.2}
TARGET_P99_US = 300.0  # the controller's compute time per step at 1 kHz with 0.2 s of preview (issue 39)


class RecordingSolver:
    """daqp.Model as mpc.py uses it, keeping each QP's bounds."""

    def __init__(self):
        self.model, self.bounds, self.problem = daqp.Model(), [], None

    def setup(self, hessian, f, matrix, upper, lower):
        self.problem = (hessian, f, matrix)
        return self.model.setup(hessian, f, matrix, upper, lower)

    def update(self, bupper, blower):
        self.bounds.append((blower.copy(), bupper.copy()))
        return self.model.update(bupper=bupper, blower=blower)

    def solve(self):
        return self.model.solve()


def percentiles_us(seconds) -> dict:
    values = np.asarray(seconds, dtype=float) * 1e6
    return {"p50_us": round(float(np.percentile(values, 50)), 1), "p99_us": round(float(np.percentile(values, 99)), 1),
            "max_us": round(float(values.max()), 1)}


def run(sets: dict, duration: float, solver_class=None):
    """(the hosted controller, its run) offline, with the road's preview of the same length."""
    if solver_class is not None:
        mpc.daqp = types.SimpleNamespace(Model=solver_class)  # the controller's solver, this module's daqp kept
    try:
        road = make_road("iso8608", road_class=sets["road_class"], vehicle_speed=sets["vehicle_speed"])
        controller = host("mpc", {k: v for k, v in sets.items() if k not in ("road_class", "vehicle_speed")}, 1e-3)
        controller.compute_times_s = []
        trajectory = run_offline(QuarterCarParameters.pick(sets), road, controller, duration,
                                 preview=PreviewSettings(preview_time=sets["preview_time"]))
        return controller, trajectory
    finally:
        mpc.daqp = daqp


def daqp_times(problem, bounds, warm: bool) -> tuple[list[float], np.ndarray]:
    hessian, f, matrix = problem
    times, answers = [], []
    model = daqp.Model()
    model.setup(hessian, f, matrix, bounds[0][1], bounds[0][0])
    for lower, upper in bounds:
        started = time.perf_counter()
        if warm:
            model.update(bupper=upper, blower=lower)
            x, _, flag, _ = model.solve()
        else:
            x, _, flag, _ = daqp.solve(hessian, f, matrix, upper, lower)
        times.append(time.perf_counter() - started)
        answers.append(x[0] if flag >= 1 else np.nan)
    return times, np.array(answers)


def osqp_times(osqp, problem, bounds, tolerance: float | None) -> tuple[list[float], np.ndarray]:
    import scipy.sparse  # noqa: PLC0415

    hessian, f, matrix = problem
    n = hessian.shape[0]
    full = scipy.sparse.csc_matrix(np.vstack([np.eye(n), matrix]))  # OSQP has no simple bounds: rows too
    solver = osqp.OSQP()
    options = {"verbose": False, "warm_starting": True, "polishing": False}
    if tolerance is not None:
        options.update(eps_abs=tolerance, eps_rel=tolerance, max_iter=100000)
    lower, upper = bounds[0]
    solver.setup(scipy.sparse.csc_matrix(hessian), f, full, np.maximum(lower, -np.inf), upper, **options)
    times, answers = [], []
    for lower, upper in bounds:
        started = time.perf_counter()
        solver.update(l=np.where(lower <= -mpc.INFINITE, -np.inf, lower), u=np.where(upper >= mpc.INFINITE, np.inf,
                                                                                      upper))
        result = solver.solve()
        times.append(time.perf_counter() - started)
        answers.append(result.x[0] if result.info.status_val in (1, 2) else np.nan)
    return times, np.array(answers)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--osqp-path", default="", help="a directory osqp is installed in (pip install --target)")
    args = parser.parse_args(argv)
    out = {"load_average_before": os.getloadavg()}
    controller, _ = run(CONSTRAINED, 4.0, RecordingSolver)
    recorder = controller.controller.core.solver
    problem, bounds = recorder.problem, recorder.bounds
    out["qp"] = {"variables": problem[0].shape[0], "rows": problem[2].shape[0], "constrained_steps": len(bounds)}
    times, reference = daqp_times(problem, bounds, warm=True)
    out["daqp_warm"] = percentiles_us(times)
    times, cold = daqp_times(problem, bounds, warm=False)
    out["daqp_cold"] = {**percentiles_us(times), "max_diff_n": float(np.nanmax(np.abs(cold - reference)) * mpc.KILO)}
    if args.osqp_path:
        sys.path.append(args.osqp_path)  # after the venv's own numpy and scipy
        import osqp  # noqa: PLC0415

        for name, tolerance in (("osqp_default", None), ("osqp_tight", 1e-7)):
            times, answers = osqp_times(osqp, problem, bounds, tolerance)
            out[name] = {**percentiles_us(times), "failed": int(np.isnan(answers).sum()),
                         "max_diff_n": float(np.nanmax(np.abs(answers - reference)) * mpc.KILO),
                         "version": osqp.__version__}
    for name, sets, duration in (("controller_class_c_preview_0.2", CLASS_C, 10.0),
                                 ("controller_constrained_preview_0.2", CONSTRAINED, 4.0)):
        controller, _ = run(sets, duration)
        figures = percentiles_us(controller.compute_times_s)
        out[name] = {**figures, "qp_solves": controller.controller.core.solves,
                     "target_p99_us": TARGET_P99_US, "meets_target": figures["p99_us"] <= TARGET_P99_US}
    out["load_average_after"] = os.getloadavg()
    print(json.dumps(out))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
