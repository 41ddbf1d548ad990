"""Replay a bag's sensor streams to a fresh guidance node and record what it commands.

``agas replay FILE`` (:mod:`agas_tools.commands.replay`) calls :func:`run_replay`:

1. :func:`load_replay_input` reads the GPS fixes, compass headings and plans of the bag
   (the CDR bytes as recorded, in log-time order) and the recorded riser commands. The
   fix and heading topics are the graph's, or a flight's driver topics
   (:func:`sensor_topics`); the heading may be a QuaternionStamped, an Imu or a Float64
   (the node's ``heading_source`` follows it).
2. A fresh ``python -m agas_guidance.guidance_node`` on an isolated ROS domain, with its
   defaults (``agas_guidance/config/guidance_controller.yaml``), ``use_sim_time``, the
   pairing's ``lockstep`` value, ``sensor_qos: reliable`` and the user's overrides.
3. The replay runs on the bag's own clock: before a message logged at ``t`` it publishes
   ``/clock = t`` (in lockstep the guidance checks its inputs against their stamps, on
   hardware against its clock: see the pairings below). The plan goes
   first (transient local; a ``--plan`` file replaces the bag's), then every fix and
   heading in log-time order (ties in file order), each as the bytes recorded.
4. Lockstep pacing: after each fix the replay waits for the riser command and the status
   stamped with that fix before it sends anything else, so the node decides exactly one
   fix at a time, as fast as it answers, and the same bag gives the same commands.

Pairing of fix and heading (``--pairing``):

* ``stamp`` (``lockstep: true``), for a recording of the lockstep graph (``agas sitl``):
  the node decides a fix stamped ``t`` with the heading stamped ``t``; the replay waits
  for the command once both were sent, in whichever order the bag has them (the node
  decides its buffered fixes in stamp order, so one still missing its heading holds the
  later ones back, and so does the replay).
* ``latest`` (``lockstep: false``), for a flight's sensor streams (headings at their own
  times): the node decides each fix on arrival with the latest heading it has taken and
  checks stamps against its own clock, and its stale-fix timer reports gaps in the fix
  stream. So the replay makes sure the node has taken everything sent before each fix
  and after each clock tick (every reliable reader acknowledged it, then a
  parameter-service round trip to the node: its executor takes ready subscriptions and
  timers before services): the heading a fix is paired with is the last one logged
  before it in the bag, the node's clock is the fix's log time, and a stale-fix report
  comes at the tick that made it due; the same bag gives the same commands and statuses
  at the same log times. The decision of a fix is the first status after it that is not
  a stale-fix report of the timer. Each decision's status names the heading used; should
  one have used another (seen about once in 60 replays on two loaded cores before ticks
  were synchronized too), the replay starts again from the beginning with a fresh node,
  up to :data:`MAX_ATTEMPTS` times.
* ``auto``: ``stamp`` if the bag holds recorded riser commands, else ``latest``.

``--check`` compares the replayed commands with the recorded ones message for message
(stamp, releases, inputs used and remaining). A lockstep recording may hold a step the
plant re-sent until the graph heard it (a fix and heading repeated with the same stamp,
e.g. step 0 before the guidance's start-up gate opened): it is sent once, and a command
repeated for it (same stamp, same command) counts once on both sides.
"""

from __future__ import annotations

from collections import Counter, deque
from dataclasses import asdict, dataclass, field, replace
import json
import math
import os
from pathlib import Path
import shutil
import signal
import sys
import tempfile
import time
from typing import Any, Callable, IO, Mapping, Sequence

from agas_guidance.guidance_law import riser_text
from agas_guidance.guidance_node import heading_deg_of, HEADING_MESSAGES
from agas_msgs.conventions import (
    listening_qos,
    NAMESPACE,
    QOS_CLOCK,
    QOS_COMMAND,
    QOS_LOCKSTEP,
    QOS_PLAN,
    qualified,
    TOPIC_CLOCK,
    TOPIC_FIX,
    TOPIC_HEADING,
    TOPIC_PLAN,
    TOPIC_RISER_COMMAND,
    TOPIC_STATUS,
)
from agas_msgs.msg import GuidanceStatus, PlannedTrajectory, RiserCommand
from agas_msgs.node_support import EXIT_CONFIG_ERROR, ns_to_stamp, stamp_to_ns
from agas_msgs.node_support import StopSignals
from agas_tools.bag_reader import (
    BagReadError,
    DAMAGE_ERRORS,
    definition_difference,
    directory_type_hashes,
    find_graph_topics,
    format_time,
    parse_definition,
    parse_run_metadata,
    RecordStream,
    resolve_bag_file,
    summarize,
)
from agas_tools.bag_writer import (
    BagWriter,
    message_definition,
    MessageDefinitionError,
    normalize_type_name,
    qos_to_dict,
    RUN_METADATA_NAME,
    type_description_hash,
)
from agas_tools.dds_profile import with_fastdds_profile
from agas_tools.errors import EXIT_FAILED, EXIT_OK, EXIT_USAGE, report, RunFailure
from agas_tools.errors import UsageError
from agas_tools.node_params import check_overrides, parse_assignment
from agas_tools.processes import (
    acquire_domain_id,
    DomainLease,
    isolated_ros_env,
    ManagedProcess,
    ros_environ,
)
from mcap.reader import SeekingReader
from mcap.records import Message
from rcl_interfaces.srv import GetParameters
import rclpy
from rclpy.context import Context
from rclpy.duration import Duration
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.publisher import Publisher
from rclpy.serialization import deserialize_message, serialize_message
from rclpy.signals import SignalHandlerOptions
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import NavSatFix
import yaml

GUIDANCE_MODULE = 'agas_guidance.guidance_node'
GUIDANCE_NAME = 'guidance_controller'
GUIDANCE_PACKAGE = 'agas_guidance'
GUIDANCE_CONFIG = 'config/guidance_controller.yaml'
REPLAY_NODE_NAME = 'bag_replay'

MAX_ATTEMPTS = 3
"""Replays of a bag whose fix and heading the node took out of order (latest pairing)."""
SLOW_ACK_S = 2.0
"""An acknowledgement slower than this, s, means the Fast DDS profile is not in effect."""

FIX_CONTENT_FAULTS = (GuidanceStatus.FAULT_NO_FIX | GuidanceStatus.FAULT_INVALID_FIX
                      | GuidanceStatus.FAULT_FIX_JUMP | GuidanceStatus.FAULT_STAMP_ORDER)
"""Faults of a fix message itself (a decision on a stale stream carries one of them)."""
HEADING_FAULTS = GuidanceStatus.FAULT_NO_HEADING | GuidanceStatus.FAULT_STAMP_ORDER
"""A decision with one of these may not use the heading it was paired with, by design."""
MODE_NAMES = {int(getattr(GuidanceStatus, n)): n[len('MODE_'):].lower().replace('_', ' ')
              for n in dir(GuidanceStatus) if n.startswith('MODE_')}
FAULT_NAMES = {int(getattr(GuidanceStatus, n)): n[len('FAULT_'):].lower().replace('_', ' ')
               for n in dir(GuidanceStatus) if n.startswith('FAULT_') and n != 'FAULT_NONE'}

#: Subscription profile for the node's answers: reliable, deep enough for any burst.
QOS_ANSWERS = listening_qos(QOS_COMMAND)

_MESSAGE_TYPES: dict[str, Any] = {
    TOPIC_FIX: NavSatFix, TOPIC_HEADING: HEADING_MESSAGES['quaternion'],
    TOPIC_PLAN: PlannedTrajectory, TOPIC_RISER_COMMAND: RiserCommand,
}
"""Message type of each replayed relative topic (the heading's depends on the bag)."""

FIX_TYPE_NAME = 'sensor_msgs/msg/NavSatFix'
HEADING_TYPE_NAMES = {'quaternion': 'geometry_msgs/msg/QuaternionStamped',
                      'imu': 'sensor_msgs/msg/Imu', 'compass_hdg': 'std_msgs/msg/Float64'}
