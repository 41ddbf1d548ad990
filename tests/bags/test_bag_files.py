"""Bag tier without a ROS graph: schema text, QoS YAML, crash-safety and recovery of files."""

from __future__ import annotations

from pathlib import Path

from agas_common.conventions import GRAPH_TOPICS, QOS_COMMAND, QOS_PLAN, qualified, TOPIC_PLAN
from agas_tools import cli
from agas_tools.bag import (
    BagWriter,
    has_summary,
    message_definition,
    normalize_type_name,
    qos_to_dict,
    read_messages,
    scan,
    written_dependencies,
)
from ament_index_python.packages import get_package_share_directory
import pytest
from rclpy.serialization import serialize_message
from support import fake_drop


def test_schema_is_the_msg_text_then_each_dependency_once_depth_first():
    """rosbag2's layout: NavSatFix.msg unchanged, then NavSatStatus, Header and Time.

    Each dependency is named as the ``.msg`` field types name it (``MSG: std_msgs/Header``),
    as rosbag2's LocalMessageDefinitionSource writes it; Foxglove's parser finds a
    dependency only under that name (tests/foxglove decodes the bags with it).
    """
    text = message_definition('sensor_msgs/msg/NavSatFix')
    share = Path(get_package_share_directory('sensor_msgs'))
    own = (share / 'msg' / 'NavSatFix.msg').read_text()
    assert text.startswith(own)
    sections = text[len(own):].split('\n' + '=' * 80 + '\n')
    assert sections[0] == ''
    names = [s.split('\n', 1)[0] for s in sections[1:]]
    assert names == ['MSG: sensor_msgs/NavSatStatus', 'MSG: std_msgs/Header',
                     'MSG: builtin_interfaces/Time']
    status = (share / 'msg' / 'NavSatStatus.msg').read_text()
    assert sections[1] == 'MSG: sensor_msgs/NavSatStatus\n' + status


def test_plant_state_schema_names_every_nested_type():
    text = message_definition('agas_msgs/msg/PlantState')
    names = [line for line in text.splitlines() if line.startswith('MSG: ')]
    assert names == ['MSG: geometry_msgs/Point', 'MSG: geometry_msgs/Vector3',
                     'MSG: std_msgs/Header', 'MSG: builtin_interfaces/Time']


def test_a_bare_dependency_is_named_with_the_including_package():
    """NavSatFix.msg writes ``NavSatStatus status``: rosbag2 names it sensor_msgs/NavSatStatus."""
    assert written_dependencies('NavSatStatus status\nstd_msgs/Header header\n'
                                'geometry_msgs/msg/Point p\nfloat64[9] c\n'
                                'int8 A = 1  # constant\n', 'sensor_msgs') == [
        'geometry_msgs/msg/Point', 'sensor_msgs/NavSatStatus', 'std_msgs/Header']


@pytest.mark.parametrize('written, context, full', [
    ('Header', 'sensor_msgs', 'std_msgs/msg/Header'),
    ('NavSatStatus', 'sensor_msgs', 'sensor_msgs/msg/NavSatStatus'),
    ('geometry_msgs/Point', 'agas_msgs', 'geometry_msgs/msg/Point'),
    ('std_msgs/msg/Header', None, 'std_msgs/msg/Header'),
])
def test_type_names_resolve_like_rosidl(written, context, full):
    assert normalize_type_name(written, context) == full


def test_offered_qos_is_written_with_rosbag2_jazzy_string_policies():
    assert qos_to_dict(QOS_PLAN) == {
        'history': 'keep_last', 'depth': 1, 'reliability': 'reliable',
        'durability': 'transient_local', 'deadline': {'sec': 0, 'nsec': 0},
        'lifespan': {'sec': 0, 'nsec': 0}, 'liveliness': 'system_default',
        'liveliness_lease_duration': {'sec': 0, 'nsec': 0},
        'avoid_ros_namespace_conventions': False}
    assert qos_to_dict(QOS_COMMAND)['durability'] == 'volatile'


