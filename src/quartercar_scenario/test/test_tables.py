"""The default metric summary: short, and never hiding what went wrong."""
from quartercar_scenario.tables import HEADLINE, metric_lines, summary_lines


def metrics(**changes):
    values = {key: 1.0 for key in HEADLINE}
    values.update(steady_state_error_m=1e-5, rms_body_accel_mps2=0.8, wheel_lift_off=False, diverged=False,
                  controller_timeouts=0, clamped_forces=0, late_steps=None,
                  recorded_fraction={"/clock": 1.0, "/plant/joint_states": 1.0, "/plant/true_joint_states": None},
                  status="finished")
    values.update(changes)
    return values


def test_a_healthy_run_shows_the_headline_and_counts_the_rest():
    lines = summary_lines(metrics())
    names = [line.split()[0] for line in lines[:-1]]
    assert names == [*HEADLINE, "status"]
    assert lines[-1] == "  (8 more: --all, or --json)"  # the 8 keys neither headline, unhealthy nor status
    assert len(metric_lines(metrics())) > len(lines)


def test_unhealthy_figures_and_a_lossy_topic_are_shown():
    lines = summary_lines(metrics(wheel_lift_off=True, controller_timeouts=3,
                                  recorded_fraction={"/clock": 1.0, "/plant/joint_states": 0.97}))
    text = "\n".join(lines)
    assert "wheel_lift_off               true" in text and "controller_timeouts          3" in text
    assert "recorded_fraction            0.97 (/plant/joint_states, the least recorded topic)" in text
    assert "diverged" not in text and "clamped_forces" not in text
