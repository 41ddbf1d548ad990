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
  one have used another, the replay starts again from the beginning with a fresh node,
  up to :data:`MAX_ATTEMPTS` times.
* ``auto``: ``stamp`` if the bag holds recorded riser commands, else ``latest``.

``--check`` compares the replayed commands with the recorded ones message for message
(stamp, releases, inputs used and remaining). A lockstep recording may hold a step the
plant re-sent until the graph heard it (a fix and heading repeated with the same stamp,
e.g. step 0 before the guidance's start-up gate opened): it is sent once, and a command
repeated for it (same stamp, same command) counts once on both sides.

The package holds one job per module: :mod:`.inputs` (the bag's streams and the pairing),
:mod:`.params` (the guidance node's parameters), :mod:`.compare` (command comparison and
the printed tables) and :mod:`.session` (the run: node, clock, sending, answers); this
module re-exports their names.
"""

from agas_tools.replay.compare import (  # noqa: F401
    collapse_repeats,
    command_table,
    CommandDifference,
    CommandFields,
    compare_commands,
    fault_counts,
    FAULT_NAMES,
    FIX_CONTENT_FAULTS,
    format_stamp,
    HEADING_FAULTS,
    MODE_NAMES,
    release_counts,
)
from agas_tools.replay.inputs import (  # noqa: F401
    _check_schema,
    BagRecord,
    choose_pairing,
    FIX_TYPE_NAME,
    HEADING_SOURCES_BY_TYPE,
    HEADING_TYPE_NAMES,
    load_replay_input,
    ReplayInput,
    sensor_topics,
)
from agas_tools.replay.params import (  # noqa: F401
    GUIDANCE_CONFIG,
    guidance_config_file,
    guidance_defaults,
    GUIDANCE_MODULE,
    GUIDANCE_NAME,
    GUIDANCE_PACKAGE,
    guidance_parameters,
    parse_parameter,
    REPLAY_PARAMETERS,
)
from agas_tools.replay.session import (  # noqa: F401
    ForeignGraph,
    MAX_ATTEMPTS,
    PairingRace,
    QOS_ANSWERS,
    REPLAY_NODE_NAME,
    Replayer,
    ReplayNode,
    ReplayOptions,
    ReplayResult,
    run_replay,
    SLOW_ACK_S,
)
