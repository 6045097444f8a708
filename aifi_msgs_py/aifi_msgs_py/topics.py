"""Topic and service names of the interface (docs/design.md, topics), and the QoS each uses.

Names are relative, so they resolve under the fish's namespace (default
``/aifi``); ``CLOCK`` is absolute because simulated time is shared by every
fish in a tank. QoS is given as plain :class:`QosSpec` records so that cores
and documentation can read it without ``rclpy``; nodes turn a spec into an
``rclpy`` profile with :func:`aifi_msgs_py.ros.qos.profile`.

Why these QoS choices: sensor and command topics are RELIABLE with a short
KEEP_LAST history, because lockstep runs must be reproducible and one dropped
sample would make two runs with the same seed differ. A driver for the real
fish must therefore publish RELIABLE too (a BEST_EFFORT publisher does not
match a RELIABLE subscriber). ``markers`` is TRANSIENT_LOCAL so that an RViz
or Foxglove started late still receives the tank.
"""

import dataclasses
import re

DEFAULT_NAMESPACE = '/aifi'

# Driver (sim_node, or a real-fish driver) -> controllers.
IR_FRONT = 'ir/front'
IR_LEFT = 'ir/left'
IR_RIGHT = 'ir/right'
IR_DOWN = 'ir/down'
IR_TOPICS = {'front': IR_FRONT, 'left': IR_LEFT, 'right': IR_RIGHT, 'down': IR_DOWN}
IMU = 'imu'
PRESSURE = 'pressure'
JOINT_STATES = 'joint_states'
BATTERY = 'battery'
GROUND_TRUTH_ODOM = 'ground_truth/odom'  # the overhead camera: evaluation only
# visualization_msgs/Marker, one a bump (aifi_msgs_py.convert.bump_to_marker): the
# simulator's contacts, evaluation only as the camera is. Added to the contract's list.
GROUND_TRUTH_BUMPS = 'ground_truth/bumps'
MARKERS = 'markers'
CLOCK = '/clock'

# Controllers -> driver.
TAIL_COMMANDS = 'tail_controller/commands'
BUOYANCY_COMMAND = 'buoyancy/command'
COG_COMMAND = 'cog/command'
RESET_SERVICE = 'reset'
_RESET_REPLY = re.compile(r'reset at t = ([0-9.eE+-]+) s')


def reset_reply(time, seed):
    """The message of sim_node's ``reset`` answer: the reset world's simulated time (a
    client's trip starts there) and its seed."""
    return f'reset at t = {time:.3f} s (seed {seed})'


def reset_reply_time(message):
    """The simulated time (s) a :func:`reset_reply` message gives; None if ``message`` is
    not one (a refusal, another driver's answer)."""
    match = _RESET_REPLY.match(message or '')
    return None if match is None else float(match.group(1))


# Between layers.
SWIM_PATTERN_COMMAND = 'swim_pattern/command'
SWIM_PATTERN_ACTIVE = 'swim_pattern/active'
SWIM_PATTERN_DONE = 'swim_pattern/done'
BEHAVIOUR_COMMAND = 'behaviour/command'
BEHAVIOUR_ACTIVE = 'behaviour/active'
# std_msgs/String: the avoid-obstacle reflex's manoeuvre under way by name, '' for none
# (aifi_behaviours.obstacle_reflex.MANOEUVRES)
BEHAVIOUR_MANOEUVRE = 'behaviour/manoeuvre'
# diagnostic_msgs/DiagnosticArray: every arbiter decision, stamped (aifi_msgs_py.convert:
# decision_to_msg): what a bump followed, from a recording or a scorer outside the nodes
BEHAVIOUR_DECISION = 'behaviour/decision'
COGNITIVE_STATE = 'cognitive/state'
COGNITIVE_REWARD = 'cognitive/reward'
# The vertical MDP's (planner_node with vertical.mode learn or deploy): std_msgs/UInt8, Float64
COGNITIVE_VERTICAL_STATE = 'cognitive/vertical_state'
COGNITIVE_VERTICAL_REWARD = 'cognitive/vertical_reward'
# Service of the cognitive layer (std_srvs/Trigger, planner_node): end the trip in
# progress and begin the next at once (see aifi_cognitive.planner_node).
COGNITIVE_END_TRIP_SERVICE = 'cognitive/end_trip'
# ... and save the tables now, with no decision (a trip ended, the next not yet begun).
COGNITIVE_SAVE_SERVICE = 'cognitive/save'
# The controllers' own resets (std_srvs/Trigger, each private to its node): start afresh
# as at the node's start (the sensor history, the manoeuvre and the tail wave under way
# forgotten; the parameters kept). A border trip through the graph begins with both, as
# an in-process trip begins with a new controller (aifi_learning.ros_clients.border_trainer).
BEHAVIOUR_RESET_SERVICE = 'behaviour_node/reset'
SWIM_PATTERN_RESET_SERVICE = 'swim_pattern_node/reset'