"""Bag type name of each heading form the guidance takes (its ``heading_source``)."""
HEADING_SOURCES_BY_TYPE = {name: source for source, name in HEADING_TYPE_NAMES.items()}


class ForeignGraph(RunFailure):
    """Another node (say, one left over from a killed run) answers on the replay's domain."""


class PairingRace(RunFailure):
    """The node decided a fix before it took the heading sent ahead of it (latest pairing)."""


# --------------------------------------------------------------------------- the input


@dataclass(frozen=True)
class BagRecord:
    """One recorded message: its CDR bytes as recorded and the decoded message."""

    relative: str
    log_time_ns: int
    data: bytes
    message: Any

    @property
    def stamp_ns(self) -> int:
        """Header stamp, ns (the log time for a message without header: Float64 headings)."""
        header = getattr(self.message, 'header', None)
        return stamp_to_ns(header.stamp) if header is not None else self.log_time_ns


@dataclass
class ReplayInput:
    """What a replay needs of a bag.

    Attributes:
        path: the bag.
        namespace: the graph namespace of its topics (``/agas``).
        topics: relative graph topic -> topic in the bag.
        sensors: fixes, headings and plans in log-time order.
        commands: the recorded riser commands in log-time order.
        run: the ``agas_run`` metadata (decoded).
        note: what was noticed while reading (a damaged file), or ''.
        heading_source: the form of the headings (the guidance's ``heading_source``).
    """

    path: Path
    namespace: str
    topics: dict[str, str]
    sensors: list[BagRecord]
    commands: list[BagRecord]
    run: dict[str, Any]
    note: str = ''
    heading_source: str = 'quaternion'

    def of(self, relative: str) -> list[BagRecord]:
        """Return the sensor records of one relative topic."""
        return [r for r in self.sensors if r.relative == relative]

    @property
    def has_commands(self) -> bool:
        """Tell whether the bag holds recorded riser commands (a recording of the graph)."""
        return TOPIC_RISER_COMMAND in self.topics


def _check_schema(topic: str, type_name: str, schema_text: str, encoding: str = 'ros2msg',
                  recorded_hash: str = '') -> None:
    """Refuse a topic whose recorded definition means something else than the installed one.

    Whoever wrote the bag (``ros2 bag record``, rosbags, Foxglove, mcap), the texts may
    differ in comments, layout, dependency order and the form of type names. Where the bag
    records the type's RIHS01 hash (channel metadata ``topic_type_hash``, or the directory's
    ``metadata.yaml``) an equal hash accepts it; otherwise both definitions are parsed
    (rosbags' parser) and compared field by field, and the first differing field is named.
    """
    name = normalize_type_name(type_name)
    try:
        installed_text = message_definition(name)
    except MessageDefinitionError as exc:
        raise UsageError(f'{type_name} is not installed: {exc}') from None
    installed_hash = type_description_hash(name)
    if recorded_hash and installed_hash and recorded_hash == installed_hash:
        return
    try:
        recorded = parse_definition(name, schema_text, encoding)
    except ValueError as exc:
        raise UsageError(f"{topic}: the bag's definition cannot be read ({exc})") from None
    difference = definition_difference(name, recorded, parse_definition(name, installed_text))
    if difference is None and recorded_hash and installed_hash:
        difference = f'type hash: recorded {recorded_hash}, installed {installed_hash}'
    if difference is not None:
        raise UsageError(f"{topic}: the bag's {name} differs from the installed one "
                         f'({difference}); it cannot be replayed as recorded')


def load_replay_input(path: str | os.PathLike[str], namespace: str | None = None,
                      fix_topic: str | None = None, heading_topic: str | None = None
                      ) -> ReplayInput:
    """Read the fixes, headings, plans and riser commands of a bag.

    Args:
        path: the ``.mcap`` bag (complete, or without summary: read up to its damage).
        namespace: the graph namespace in the bag; None: found from the topics.
        fix_topic: the bag's NavSatFix topic (None: the graph's, else the only one).
        heading_topic: the bag's heading topic, of any form in
            :data:`HEADING_SOURCES_BY_TYPE` (None: see :func:`sensor_topics`).

    Raises:
        UsageError: if the file is unreadable, holds no fixes, or was recorded with
            other message definitions.
    """
    try:
        hashes = directory_type_hashes(path)
        path = resolve_bag_file(path)
        info = summarize(path)
    except BagReadError as exc:
        raise UsageError(str(exc)) from None
    bag_topics = {t.name: t.type_name for t in info.topics}
    names = find_graph_topics(bag_topics, namespace)
    heading_source = sensor_topics(path, bag_topics, names, namespace, fix_topic,
                                   heading_topic)
    fix_name = names[TOPIC_FIX]
    graph_ns = (fix_name[:-len('/' + TOPIC_FIX)] or '/') if fix_name.endswith(
        '/' + TOPIC_FIX) else (namespace or NAMESPACE)
    types = {**_MESSAGE_TYPES, TOPIC_HEADING: HEADING_MESSAGES[heading_source]}
    wanted = {names[r]: r for r in types if r in names}
    records: list[BagRecord] = []
    checked: set[int] = set()
    note = ''
    try:
        if info.indexed:
            with open(path, 'rb') as stream:
                reader = SeekingReader(stream)
                for schema, channel, message in reader.iter_messages(
                        topics=sorted(wanted), log_time_order=True):
                    relative = wanted[channel.topic]
                    records.append(_record(relative, types[relative], message, schema,
                                           channel, checked, hashes))
        else:
            raw = RecordStream(path)
            for item in raw:
                if not isinstance(item, Message):
                    continue
                channel = raw.bag.channels.get(item.channel_id)
                if channel is None or channel.topic not in wanted:
                    continue
                relative = wanted[channel.topic]
                records.append(_record(relative, types[relative], item,
                                       raw.bag.schemas.get(channel.schema_id), channel,
                                       checked, hashes))
            records.sort(key=lambda r: r.log_time_ns)
            note = f'{path} is incomplete ({raw.bag.error}); replaying what was read'
    except DAMAGE_ERRORS + (OSError,) as exc:
        raise UsageError(f'{path}: cannot read: {exc} (a damaged bag: agas bag recover '
                         f'{path} OUT.mcap keeps what is intact)') from None
    run = parse_run_metadata(info.metadata.get(RUN_METADATA_NAME, {}))
    return ReplayInput(path, graph_ns, names,
                       [r for r in records if r.relative != TOPIC_RISER_COMMAND],
                       [r for r in records if r.relative == TOPIC_RISER_COMMAND], run, note,
                       heading_source)


