"""A rosbag2-compatible MCAP writer on the ``mcap`` package (no rclpy needed).

The files follow what rosbag2's MCAP storage plugin writes in ROS 2 Jazzy, so that
``ros2 bag info/play`` on a full ROS install, Foxglove, ``rosbags`` and ``mcap`` +
``mcap_ros2`` all read them:

* header profile ``ros2``; every channel ``cdr``-encoded; one schema per type, encoding
  ``ros2msg``, named ``pkg/msg/Type``, whose data is the type's ``.msg`` text followed, for
  every transitive dependency (depth first, each once, dependencies of a type in sorted
  order), by a line of 80 ``=``, a line ``MSG: pkg/Type`` naming the dependency exactly
  as the ``.msg`` field types name it (``std_msgs/Header``; a bare ``Type`` as
  ``pkg/Type`` of the including package), as rosbag2's ``LocalMessageDefinitionSource``
  does and as Foxglove's parser (``@foxglove/rosmsg``) requires, and that type's ``.msg``
  text. The ``.msg`` files are read unchanged (comments and constants kept) from the
  ament index, as rosbag2 does. :func:`message_definition` is the one function that builds it,
  for the bags and for the live Foxglove server;
* channel metadata ``offered_qos_profiles`` (the YAML list rosbag2 Jazzy writes, with
  string policies) and ``topic_type_hash`` (the type's ``RIHS01_`` hash);
* on close, a Metadata record ``rosbag2`` whose ``serialized_metadata`` is the bag
  metadata (``rosbag2_bagfile_information``, version 9) so that ``ros2 bag`` needs no
  ``metadata.yaml`` next to the file.

Our own addition is a Metadata record ``agas_run`` (seed, parameters, software version;
every value a JSON text), written when the file is opened so that a killed recorder
still leaves it in the file.

Crash safety: messages are gathered in small chunks (64 KiB by default) and the file is
flushed to the operating system at least every ``flush_period_s`` (0.5 s by default), so
a SIGKILL loses at most the messages of the last flush period; ``agas bag recover``
rebuilds the index and summary of such a file.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
import json
import os
from pathlib import Path
import time
from typing import Any, BinaryIO, Callable

from agas_common.units import NS_PER_S
from agas_tools import software_version
from agas_tools.bag.definitions import message_definition, type_description_hash
from mcap.writer import CompressionType, LIBRARY_IDENTIFIER, Writer
import yaml

PROFILE = 'ros2'


MESSAGE_ENCODING = 'cdr'


SCHEMA_ENCODING = 'ros2msg'


METADATA_VERSION = 9


STORAGE_IDENTIFIER = 'mcap'


ROS_DISTRO = 'jazzy'


ROSBAG2_METADATA_NAME = 'rosbag2'


ROSBAG2_METADATA_KEY = 'serialized_metadata'


RUN_METADATA_NAME = 'agas_run'


DEFAULT_CHUNK_SIZE = 64 * 1024
"""Bytes of message data gathered before a chunk is written (rosbag2's default is 768 KiB)."""


DEFAULT_FLUSH_PERIOD_S = 0.5
"""Longest time a received message waits in memory before it reaches the file, s."""


def _duration_dict(duration: Any) -> dict[str, int]:
    nanoseconds = int(getattr(duration, 'nanoseconds', duration))
    return {'sec': nanoseconds // NS_PER_S, 'nsec': nanoseconds % NS_PER_S}


def _policy_name(policy: Any) -> str:
    name = getattr(policy, 'name', policy)
    return str(name).lower()


def qos_to_dict(profile: Any) -> dict[str, Any]:
    """One offered QoS profile as rosbag2 (metadata version 9) writes it.

    Args:
        profile: an ``rclpy.qos.QoSProfile`` (or anything with its attributes: policies
            with an enum ``name``, durations with ``nanoseconds``).

    Returns:
        ``history``, ``depth``, ``reliability``, ``durability``, ``deadline``,
        ``lifespan``, ``liveliness``, ``liveliness_lease_duration`` (``sec``/``nsec``) and
        ``avoid_ros_namespace_conventions``; policies as rmw's strings ('keep_last',
        'reliable', 'transient_local', 'automatic', 'unknown', ...).
    """
    return {
        'history': _policy_name(profile.history),
        'depth': int(profile.depth),
        'reliability': _policy_name(profile.reliability),
        'durability': _policy_name(profile.durability),
        'deadline': _duration_dict(profile.deadline),
        'lifespan': _duration_dict(profile.lifespan),
        'liveliness': _policy_name(profile.liveliness),
        'liveliness_lease_duration': _duration_dict(profile.liveliness_lease_duration),
        'avoid_ros_namespace_conventions': bool(profile.avoid_ros_namespace_conventions),
    }


def qos_profiles_yaml(profiles: Sequence[Mapping[str, Any]]) -> str:
    """Serialize ``offered_qos_profiles`` channel metadata: a YAML list ('' if none)."""
    if not profiles:
        return ''
    return yaml.safe_dump([dict(p) for p in profiles], sort_keys=False,
                          default_flow_style=False).rstrip('\n')


def parse_qos_profiles_yaml(text: str) -> list[dict[str, Any]]:
    """Inverse of :func:`qos_profiles_yaml` ([] for '' or for text that is not a list)."""
    if not text:
        return []
    try:
        loaded = yaml.safe_load(text)
    except yaml.YAMLError:
        return []
    return [dict(p) for p in loaded if isinstance(p, dict)] if isinstance(loaded, list) else []


@dataclass
class TopicRecord:
    """What the writer knows of one topic (one channel)."""

    name: str
    type_name: str
    channel_id: int
    offered_qos: list[dict[str, Any]]
    type_hash: str
    message_count: int = 0


def bag_metadata(file_name: str, topics: Sequence[TopicRecord], start_ns: int | None,
                 end_ns: int | None,
                 custom_data: Mapping[str, str] | None = None) -> dict[str, Any]:
    """Build the ``rosbag2_bagfile_information`` mapping (version 9) of a one-file bag.

    Args:
        file_name: the bag file's name (``relative_file_paths`` and ``files``).
        topics: every topic written, with its message count.
        start_ns: log time of the earliest message, ns (None without messages).
        end_ns: log time of the latest message, ns.
        custom_data: rosbag2's ``custom_data`` strings (None: none).
    """
    count = sum(t.message_count for t in topics)
    start = int(start_ns) if start_ns is not None else 0
    duration = int(end_ns - start_ns) if start_ns is not None and end_ns is not None else 0
    return {
        'version': METADATA_VERSION,
        'storage_identifier': STORAGE_IDENTIFIER,
        'duration': {'nanoseconds': duration},
        'starting_time': {'nanoseconds_since_epoch': start},
        'message_count': count,
        'topics_with_message_count': [
            {
                'topic_metadata': {
                    'name': t.name,
                    'type': t.type_name,
                    'serialization_format': MESSAGE_ENCODING,
                    'offered_qos_profiles': [dict(p) for p in t.offered_qos],
                    'type_description_hash': t.type_hash,
                },
                'message_count': t.message_count,
            }
            for t in topics
        ],
        'compression_format': '',
        'compression_mode': '',
        'relative_file_paths': [file_name],
        'files': [{
            'path': file_name,
            'starting_time': {'nanoseconds_since_epoch': start},
            'duration': {'nanoseconds': duration},
            'message_count': count,
        }],
        'custom_data': dict(custom_data) if custom_data else None,
        'ros_distro': ROS_DISTRO,
    }


def dump_bag_metadata(metadata: Mapping[str, Any]) -> str:
    """YAML text of :func:`bag_metadata` (the ``serialized_metadata`` value)."""
    return yaml.safe_dump(dict(metadata), sort_keys=False, default_flow_style=False)


def json_default(value: Any) -> Any:
    """``json.dumps`` fallback: numpy scalars and arrays, paths.

    Raises:
        TypeError: for anything else that JSON cannot hold.
    """
    if hasattr(value, 'tolist'):
        return value.tolist()
    if isinstance(value, os.PathLike):
        return os.fspath(value)
    raise TypeError(f'{type(value).__name__} is not JSON serializable')


def run_metadata_record(run: Mapping[str, Any]) -> dict[str, str]:
    """Encode the ``agas_run`` record: every value of ``run`` as a JSON text.

    ``software_version`` is added unless ``run`` has it. Typical keys: ``seed`` (int),
    ``parameters`` (a mapping of the run's parameters), ``scenario``.

    Raises:
        TypeError: if a value cannot be written as JSON.
    """
    record = {str(key): json.dumps(value, sort_keys=True, default=json_default)
              for key, value in run.items()}
    record.setdefault('software_version', json.dumps(software_version()))
    return record


class BagWriter:
    """Write one rosbag2-compatible MCAP file; use as a context manager or call close().

    Args:
        path: the ``.mcap`` file to create (its directory is created if missing).
        run: the ``agas_run`` metadata (see :func:`run_metadata_record`); None: only the
            software version is recorded.
        chunk_size: bytes of messages per chunk.
        flush_period_s: :meth:`flush_if_due` flushes when the last flush is this old.
        overwrite: replace an existing file instead of refusing.
        clock: monotonic time source in seconds (for tests).
        run_record: an already encoded ``agas_run`` record, written as is; empty: no
            ``agas_run`` record (recovery copies the input's metadata records itself).

    Raises:
        FileExistsError: if ``path`` exists and ``overwrite`` is false.
        OSError: if the file cannot be created.
    """

    def __init__(self, path: str | os.PathLike[str], *, run: Mapping[str, Any] | None = None,
                 chunk_size: int = DEFAULT_CHUNK_SIZE,
                 flush_period_s: float = DEFAULT_FLUSH_PERIOD_S, overwrite: bool = False,
                 clock: Callable[[], float] = time.monotonic,
                 run_record: Mapping[str, str] | None = None) -> None:
        if chunk_size <= 0 or flush_period_s <= 0.0:
            raise ValueError('chunk_size and flush_period_s must be positive')
        self.path = Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self._stream: BinaryIO | None = open(self.path, 'wb' if overwrite else 'xb')
        self._writer = Writer(self._stream, chunk_size=chunk_size,
                              compression=CompressionType.NONE)
        self._writer.start(profile=PROFILE,
                           library=f'agas_tools/{software_version()} {LIBRARY_IDENTIFIER}')
        self._schemas: dict[str, int] = {}
        self._topics: dict[str, TopicRecord] = {}
        self._by_channel: dict[int, TopicRecord] = {}
        self.start_ns: int | None = None
        self.end_ns: int | None = None
        self._flush_period_s = float(flush_period_s)
        self._clock = clock
        self._last_flush_s = clock()
        record = dict(run_record) if run_record is not None \
            else run_metadata_record(run or {})
        if record:
            self._writer.add_metadata(RUN_METADATA_NAME, record)
        self.flush()

    # -- topics ------------------------------------------------------------------------
    def add_topic(self, name: str, type_name: str, *,
                  offered_qos: Sequence[Mapping[str, Any]] = (),
                  schema_text: str | None = None, schema_encoding: str = SCHEMA_ENCODING,
                  channel_metadata: Mapping[str, str] | None = None) -> int:
        """Register a topic (schema + channel) and return its channel id.

        Args:
            name: fully qualified topic name.
            type_name: ``pkg/msg/Type``.
            offered_qos: the publishers' offered profiles (:func:`qos_to_dict`).
            schema_text: the schema data; None: built by :func:`message_definition`.
            schema_encoding: the schema encoding (``ros2msg``).
            channel_metadata: channel metadata to write unchanged (recovery); None: built
                from ``offered_qos`` and :func:`type_description_hash`.

        Raises:
            MessageDefinitionError: if the type's definition cannot be found.
            ValueError: if the topic was added before with another type.
        """
        if name in self._topics:
            known = self._topics[name]
            if known.type_name != type_name:
                raise ValueError(f'topic {name} was added as {known.type_name}, '
                                 f'not {type_name}')
            return known.channel_id
        if type_name not in self._schemas:
            data = schema_text if schema_text is not None else message_definition(type_name)
            self._schemas[type_name] = self._writer.register_schema(
                name=type_name, encoding=schema_encoding, data=data.encode('utf-8'))
        if channel_metadata is None:
            qos = [dict(p) for p in offered_qos]
            type_hash = type_description_hash(type_name)
            metadata = {'offered_qos_profiles': qos_profiles_yaml(qos),
                        'topic_type_hash': type_hash}
        else:
            metadata = dict(channel_metadata)
            qos = parse_qos_profiles_yaml(metadata.get('offered_qos_profiles', ''))
            type_hash = metadata.get('topic_type_hash', '')
        channel_id = self._writer.register_channel(
            topic=name, message_encoding=MESSAGE_ENCODING,
            schema_id=self._schemas[type_name], metadata=metadata)
        record = TopicRecord(name, type_name, channel_id, qos, type_hash)
        self._topics[name] = record
        self._by_channel[channel_id] = record
        return channel_id

    @property
    def topics(self) -> list[TopicRecord]:
        """Return the topics added so far, in the order they were added."""
        return list(self._topics.values())

    @property
    def message_count(self) -> int:
        """Messages written so far."""
        return sum(t.message_count for t in self._topics.values())

    # -- messages ----------------------------------------------------------------------
    def write(self, channel_id: int, data: bytes, log_time_ns: int,
              publish_time_ns: int | None = None) -> None:
        """Write one serialized (CDR) message.

        Args:
            channel_id: from :meth:`add_topic`.
            data: the CDR bytes (``rclpy.serialization.serialize_message`` or a raw
                subscription).
            log_time_ns: receive time, ns (the bag's time axis).
            publish_time_ns: header stamp, ns; None: the log time.
        """
        record = self._by_channel[channel_id]
        log_time_ns = int(log_time_ns)
        self._writer.add_message(
            channel_id=channel_id, log_time=log_time_ns, data=data,
            publish_time=log_time_ns if publish_time_ns is None else int(publish_time_ns),
            sequence=record.message_count + 1)  # 1, 2, ... per channel
        record.message_count += 1
        if self.start_ns is None or log_time_ns < self.start_ns:
            self.start_ns = log_time_ns
        if self.end_ns is None or log_time_ns > self.end_ns:
            self.end_ns = log_time_ns
        self.flush_if_due()

    def add_metadata(self, name: str, data: Mapping[str, str]) -> None:
        """Write a Metadata record (string keys and values)."""
        self._writer.add_metadata(name, {str(k): str(v) for k, v in data.items()})

    # -- durability --------------------------------------------------------------------
    def flush(self) -> None:
        """Close the open chunk and hand everything written so far to the operating system."""
        if self._stream is None:
            return
        self._writer.flush()
        self._last_flush_s = self._clock()

    def flush_if_due(self) -> bool:
        """Flush if the last flush is at least ``flush_period_s`` old; True if it flushed."""
        if self._stream is not None and \
                self._clock() - self._last_flush_s >= self._flush_period_s:
            self.flush()
            return True
        return False

    def close(self) -> None:
        """Write the ``rosbag2`` metadata, the summary and the index, and close the file."""
        if self._stream is None:
            return
        metadata = bag_metadata(self.path.name, self.topics, self.start_ns, self.end_ns)
        self._writer.add_metadata(ROSBAG2_METADATA_NAME,
                                  {ROSBAG2_METADATA_KEY: dump_bag_metadata(metadata)})
        self._writer.finish()
        stream, self._stream = self._stream, None
        stream.close()

    @property
    def closed(self) -> bool:
        """Return True once close() has run."""
        return self._stream is None

    def __enter__(self) -> 'BagWriter':
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
