"""The start/stop protocol of a run with its recorder, written once for every engine that runs nodes.

1. prepare(): the recording's place (an old file of that name removed) and the nodes' log directory.
2. The specs: Scenario.nodes(run_id=...) and Scenario.recorder(...); the run_id tags the plant's events, so a
   previous run's plant saying goodbye is not taken for this one's.
3. The recorder gets the run's provenance (on contract.RECORDER_METADATA, or handed over in-process) and must
   see a publisher on every loop topic (RecorderStatus) before the plant steps (contract.PLANT_START).
4. The plant's events are collected (PlantEvents) until its final one, the recorder's counts until they hold
   every message of the run (RecorderStatus.received_all).
5. PlantEvents.finish(): the RunResult's status, message and summary from the plant's events.

`execute` holds the order of these steps, once: each engine that runs nodes gives it a RunSteps, its way of
doing each step (runner.ProcessRun over DDS, inprocess.InProcessRun by direct calls).
"""
from __future__ import annotations

import json
import os
import time
import uuid
from collections.abc import Callable
from typing import Protocol

from quartercar_common import contract
from quartercar_plant.sensors import publishes_true_state
from quartercar_scenario.run_result import RunError, RunResult
from quartercar_scenario.scenario import Scenario


def prepare(output: str, log_dir: str | None = None) -> tuple[str, str]:
    """(output, log_dir), absolute: output's directory made and an old file of that name removed; log_dir made,
    by default beside the recording (RUN.logs/)."""
    output = os.path.abspath(output)
    os.makedirs(os.path.dirname(output), exist_ok=True)
    if os.path.exists(output):
        os.remove(output)
    log_dir = log_dir or os.path.splitext(output)[0] + ".logs"
    os.makedirs(log_dir, exist_ok=True)
    return output, log_dir


def new_run_id() -> str:
    return uuid.uuid4().hex


class RunSteps(Protocol):
    """One run's steps of the protocol, as an engine carries them out."""

    def start_nodes(self) -> None:
        """Every node of the run, the recorder first, until all are up."""

    def send_provenance(self) -> dict:
        """The run's provenance records to the recorder; returned."""

    def until_recorder_ready(self, records: dict) -> None:
        """Until the recorder has the records and would record the first message of every loop topic."""

    def run_plant(self) -> None:
        """Start the plant and take its events until its final one; the result's status from them."""

    def until_recorded(self, records: dict) -> None:
        """Until the recorder holds every message of the run (or, realtime, has stopped receiving)."""

    def end_run(self) -> None:
        """What follows a run that went to its end: the plant let go, the recorder's counts."""

    def stop(self) -> None:
        """Every node stopped, whether or not the run went to its end."""


def execute(steps: RunSteps, phase: Callable[[str], None]) -> None:
    """The protocol's steps in their one order, each phase timed by phase(name); stop() whatever happens."""
    try:
        steps.start_nodes()
        phase("nodes_visible")
        records = steps.send_provenance()
        steps.until_recorder_ready(records)
        phase("recorder_ready")
        steps.run_plant()
        phase("plant_done")
        steps.until_recorded(records)
        steps.end_run()
    finally:
        steps.stop()
    phase("stopped")


class PlantEvents:
    """The plant's events of one run (contract.PLANT_EVENTS, JSON with an "event" key)."""

    def __init__(self, run_id: str):
        self.run_id = run_id
        self.events: list[dict] = []

    def take(self, event: dict) -> None:
        """An event heard on the domain: this run's only (a previous run's plant may still be saying goodbye)."""
        if event.get("run_id") == self.run_id:
            self.events.append(event)

    def add(self, name: str, **fields) -> None:
        """An event of this run's plant, heard in its own process."""
        self.events.append({"event": name, **fields})

    def started(self) -> bool:
        return any(e["event"] == contract.STARTED for e in self.events)

    def final(self) -> dict | None:
        """The event that ended the plant's run, if it came."""
        return next((e for e in self.events if e["event"] in contract.FINAL_EVENTS), None)

    def summary(self) -> dict | None:
        """The plant's end-of-run summary (its last `finished`), if it came."""
        return next((e for e in reversed(self.events) if e["event"] == contract.FINISHED), None)

    def finish(self, result: RunResult) -> None:
        """The result's status, message and plant summary, from the final event and the summary."""
        final, summary = self.final(), self.summary()
        if final is None:
            raise RunError("the plant ended without a final event")
        if summary is None:
            raise RunError("the plant ended without its summary")
        result.status, result.message = final["event"], final.get("message", "")
        result.plant_summary = summary


def plant_publishes_truth(provenance: dict) -> bool:
    plant = provenance.get("quartercar.parameters.plant", {})
    return publishes_true_state({k: json.loads(v) for k, v in plant.items()})


def answers_expected(scenario: Scenario, summary: dict) -> int:
    """The answers the recorder must hold on each answer topic: one per step, unless the active controller was
    lost for a while (killed, stopped): then as many as it sent, which nobody can count."""
    if scenario.kill_controller_at is not None or summary.get("fallback_spans"):
        return 0
    return summary["steps"]