def sensor_topics(path: Path, bag_topics: Mapping[str, str], names: dict[str, str],
                  namespace: str | None, fix_topic: str | None, heading_topic: str | None
                  ) -> str:
    """Choose the fix and heading topics of a bag (into ``names``); return the heading form.

    The GPS: ``fix_topic``, else the graph's, else the bag's only NavSatFix topic. The
    compass: ``heading_topic``, else the graph's, else the bag's only QuaternionStamped or
    Imu topic, or a Float64 topic whose name ends in ``compass_hdg`` (MAVROS); a bag
    without one is replayed without headings (the node reports "no heading").

    Raises:
        UsageError: a named topic missing or of the wrong type, no fix topic, or several
            candidates and none named.
    """
    def listed(topics: Sequence[str]) -> str:
        return ', '.join(f'{t} ({bag_topics[t]})' for t in topics) or 'none'

    fixes = sorted(t for t, ty in bag_topics.items() if ty == FIX_TYPE_NAME)
    if fix_topic is not None:
        if bag_topics.get(fix_topic) != FIX_TYPE_NAME:
            raise UsageError(f'--fix-topic {fix_topic}: not a {FIX_TYPE_NAME} topic of '
                             f'{path} (its NavSatFix topics: {", ".join(fixes) or "none"})')
        names[TOPIC_FIX] = fix_topic
    elif TOPIC_FIX not in names:
        if not fixes:
            where = qualified(TOPIC_FIX, namespace or NAMESPACE)
            raise UsageError(f'{path}: no GPS fixes in the bag ({FIX_TYPE_NAME} on '
                             f'{where} or */{TOPIC_FIX}, or any one NavSatFix topic)')
        if len(fixes) > 1:
            raise UsageError(f'{path} has several NavSatFix topics ({", ".join(fixes)}); '
                             'choose one with --fix-topic')
        names[TOPIC_FIX] = fixes[0]
    if heading_topic is not None:
        if bag_topics.get(heading_topic) not in HEADING_SOURCES_BY_TYPE:
            kinds = [t for t, ty in bag_topics.items() if ty in HEADING_SOURCES_BY_TYPE]
            raise UsageError(f'--heading-topic {heading_topic}: not a heading topic of '
                             f'{path} (one of {", ".join(HEADING_SOURCES_BY_TYPE)}; the bag '
                             f'has: {listed(sorted(kinds))})')
        names[TOPIC_HEADING] = heading_topic
    elif TOPIC_HEADING not in names:
        mavros_hdg = HEADING_TYPE_NAMES['compass_hdg']
        headings = sorted(t for t, ty in bag_topics.items()
                          if HEADING_SOURCES_BY_TYPE.get(ty) in ('quaternion', 'imu')
                          or (ty == mavros_hdg and t.endswith('compass_hdg')))
        if len(headings) > 1:
            raise UsageError(f'{path} has several heading topics ({listed(headings)}); '
                             'choose one with --heading-topic')
        if headings:
            names[TOPIC_HEADING] = headings[0]
    if TOPIC_HEADING not in names:
        return 'quaternion'
    return HEADING_SOURCES_BY_TYPE[bag_topics[names[TOPIC_HEADING]]]


def _record(relative: str, msg_type: Any, message: Message, schema: Any, channel: Any,
            checked: set[int], hashes: Mapping[str, str] | None = None) -> BagRecord:
    """Decode one raw message of a graph topic (its schema checked once per channel).

    ``hashes``: topic -> recorded type hash of a bag directory's metadata.yaml.
    """
    if channel.id not in checked:
        if schema is None:
            raise UsageError(f'{channel.topic}: the bag has no schema for this channel')
        recorded_hash = (dict(channel.metadata).get('topic_type_hash', '')
                         or (hashes or {}).get(channel.topic, ''))
        _check_schema(channel.topic, schema.name, schema.data.decode('utf-8', 'replace'),
                      schema.encoding, recorded_hash)
        checked.add(channel.id)
    try:
        decoded = deserialize_message(bytes(message.data), msg_type)
    except Exception as exc:  # rclpy raises plain exceptions for bad CDR
        raise UsageError(f'{channel.topic}: message at log time {message.log_time} does '
                         f'not decode: {exc}') from None
    return BagRecord(relative, int(message.log_time), bytes(message.data), decoded)


def choose_pairing(requested: str, has_commands: bool, heading_source: str = 'quaternion'
                   ) -> tuple[str, str]:
    """Resolve ``--pairing`` to 'stamp' or 'latest'; return it with the reason.

    Raises:
        UsageError: for ``stamp`` with Float64 headings (they carry no stamp).
    """
    unstamped = heading_source == 'compass_hdg'
    if requested == 'stamp':
        if unstamped:
            raise UsageError('--pairing stamp: the std_msgs/Float64 headings of the bag carry '
                             'no stamp to pair a fix with; use --pairing latest')
        return 'stamp', 'as asked (--pairing stamp)'
    if requested == 'latest':
        return 'latest', 'as asked (--pairing latest)'
    if unstamped:
        return 'latest', ('the headings (std_msgs/Float64) carry no stamp: each fix with '
                          'the latest heading, as in flight')
    if has_commands:
        return 'stamp', ('the bag holds recorded riser commands (a lockstep graph '
                         'recording): each fix with the heading of its stamp')
    return 'latest', ('the bag holds only sensor streams: each fix with the latest '
                      'heading, as in flight')


# --------------------------------------------------------------------------- parameters


def guidance_config_file() -> Path:
    """Find the guidance node's default parameter file (installed share, else source tree).

    Raises:
        UsageError: if neither exists.
    """
    try:
        from ament_index_python.packages import get_package_share_directory
        path = Path(get_package_share_directory(GUIDANCE_PACKAGE)) / GUIDANCE_CONFIG
        if path.is_file():
            return path
    except (ImportError, LookupError, ValueError):
        pass
    source = Path(__file__).resolve().parents[2] / GUIDANCE_PACKAGE / GUIDANCE_CONFIG
    if source.is_file():
        return source
    raise UsageError(f'cannot find {GUIDANCE_PACKAGE}/{GUIDANCE_CONFIG}: source '
                     'scripts/env.sh (or run bash scripts/setup.sh)')


def guidance_defaults(config_file: Path) -> dict[str, Any]:
    """Read the ``ros__parameters`` of the guidance node's parameter file."""
    try:
        data = yaml.safe_load(config_file.read_text(encoding='utf-8')) or {}
        return dict(next(iter(data.values()))['ros__parameters'])
    except (OSError, yaml.YAMLError, StopIteration, KeyError, TypeError, AttributeError):
        raise UsageError(f'{config_file}: not a ROS parameter file') from None


def parse_parameter(text: str) -> tuple[str, Any]:
    """Parse a ``--param NAME:=VALUE`` (the grammar of :mod:`agas_tools.node_params`)."""
    return parse_assignment(text, '--param')


REPLAY_PARAMETERS = {
    'sensor_qos': 'reliable',    # nothing the replay sends may be dropped
    'use_sim_time': True,        # the bag's clock
    'checkpoint_file': '',       # a fresh node: neither resume from nor write a checkpoint
    'wait_for_subscribers': 0,   # the replay is the only command subscriber
}
"""What the replay sets on its guidance node besides ``lockstep`` (overrides still win)."""

_NOT_FROM_THE_RUN = set(REPLAY_PARAMETERS) | {'lockstep', 'fix_topic', 'heading_source',
                                              'heading_topic'}


def guidance_parameters(pairing: str, defaults: Mapping[str, Any], run: Mapping[str, Any],
                        overrides: Mapping[str, Any], heading_source: str = 'quaternion'
                        ) -> dict[str, Any]:
    """Return the parameters of the replay's guidance node, on top of its parameter file.

    Precedence, lowest first: the bag's ``agas_run`` ``guidance_parameters`` (the
    guidance-law and data-check values the recording was made with, when the recorder
    was told them), the pairing (``lockstep``) with :data:`REPLAY_PARAMETERS` and the
    heading form (``heading_source``, on the graph's heading topic), then ``overrides``.

    Raises:
        UsageError: if an override names a parameter the node does not have.
    """
    known = set(defaults) | {'use_sim_time'}
    unknown = sorted(set(overrides) - known)
    if unknown:
        raise UsageError(f'unknown guidance parameter(s) {unknown}; the node has: '
                         f'{", ".join(sorted(known))}')
    overrides = check_overrides(overrides, {**defaults, 'use_sim_time': True}, '--param')
    params: dict[str, Any] = {}
    recorded = run.get('guidance_parameters')
    if isinstance(recorded, Mapping):
        params.update({k: v for k, v in recorded.items()
                       if k in defaults and k not in _NOT_FROM_THE_RUN})
    params.update(lockstep=pairing == 'stamp', **REPLAY_PARAMETERS)
    # The replay sends the bag's headings, whatever their form, on the graph's topic.
    params.update(heading_source=heading_source, heading_topic=TOPIC_HEADING)
    params.update(overrides)
    return params


