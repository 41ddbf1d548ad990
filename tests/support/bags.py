"""Helpers of the bag tier: reader-independent message dicts, the fake drop's send log."""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path
import types
from typing import Any

from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory
import numpy as np
from rosbags.highlevel import AnyReader
from rosbags.typesys import get_types_from_msg, get_typestore, Stores


def plain(value: Any) -> Any:
    """Convert a message to nested dicts/lists of scalars, whichever library decoded it.

    Handles rclpy messages, rosbags dataclasses and mcap_ros2 dynamic messages; constants
    are left out.
    """
    if hasattr(value, 'get_fields_and_field_types'):
        return {name: plain(getattr(value, name)) for name in value.get_fields_and_field_types()}
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        # rosbags adds __msgtype__ and the constants (UPPER_CASE by the ROS naming rules).
        return {f.name: plain(getattr(value, f.name)) for f in dataclasses.fields(value)
                if not f.name.startswith('__') and not f.name.isupper()}
    if isinstance(value, types.SimpleNamespace):
        names = getattr(value, '__slots__', None) or list(vars(value))
        return {name: plain(getattr(value, name)) for name in names}
    if isinstance(value, np.ndarray):
        return [plain(v) for v in value.tolist()]
    if isinstance(value, (list, tuple)) or (hasattr(value, 'tolist') and
                                            not isinstance(value, np.generic)):
        return [plain(v) for v in list(value)]
    if isinstance(value, np.generic):
        return value.item()
    return value


@dataclasses.dataclass(frozen=True)
class Sent:
    """One message the fake drop published."""

    topic: str          # relative topic name
    k: int              # step (-1: the plan)
    stamp_ns: int
    sent_s: float       # wall time of publish()


def read_sent_log(path: Path) -> tuple[list[Sent], bool]:
    """Read the fake drop's log: the messages sent, and whether it finished its steps."""
    sent: list[Sent] = []
    done = False
    if not path.exists():
        return sent, done
    for line in path.read_text().splitlines():
        try:
            entry = json.loads(line)
        except ValueError:      # a line being written
            continue
        if entry.get('done'):
            done = True
        elif 'topic' in entry:
            sent.append(Sent(entry['topic'], entry['k'], entry['stamp_ns'], entry['sent_s']))
    return sent, done


def read_with_mcap(bag: Path) -> list[tuple[str, int, int, Any]]:
    """(topic, log time, publish time, decoded) with mcap + mcap_ros2."""
    with open(bag, 'rb') as stream:
        reader = make_reader(stream, decoder_factories=[DecoderFactory()])
        return [(channel.topic, message.log_time, message.publish_time, decoded)
                for _s, channel, message, decoded in reader.iter_decoded_messages()]


def read_with_rosbags(bag: Path) -> list[tuple[str, int, Any]]:
    """(topic, log time, decoded) with rosbags, types registered from the bag's schemas."""
    typestore = get_typestore(Stores.ROS2_JAZZY)
    with AnyReader([bag]) as reader:
        for connection in reader.connections:
            typestore.register(get_types_from_msg(connection.msgdef.data, connection.msgtype))
        return [(connection.topic, log_time,
                 typestore.deserialize_cdr(raw, connection.msgtype))
                for connection, log_time, raw in reader.messages()]


def stamp_of(decoded: Any) -> int:
    """Header stamp (or Clock value) of a decoded message, ns."""
    stamp = decoded.clock if hasattr(decoded, 'clock') else decoded.header.stamp
    return stamp.sec * 1_000_000_000 + stamp.nanosec
