"""Bag tier: ``agas replay`` takes standard bags, whoever wrote them.

``bags/sample_drop.mcap`` (a recording of the node graph) is rewritten by other writers:
rosbags' own ``Writer`` (a rosbag2 directory: ``metadata.yaml`` + ``.mcap``, with rosbags'
own definition text and the RIHS01 hashes in ``metadata.yaml``), and ``mcap``'s writer with
definition texts edited the way other tools format them. A text that means the same type
is replayed; a truly different definition is refused naming the first differing field.
"""

from __future__ import annotations

from pathlib import Path
import re
import subprocess
import sys
from typing import Callable

from agas_tools import cli
from agas_tools.bag import (
    definition_difference,
    load_drop,
    message_definition,
    parse_definition,
    resolve_bag_file,
    type_description_hash,
)
from agas_tools.errors import UsageError
from agas_tools.replay import _check_schema
from mcap.reader import make_reader
from mcap.writer import Writer as McapWriter
import pytest
from rosbags.rosbag2 import StoragePlugin, Writer
from rosbags.typesys import get_types_from_msg, get_typestore, Stores
import yaml

SAMPLE = Path(__file__).resolve().parents[2] / 'bags' / 'sample_drop.mcap'
NAVSATFIX = 'sensor_msgs/msg/NavSatFix'
REPLAY_TIMEOUT_S = 120.0


def rosbags_directory(source: Path, target: Path) -> Path:
    """Rewrite a bag with rosbags' Writer (its definitions and hashes), as a directory."""
    store = get_typestore(Stores.ROS2_JAZZY)
    with source.open('rb') as stream:
        reader = make_reader(stream)
        summary = reader.get_summary()
        assert summary is not None
        for schema in summary.schemas.values():
            if schema.name.startswith('agas_msgs/'):
                store.register(get_types_from_msg(schema.data.decode(), schema.name))
        with Writer(target, version=9, storage_plugin=StoragePlugin.MCAP) as writer:
            connections = {ch.id: writer.add_connection(
                ch.topic, summary.schemas[ch.schema_id].name, typestore=store)
                for ch in summary.channels.values()}
            for _schema, channel, message in reader.iter_messages(log_time_order=True):
                writer.write(connections[channel.id], message.log_time, message.data)
    return target


def mcap_copy(source: Path, target: Path, edit: Callable[[str, str], str]) -> Path:
    """Rewrite a bag with mcap's own writer, each schema's text passed through ``edit``."""
    with source.open('rb') as stream, target.open('wb') as out:
        reader = make_reader(stream)
        summary = reader.get_summary()
        assert summary is not None
        writer = McapWriter(out)
        writer.start(profile='ros2', library='mcap-test')
        schemas = {sid: writer.register_schema(s.name, s.encoding,
                                               edit(s.name, s.data.decode()).encode())
                   for sid, s in summary.schemas.items()}
        channels = {cid: writer.register_channel(c.topic, c.message_encoding,
                                                 schemas[c.schema_id])
                    for cid, c in summary.channels.items()}
        for _schema, channel, message in reader.iter_messages(log_time_order=True):
            writer.add_message(channels[channel.id], message.log_time, message.data,
                               message.publish_time)
        writer.finish()
    return target


def replay(*args: str | Path) -> tuple[int, str]:
    """Run ``agas replay ARGS`` as its own process; return the exit code and the output."""
    proc = subprocess.run([sys.executable, '-m', 'agas_tools.cli', 'replay', *map(str, args)],
                          capture_output=True, text=True, timeout=REPLAY_TIMEOUT_S)
    return proc.returncode, proc.stdout + proc.stderr


def rosbags_text(type_name: str) -> str:
    """Return rosbags' own definition text of an installed type."""
    return get_typestore(Stores.ROS2_JAZZY).generate_msgdef(type_name, ros_version=2)[0]


def test_a_rosbags_directory_replays_with_the_recorded_commands(tmp_path: Path) -> None:
    """rosbags' directory (its own texts, hashes in metadata.yaml) replays; --check passes."""
    bag = rosbags_directory(SAMPLE, tmp_path / 'flight')
    assert rosbags_text(NAVSATFIX) != message_definition(NAVSATFIX)  # really another text
    info = yaml.safe_load((bag / 'metadata.yaml').read_text())['rosbag2_bagfile_information']
    hashes = {t['topic_metadata']['type']: t['topic_metadata']['type_description_hash']
              for t in info['topics_with_message_count']}
    assert hashes[NAVSATFIX] == type_description_hash(NAVSATFIX)
    code, output = replay(bag, '--check')
    assert code == 0, output
    assert 'check passed: all 165 commands equal the recorded ones' in output


