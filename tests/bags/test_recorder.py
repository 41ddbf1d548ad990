"""Bag tier: a recorded drop reads back intact, identically, with two independent readers.

The fake drop (tests/support/fake_drop.py) publishes every graph topic from its own
process; the recorder runs as its own process with ``stop_when_landed``. The bag is then
read with rosbags (AnyReader, types registered from the bag's own schemas) and with
mcap + mcap_ros2, and compared with what was published.
"""

from __future__ import annotations

from collections import Counter
import json
from typing import Any

from agas_common.conventions import GRAPH_TOPICS, qualified, TOPIC_CLOCK, TOPIC_PLAN
from agas_tools import __version__
from agas_tools.bag import has_summary
from mcap.reader import make_reader
from rosbags.typesys import get_types_from_msg, get_typestore, Stores
from support import fake_drop
from support.bags import plain, read_with_mcap, read_with_rosbags, stamp_of
import yaml

STEPS = 200


def expected_messages() -> dict[tuple[str, int], Any]:
    """(fully qualified topic, stamp ns) -> the message the fake drop published."""
    expected = {(qualified(TOPIC_PLAN), fake_drop.stamp_ns(fake_drop.plan())): fake_drop.plan()}
    for k in range(STEPS + 1):
        for relative, msg in fake_drop.step_messages(k, STEPS):
            expected[(qualified(relative), fake_drop.stamp_ns(msg))] = msg
    return expected


def test_recorder_stops_by_itself_after_landing_and_closes_the_bag(recorded_drop):
    """stop_when_landed: exit code 0 and a complete file (summary and index)."""
    assert recorded_drop.recorder_exit_code == 0, recorded_drop.recorder_log
    assert has_summary(recorded_drop.bag)


def test_every_published_message_is_in_the_bag_exactly_once(recorded_drop):
    """Nothing lost, nothing duplicated: the bag holds the publisher's log, message for message."""
    sent = Counter((qualified(s.topic), s.stamp_ns) for s in recorded_drop.sent)
    recorded = Counter((topic, stamp_of(decoded))
                       for topic, _log, _pub, decoded in read_with_mcap(recorded_drop.bag))
    assert sum(sent.values()) == (STEPS + 1) * 6 + 1
    assert recorded == sent


def test_rosbags_and_mcap_decode_the_same_fields_as_were_published(recorded_drop):
    """Every field of every message is identical in both readers and as published.

    Own types included: the comparison is with the messages the fake drop built.
    """
    expected = expected_messages()
    by_mcap = {(topic, stamp_of(d)): plain(d) for topic, _l, _p, d in
               read_with_mcap(recorded_drop.bag)}
    by_rosbags = {(topic, stamp_of(d)): plain(d) for topic, _l, d in
                  read_with_rosbags(recorded_drop.bag)}
    assert by_rosbags.keys() == by_mcap.keys() == expected.keys()
    for key, msg in expected.items():
        assert by_mcap[key] == plain(msg), key
        assert by_rosbags[key] == by_mcap[key], key
    topics = {topic for topic, _stamp in by_mcap}
    assert topics == {qualified(t) for t in GRAPH_TOPICS}


def test_schemas_are_complete_rosbag2_definitions_with_the_rosidl_type_hash(recorded_drop):
    """Each schema alone defines its type and dependencies, hashing to rosidl's RIHS01.

    The same hash means the exact definition the publishers were built from.
    """
    with open(recorded_drop.bag, 'rb') as stream:
        summary = make_reader(stream).get_summary()
    assert summary is not None
    for channel in summary.channels.values():
        schema = summary.schemas[channel.schema_id]
        assert (channel.message_encoding, schema.encoding) == ('cdr', 'ros2msg')
        assert schema.name == GRAPH_TOPICS[
            next(t for t in GRAPH_TOPICS if qualified(t) == channel.topic)][0]
        text = schema.data.decode()
        typestore = get_typestore(Stores.EMPTY)
        typestore.register(get_types_from_msg(text, schema.name))
        type_hash = channel.metadata['topic_type_hash']
        assert type_hash.startswith('RIHS01_')
        assert typestore.hash_rihs01(schema.name) == type_hash, schema.name
        for line in text.splitlines():
            if line.startswith('MSG: '):
                assert line.count('/') == 1, line   # pkg/Type, as rosbag2 writes it
        assert '\n' + '=' * 80 + '\nMSG: builtin_interfaces/Time\n' in text


def test_bag_metadata_is_the_rosbag2_jazzy_layout(recorded_drop):
    """The rosbag2 metadata record, the channels' offered QoS and the agas_run record."""
    with open(recorded_drop.bag, 'rb') as stream:
        reader = make_reader(stream)
        header = reader.get_header()
        summary = reader.get_summary()
        assert summary is not None and summary.statistics is not None
        records = {m.name: m.metadata for m in reader.iter_metadata()}
    assert header.profile == 'ros2'
    info = yaml.safe_load(records['rosbag2']['serialized_metadata'])
    assert info['version'] == 9
    assert info['storage_identifier'] == 'mcap'
    assert info['relative_file_paths'] == [recorded_drop.bag.name]
    assert info['message_count'] == summary.statistics.message_count == (STEPS + 1) * 6 + 1
    assert info['starting_time']['nanoseconds_since_epoch'] == 0
    assert info['duration']['nanoseconds'] == STEPS * 1_000_000_000
    counts = {c.topic: summary.statistics.channel_message_counts[c.id]
              for c in summary.channels.values()}
    by_topic = {t['topic_metadata']['name']: t for t in info['topics_with_message_count']}
    assert {name: t['message_count'] for name, t in by_topic.items()} == counts
    for relative, (_type, qos) in GRAPH_TOPICS.items():
        meta = by_topic[qualified(relative)]['topic_metadata']
        assert meta['serialization_format'] == 'cdr'
        assert meta['type_description_hash'].startswith('RIHS01_')
        offered = meta['offered_qos_profiles']
        assert offered, relative
        want_durability = 'transient_local' if relative == TOPIC_PLAN else 'volatile'
        for profile in offered:
            assert profile['reliability'] == 'reliable'
            assert profile['durability'] == want_durability
            assert profile['liveliness'] == 'automatic'
            assert set(profile['deadline']) == {'sec', 'nsec'}
        channel = next(c for c in summary.channels.values() if c.topic == qualified(relative))
        assert yaml.safe_load(channel.metadata['offered_qos_profiles']) == offered
    run = {key: json.loads(value) for key, value in records['agas_run'].items()}
    assert run['seed'] == 42
    assert run['parameters'] == {'control_period_s': 1.0, 'dt_s': 0.05}
    assert run['software_version'].startswith(__version__)


def test_log_time_is_sim_time_and_never_before_the_stamp(recorded_drop):
    """Replay on the bag's clock: no message is logged before its stamp's sim time.

    /clock is logged at its own value; publish time is the header stamp.
    """
    messages = read_with_mcap(recorded_drop.bag)
    for topic, log_time, publish_time, decoded in messages:
        assert publish_time == stamp_of(decoded)
        assert log_time >= publish_time, topic
        if topic == TOPIC_CLOCK:
            assert log_time == publish_time
    assert max(log for _t, log, _p, _d in messages) == STEPS * 1_000_000_000
