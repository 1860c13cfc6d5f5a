"""The report's names and colours for the built-in controllers come from their entry points and Parameters."""
from quartercar_analysis import report
from quartercar_controller import built_in

STUDY_ORDER_BEFORE = ("passive", "p", "pi", "pid", "report_pid", "skyhook", "groundhook", "hybrid", "lqr",
                      "lq_preview", "mpc")


def test_every_built_in_controller_has_its_derived_label_and_the_study_order_is_kept():
    assert report.built_in_controllers() == STUDY_ORDER_BEFORE
    for name in built_in.names():
        assert report.CONTROLLER_STYLE[name][0] == built_in.label(name)
    assert report.CONTROLLER_STYLE["pid"] == ("PID 2044/29116/500", "tab:green", "-")


def test_a_controller_without_a_colour_comes_last_with_one_no_other_line_has(monkeypatch):
    monkeypatch.setattr(built_in, "names", lambda: ("toy", *STUDY_ORDER_BEFORE))
    assert report.built_in_controllers() == (*STUDY_ORDER_BEFORE, "toy")
    styles = report.line_styles(["pid", "toy"])
    assert styles["toy"][0] == "toy" and styles["toy"][1] not in (None, styles["pid"][1])