# --------------------------------------------------------------------------- commands


def format_stamp(stamp_ns: int) -> str:
    """Format a stamp: seconds for sim time, a UTC date and time for wall-clock stamps."""
    return format_time(stamp_ns, sim_suffix='')


@dataclass(frozen=True)
class CommandFields:
    """The fields of a RiserCommand that --check compares."""

    stamp_ns: int
    release: tuple[bool, bool, bool, bool]
    inputs_used: int
    inputs_remaining: int

    @classmethod
    def of(cls, msg: RiserCommand) -> CommandFields:
        """Fields of a message."""
        return cls(stamp_to_ns(msg.header.stamp),
                   (bool(msg.release_a), bool(msg.release_b), bool(msg.release_c),
                    bool(msg.release_d)),
                   int(msg.inputs_used), int(msg.inputs_remaining))

    @property
    def letters(self) -> str:
        """Give the released risers' letters, 'none' for none."""
        return riser_text(self.release)

    def __str__(self) -> str:
        return (f't {format_stamp(self.stamp_ns)}  released {self.letters:<2}  inputs_used '
                f'{self.inputs_used}  inputs_remaining {self.inputs_remaining}')


@dataclass(frozen=True)
class CommandDifference:
    """One position of the command sequences where recorded and replayed differ."""

    index: int
    recorded: CommandFields | None
    replayed: CommandFields | None

    def lines(self) -> list[str]:
        """Describe the difference in three lines."""
        stamp = (self.recorded or self.replayed)
        assert stamp is not None
        return [f'first difference: command #{self.index + 1} (stamp '
                f'{format_stamp(stamp.stamp_ns)})',
                f'  recorded:  {self.recorded if self.recorded else "(none)"}',
                f'  replayed:  {self.replayed if self.replayed else "(none)"}']

    def to_dict(self) -> dict[str, Any]:
        """JSON form."""
        def one(c: CommandFields | None) -> dict[str, Any] | None:
            return None if c is None else {**asdict(c), 'release': list(c.release)}
        return {'index': self.index, 'recorded': one(self.recorded),
                'replayed': one(self.replayed)}


def collapse_repeats(commands: Sequence[CommandFields]) -> list[CommandFields]:
    """Drop each command equal to the one before it (the answer to a re-sent step)."""
    return [c for i, c in enumerate(commands) if i == 0 or c != commands[i - 1]]


def compare_commands(recorded: Sequence[CommandFields], replayed: Sequence[CommandFields]
                     ) -> list[CommandDifference]:
    """Compare two command sequences position by position (a missing one is a difference)."""
    differences = []
    for index in range(max(len(recorded), len(replayed))):
        a = recorded[index] if index < len(recorded) else None
        b = replayed[index] if index < len(replayed) else None
        if a != b:
            differences.append(CommandDifference(index, a, b))
    return differences


def _counts(counter: Counter[str]) -> str:
    return ' | '.join(f'{name} {count}' for name, count in counter.most_common()) or '-'


def release_counts(commands: Sequence[CommandFields]) -> Counter[str]:
    """How often each set of risers was commanded released ('none' for none)."""
    return Counter(c.letters for c in commands)


def fault_counts(statuses: Sequence[GuidanceStatus]) -> Counter[str]:
    """In how many statuses each fault bit was set."""
    faults: Counter[str] = Counter()
    for status in statuses:
        for bit, name in FAULT_NAMES.items():
            if int(status.faults) & bit:
                faults[name] += 1
    return faults


def command_table(commands: Sequence[CommandFields], statuses: Sequence[GuidanceStatus]
                  ) -> list[str]:
    """Summarize what the node commanded: commands, releases, inputs, modes, faults."""
    lines = []
    if commands:
        lines.append(f'  commands   {len(commands)}, t {format_stamp(commands[0].stamp_ns)} .. '
                     f'{format_stamp(commands[-1].stamp_ns)}')
        lines.append(f'  releases   {_counts(release_counts(commands))}')
        last = commands[-1]
        budget = ('budget not enforced' if last.inputs_remaining < 0
                  else f'{last.inputs_remaining} left in the budget')
        lines.append(f'  inputs     {last.inputs_used} used ({budget})')
    else:
        lines.append('  commands   0')
    modes = Counter(MODE_NAMES.get(int(s.mode), f'mode {s.mode}') for s in statuses)
    lines.append(f'  modes      {_counts(modes)}  ({len(statuses)} statuses)')
    faults = fault_counts(statuses)
    lines.append(f'  faults     {_counts(faults) if faults else "none"}')
    return lines


# --------------------------------------------------------------------------- the run


@dataclass(frozen=True)
class ReplayOptions:
    """What ``agas replay`` was asked to do.

    Attributes:
        bag: the bag to replay.
        check: compare the replayed commands with the recorded ones.
        out: MCAP bag to write (inputs sent, commands and statuses received), or None.
        json_path: result file, or None.
        plan_file: plan JSON/YAML to use instead of the bag's plan, or None.
        pairing: 'auto', 'stamp' or 'latest'.
        parameters: guidance parameter overrides.
        namespace: graph namespace in the bag (None: found from the topics).
        fix_topic: the bag's NavSatFix topic (None: found, see :func:`sensor_topics`).
        heading_topic: the bag's heading topic (None: found).
        timeout_s: wall seconds to wait for one answer of the node.
        progress_period_s: wall seconds between progress lines.
        overwrite: replace ``out`` if it exists.
        log_dir: where the guidance node's log goes (default: a temporary directory).
    """

    bag: Path
    check: bool = False
    out: Path | None = None
    json_path: Path | None = None
    plan_file: Path | None = None
    pairing: str = 'auto'
    parameters: Mapping[str, Any] = field(default_factory=dict)
    namespace: str | None = None
    fix_topic: str | None = None
    heading_topic: str | None = None
    timeout_s: float = 10.0
    progress_period_s: float = 2.0
    overwrite: bool = False
    log_dir: Path | None = None


@dataclass
class ReplayResult:
    """Outcome of a replay (the ``--json`` content)."""

    bag: str
    ok: bool = False
    message: str = ''
    pairing: str = ''
    pairing_reason: str = ''
    parameters: dict[str, Any] = field(default_factory=dict)
    fixes: int = 0
    headings: int = 0
    plans: int = 0
    commands: int = 0
    statuses: int = 0
    checked: bool = False
    recorded_commands: int = 0
    unpaired_fixes: int = 0
    resent_skipped: int = 0
    pairing_mismatches: int = 0
    differences: int = 0
    first_difference: dict[str, Any] | None = None
    inputs_used: int | None = None
    releases: dict[str, int] = field(default_factory=dict)
    modes: dict[str, int] = field(default_factory=dict)
    faults: dict[str, int] = field(default_factory=dict)
    wall_s: float = math.nan
    replay_wall_s: float = math.nan
    out: str | None = None

    def to_json(self) -> str:
        """JSON text; NaN becomes null."""
        data = {k: (None if isinstance(v, float) and not math.isfinite(v) else v)
                for k, v in asdict(self).items()}
        return json.dumps(data, indent=1) + '\n'