def test_the_mcap_file_of_a_rosbags_directory_alone_replays_by_parsed_fields(
        tmp_path: Path) -> None:
    """Without metadata.yaml no hash is recorded: the parsed definitions are compared."""
    directory = rosbags_directory(SAMPLE, tmp_path / 'flight')
    alone = tmp_path / 'alone.mcap'
    alone.write_bytes(resolve_bag_file(directory).read_bytes())
    with alone.open('rb') as stream:
        summary = make_reader(stream).get_summary()
        assert summary is not None
        channels = summary.channels.values()
    assert all('topic_type_hash' not in c.metadata for c in channels)
    code, output = replay(alone, '--check')
    assert code == 0, output
    assert 'check passed' in output


def reformat(text: str) -> str:
    """Format a definition as another tool might: no comments, short names, other spacing."""
    lines = []
    for line in text.splitlines():
        line = line.split('#', 1)[0].rstrip()
        line = re.sub(r'\b(\w+)/msg/(\w+)', r'\1/\2', line)
        spaced = line and not line.startswith(('MSG:', '='))
        lines.append(re.sub(r'^(\S+) +', r'\1   ', line) if spaced else line)
    return '\n'.join(lines)


@pytest.mark.parametrize('writer', ['reformatted', 'rosbags'])
def test_a_definition_that_means_the_same_is_accepted(writer: str) -> None:
    """Comments, spacing, short type names and dependency order do not matter."""
    text = reformat(message_definition(NAVSATFIX)) if writer == 'reformatted' \
        else rosbags_text(NAVSATFIX)
    _check_schema('/gnss/fix', NAVSATFIX, text)


@pytest.mark.parametrize('old, new, field', [
    ('float64 altitude', 'float32 altitude', "field altitude: recorded 'float32 altitude', "
                                             "installed 'float64 altitude'"),
    ('uint32 nanosec', 'int32 nanosec', 'field header.stamp.nanosec'),
    ('float64 longitude', 'float64 lon', 'field lon'),
    ('uint8 COVARIANCE_TYPE_KNOWN = 3', 'uint8 COVARIANCE_TYPE_KNOWN = 4',
     'constant sensor_msgs/msg/NavSatFix.COVARIANCE_TYPE_KNOWN'),
])
def test_a_truly_different_definition_is_refused_naming_the_first_differing_field(
        old: str, new: str, field: str) -> None:
    """Another type under the same name is refused; the message names the field."""
    text = message_definition(NAVSATFIX)
    assert old in text
    with pytest.raises(UsageError, match=re.escape(field)) as info:
        _check_schema('/gnss/fix', NAVSATFIX, text.replace(old, new, 1))
    assert '\n' not in str(info.value)


FLOAT64_IDL = """module std_msgs {
  module msg {
    struct Float64 {
      %s data;
    };
  };
};
"""
"""``std_msgs/msg/Float64`` in IDL, as a ros2idl schema (the field type left open)."""


def test_a_ros2idl_schema_is_compared_by_its_fields() -> None:
    """A ros2idl schema (MCAP's IDL layout) of the same type is accepted, another refused."""
    name = 'std_msgs/msg/Float64'
    text = '=' * 80 + f'\nIDL: {name}\n' + FLOAT64_IDL % 'double'
    _check_schema('/mavros/global_position/compass_hdg', name, text, 'ros2idl')
    with pytest.raises(UsageError, match="field data: recorded 'float32 data'"):
        _check_schema('/mavros/global_position/compass_hdg', name,
                      text.replace('double', 'float'), 'ros2idl')


def test_a_recorded_type_hash_decides_where_there_is_one() -> None:
    """An equal RIHS01 hash accepts; a different one refuses even with the same text."""
    installed = type_description_hash(NAVSATFIX)
    assert installed.startswith('RIHS01_')
    _check_schema('/gnss/fix', NAVSATFIX, rosbags_text(NAVSATFIX), recorded_hash=installed)
    with pytest.raises(UsageError, match='type hash: recorded RIHS01_00'):
        _check_schema('/gnss/fix', NAVSATFIX, message_definition(NAVSATFIX),
                      recorded_hash='RIHS01_' + '0' * 64)