class RecorderStatus:
    """The recorder's status (contract.RECORDER_STATUS) as one run's orchestrator reads it."""

    def __init__(self, output: str):
        self.output = output  # the recording of this run: a status that names another is not this run's recorder's
        self.values: dict = {}
        self.history: list[tuple[float, dict]] | None = []  # until the plant's start: when each status came

    def take(self, status: dict) -> None:
        # A ghost of an earlier run, or another user's recorder on the domain, writes another file (a path
        # without .mcap becomes a file inside it: recorder_node).
        written = str(status.get(contract.STATUS_OUTPUT, ""))
        if written != self.output and not written.startswith(self.output + os.sep):
            return
        self.values.update(status)
        if self.history is not None:
            self.history.append((time.monotonic(), dict(self.values)))

    @property
    def counts(self) -> dict:
        return self.values.get(contract.STATUS_MESSAGE_COUNTS, {})

    def recorded(self, topic: str) -> int:
        return int(self.counts.get(topic, 0))

    def missing(self, provenance: dict, topics) -> str:
        """What the recorder has not seen yet ("" once ready): a publisher on every loop topic and the
        run's metadata records."""
        if not self.values:
            return f"no status from the recorder on {contract.RECORDER_STATUS}"
        missing = self.publishers_missing(self.values, provenance, topics)
        records = self.values.get(contract.STATUS_METADATA_RECORDS, 0)
        return "; ".join([*(["no publisher seen on " + ", ".join(missing)] if missing else []),
                          *([f"{records} of {len(provenance)} metadata records"] if records < len(provenance) else [])])

    @staticmethod
    def publishers_missing(status: dict, provenance: dict, topics) -> list[str]:
        """The recorded topics on which the recorder has not seen a publisher in this status."""
        publishers = status.get(contract.STATUS_PUBLISHER_COUNTS, {})
        optional = [contract.PLANT_EVENTS]
        if not plant_publishes_truth(provenance):
            optional.append(contract.PLANT_TRUE_JOINT_STATES)
        if json.loads(provenance.get("quartercar.scenario", {}).get("controller_command", "[]")):
            # A user's (quarter-car) controller answers on either force topic; the plant takes the stamped one.
            pair = (contract.ACTUATOR_FORCE, contract.ACTUATOR_FORCE_STAMPED)
            optional += pair if any(publishers.get(t) for t in pair) else pair[1:]
        return [t for t in topics if t not in optional and not publishers.get(t)]

    def all_seen_at(self, provenance: dict, topics) -> float:
        """When the recorder first saw every publisher (now if no status said so); the history ends here."""
        seen_at = next((t for t, status in self.history or ()
                        if not self.publishers_missing(status, provenance, topics)), time.monotonic())
        self.history = None
        return seen_at

    def answer_topic(self, corner: str) -> str:
        """Where a corner's controller answers: the stamped topic, or the plain one for a controller that
        publishes only that (a user's, on the public contract)."""
        stamped = contract.actuator_force_stamped_topic(corner)
        publishers = self.values.get(contract.STATUS_PUBLISHER_COUNTS, {})
        return stamped if publishers.get(stamped) or not publishers.get(contract.actuator_force_topic(corner)) \
            else contract.actuator_force_topic(corner)

    def received_all(self, scenario: Scenario, summary: dict, provenance: dict):
        """A predicate: the recorder holds every topic the plant writes each step, not only the states (the
        SIGINT that ends the plant's wait for its readers' acknowledgements would lose what it lacks then)."""
        steps = summary["steps"]
        answers = answers_expected(scenario, summary)
        truths = steps if plant_publishes_truth(provenance) else 0
        answer_topics = [self.answer_topic(c) for c in scenario.corners]
        clocks = steps if scenario.mode == "lockstep" else 0

        def received() -> bool:
            return (all(self.recorded(topic) >= steps for topic in (
                        contract.PLANT_JOINT_STATES, contract.PLANT_IMU, contract.PLANT_ROAD))
                    and self.recorded(contract.CLOCK) >= clocks
                    and self.recorded(contract.PLANT_TRUE_JOINT_STATES) >= truths
                    and all(self.recorded(topic) >= answers for topic in answer_topics)
                    and self.recorded(contract.PLANT_EVENTS) >= 2)
        return received

    def quiet_or(self, predicate, quiet_s: float):
        """A predicate: predicate() or the recorder's counts unchanged for quiet_s."""
        seen = {"counts": None, "since": time.monotonic()}

        def check() -> bool:
            if predicate():
                return True
            counts = self.values.get(contract.STATUS_MESSAGE_COUNTS)
            if counts != seen["counts"]:
                seen.update(counts=dict(counts or {}), since=time.monotonic())
            return time.monotonic() - seen["since"] >= quiet_s
        return check
