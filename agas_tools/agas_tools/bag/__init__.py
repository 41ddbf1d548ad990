"""AGAS bags: MCAP files in rosbag2's layout, written, read, recovered and turned into arrays.

Laid out as rosbags' ``rosbag2`` package is, one job per module:

* :mod:`~agas_tools.bag.writer`: :class:`BagWriter` (rosbag2-compatible MCAP, crash-safe
  chunks, run metadata);
* :mod:`~agas_tools.bag.definitions`: message definitions, built for writing and parsed
  and compared on reading;
* :mod:`~agas_tools.bag.reader`: decoded messages and summaries of complete and
  incomplete files (on ``mcap``'s readers);
* :mod:`~agas_tools.bag.recover`: reading record by record past damage, and
  :func:`recover` (``agas bag recover``);
* :mod:`~agas_tools.bag.arrays`: a drop's streams as numpy series (:func:`load_drop`);
* :mod:`~agas_tools.bag.files`, :mod:`~agas_tools.bag.times`,
  :mod:`~agas_tools.bag.errors`: where a bag's file is, its times, what is raised.
"""

from agas_tools.bag.arrays import (
    CommandSeries,
    drop_outcome,
    DropData,
    DropOutcome,
    find_fix_topic,
    find_graph_topics,
    FixSeries,
    HeadingSeries,
    load_drop,
    PlanData,
    StatusSeries,
    TruthSeries,
)
from agas_tools.bag.definitions import (
    definition_difference,
    message_definition,
    msg_dependencies,
    normalize_type_name,
    parse_definition,
    type_description_hash,
    written_dependencies,
)
from agas_tools.bag.errors import BagReadError, DAMAGE_ERRORS, MessageDefinitionError
from agas_tools.bag.files import directory_type_hashes, resolve_bag_file
from agas_tools.bag.reader import (
    BagMessage,
    BagSummary,
    has_summary,
    MessageStream,
    parse_run_metadata,
    read_messages,
    summarize,
    TopicSummary,
)
from agas_tools.bag.recover import (
    DamagedSpan,
    RawBag,
    RecordStream,
    recover,
    scan,
    summary_definitions,
)
from agas_tools.bag.times import format_time, stamp_s, WALL_CLOCK_MIN_NS
from agas_tools.bag.writer import (
    bag_metadata,
    BagWriter,
    DEFAULT_CHUNK_SIZE,
    DEFAULT_FLUSH_PERIOD_S,
    dump_bag_metadata,
    json_default,
    MESSAGE_ENCODING,
    parse_qos_profiles_yaml,
    qos_profiles_yaml,
    qos_to_dict,
    ROSBAG2_METADATA_NAME,
    RUN_METADATA_NAME,
    run_metadata_record,
    SCHEMA_ENCODING,
    TopicRecord,
)

__all__ = [
    'BagMessage', 'BagReadError', 'BagSummary', 'BagWriter', 'CommandSeries', 'DAMAGE_ERRORS',
    'DEFAULT_CHUNK_SIZE', 'DEFAULT_FLUSH_PERIOD_S', 'DamagedSpan', 'DropData', 'DropOutcome',
    'FixSeries', 'HeadingSeries', 'MESSAGE_ENCODING', 'MessageDefinitionError', 'MessageStream',
    'PlanData', 'ROSBAG2_METADATA_NAME', 'RUN_METADATA_NAME', 'SCHEMA_ENCODING', 'RawBag',
    'RecordStream', 'StatusSeries',
    'TopicRecord', 'TopicSummary', 'TruthSeries', 'WALL_CLOCK_MIN_NS', 'bag_metadata',
    'definition_difference', 'directory_type_hashes', 'drop_outcome', 'dump_bag_metadata',
    'find_fix_topic', 'find_graph_topics', 'format_time', 'has_summary', 'json_default',
    'load_drop', 'message_definition', 'msg_dependencies', 'normalize_type_name',
    'parse_definition', 'parse_qos_profiles_yaml', 'parse_run_metadata', 'qos_profiles_yaml',
    'qos_to_dict', 'read_messages', 'recover', 'resolve_bag_file', 'run_metadata_record',
    'scan', 'stamp_s', 'summarize', 'summary_definitions', 'type_description_hash',
    'written_dependencies',
]