def test_parsed_definitions_of_two_writers_are_equal() -> None:
    """rosbags' text and ours of each graph type parse to the same fields and constants."""
    for name in (NAVSATFIX, 'geometry_msgs/msg/QuaternionStamped', 'sensor_msgs/msg/Imu'):
        ours = parse_definition(name, message_definition(name))
        assert definition_difference(name, parse_definition(name, rosbags_text(name)),
                                     ours) is None


def test_a_bag_with_a_changed_fix_definition_is_a_one_line_refusal(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """A bag whose NavSatFix is another type: one line naming the topic and the field."""
    bag = mcap_copy(SAMPLE, tmp_path / 'other.mcap',
                    lambda name, text: text.replace('float64 altitude', 'float32 altitude')
                    if name == NAVSATFIX else text)
    code = cli.main(['replay', str(bag)])
    err = capsys.readouterr().err
    assert code != 0
    assert "/agas/gps/fix: the bag's sensor_msgs/msg/NavSatFix differs from the installed " \
        "one (field altitude: recorded 'float32 altitude'" in err
    assert len(err.strip().splitlines()) == 1


def test_a_bag_recorded_before_the_plan_fields_were_renamed_loads_and_replays(
        tmp_path: Path) -> None:
    """A PlannedTrajectory with time_s / origin_altitude_m (older bags): --check passes.

    The renamed fields are accepted by name only: a changed type is still refused.
    """
    plan_type = 'agas_msgs/msg/PlannedTrajectory'

    def old_names(name: str, text: str) -> str:
        if name != plan_type:
            return text
        return re.sub(r'\borigin_ellipsoid_height_m\b', 'origin_altitude_m',
                      re.sub(r'\bt_s\b', 'time_s', text))

    bag = mcap_copy(SAMPLE, tmp_path / 'old_names.mcap', old_names)
    installed = parse_definition(plan_type, message_definition(plan_type))
    assert definition_difference(plan_type, parse_definition(
        plan_type, old_names(plan_type, message_definition(plan_type))), installed) is not None
    old, new = load_drop(bag).plan, load_drop(SAMPLE).plan
    assert old is not None and new is not None
    assert old.t_s.tolist() == new.t_s.tolist()
    assert old.origin_ellipsoid_height_m == new.origin_ellipsoid_height_m
    code, output = replay(bag, '--check')
    assert code == 0, output
    changed = mcap_copy(SAMPLE, tmp_path / 'old_changed.mcap', lambda name, text: old_names(
        name, text).replace('float64[] time_s', 'float32[] time_s'))
    code, output = replay(changed)
    assert code == 2 and "field time_s: recorded 'float32[] time_s'" in output, output


def test_a_reformatted_mcap_bag_replays(tmp_path: Path) -> None:
    """mcap's writer with texts of another layout and short type names: --check passes."""
    bag = mcap_copy(SAMPLE, tmp_path / 'reformatted.mcap', lambda _name, text: reformat(text))
    code, output = replay(bag, '--check')
    assert code == 0, output


@pytest.mark.parametrize('layout, message', [
    ('empty', 'a directory without an MCAP file'),
    ('split', 'a split bag of 2 files'),
    ('sqlite3', 'of sqlite3 storage'),
])
def test_a_directory_that_cannot_be_read_is_a_one_line_usage_error(
        tmp_path: Path, capsys: pytest.CaptureFixture[str], layout: str, message: str) -> None:
    """An empty, split or sqlite3 bag directory: exit 2 with one line saying why."""
    directory = tmp_path / layout
    directory.mkdir()
    if layout != 'empty':
        files = ['a.mcap', 'b.mcap'] if layout == 'split' else ['a.db3']
        info = {'storage_identifier': 'mcap' if layout == 'split' else 'sqlite3',
                'relative_file_paths': files}
        (directory / 'metadata.yaml').write_text(
            yaml.safe_dump({'rosbag2_bagfile_information': info}))
    code = cli.main(['replay', str(directory)])
    err = capsys.readouterr().err
    assert code == 2 and message in err and len(err.strip().splitlines()) == 1
