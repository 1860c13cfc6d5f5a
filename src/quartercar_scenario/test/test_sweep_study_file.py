"""Study files for `quartercar sweep`: expansion into runs, the shipped examples, one-line errors with the
line, the domain lease and the sweep plot's aggregation. No node processes."""
import os
import socket
import subprocess

import pytest

from quartercar_analysis.sweep_plot import aggregate, plot_sweep
from quartercar_scenario.domain_lease import DomainLease
from quartercar_scenario.study import SECTION_45
from quartercar_scenario.study_file import StudyError, load_study

STUDIES = os.path.join(os.path.dirname(__file__), "..", "studies")


def study_from(tmp_path, text, name="study.yaml"):
    path = tmp_path / name
    path.write_text(text)
    return load_study(str(path))


def test_shipped_section_4_5_runs_the_same_parameter_sets_as_quartercar_study():
    study = load_study(os.path.join(STUDIES, "section_4_5.yaml"))
    assert study.cases == list(SECTION_45.items())
    assert (study.profiles, study.controllers, study.duration) == (["ramp-step-ramp"], ["p", "pi", "pid"], 20.0)
    runs = study.runs()
    assert len(runs) == 9 and study.plot_x == "case"
    table_reading = [r for r in runs if r.case == "new, table reading (ks 1800)"]
    assert [r.controller for r in table_reading] == ["p", "pi", "pid"]
    assert table_reading[0].scenario.sets == {"unsprung_mass": 90.0, "tire_stiffness": 170000.0,
                                              "tire_damping": 900.0, "suspension_stiffness": 1800.0}


@pytest.mark.parametrize("name,count", [("stiffness", 20), ("sine_frequency", 28), ("road_class", 36)])
def test_shipped_grid_studies_load(name, count):
    study = load_study(os.path.join(STUDIES, f"{name}.yaml"))
    assert len(study.runs()) == count and study.plot_x in study.grid


def test_grid_x_cases_x_profiles_x_controllers_with_set_then_case_then_grid(tmp_path):
    study = study_from(tmp_path, """
profile: [step, sine]
controllers: [passive, pid]
duration: 2
set: {amplitude: 0.02, kp: 1000.0}
grid:
  suspension_stiffness: [9000, 18000.0]
  frequency: [1.0, 2.0, 4.0]
cases:
  - {name: soft gains, set: {kp: 500.0}}
  - {name: default}
""")
    runs = study.runs()
    assert len(runs) == 2 * 2 * 3 * 2 * 2
    assert len({r.label for r in runs}) == len(runs)
    first = runs[0]
    assert (first.case, first.profile, first.controller) == ("soft gains", "step", "passive")
    assert first.scenario.sets == {"amplitude": 0.02, "kp": 500.0, "suspension_stiffness": 9000, "frequency": 1.0}
    assert runs[-1].scenario.sets["kp"] == 1000.0               # the second case keeps the study-wide value
    assert runs[-1].scenario.duration == 2.0 and study.varying == ["case", "profile", "suspension_stiffness",
                                                                   "frequency"]


