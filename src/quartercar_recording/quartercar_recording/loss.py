"""What a recorder lost: gaps in each writer's sequence numbers, and the fraction of a run recorded.

No ROS imports: the recorder feeds SequenceGaps the sample info's ``publication_sequence_number`` and writes, per
topic, what it received and lost into the file (metadata record COUNTS_RECORD); metrics read them back with
:func:`recorded_fractions`.
"""
from __future__ import annotations

import json

COUNTS_RECORD = "quartercar_recorder_counts"  # metadata: topic -> JSON {"received": n, "lost": m or null}
# metadata: topic -> messages the recorder dropped because a publisher not of the run sent them (run_endpoints.py)
FOREIGN_RECORD = "quartercar_recorder_foreign"


class SequenceGaps:
    """Messages missing between the ones received from one writer: DDS numbers a writer's samples 1, 2, 3...

    Only gaps are counted, not what came before the first sample (a reader that joins late never was owed it)
    nor after the last (the run's own count says that). A number that does not increase means a second writer
    on the topic; rclpy's sample info does not say which writer sent a sample, so the count is then unknown.
    """

    __slots__ = ("last", "lost", "several_writers")

    def __init__(self):
        self.last = None
        self.lost = 0
        self.several_writers = False

    def add(self, sequence: int | None) -> None:
        if sequence is None:
            return
        last = self.last
        if last is not None:
            if sequence <= last:
                self.several_writers = True
            else:
                self.lost += sequence - last - 1
        self.last = sequence

    def count(self) -> int | None:
        """The lost messages; None with several writers."""
        return None if self.several_writers else self.lost


def counts_record(received: dict[str, int], gaps: dict[str, SequenceGaps]) -> dict[str, str]:
    """The COUNTS_RECORD metadata of a recording: per topic the messages received and lost (null: unknown)."""
    return {topic: json.dumps({"received": received.get(topic, 0), "lost": g.count()}) for topic, g in gaps.items()}


def recorded_fractions(record: dict[str, str], steps: int | None,
                       per_step_topics: tuple[str, ...]) -> dict[str, float | None]:
    """Per topic, the messages in the file over the messages sent: received / (received + lost in gaps).

    For `per_step_topics` (the plant's own, one message a step) the run's `steps` bound it too, so a tail the
    recorder never received counts as lost. None where it cannot be told (several writers, nothing sent).

    >>> recorded_fractions({"/a": '{"received": 90, "lost": 0}', "/b": '{"received": 10, "lost": null}'},
    ...                    100, ("/a",))
    {'/a': 0.9, '/b': None}
    """
    out: dict[str, float | None] = {}
    for topic, text in record.items():
        counts = json.loads(text)
        received, lost = counts["received"], counts["lost"]
        sent = None if lost is None else received + lost
        if topic in per_step_topics and steps is not None:
            sent = max(steps, sent or 0)
        out[topic] = received / sent if sent else None
    return out