class FlushedBag:
    """The fake drop written with a flush every ``every`` steps; file size after each flush."""

    def __init__(self, path: Path, steps: int = 100, every: int = 10) -> None:
        self.path = path
        self.boundaries: list[int] = []   # file size after each flush
        self.counts: list[int] = []       # messages in the file at that size
        writer = BagWriter(path, run={'seed': 3}, flush_period_s=1e9)
        self.boundaries.append(path.stat().st_size)
        self.counts.append(0)
        plan_channel = writer.add_topic(qualified(TOPIC_PLAN), GRAPH_TOPICS[TOPIC_PLAN][0])
        writer.write(plan_channel, serialize_message(fake_drop.plan()), 0)
        channels = {}
        for k in range(steps):
            for relative, msg in fake_drop.step_messages(k, steps):
                if relative not in channels:
                    channels[relative] = writer.add_topic(qualified(relative),
                                                          GRAPH_TOPICS[relative][0])
                stamp = fake_drop.stamp_ns(msg)
                writer.write(channels[relative], serialize_message(msg), stamp, stamp)
            if (k + 1) % every == 0:
                writer.flush()
                self.boundaries.append(path.stat().st_size)
                self.counts.append(writer.message_count)
        self.total = writer.message_count
        writer.close()


def damaged_copy(bag: FlushedBag, out: Path, cut: int | None = None,
                 flip: int | None = None) -> Path:
    data = bytearray(bag.path.read_bytes())
    if flip is not None:
        data[flip] ^= 0xFF
    out.write_bytes(bytes(data[:cut] if cut is not None else data))
    return out


def test_each_flush_leaves_a_readable_prefix(tmp_path):
    """What a SIGKILL right after a flush leaves is readable up to that flush, in full."""
    bag = FlushedBag(tmp_path / 'full.mcap')
    for j in (1, 5, len(bag.boundaries) - 1):
        cut = damaged_copy(bag, tmp_path / f'cut{j}.mcap', cut=bag.boundaries[j])
        stream = read_messages(cut)
        assert len(list(stream)) == bag.counts[j]
        assert not has_summary(cut)


def test_recover_stops_at_a_truncated_chunk(tmp_path, capsys):
    """A file cut inside a chunk gives back every message of the chunks before the cut."""
    bag = FlushedBag(tmp_path / 'full.mcap')
    j = 4
    cut = (bag.boundaries[j] + bag.boundaries[j + 1]) // 2
    damaged = damaged_copy(bag, tmp_path / 'cut.mcap', cut=cut)
    out = tmp_path / 'recovered.mcap'
    assert cli.main(['bag', 'recover', str(damaged), str(out)]) == 0
    report = capsys.readouterr().out
    assert 'truncated record (opcode 0x06)' in report
    assert f'recovered {bag.counts[j]} messages on 7 topics' in report
    assert has_summary(out)
    assert len(list(read_messages(out))) == bag.counts[j]
    assert {m.name for m in scan(out).metadata} >= {'agas_run', 'rosbag2'}


def test_recover_drops_only_the_chunk_that_fails_its_crc(tmp_path, capsys):
    bag = FlushedBag(tmp_path / 'full.mcap')
    j = 6
    flip = (bag.boundaries[j] + bag.boundaries[j + 1]) // 2
    damaged = damaged_copy(bag, tmp_path / 'flipped.mcap', flip=flip)
    out = tmp_path / 'recovered.mcap'
    assert cli.main(['bag', 'recover', str(damaged), str(out)]) == 0
    report = capsys.readouterr().out
    assert 'corrupt record' in report and 'crc' in report.lower()
    lost = bag.counts[j + 1] - bag.counts[j]  # the flushed chunk that holds the flip
    assert f'recovered {bag.total - lost} messages' in report


def test_recover_of_a_complete_bag_copies_every_message(tmp_path, capsys):
    bag = FlushedBag(tmp_path / 'full.mcap')
    out = tmp_path / 'copy.mcap'
    assert cli.main(['bag', 'recover', str(bag.path), str(out)]) == 0
    assert 'was complete' in capsys.readouterr().out
    original = [(m.topic, m.log_time_ns, m.publish_time_ns) for m in read_messages(bag.path)]
    copied = [(m.topic, m.log_time_ns, m.publish_time_ns) for m in read_messages(out)]
    assert copied == original and len(copied) == bag.total


def test_recover_refuses_to_overwrite_without_force(tmp_path, capsys):
    bag = FlushedBag(tmp_path / 'full.mcap', steps=10)
    out = tmp_path / 'exists.mcap'
    out.write_bytes(b'keep me')
    assert cli.main(['bag', 'recover', str(bag.path), str(out)]) == 2
    assert 'use --force' in capsys.readouterr().err
    assert out.read_bytes() == b'keep me'
    assert cli.main(['bag', 'recover', str(bag.path), str(out), '--force']) == 0
    assert has_summary(out)
