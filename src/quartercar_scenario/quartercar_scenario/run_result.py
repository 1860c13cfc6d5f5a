"""What every engine gives back: a RunResult; and the errors of a run that could not complete."""
from __future__ import annotations

import os
from dataclasses import dataclass, field

from quartercar_common import contract
from quartercar_scenario.scenario import Scenario


class RunError(RuntimeError):
    """The run could not complete; the message says why in one line."""


class RunInterrupted(KeyboardInterrupt):
    """Ctrl-C during a run, its nodes stopped: the message says where the recording is and how complete."""


@dataclass
class RunResult:
    """One run, whatever engine ran it: its recording, the plant's end of run and the recorder's counts."""
    scenario: Scenario
    output: str
    domain_id: int  # -1: no ROS domain (offline)
    plant_summary: dict = field(default_factory=dict)
    status: str = contract.FINISHED        # finished | diverged | road_lost
    message: str = ""
    recorder_counts: dict = field(default_factory=dict)
    # Wall seconds from the run's start until: every node visible, the recorder sees every topic, the plant's end
    # of run, and the nodes stopped (the run's fixed cost is the first two and the last minus the third).
    phase_s: dict = field(default_factory=dict)

    @property
    def degraded(self) -> str:
        """One line when the controller's fallback or a held road exceeded the plant's bounds, else ''."""
        return self.plant_summary.get("degraded") or ""


def recording_state(path: str, scenario: Scenario) -> str:
    """One line on the recording a stopped run left: written or not, closed or not, how many of its steps."""
    if not os.path.isfile(path) or not os.path.getsize(path):
        return f"no recording was written ({path})"
    from mcap.reader import make_reader

    try:
        with open(path, "rb") as stream:
            summary = make_reader(stream).get_summary()
    except Exception:  # cut short: the reader's errors are its own types
        summary = None
    if summary is None or summary.statistics is None:
        return f"the recording {path} was not closed (the recorder did not finish it): it may be cut short"
    counts = {summary.channels[c].topic: n for c, n in summary.statistics.channel_message_counts.items()
              if c in summary.channels}
    recorded, steps = counts.get(contract.PLANT_JOINT_STATES, 0), round(scenario.duration / scenario.time_step)
    if recorded >= steps:
        return f"the recording {path} is complete ({recorded} steps)"
    return (f"the recording {path} is closed but incomplete: {recorded} of {steps} steps "
            f"({recorded * scenario.time_step:.3f} of {scenario.duration:g} s)")