class ReplayNode(Node):
    """Publishes the bag's streams and /clock; takes the node's commands and statuses."""

    def __init__(self, context: Context, namespace: str, guidance_name: str,
                 on_answer: Callable[[str, bytes], None],
                 heading_type: Any = HEADING_MESSAGES['quaternion']) -> None:
        super().__init__(REPLAY_NODE_NAME, namespace=namespace, context=context,
                         start_parameter_services=False)
        self.guidance_name = guidance_name
        self.clock_pub = self.create_publisher(Clock, TOPIC_CLOCK, QOS_CLOCK)
        self.pubs: dict[str, Publisher] = {
            TOPIC_FIX: self.create_publisher(NavSatFix, TOPIC_FIX, QOS_LOCKSTEP),
            TOPIC_HEADING: self.create_publisher(heading_type, TOPIC_HEADING, QOS_LOCKSTEP),
            TOPIC_PLAN: self.create_publisher(PlannedTrajectory, TOPIC_PLAN, QOS_PLAN),
        }
        self.command_sub = self.create_subscription(
            RiserCommand, TOPIC_RISER_COMMAND,
            lambda data: on_answer(TOPIC_RISER_COMMAND, data), QOS_ANSWERS, raw=True)
        self.status_sub = self.create_subscription(
            GuidanceStatus, TOPIC_STATUS, lambda data: on_answer(TOPIC_STATUS, data),
            QOS_ANSWERS, raw=True)
        self.parameters_client = self.create_client(
            GetParameters, f'{guidance_name}/get_parameters')

    def graph_ready(self) -> bool:
        """Tell whether the guidance node is matched on every stream and serves parameters."""
        return (all(p.get_subscription_count() > 0 for p in self.pubs.values())
                and self.command_sub.get_publisher_count() > 0
                and self.status_sub.get_publisher_count() > 0
                and self.parameters_client.service_is_ready())


