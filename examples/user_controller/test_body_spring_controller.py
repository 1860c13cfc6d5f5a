"""The user's controller node tested against the plant with quartercar's pytest plugin (fixture quartercar_run).

Run with `pytest examples/user_controller` in a sourced workspace: the plugin is installed with quartercar.
"""
import os
import sys

import numpy as np

CONTROLLER = [sys.executable, os.path.join(os.path.dirname(os.path.abspath(__file__)), "body_spring_controller.py")]


def test_with_the_default_gain_it_is_the_report_p_controller(quartercar_run):
    mine = quartercar_run(controller_command=CONTROLLER, profile="step", duration=2.0)
    report_p = quartercar_run(controller="p", profile="step", duration=2.0)  # the registered preset, offline
    assert mine.metrics["status"] == "finished" and mine.t.size == 2000
    for signal in ("body", "wheel", "road", "force"):
        np.testing.assert_array_equal(getattr(mine, signal), getattr(report_p, signal))

