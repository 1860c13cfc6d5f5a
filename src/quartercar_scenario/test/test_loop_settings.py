"""loop_settings (what `quartercar loop` and `quartercar tune` analyse): preset, then params file, then --set;
and the loop figures as printed."""
import pytest

from quartercar_common.params_file import ParamsFileError
from quartercar_scenario.loop import characteristics_lines, loop_settings


def test_a_params_file_overrides_the_preset_and_sets_override_both(tmp_path):
    path = tmp_path / "gains.yaml"
    path.write_text("/**:\n  ros__parameters:\n    kp: 1500.0\n    kd: 40.0\n    use_sim_time: true\n")
    plant, pid = loop_settings("pi", str(path), {"kd": 60.0, "unsprung_mass": 90.0})
    assert (pid.kp, pid.ki, pid.kd) == (1500.0, 29116.0, 60.0)   # ki: the report's PI gain (pi.yaml)
    assert plant.unsprung_mass == 90.0
    plant, pid = loop_settings("p")
    assert (pid.kp, pid.ki, pid.kd) == (2044.0, 0.0, 0.0)


def test_unknown_names_and_malformed_files_are_refused(tmp_path):
    with pytest.raises(ValueError, match=r"^unknown parameter\(s\) ks, zeta$"):
        loop_settings("pid", sets={"ks": 1.0, "zeta": 2.0})
    path = tmp_path / "bad.yaml"
    path.write_text("/**:\n  gains: {kp: 1.0}\n")
    with pytest.raises(ParamsFileError, match=f"^{path}:1: node '/\\*\\*' has no 'ros__parameters' mapping$"):
        loop_settings("pid", str(path))


def test_characteristics_lines():
    lines = characteristics_lines({"kp": 2044.0, "rise_time_s": 1.0712345, "gain_margin_db": None,
                                   "closed_loop_stable": True, "closed_loop_poles": [(-1.5, 2.0), (-1.5, -2.0)]})
    assert lines == ["  kp                       2044", "  rise_time_s              1.071",
                     "  gain_margin_db           -", "  closed_loop_stable       true",
                     "  closed_loop_poles        -1.5+2j, -1.5-2j"]