class Replayer:
    """One replay (see the module docstring); :meth:`run` always stops the node it started."""

    def __init__(self, options: ReplayOptions, out: IO[str] | None = None, attempt: int = 1,
                 stop: StopSignals | None = None) -> None:
        self.options = options
        self.out = out if out is not None else sys.stdout
        self.attempt = attempt
        # Ctrl-C / SIGTERM: KeyboardInterrupt, but never inside a spin (see StopSignals).
        self.stop = stop if stop is not None else StopSignals(raise_outside_spin=True)
        self.lease: DomainLease | None = None
        self._domain_id = -1
        # Its own name: the replay talks to this node, not to one of the same name that a
        # killed run may have left on the domain.
        self.guidance_name = f'{GUIDANCE_NAME}_replay_{os.getpid()}'
        self.t0_s = time.monotonic()
        self.guidance: ManagedProcess | None = None
        self.writer: BagWriter | None = None
        self._channels: dict[str, int] = {}
        self._held_commands: deque[tuple[bytes, int, int, None]] = deque()
        self._held_statuses: deque[tuple[bytes, int, int, GuidanceStatus]] = deque()
        self.node: ReplayNode | None = None
        self.executor: SingleThreadedExecutor | None = None
        self.clock_ns: int | None = None
        self._unsynced: set[str] = set()
        self.commands: list[CommandFields] = []
        self.statuses: list[GuidanceStatus] = []
        # WAITING statuses among statuses[:i + 1] (those come without a command).
        self._waiting_through: list[int] = []
        self._got_commands: Counter[int] = Counter()
        self._got_statuses: Counter[int] = Counter()
        self._want_commands: Counter[int] = Counter()
        self._want_statuses: Counter[int] = Counter()
        self._last_decided_ns: int | None = None
        self._pending_fixes: set[int] = set()
        self._headings_sent: set[int] = set()
        self.pairing = 'stamp'
        self.differences: list[CommandDifference] = []
        self._heading_deg: dict[int, float] = {}
        self._latest_heading_deg = math.nan
        self.pairing_mismatches = 0
        self._slow_ack_noted = False

    def say(self, text: str) -> None:
        """One line on stdout."""
        print(text, file=self.out, flush=True)

    # -------------------------------------------------------------- set-up

    def _prepare(self, result: ReplayResult
                 ) -> tuple[ReplayInput, PlannedTrajectory | None, dict[str, Any]]:
        opts = self.options
        data = load_replay_input(opts.bag, opts.namespace, opts.fix_topic, opts.heading_topic)
        if data.note:
            self.say(f'note: {data.note}')
        if opts.check and not data.has_commands:
            raise UsageError(f'--check: {opts.bag} holds no recorded riser commands '
                             f'({qualified(TOPIC_RISER_COMMAND, data.namespace)}), so '
                             'there is nothing to compare against; replay it without '
                             '--check to see what guidance would have commanded')
        self.pairing, reason = choose_pairing(opts.pairing, data.has_commands,
                                              data.heading_source)
        plan_msg = None
        if opts.plan_file is not None:
            from agas_guidance.plan_messages import read_plan_file  # noqa: PLC0415
            try:
                record = read_plan_file(opts.plan_file)
            except OSError as exc:
                raise UsageError(f'--plan {opts.plan_file}: cannot read: '
                                 f'{exc.strerror}') from None
            except ValueError as exc:
                raise UsageError(f'--plan: {exc}') from None
            first_ns = data.sensors[0].log_time_ns if data.sensors else 0
            plan_msg = record.to_msg(stamp=ns_to_stamp(max(0, first_ns)))
            if data.of(TOPIC_PLAN):
                self.say(f"note: using the plan of {opts.plan_file}, not the bag's")
        elif not data.of(TOPIC_PLAN):
            raise UsageError(f'{opts.bag} holds no plan '
                             f'({qualified(TOPIC_PLAN, data.namespace)}); give one with '
                             '--plan FILE (a plan JSON/YAML as the planner node writes)')
        params = guidance_parameters(self.pairing, guidance_defaults(guidance_config_file()),
                                     data.run, opts.parameters, data.heading_source)
        result.pairing, result.pairing_reason, result.parameters = self.pairing, reason, params
        result.recorded_commands = len(data.commands)
        return data, plan_msg, params

    def _start_guidance(self, env: Mapping[str, str], namespace: str,
                        params: Mapping[str, Any], work: Path) -> None:
        params_file = work / 'guidance_replay.yaml'
        params_file.write_text(yaml.safe_dump({'/**': {'ros__parameters': dict(params)}},
                                              sort_keys=False), encoding='utf-8')
        cmd = [sys.executable, '-m', GUIDANCE_MODULE, '--ros-args', '-r', f'__ns:={namespace}',
               '-r', f'__node:={self.guidance_name}', '--params-file',
               str(guidance_config_file()), '--params-file', str(params_file)]
        self.guidance = ManagedProcess(GUIDANCE_NAME, cmd, env,
                                       log_path=work / f'{GUIDANCE_NAME}.log')

    def _check_alone(self) -> None:
        """Refuse a domain on which some other node listens to the fixes or commands.

        Checked at the start and at every synchronization: a node left over from a killed
        run may be discovered only a few seconds after the replay began.
        """
        assert self.node is not None
        domain_id = self._domain_id
        counts = (self.node.pubs[TOPIC_FIX].get_subscription_count(),
                  self.node.command_sub.get_publisher_count(),
                  self.node.status_sub.get_publisher_count())
        others = sorted(f'{ns.rstrip("/")}/{name}' for name, ns
                        in self.node.get_node_names_and_namespaces()
                        if name not in (REPLAY_NODE_NAME, self.guidance_name))
        if counts != (1, 1, 1) or others:
            names = others or ['(unnamed)']
            raise ForeignGraph(f'ROS domain {domain_id} is in use by other nodes too '
                               f'({", ".join(names)}): a process left over from another run?')

    def _check_guidance(self) -> None:
        assert self.guidance is not None
        code = self.guidance.poll()
        if code is None:
            return
        tail = self.guidance.log_tail(8)
        if code == EXIT_CONFIG_ERROR:
            last = tail.splitlines()[-1] if tail else 'refused to start'
            raise UsageError(f'the guidance node refused its parameters: {last}')
        indented = '\n'.join('    ' + line for line in tail.splitlines()) or '    (none)'
        raise RunFailure(f'the guidance node (pid {self.guidance.pid}) exited with code '
                         f'{code}; last log lines:\n{indented}')

    def _wait(self, condition: Callable[[], bool], what: str) -> None:
        """Spin until condition() holds; RunFailure if the node dies or on timeout."""
        assert self.executor is not None
        deadline = time.monotonic() + self.options.timeout_s
        while not condition():
            self._check_guidance()
            if time.monotonic() > deadline:
                raise RunFailure(f'timed out after {self.options.timeout_s:g} s waiting '
                                 f'for {what}')
            self.stop.spin_once(self.executor, 0.05)

    # -------------------------------------------------------------- output bag

    def _open_out(self, namespace: str, run: Mapping[str, Any], heading_source: str) -> None:
        opts = self.options
        if opts.out is None:
            return
        metadata = {'source': 'agas replay', 'replayed_bag': str(opts.bag),
                    'pairing': self.pairing}
        if 'seed' in run:
            metadata['seed'] = run['seed']
        try:
            self.writer = BagWriter(opts.out, run=metadata, overwrite=opts.overwrite)
        except FileExistsError:
            raise UsageError(f'{opts.out} exists (use --force to overwrite it)') from None
        except OSError as exc:
            raise UsageError(f'cannot write {opts.out}: {exc.strerror}') from None
        topics = ((TOPIC_CLOCK, 'rosgraph_msgs/msg/Clock', QOS_CLOCK),
                  (TOPIC_PLAN, 'agas_msgs/msg/PlannedTrajectory', QOS_PLAN),
                  (TOPIC_FIX, 'sensor_msgs/msg/NavSatFix', QOS_LOCKSTEP),
                  (TOPIC_HEADING, HEADING_TYPE_NAMES[heading_source], QOS_LOCKSTEP),
                  (TOPIC_RISER_COMMAND, 'agas_msgs/msg/RiserCommand', QOS_COMMAND),
                  (TOPIC_STATUS, 'agas_msgs/msg/GuidanceStatus', QOS_COMMAND))
        for relative, type_name, qos in topics:
            self._channels[relative] = self.writer.add_topic(
                qualified(relative, namespace), type_name, offered_qos=[qos_to_dict(qos)])

    def _write(self, relative: str, data: bytes, stamp_ns: int) -> None:
        if self.writer is not None:
            self.writer.write(self._channels[relative], data, self.clock_ns or 0, stamp_ns)

    def _hold_answer(self, relative: str, data: bytes, stamp_ns: int,
                     status: GuidanceStatus | None = None) -> None:
        """Keep an answer of the node for the output bag until its commit is complete."""
        if self.writer is None:
            return
        item = (data, stamp_ns, self.clock_ns or 0, status)
        (self._held_commands if relative == TOPIC_RISER_COMMAND
         else self._held_statuses).append(item)

    def _write_answers(self, final: bool = False) -> None:
        """Write the node's complete commits (a command, then its status) held so far.

        Commands and statuses come from two writers, so they do not arrive in the order of
        the node's commits; they are paired here in their writers' order (a WAITING status
        has no command). A commit is logged at the replay clock it arrived at, but a report
        of the node's stale-fix timer at its own stamp (the tick that made it due), so the
        same bag gives the same output file however the answers were delayed.
        """
        while self._held_statuses:
            data, stamp_ns, received_ns, status = self._held_statuses[0]
            assert status is not None
            waiting = int(status.mode) == GuidanceStatus.MODE_WAITING
            if not waiting and not self._held_commands:
                break  # its command is still on its way
            self._held_statuses.popleft()
            log_ns = stamp_ns if _is_timer_report(status) else received_ns
            if not waiting:
                c_data, c_stamp_ns, _received, _none = self._held_commands.popleft()
                self._write_at(TOPIC_RISER_COMMAND, c_data, log_ns, c_stamp_ns)
            self._write_at(TOPIC_STATUS, data, log_ns, stamp_ns)
        if final:
            for data, stamp_ns, received_ns, _none in self._held_commands:
                self._write_at(TOPIC_RISER_COMMAND, data, received_ns, stamp_ns)
            self._held_commands.clear()

    def _write_at(self, relative: str, data: bytes, log_ns: int, stamp_ns: int) -> None:
        assert self.writer is not None
        self.writer.write(self._channels[relative], data, log_ns, stamp_ns)

    # -------------------------------------------------------------- sending

    def _set_clock(self, t_ns: int) -> None:
        """Publish /clock = t_ns if it moves the clock forward."""
        assert self.node is not None
        if self.clock_ns is not None and t_ns <= self.clock_ns:
            return
        if self.pairing == 'latest' and self._unsynced - {TOPIC_CLOCK}:
            # What was sent at the old tick (a heading after the fix of its step) is taken
            # at that tick: the node stamps a Float64 heading with its clock and ages every
            # heading from its receive time, and takes a waiting /clock before it.
            self._sync()
        self._write_answers()
        self.clock_ns = t_ns
        msg = Clock(clock=ns_to_stamp(max(0, t_ns)))
        self.node.clock_pub.publish(msg)
        self._unsynced.add(TOPIC_CLOCK)
        self._write(TOPIC_CLOCK, serialize_message(msg), t_ns)
        if self.pairing == 'latest':
            # The node checks stamps against its clock (its /clock subscription is best
            # effort, depth 1) and runs a stale-fix timer on it: one tick at a time, taken
            # (and the timer run) before anything else is sent.
            self._sync(rounds=2)

    def _send(self, relative: str, data: bytes, stamp_ns: int) -> None:
        assert self.node is not None
        self.node.pubs[relative].publish(data)
        self._unsynced.add(relative)
        self._write(relative, data, stamp_ns)

    def _sync(self, rounds: int = 1) -> None:
        """Return once the node has taken everything sent so far (see the module docstring).

        Acknowledgements are awaited for the plan and, with latest pairing, the headings
        (whose order before the next fix matters); with stamp pairing the node pairs by
        stamp, and the service round trip alone keeps /clock ahead of the next fix.

        Args:
            rounds: service round trips; after a clock tick two: the first has the node
                take the tick, the second runs the timer the tick made due.
        """
        assert self.node is not None
        ordered = {TOPIC_PLAN, TOPIC_HEADING} if self.pairing == 'latest' else {TOPIC_PLAN}
        timeout = Duration(seconds=self.options.timeout_s)
        for relative in sorted(self._unsynced & ordered):
            start_s = time.monotonic()
            if not self.node.pubs[relative].wait_for_all_acked(timeout):
                self._check_guidance()
                raise RunFailure(f'the guidance node did not acknowledge {relative} '
                                 f'within {self.options.timeout_s:g} s')
            if time.monotonic() - start_s > SLOW_ACK_S and not self._slow_ack_noted:
                self._slow_ack_noted = True
                self.say('note: DDS acknowledgements take seconds in this process (the '
                         "replay's Fast DDS profile is read once per process: was DDS started "
                         'before?); run `agas replay` as its own process to replay fast')
        self._unsynced.clear()
        self._check_alone()
        for _ in range(rounds):
            future = self.node.parameters_client.call_async(GetParameters.Request(names=[]))
            self._wait(future.done, 'the guidance node to take the messages sent')

    def _on_answer(self, relative: str, data: bytes) -> None:
        if relative == TOPIC_RISER_COMMAND:
            command = CommandFields.of(deserialize_message(data, RiserCommand))
            self.commands.append(command)
            self._got_commands[command.stamp_ns] += 1
            self._hold_answer(relative, data, command.stamp_ns)
        else:
            status = deserialize_message(data, GuidanceStatus)
            self.statuses.append(status)
            waiting = int(status.mode) == GuidanceStatus.MODE_WAITING
            self._waiting_through.append(
                (self._waiting_through[-1] if self._waiting_through else 0) + waiting)
            stamp_ns = stamp_to_ns(status.header.stamp)
            self._got_statuses[stamp_ns] += 1
            self._hold_answer(relative, data, stamp_ns, status)

    def _check_pairing(self, status: GuidanceStatus, expected_deg: float) -> bool:
        """Count a decision that used another heading than the one it was paired with.

        A decision without a heading, or with a heading fault (a heading refused as NaN,
        out of order or stale), is not a pairing error: the error is a decision with an
        older heading than the one sent ahead of its fix. Returns True if the pairing held.
        """
        if (int(status.faults) & HEADING_FAULTS or math.isnan(status.heading_deg)
                or _same_heading(expected_deg, status.heading_deg)):
            return True
        self.pairing_mismatches += 1
        return False

    def _expect_decision(self, stamp_ns: int) -> None:
        """Wait for the command and status stamped with a fix (stamp pairing)."""
        self._last_decided_ns = stamp_ns
        self._want_commands[stamp_ns] += 1
        self._want_statuses[stamp_ns] += 1
        self._wait(lambda: (self._got_commands[stamp_ns] >= self._want_commands[stamp_ns]
                            and self._got_statuses[stamp_ns] >= self._want_statuses[stamp_ns]),
                   f'the riser command and status of the fix stamped {format_stamp(stamp_ns)}')
        status = next(s for s in reversed(self.statuses)
                      if stamp_to_ns(s.header.stamp) == stamp_ns)
        self._check_pairing(status, self._heading_deg.get(stamp_ns, math.nan))

    def _expect_latest_decision(self, stamp_ns: int, first_status: int) -> None:
        """Wait for the decision of a fix just sent (latest pairing, hardware semantics).

        Every fix is decided (one command, then one status); between fixes the node's
        stale-fix timer may commit reports of its own, stamped with its clock. The decision
        is the first status after ``first_status`` that is not such a report and carries
        the fix's stamp, or the receive time for a fix refused for its stamp.
        """
        found: list[int] = []

        def decided() -> bool:
            if not found:
                for index in range(first_status, len(self.statuses)):
                    status = self.statuses[index]
                    if _is_timer_report(status):
                        continue
                    if (stamp_to_ns(status.header.stamp) == stamp_ns
                            or int(status.faults) & GuidanceStatus.FAULT_STAMP_ORDER):
                        found.append(index)
                        break
            if not found:
                return False
            # Each status comes with a command published just before it, but for a WAITING
            # status (no plan flown yet).
            return len(self.commands) >= found[0] + 1 - self._waiting_through[found[0]]

        self._wait(decided, f'the decision of the fix stamped {format_stamp(stamp_ns)}')
        if not self._check_pairing(self.statuses[found[0]], self._latest_heading_deg):
            raise PairingRace(f'the node decided the fix stamped {format_stamp(stamp_ns)} '
                              'before it took the heading sent ahead of it')

    def _fix_sent(self, stamp_ns: int, first_status: int) -> None:
        """Wait for the answers the node owes once a fix was sent (none for an old stamp)."""
        if self.pairing == 'latest':
            self._expect_latest_decision(stamp_ns, first_status)
            return
        last = self._last_decided_ns
        if last is not None and stamp_ns == last:
            self._want_commands[stamp_ns] += 1  # a re-sent step: the same command again
            self._wait(lambda: self._got_commands[stamp_ns] >= self._want_commands[stamp_ns],
                       f'the repeated command of the fix stamped {format_stamp(stamp_ns)}')
        elif last is not None and stamp_ns < last:
            return  # older than a decision: the node ignores it
        else:
            self._pending_fixes.add(stamp_ns)
            self._decide_pending()

    def _heading_sent(self, stamp_ns: int, msg: Any) -> None:
        heading_deg = heading_deg_of(msg)  # what the node takes from it
        self._latest_heading_deg = heading_deg
        if self.pairing != 'stamp':
            return
        if self._last_decided_ns is not None and stamp_ns <= self._last_decided_ns:
            return  # older than a decision: the node ignores it
        self._heading_deg[stamp_ns] = heading_deg
        self._headings_sent.add(stamp_ns)
        self._decide_pending()

    def _decide_pending(self) -> None:
        """Wait for the decisions of the buffered fixes that have their heading (stamp pairing).

        The node decides its buffered fixes in stamp order and stops at the first one whose
        heading it does not hold yet, so a fix waiting for its heading holds back the later
        ones too.
        """
        for stamp_ns in sorted(self._pending_fixes):
            if stamp_ns not in self._headings_sent:
                return
            self._pending_fixes.discard(stamp_ns)
            self._expect_decision(stamp_ns)

    # -------------------------------------------------------------- the run

    def run(self) -> ReplayResult:
        """Replay the bag; always stops the guidance node and closes the output bag."""
        opts = self.options
        result = ReplayResult(bag=str(opts.bag), out=str(opts.out) if opts.out else None)
        data, plan_msg, params = self._prepare(result)
        n_fixes = len(data.of(TOPIC_FIX))
        if self.attempt == 1:
            self.say(f'replaying {opts.bag}: {n_fixes} fixes, {len(data.of(TOPIC_HEADING))} '
                     f'headings, {len(data.of(TOPIC_PLAN))} plan(s), {len(data.commands)} '
                     'recorded commands')
            self.say(f'pairing {self.pairing}: {result.pairing_reason}')
            if not data.topics[TOPIC_FIX].endswith('/' + TOPIC_FIX) or (
                    data.heading_source != 'quaternion'):
                heading = data.topics.get(TOPIC_HEADING, 'none')
                self.say(f'sensor topics: fixes {data.topics[TOPIC_FIX]}, headings {heading} '
                         f'(heading_source {data.heading_source})')
        work = opts.log_dir or Path(tempfile.mkdtemp(prefix='agas-replay-'))
        work.mkdir(parents=True, exist_ok=True)
        try:
            lease = acquire_domain_id()
        except RuntimeError as exc:
            raise RunFailure(str(exc)) from None
        self.lease = lease
        env = with_fastdds_profile(isolated_ros_env(lease.domain_id), work, 'replay',
                                   prompt_acknowledgements=True)
        context = Context()
        race = foreign = False
        with ros_environ(env):  # for this process's own rclpy participant
            try:
                self._open_out(data.namespace, data.run, data.heading_source)
                rclpy.init(context=context, domain_id=lease.domain_id,
                           signal_handler_options=SignalHandlerOptions.NO)
                self.node = ReplayNode(context, data.namespace, self.guidance_name,
                                       self._on_answer, HEADING_MESSAGES[data.heading_source])
                self.executor = SingleThreadedExecutor(context=context)
                self.executor.add_node(self.node)
                self._start_guidance(env, data.namespace, params, work)
                self.say(f'guidance node pid {self.guidance.pid} on ROS domain '
                         f'{lease.domain_id}')
                self._wait(self.node.graph_ready, 'the guidance node to join the replay')
                self._domain_id = lease.domain_id
                self._check_alone()
                replay_t0_s = time.monotonic()
                self._replay(data, plan_msg, n_fixes, result)
                result.replay_wall_s = time.monotonic() - replay_t0_s
                result.ok = True
            except RunFailure as failure:
                result.message = str(failure)
                race = isinstance(failure, PairingRace)
                foreign = isinstance(failure, ForeignGraph)
                if self.guidance is not None and not (race or foreign):
                    failure.args = (f'{failure}\n  (guidance node log: '
                                    f'{self.guidance.log_path})',)
                raise
            finally:
                if self.guidance is not None:
                    code = self.guidance.stop(timeout_s=5.0)
                    if result.ok and code not in (0, -signal.SIGINT):
                        self.say(f'warning: the guidance node exited with code {code}')
                if self.executor is not None:
                    self.executor.shutdown()
                if self.node is not None:
                    self.node.destroy_node()
                rclpy.try_shutdown(context=context)
                if not foreign:
                    lease.release()  # an occupied domain stays held: a retry gets another
                if self.writer is not None:
                    self._write_answers(final=True)
                    self.writer.close()
                result.wall_s = time.monotonic() - self.t0_s
                self._fill(result, data)
                if opts.json_path is not None:
                    opts.json_path.write_text(result.to_json(), encoding='utf-8')
                if opts.log_dir is None and (result.ok or race or foreign
                                             or self.guidance is None):
                    shutil.rmtree(work, ignore_errors=True)
        return result

    def _replay(self, data: ReplayInput, plan_msg: PlannedTrajectory | None, n_fixes: int,
                result: ReplayResult) -> None:
        sensors = list(data.sensors)
        first_ns = sensors[0].log_time_ns if sensors else 0
        self._set_clock(first_ns)
        if plan_msg is not None:
            self._send(TOPIC_PLAN, serialize_message(plan_msg),
                       stamp_to_ns(plan_msg.header.stamp))
            sensors = [r for r in sensors if r.relative != TOPIC_PLAN]
        else:
            first_plan = next(r for r in sensors if r.relative == TOPIC_PLAN)
            self._send(TOPIC_PLAN, first_plan.data, first_plan.stamp_ns)
            sensors.remove(first_plan)
        result.plans = 1
        self._sync()
        next_progress_s = time.monotonic() + self.options.progress_period_s
        sent: dict[str, dict[int, bytes]] = {TOPIC_FIX: {}, TOPIC_HEADING: {}}
        for record in sensors:
            if self.pairing == 'stamp' and record.relative in sent:
                # A step the plant re-sent until the graph heard it: sent once.
                if sent[record.relative].get(record.stamp_ns) == record.data:
                    result.resent_skipped += record.relative == TOPIC_FIX
                    continue
                sent[record.relative][record.stamp_ns] = record.data
            self._set_clock(record.log_time_ns)
            if record.relative == TOPIC_FIX:
                if self._unsynced:
                    self._sync()
                first_status = len(self.statuses)
                self._send(TOPIC_FIX, record.data, record.stamp_ns)
                result.fixes += 1
                self._fix_sent(record.stamp_ns, first_status)
            elif record.relative == TOPIC_HEADING:
                self._send(TOPIC_HEADING, record.data, record.stamp_ns)
                result.headings += 1
                self._heading_sent(record.stamp_ns, record.message)
            else:
                self._send(TOPIC_PLAN, record.data, record.stamp_ns)
                result.plans += 1
            if time.monotonic() >= next_progress_s:
                next_progress_s = time.monotonic() + self.options.progress_period_s
                self.say(f'[replay {time.monotonic() - self.t0_s:6.1f} s] fix '
                         f'{result.fixes}/{n_fixes}, t {format_stamp(self.clock_ns or 0)}, '
                         f'{len(self.commands)} commands')
        self._sync()  # the node has taken the last messages sent
        result.unpaired_fixes = len(self._pending_fixes)
        result.pairing_mismatches = self.pairing_mismatches

    def _fill(self, result: ReplayResult, data: ReplayInput) -> None:
        result.commands, result.statuses = len(self.commands), len(self.statuses)
        result.inputs_used = self.commands[-1].inputs_used if self.commands else None
        result.releases = dict(release_counts(self.commands))
        result.modes = dict(Counter(MODE_NAMES.get(int(s.mode), str(s.mode))
                                    for s in self.statuses))
        result.faults = dict(fault_counts(self.statuses))
        if self.options.check and result.ok:
            recorded = [CommandFields.of(r.message) for r in data.commands]
            replayed = self.commands
            if self.pairing == 'stamp':
                recorded, replayed = collapse_repeats(recorded), collapse_repeats(replayed)
            differences = compare_commands(recorded, replayed)
            result.recorded_commands = len(recorded)
            result.checked = True
            result.differences = len(differences)
            result.first_difference = differences[0].to_dict() if differences else None
            self.differences = differences


