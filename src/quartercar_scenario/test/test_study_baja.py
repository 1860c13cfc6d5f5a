"""The study's Baja section: every controller over the step and a Baja course's roads with the nonlinear corner on,
on the offline loop in the study's process; its rows are the recorded offline engine's, its shaded spans the
airborne time, its sentences read off the rows, and no other table of the study gains a row."""
from types import SimpleNamespace

import pytest

import quartercar
from quartercar_analysis.report import airborne_spans
from quartercar_analysis.run import metric_keys
from quartercar_scenario import study, study_baja

# What the run itself gives (the loop's health needs a recording's events: the section's runs have none).
MOTION = (*metric_keys()["motion"], "steps", "sim_time_s")


def baja_run(road: str, controller: str):
    return next(r for r in study.study_runs(10.0)
                if r.group == study_baja.GROUP and (r.road, r.controller) == (road, controller))


def test_every_controller_meets_the_step_and_every_baja_road_with_the_corner_on():
    runs = [r for r in study.study_runs(10.0) if r.group == study_baja.GROUP]
    assert [(r.road, r.controller) for r in runs] == [(road, c) for road in study_baja.ROADS
                                                      for c in study.CONTROLLERS]
    assert set(study_baja.ROADS) == {"step", "jump", "log", "whoops", "pothole", "drop"}
    assert all(r.offline and r.scenario.sets == study_baja.SETS and r.scenario.duration == study_baja.DURATION
               for r in runs)
    assert study_baja.CORNER["tire_lift_off"] is True
    assert not any(r.offline for r in study.study_runs(10.0) if r.group != study_baja.GROUP)


@pytest.mark.parametrize("road,controller", [("jump", "passive"), ("step", "lqr")])
def test_a_sections_row_is_the_recorded_offline_engines_run(road, controller, tmp_path):
    item = baja_run(road, controller)
    [(_, result, data)] = study.execute(None, [item], str(tmp_path))
    row = study.run_row(item, result, data)
    engine = quartercar.simulate(profile=road, controller=controller, duration=study_baja.DURATION,
                                 engine="offline", set=study_baja.SETS).metrics
    for key in MOTION:
        if isinstance(row[key], float):
            assert row[key] == pytest.approx(engine[key], rel=1e-9, abs=1e-12), key
        else:
            assert row[key] == engine[key], key
    assert row["airborne_time_s"] > 0.0    # the corner is on: the tire leaves the road there


def test_the_shaded_spans_are_the_airborne_time(tmp_path):
    [(_, _, data)] = study.execute(None, [baja_run("jump", "passive")], str(tmp_path))
    spans = airborne_spans(data)
    metrics = study.run_row(baja_run("jump", "passive"), SimpleNamespace(status="finished", message="", output=""),
                            data)
    shaded = sum(end - start for start, end in spans)
    assert spans and shaded > 0.05
    # Sampled at 1 ms, each span's ends are within a step of the located lift-off and landing.
    assert abs(shaded - metrics["airborne_time_s"]) <= 2e-3 * len(spans)
    assert all(start >= 0.5 for start, _ in spans)   # not before the car reaches the ramp


def test_the_sentences_say_who_keeps_the_tire_on_the_road():
    rows = [{"road": "step", "controller": c, "airborne_time_s": t} for c, t in (("passive", 0.0), ("lqr", 0.012))]
    rows += [{"road": "jump", "controller": c, "airborne_time_s": t} for c, t in (("passive", 0.21), ("lqr", 0.3))]
    rows += [{"road": "log", "controller": c, "airborne_time_s": 0.0} for c in ("passive", "lqr")]
    assert study_baja.sentences(rows) == [
        "step: the tire stays on the road under passive; longest: lqr, 12 ms.",
        "jump: no controller keeps the tire on the road; shortest in the air: passive, 210 ms; longest: lqr, 300 ms.",
        "log: every controller keeps the tire on the road."]