# Lockstep: added to the contract's first topic list by the project (docs/lockstep.md).
# std_msgs/Header: a controller that answers ticks at its own period says on it when it
# next has to be waited for (stamp: that simulated time; frame_id: the node's full name).
LOCKSTEP_ANSWER = 'lockstep/answer'

TAIL_JOINT_NAMES = ('tail_joint_1', 'tail_joint_2', 'tail_joint_3')


@dataclasses.dataclass(frozen=True)
class QosSpec:
    """A QoS profile described without rclpy."""

    depth: int
    reliable: bool = True
    transient_local: bool = False


# Wall seconds a stopping process waits for its RELIABLE readers to acknowledge what it
# published (aifi_msgs_py.ros.runtime.wait_until_delivered): a gap a reader missed is
# repaired only at the writer's next heartbeat, and dies with the writer.
DELIVERY_WAIT_S = 3.0

SENSOR_QOS = QosSpec(depth=10)
# The overhead camera is for evaluation and recording, often by another process: 40 s of
# frames (the recorder's own queue, aifi_learning.recording.recorder_node.QUEUE_DEPTH),
# so that one running behind on a loaded machine catches up instead of losing frames (a
# RELIABLE KEEP_LAST writer drops unacknowledged samples once its history is full: a
# recorder process lost 30-140 of 500 frames in suite runs with a depth of 10, and 15-106
# with 250). TRANSIENT_LOCAL: a reader whose match the writer completes only after the
# graph has started (discovery under load) is sent the frames it missed, from that history,
# instead of losing them (183 of 500 once with depth 1000 alone).
CAMERA_QOS = QosSpec(depth=1000, transient_local=True)
COMMAND_QOS = QosSpec(depth=10)
STATUS_QOS = QosSpec(depth=10)
CLOCK_QOS = QosSpec(depth=10)
MARKER_QOS = QosSpec(depth=1, transient_local=True)
# Every bump of a run for a recorder or a viewer that joins late (a school bumps hundreds
# of times in five minutes).
BUMP_QOS = QosSpec(depth=1000, transient_local=True)
# Decisions (10 a second) for a recorder or a scorer in another process: 40 s of them, as
# the camera's CAMERA_QOS keeps 40 s of frames, and for the same reasons.
DECISION_QOS = QosSpec(depth=400, transient_local=True)
# The latest answer of each controller is all the simulator needs, also when it joins late;
# depth 10, not 1: a KEEP_LAST reader keeps that many samples of ALL its writers together.
LOCKSTEP_QOS = QosSpec(depth=10, transient_local=True)

# Which spec each topic uses: the one table nodes consult.
TOPIC_QOS = {
    IR_FRONT: SENSOR_QOS, IR_LEFT: SENSOR_QOS, IR_RIGHT: SENSOR_QOS, IR_DOWN: SENSOR_QOS,
    IMU: SENSOR_QOS, PRESSURE: SENSOR_QOS, JOINT_STATES: SENSOR_QOS, BATTERY: SENSOR_QOS,
    GROUND_TRUTH_ODOM: CAMERA_QOS, GROUND_TRUTH_BUMPS: BUMP_QOS, MARKERS: MARKER_QOS,
    CLOCK: CLOCK_QOS,
    TAIL_COMMANDS: COMMAND_QOS, BUOYANCY_COMMAND: COMMAND_QOS, COG_COMMAND: COMMAND_QOS,
    SWIM_PATTERN_COMMAND: COMMAND_QOS, SWIM_PATTERN_ACTIVE: STATUS_QOS,
    SWIM_PATTERN_DONE: STATUS_QOS, BEHAVIOUR_COMMAND: COMMAND_QOS,
    BEHAVIOUR_ACTIVE: STATUS_QOS, BEHAVIOUR_MANOEUVRE: STATUS_QOS,
    BEHAVIOUR_DECISION: DECISION_QOS,
    COGNITIVE_STATE: STATUS_QOS, COGNITIVE_REWARD: STATUS_QOS,
    COGNITIVE_VERTICAL_STATE: STATUS_QOS, COGNITIVE_VERTICAL_REWARD: STATUS_QOS,
    LOCKSTEP_ANSWER: LOCKSTEP_QOS,
}

# Topics no controller (swim-pattern, behaviour, cognitive code) may subscribe to: ground truth.
CONTROLLER_FORBIDDEN_TOPICS = (GROUND_TRUTH_ODOM, GROUND_TRUTH_BUMPS)