def _is_timer_report(status: GuidanceStatus) -> bool:
    """Tell a stale-fix report of the node's timer from the decision of a fix.

    The timer reports FAULT_STALE_FIX alone among the fix faults; a decision on a fix
    reports STALE_FIX only together with what made that fix unusable.
    """
    faults = int(status.faults)
    return bool(faults & GuidanceStatus.FAULT_STALE_FIX) and not faults & FIX_CONTENT_FAULTS


def _same_heading(expected_deg: float, used_deg: float) -> bool:
    """Tell whether the heading a decision used is the one the replay paired it with."""
    if math.isnan(expected_deg) or math.isnan(used_deg):
        return math.isnan(expected_deg) and math.isnan(used_deg)
    return abs((used_deg - expected_deg + 180.0) % 360.0 - 180.0) <= 1e-9


def _attempts(options: ReplayOptions, out: IO[str] | None, err: IO[str], stop: StopSignals
              ) -> tuple[int | None, Replayer, ReplayResult | None]:
    """Run the replay, again on a race or an occupied domain; return (exit code, ...).

    The exit code is None when a replay finished (its result follows).
    """
    occupied: list[DomainLease] = []
    try:
        for attempt in range(1, MAX_ATTEMPTS + 1):
            # A retry overwrites the --out bag of the attempt before it.
            replayer = Replayer(options if attempt == 1 else replace(options, overwrite=True),
                                out, attempt, stop)
            try:
                return None, replayer, replayer.run()
            except UsageError as exc:
                report('replay', exc, err)
                return EXIT_USAGE, replayer, None
            except (ForeignGraph, PairingRace) as exc:
                if isinstance(exc, ForeignGraph) and replayer.lease is not None:
                    occupied.append(replayer.lease)
                if attempt == MAX_ATTEMPTS:
                    report('replay', f'{exc}, in each of {MAX_ATTEMPTS} attempts', err)
                    return EXIT_FAILED, replayer, None
                replayer.say(f'note: {exc}; replaying again from the start with a fresh node '
                             f'(attempt {attempt + 1} of {MAX_ATTEMPTS})')
            except RunFailure as exc:
                report('replay', exc, err)
                return EXIT_FAILED, replayer, None
        raise AssertionError('unreachable')
    finally:
        for lease in occupied:
            lease.release()


