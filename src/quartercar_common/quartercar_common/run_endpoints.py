"""Which publishers a run's node takes loop messages from: the run's own, as the graph shows them at its start.

Before the start every publisher is taken (nodes come up in any order, and a manual `ros2 run` has no start
protocol). At the start the node closes the set: the publishers matched then, by endpoint GID, per topic.
A sample from any other publisher (a stranger that joined later, another run on the domain) is dropped and
counted, with one warning per topic. The GID comes from the sample info (sample_origin.py); where it is not
known (None) the sample is taken, as before. A stranger already there at the start is simulate's to refuse
(quartercar_scenario.domain_check). No rclpy import: the node passes its graph.
"""
from __future__ import annotations

from collections.abc import Callable, Iterable

from quartercar_common.sample_origin import endpoint_gid


def graph_publishers(node, topics: Iterable[str], node_name: str | None = None) -> dict[str, set[bytes]]:
    """The GIDs of the publishers the node's graph shows on each topic (only node_name's, if given)."""
    return {topic: {endpoint_gid(info) for info in node.get_publishers_info_by_topic(topic)
                    if node_name is None or info.node_name == node_name}
            for topic in topics}


class RunEndpoints:
    """The run's own publishers per topic once closed; foreign[topic]: the samples dropped since."""

    def __init__(self, warn: Callable[[str], None]):
        self._warn = warn
        self._own: dict[str, set[bytes]] | None = None
        self.foreign: dict[str, int] = {}

    @property
    def closed(self) -> bool:
        return self._own is not None

    @property
    def total(self) -> int:
        return sum(self.foreign.values())

    def close(self, own: dict[str, set[bytes]]) -> None:
        """From now on only these publishers (topic -> GIDs) are the run's."""
        self._own = {topic: set(gids) for topic, gids in own.items()}

    def admit(self, own: dict[str, set[bytes]]) -> None:
        """More publishers of the run's (a controller the run is told to switch to)."""
        if self._own is not None:
            for topic, gids in own.items():
                self._own.setdefault(topic, set()).update(gids)

    def accepts(self, topic: str, gid: bytes | None) -> bool:
        """Whether a sample on topic from the publisher gid is the run's; a foreign one is counted."""
        if self._own is None or gid is None or gid in self._own.get(topic, ()):
            return True
        count = self.foreign.get(topic, 0)
        if not count:
            self._warn(f"{topic}: dropped a message from a publisher that is not this run's (it was not on the "
                       f"topic when the run started); such messages are counted in foreign_messages")
        self.foreign[topic] = count + 1
        return False