# Malformed files: one line, naming the file and the line --------------------------------------------------
@pytest.mark.parametrize("text,line,fragment", [
    ("grid:\n  suspension_stiffness: [1, 2\nplot: {}\n", 3, "malformed YAML: expected ',' or ']'"),
    ("name: a\nsweep:\n  suspension_stiffness: [1.0]\n", 2, "unknown key 'sweep'"),
    ("grid:\n  suspension_stifness: [1.0]\n", 2, "unknown parameter 'suspension_stifness'"),
    ("duration: ten\n", 1, "duration must be a number > 0, got str 'ten'"),
    ("duration: true\n", 1, "duration must be a number > 0, got bool True"),
    ("grid:\n  suspension_stiffness:\n    - 18000\n    - soft\n", 4, "suspension_stiffness must be a number"),
    ("set:\n  tire_stiffness: -5\n", 2, "tire_stiffness must be > 0, got -5.0"),
    ("profile: [step, bump]\ncases:\n  - name: a\n    set: {bump_shape: square}\n", 4,
     "cases[0].set.bump_shape: bump_shape must be one of one_minus_cos, half_sine, got 'square'"),
    ("controllers: [p, hinf]\n", 1, "controllers must be one of groundhook, hybrid, lq_preview, lqr, mpc, p, "
                                     "passive, pi, pid, report_pid, skyhook, got 'hinf'"),
    ("profile: iso8608\ngrid:\n  seed: [1, 2]\n  road_class: [A, Z]\n", 4, "grid.road_class: road_class must be"),
    ("profile: file\nset: {road_file: /no/such/road.csv}\n", 2, "set.road_file: /no/such/road.csv: cannot read"),
    ("controllers: [skyhook]\nset: {semi_active: true, semi_active_max_damping: -1.0}\n", 2,
     "set.semi_active_max_damping: "),
    ("profile: gravel\n", 1, "profile must be one of bump, chirp, drop, file, iso8608, jump, log, multisine, "
                              "pothole, ramp-step-ramp, sine, step, whoops, got"),
    ("grid:\n  suspension_stiffness: 18000\n", 2, "grid.suspension_stiffness must be a non-empty list"),
    ("grid:\n  profile: [step, sine]\n", 2, "use the top-level 'profile' key"),
    ("set:\n  run_id: abc\n", 2, "'run_id' is set by the sweep"),
    ("set: {kp: 1.0}\ngrid:\n  kp: [1.0, 2.0]\n", 3, "grid.kp: also under 'set'"),
    ("grid:\n  kp: [1.0, 2.0]\ncases:\n  - name: a\n    set: {kp: 3.0}\n", 5, "cases[0].set.kp: also a grid axis"),
    ("cases:\n  - {name: a}\n  - {name: a}\n", 3, "'a' is used twice"),
    ("cases:\n  - {set: {kp: 1.0}}\n", 2, "cases[0]: needs a 'name'"),
    ("duration: 1\nduration: 2\n", 2, "duplicate key 'duration'"),
    ("name: ..\n", 1, "name must be letters, digits, _ . - (not first: .)"),
    ("plot:\n  metrics: [peak_body_displacement_m, comfort]\n", 2, "plot.metrics must be one of"),
    ("grid: {kp: [1.0]}\nplot: {x: ki}\n", 2, "plot.x must be one of kp, profile, got 'ki'"),
    ("name: a\nduration: !seconds 5\n", 2, "malformed YAML: could not determine a constructor for the tag '!seconds'"),
    ("- step\n- sine\n", 1, "study must be a mapping, got a list"),
    ("", 1, "empty study file"),
])
def test_a_malformed_study_file_is_one_line_naming_file_and_line(tmp_path, text, line, fragment):
    path = tmp_path / "bad.yaml"
    path.write_text(text)
    with pytest.raises(StudyError) as error:
        load_study(str(path))
    message = str(error.value)
    assert message.startswith(f"{path}:{line}: "), message
    assert fragment in message and "\n" not in message


def test_the_cli_prints_the_study_file_error_in_one_line(tmp_path):
    path = tmp_path / "bad.yaml"
    path.write_text("controllers: [pid]\ngrid:\n  suspension_stiffness: [18000, -1]\n")
    result = subprocess.run(["quartercar", "sweep", str(path)], capture_output=True, text=True, timeout=60)
    assert result.returncode == 2 and "Traceback" not in result.stderr
    assert result.stderr.strip() == (f"quartercar: error: {path}:3: grid.suspension_stiffness: "
                                     "suspension_stiffness must be > 0, got -1.0")


# Domains -----------------------------------------------------------------------------------------------
# 228..231: outside choose_domain's 1..101 (other sessions' runs) and, at ports 64410+, above the
# kernel's ephemeral range, so nothing else on the host holds them.
def test_leases_never_share_a_domain_and_skip_one_a_participant_holds(tmp_path):
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as participant:
        participant.bind(("", 7400 + 250 * 228 + 10))   # what a DDS participant on domain 228 binds first
        lease = lambda: DomainLease(range(228, 232), str(tmp_path))
        first, second = lease(), lease()
        assert (first.acquire(), second.acquire()) == (229, 230)
        first.release()
        with lease() as third:
            assert third == 231                             # the least recently used free one
            with lease() as fourth:
                assert fourth == 229                        # released, so free again
        second.release()


def test_no_free_domain_is_a_clear_error(tmp_path):
    with DomainLease([231], str(tmp_path)):
        with pytest.raises(RuntimeError, match=r"no free ROS domain in 231\.\.231"):
            DomainLease([231], str(tmp_path)).acquire()


# Plots -------------------------------------------------------------------------------------------------
def test_runs_that_differ_only_in_a_seed_are_one_point_mean_min_max():
    rows = [{"controller": "pid", "ks": 9000.0, "seed": s, "m": v} for s, v in ((1, 1.0), (2, 2.0), (3, 6.0))]
    rows += [{"controller": "pid", "ks": 18000.0, "seed": 1, "m": None},     # diverged: no figure
             {"controller": "pid", "ks": 18000.0, "seed": 2, "m": 4.0},
             {"controller": "passive", "ks": 9000.0, "seed": 1, "m": 0.5}]
    assert aggregate(rows, "ks", "m") == {"pid": [(9000.0, 3.0, 1.0, 6.0, 3), (18000.0, 4.0, 4.0, 4.0, 1)],
                                          "passive": [(9000.0, 0.5, 0.5, 0.5, 1)]}


def test_sweep_plot_writes_a_png_for_numeric_and_case_axes(tmp_path):
    rows = [{"controller": c, "case": case, "ks": ks, "m": ks * (1 + i)}
            for i, c in enumerate(("p", "pid")) for case, ks in (("old", 18000.0), ("new", 1800.0))]
    for x in ("ks", "case"):
        path = plot_sweep(rows, x, "m", str(tmp_path / f"{x}.png"), spread_over=["seed"])
        assert os.path.getsize(path) > 10_000