def run_replay(options: ReplayOptions, out: IO[str] | None = None,
               err: IO[str] | None = None) -> int:
    """Run ``agas replay``; return the exit code (0 ok, 1 differences or failure, 2 usage).

    SIGTERM stops the replay like Ctrl-C (the guidance node is stopped, the bags closed).

    Args:
        options: what to replay and how.
        out: progress and results (default: stdout at the time of the call).
        err: the one-line errors (default: stderr at the time of the call).
    """
    err = err if err is not None else sys.stderr

    with StopSignals(raise_outside_spin=True) as stop:  # installs only on the main thread
        code, replayer, result = _attempts(options, out, err, stop)
    if code is not None:
        return code
    assert result is not None
    say = replayer.say
    if result.pairing_mismatches:
        say(f'warning: {result.pairing_mismatches} decisions used another heading than the '
            'one the replay paired their fix with (the replay is not deterministic here)')
    if result.resent_skipped:
        say(f'note: {result.resent_skipped} re-sent steps (a fix and heading repeated with '
            'the same stamp until the graph heard them) were sent once; repeated commands '
            'of a step count once in the check')
    if result.unpaired_fixes:
        say(f'note: {result.unpaired_fixes} fixes had no heading of their stamp in the bag; '
            'the node (lockstep) left them undecided')
    say(f'guidance commands ({result.pairing} pairing):')
    for line in command_table(replayer.commands, replayer.statuses):
        say(line)
    summary = (f'{result.fixes} fixes replayed, {result.commands} commands, ')
    code = EXIT_OK
    if result.checked:
        differences = replayer.differences
        if differences:
            for line in differences[0].lines():
                say(line)
            compared = max(result.recorded_commands, result.commands)
            say(f'check FAILED: {len(differences)} of {compared} commands differ from the '
                'recording')
            code = EXIT_FAILED
        else:
            say(f'check passed: all {result.commands} commands equal the recorded ones')
        summary += f'{result.differences} differences, '
    else:
        summary += 'not checked, '
    summary += (f'wall {result.wall_s:.2f} s (replay {result.replay_wall_s:.2f} s after '
                'start-up)')
    if options.out is not None:
        say(f'wrote {options.out}')
    say(summary)
    return code
