"""Bad input (issue 7, item 3): property-based tests of every node's parameters and topics.

Hypothesis throws random parameter values and random message contents at
``sim_node``, ``swim_pattern_node``, ``behaviour_node``, ``planner_node``,
``tail_beat`` and ``bag_recorder`` (NaN, +-inf, huge, negative, wrong
lengths, empty strings, unknown names, wrong types), and checks that

* no node dies: every callback returns (an exception out of a callback
  comes out of ``spin_once`` and fails the test), and after each example
  the node still ticks, decides or answers;
* a parameter set is verdicted as docs/design.md: parameters says: invalid (out of
  the descriptor's range, not finite, wrong type, read-only, unknown name)
  is refused with a non-empty reason and changes nothing; valid (inside the
  range, read from ``describe_parameters``) is accepted, unless the node has
  a documented cross-parameter rule, and then the reason names it. A value
  within rclpy's edge tolerance (1e-6 relative) just outside a range may go
  either way, but whatever the verdict the node must stay consistent;
* the node's core sees what its parameters say (generator, arbiter,
  learner, event extractor, tail beat), and for ``sim_node`` anything it
  accepted resets into a world that stays finite (pose, velocities, joint
  angles within the servo stop, depth) over the next ticks;
* a malformed command is refused and changes nothing (``sim_node``'s
  joints, pump and CoG keep their value, a refused tail command does not
  answer the lockstep tick), a malformed reading never reaches the core's
  state, and what a node publishes stays finite and well-formed.

Each node is built once per test function and reused across the
hypothesis examples (hence the suppressed function-scoped-fixture health
check); each example restores the parameters it changed first, so examples
are independent. Parameters go through the node's own ``set_parameters``
/ ``set_parameters_atomically`` (the on-set callbacks) and, for some
examples, through the standard parameter services; messages go through a
probe node in the same context, spun (no sleeps) until the node's callback
has run. ``AIFI_PROPERTY_EXAMPLES`` overrides the 200 examples per test.
"""

import collections
import dataclasses
import math
import os
import sys
from pathlib import Path

import pytest

pytest.importorskip('hypothesis')
from hypothesis import HealthCheck, example, given, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402

import rclpy  # noqa: E402
from rcl_interfaces.msg import ParameterType  # noqa: E402
from rcl_interfaces.srv import SetParameters, SetParametersAtomically  # noqa: E402
from rclpy.exceptions import ParameterNotDeclaredException  # noqa: E402
from rclpy.parameter import Parameter  # noqa: E402
from rosgraph_msgs.msg import Clock  # noqa: E402
from sensor_msgs.msg import FluidPressure, Imu, Range  # noqa: E402
from std_msgs.msg import Float64, Float64MultiArray, String, UInt8  # noqa: E402
from std_srvs.srv import Trigger  # noqa: E402

from aifi_msgs_py import convert, topics  # noqa: E402
from aifi_msgs_py.ros import qos as ros_qos  # noqa: E402
from aifi_msgs_py.enums import Behaviour, SwimPattern  # noqa: E402
from aifi_msgs_py.ros.runtime import make_executor  # noqa: E402
from rostest_utils import spin_until  # noqa: E402

pytestmark = pytest.mark.ros

EXAMPLES = int(os.environ.get('AIFI_PROPERTY_EXAMPLES', '200'))
# In CI (``CI`` set, as .ci/run does) the examples are derandomised: the same 200+ each run,
# so a red CI is reproducible; elsewhere every run explores new ones.
PROPERTY = settings(max_examples=EXAMPLES, deadline=None, database=None,
                    derandomize=bool(os.environ.get('CI')),
                    suppress_health_check=[HealthCheck.function_scoped_fixture,
                                           HealthCheck.too_slow, HealthCheck.data_too_large])
TIMEOUT = 5.0   # wall seconds for any one callback to run / answer to come

T = ParameterType
VALID, INVALID, EITHER = 'valid', 'invalid', 'either'

# -- value strategies -----------------------------------------------------------------

TEXT = st.text(alphabet=st.characters(blacklist_categories=('Cs',), blacklist_characters='\x00'),
               max_size=24)
ANY_FLOAT = st.floats(allow_nan=True, allow_infinity=True)
NON_FINITE = st.sampled_from([math.nan, math.inf, -math.inf])
HUGE = st.sampled_from([1e308, -1e308, sys.float_info.max, -sys.float_info.max, 1e30, -1e30,
                        2.0 ** 63, 5e-324, -0.0])
NASTY_FLOAT = st.one_of(ANY_FLOAT, NON_FINITE, HUGE)
INT64 = st.one_of(st.integers(-2 ** 63, 2 ** 63 - 1),
                  st.sampled_from([-2 ** 63, -1, 0, 1, 2 ** 31, 2 ** 63 - 1]))

_OF_TYPE = {
    T.PARAMETER_BOOL: st.booleans(),
    T.PARAMETER_INTEGER: INT64,
    T.PARAMETER_DOUBLE: NASTY_FLOAT,
    T.PARAMETER_STRING: TEXT,
    T.PARAMETER_DOUBLE_ARRAY: st.lists(NASTY_FLOAT, min_size=1, max_size=9),
    T.PARAMETER_STRING_ARRAY: st.lists(TEXT, min_size=1, max_size=4),
    T.PARAMETER_INTEGER_ARRAY: st.lists(INT64, min_size=1, max_size=4),
    T.PARAMETER_BOOL_ARRAY: st.lists(st.booleans(), min_size=1, max_size=4),
}


def type_of(value):
    return Parameter.Type.from_parameter_value(value).value


def _range(desc):
    if desc.floating_point_range:
        r = desc.floating_point_range[0]
    elif desc.integer_range:
        r = desc.integer_range[0]
    else:
        return None
    return min(r.from_value, r.to_value), max(r.from_value, r.to_value)


def values_for(desc, extra=None):
    """Valid and invalid values for a parameter of descriptor ``desc``."""
    wrong = [s for t, s in _OF_TYPE.items() if t != desc.type]
    options = [st.one_of(wrong)]
    bounds = _range(desc)
    if desc.type == T.PARAMETER_DOUBLE:
        options.append(NASTY_FLOAT)
        if bounds is not None:
            lo, hi = bounds
            margin = 1e-5 * max(1.0, abs(lo), abs(hi))
            inside = st.one_of(st.floats(lo, hi), st.sampled_from([lo, hi]))
            outside = st.one_of(st.floats(max_value=lo - margin), st.floats(min_value=hi + margin))
            band = st.sampled_from([e + d * 5e-7 * abs(e) for e in (lo, hi) for d in (-1, 1) if e])
            options += [inside, inside, inside, outside, band]
    elif desc.type == T.PARAMETER_INTEGER:
        options.append(INT64)
        if bounds is not None:
            lo, hi = bounds
            options += [st.integers(lo, hi), st.integers(lo, hi), st.sampled_from([lo, hi]),
                        st.sampled_from([lo - 1, hi + 1])]
    elif desc.type in _OF_TYPE:
        options.append(_OF_TYPE[desc.type])
        if desc.type == T.PARAMETER_STRING:
            options.append(st.just(''))
    if extra is not None:
        options += [extra, extra]
    return st.one_of(options)


def descriptor_verdict(desc, value):
    """What the descriptor alone says of ``value``: VALID, INVALID or EITHER (edge band)."""
    if desc.read_only or type_of(value) != desc.type:
        return INVALID
    bounds = _range(desc)
    if desc.type == T.PARAMETER_DOUBLE:
        if not math.isfinite(value):
            return INVALID
        if bounds is not None:
            lo, hi = bounds
            if lo <= value <= hi:
                return VALID
            near = any(math.isclose(value, e, rel_tol=1e-6) for e in (lo, hi))
            return EITHER if near else INVALID
    if desc.type == T.PARAMETER_INTEGER and bounds is not None:
        return VALID if bounds[0] <= value <= bounds[1] else INVALID
    if desc.type == T.PARAMETER_DOUBLE_ARRAY and not all(math.isfinite(v) for v in value):
        return INVALID
    if desc.type == T.PARAMETER_STRING and desc.additional_constraints.startswith('one of: '):
        return VALID if value in desc.additional_constraints[8:].split(', ') else INVALID
    return VALID


UNKNOWN_NAMES = st.one_of(
    st.sampled_from(['', ' ', '.', 'nope', 'sharp_turn.bend_4', 'fish.fins', 'Alpha',
                     'cruise.frequency ', 'use_sim_time.x', 'events', 'fish..head_mass']),
    st.from_regex(r'[a-z_]{1,12}(\.[a-z_0-9]{1,12}){0,2}', fullmatch=True))


# -- the rig: one node under test, a probe, one executor ------------------------------------

class Rig:
    """The node under test and a probe node on one executor in the test's context."""

    def __init__(self, context, node):
        self.node = node
        self.executor = make_executor('events', context=context)
        self.probe = rclpy.create_node('bad_input_probe', context=context,
                                       namespace=node.get_namespace())
        self.executor.add_node(node)
        self.executor.add_node(self.probe)
        base = node.get_fully_qualified_name()
        self.set_one = self.probe.create_client(SetParameters, base + '/set_parameters')
        self.set_all = self.probe.create_client(SetParametersAtomically,
                                                base + '/set_parameters_atomically')
        self.table = parameter_table(node)
        self.baseline = snapshot(node, self.table)

    def spin_until(self, predicate, timeout=TIMEOUT):
        return spin_until(self.executor, predicate, timeout)

    def call(self, client, request):
        assert self.spin_until(client.service_is_ready), f'{client.srv_name} is not served'
        future = client.call_async(request)
        assert self.spin_until(future.done), f'no answer from {client.srv_name}: node dead?'
        return future.result()

    def publisher(self, msg_type, topic, qos_topic=None):
        pub = self.probe.create_publisher(msg_type, topic, ros_qos.for_topic(qos_topic or topic))
        assert self.spin_until(lambda: pub.get_subscription_count() > 0), topic
        return pub

    def collect(self, msg_type, topic):
        received = []
        self.probe.create_subscription(msg_type, topic, received.append, ros_qos.for_topic(topic))
        return received

    def restore(self, names=None):
        """Put back the baseline value of every parameter (of ``names``) that differs."""
        now = snapshot(self.node, self.table)
        changed = [Parameter(n, value=v) for n, v in self.baseline.items()
                   if now[n] != v and not self.table[n].read_only and (names is None or n in names)]
        if changed:
            result = self.node.set_parameters_atomically(changed)
            assert result.successful, result.reason

    def close(self):
        for node in (self.probe, self.node):
            self.executor.remove_node(node)
            node.destroy_node()
        self.executor.shutdown()


def parameter_table(node):
    names = list(node.list_parameters([], 0).names)
    return dict(zip(names, node.describe_parameters(names)))


def snapshot(node, table):
    out = {}
    for name in table:
        value = node.get_parameter_or(name).value   # unset (bag_recorder's topics): None
        out[name] = list(value) if isinstance(value, (list, tuple)) or hasattr(value, 'tolist') \
            else value
    return out


@pytest.fixture
def make_rig(ros_context):
    rigs = []

    def make(node_class, **kwargs):
        node = node_class(context=ros_context, **kwargs)
        rig = Rig(ros_context, node)
        rigs.append(rig)
        return rig
    yield make
    for rig in rigs:
        rig.close()


def overrides(**values):
    return [Parameter(k, value=v) for k, v in values.items()]


# -- the parameter property, shared by every node ----------------------------------------

@st.composite
def parameter_sets(draw, table, extras=None):
    """1-3 operations, each ('api' | 'atomic' | 'service', [(name, value), ...])."""
    extras = extras or {}
    names = sorted(table)
    ops = []
    for _ in range(draw(st.integers(1, 3))):
        route = draw(st.sampled_from(['api', 'api', 'atomic', 'service']))
        params = []
        for _ in range(1 if route == 'api' else draw(st.integers(1, 3))):
            if draw(st.integers(0, 9)) == 0:
                params.append((draw(UNKNOWN_NAMES.filter(lambda n: n not in table)),
                               draw(st.one_of(list(_OF_TYPE.values())))))
            else:
                name = draw(st.sampled_from(names))
                params.append((name, draw(values_for(table[name], extras.get(name)))))
        if len({n for n, _ in params}) == len(params):
            ops.append((route, params))
    return ops


def expected_verdict(rig, rule, params):
    """The verdict a batch should get, and the reason fragments that name a refusal."""
    pending = snapshot(rig.node, rig.table)
    pending.update(dict(params))
    verdicts, reasons = [], []
    for name, value in params:
        desc = rig.table.get(name)
        if desc is None:
            verdicts.append(INVALID)
            continue
        verdict = descriptor_verdict(desc, value)
        if verdict != INVALID and rule is not None:
            said = rule(rig, name, value, pending)
            if said == EITHER:
                verdict = EITHER
            elif said is not None:
                verdict = INVALID
                reasons.append(said)
        verdicts.append(verdict)
    if INVALID in verdicts:
        return INVALID, reasons
    return (VALID if all(v == VALID for v in verdicts) else EITHER), reasons


def apply(rig, route, params):
    """Set ``params`` by ``route``; return the SetParametersResult (refusals as results)."""
    node = rig.node
    ps = [Parameter(n, value=v) for n, v in params]
    unknown = [n for n, _ in params if n not in rig.table]
    if route == 'service':
        request = SetParametersAtomically.Request(parameters=[p.to_parameter_msg() for p in ps])
        if len(ps) == 1 and unknown:
            # the one-by-one service, as `ros2 param set` calls it
            return rig.call(rig.set_one, SetParameters.Request(
                parameters=request.parameters)).results[0]
        return rig.call(rig.set_all, request).result
    if unknown:
        try:    # rclpy raises, except for a name '' (the nodes refuse that one themselves)
            return node.set_parameters_atomically(ps) if route == 'atomic' else \
                node.set_parameters(ps)[0]
        except ParameterNotDeclaredException:
            return None
    if route == 'atomic':
        return node.set_parameters_atomically(ps)
    return node.set_parameters(ps)[0]


def check_parameter_examples(rig, data, rule=None, extras=None, after=None, restore_first=None):
    """One hypothesis example of the parameter property (see the module docstring)."""
    rig.restore()
    if restore_first is not None:
        restore_first()
    for route, params in data.draw(parameter_sets(rig.table, extras)):
        before = snapshot(rig.node, rig.table)
        verdict, reasons = expected_verdict(rig, rule, params)
        result = apply(rig, route, params)
        now = snapshot(rig.node, rig.table)
        what = f'{route} {params}: {result}'
        if result is None:      # unknown name through the node's own API: rclpy raised
            assert now == before, what
            continue
        if verdict == INVALID:
            assert not result.successful, f'accepted an invalid set: {what}'
        elif verdict == VALID:
            assert result.successful, f'refused a valid set: {what}'
        if result.successful:
            expected = dict(before)
            expected.update({n: (list(v) if isinstance(v, (list, tuple)) else v)
                             for n, v in params})
            assert now == expected, what
        else:
            assert result.reason.strip(), f'refused without a reason: {what}'
            assert now == before, f'a refused set changed something: {what}'
            only_rules = all(n in rig.table and descriptor_verdict(rig.table[n], v) != INVALID
                             for n, v in params)
            if verdict == INVALID and only_rules and reasons:
                assert any(f in result.reason for f in reasons), f'reason names no rule: {what}'
    if after is not None:
        after()


def run_property(test, name):
    """Run a hypothesis ``test`` (an inner @given function counting into ``test.examples``);
    check it ran at least EXAMPLES examples and print how many ran in how long."""
    import time
    test.examples = 0
    start = time.perf_counter()
    test()
    wall = time.perf_counter() - start
    print(f'{name}: {test.examples} examples in {wall:.2f} s')
    assert test.examples >= EXAMPLES, (name, test.examples)


def finite(*values):
    return all(isinstance(v, (int, float)) and math.isfinite(v) for v in values)


# =========================================================================================
# sim_node
# =========================================================================================

from aifi_sim.sim_node import SimNode  # noqa: E402
from aifi_sim.tank import load_tank  # noqa: E402

TANKS = Path(__file__).resolve().parent.parent / 'aifi_sim' / 'aifi_sim' / 'tanks'
SIM_BASE = dict(lockstep=True, lockstep_timeout=3600.0, seed=7, start_poses=[1.5, 1.0, 0.0, 0.5])


class ProbedSim(SimNode):
    """SimNode counting its command callbacks (so a test can spin until one has run)."""

    def __init__(self, **kwargs):
        self.seen = collections.Counter()
        super().__init__(**kwargs)

    def on_tail_command(self, port, msg):
        try:
            super().on_tail_command(port, msg)
        finally:
            self.seen['tail'] += 1

    def on_scalar_command(self, port, msg, which):
        try:
            super().on_scalar_command(port, msg, which)
        finally:
            self.seen[which] += 1


@pytest.fixture
def tank_files(tmp_path, monkeypatch):
    """Good and bad tank files; the working directory is an empty folder (random names)."""
    work = tmp_path / 'cwd'
    work.mkdir()
    monkeypatch.chdir(work)
    bad = tmp_path / 'bad'
    bad.mkdir()
    (bad / 'list.yaml').write_text('- 1\n- 2\n')
    (bad / 'broken.yaml').write_text('tank: {length: [\n')
    (bad / 'negative.yaml').write_text('tank: {length: -3.0, width: 2.0, depth: 1.0}\n')
    (bad / 'nan.yaml').write_text('tank: {length: .nan, width: 2.0, depth: 1.0}\n')
    (bad / 'binary.yaml').write_bytes(bytes(range(256)) * 4)
    good = sorted(str(p) for p in TANKS.glob('*.yaml'))
    return good, sorted(str(p) for p in bad.iterdir()) + [str(bad), str(tmp_path / 'missing.yaml')]


def sim_rule(rig, name, value, pending):
    """sim_node's documented rules beyond the descriptors (its docstring, _build_simulator)."""
    node = rig.node
    if name in ('fish_namespaces', 'fish_names'):
        return None if list(value) == list(rig.baseline[name]) else 'fixed at start-up'
    if name in ('start_poses', 'tank_file'):
        try:
            tank = load_tank(pending['tank_file'] or None)
        except ValueError:
            return 'tank file' if name == 'tank_file' else EITHER
        poses = list(pending['start_poses'])
        if len(poses) != 4 * len(node.ports):
            return 'start_poses' if name == 'start_poses' else EITHER
        if not all(math.isfinite(v) for v in poses):
            return 'finite'
        if not all(-math.pi <= poses[i + 2] <= math.pi for i in range(0, len(poses), 4)):
            return 'yaw'
        if not all(tank.contains(poses[i], poses[i + 1]) for i in range(0, len(poses), 4)):
            return 'outside the tank'
    return None


def world_is_sane(sim_node):
    sim = sim_node.sim
    limit = sim.fish_config.joint_limit
    for port in sim_node.ports:
        truth = sim.ground_truth(port.name)
        fish = sim.fish(port.name)
        state = dataclasses.astuple(truth)
        assert finite(*state), f'non-finite world state {truth}'
        assert finite(*fish.joint_angles(), *fish.joint_rates(), fish.depth, fish.pitch,
                      fish.sink_speed, fish.pump_fill, fish.cog), fish.joint_angles()
        assert all(abs(a) <= limit + 0.2 for a in fish.joint_angles()), \
            f'joints {fish.joint_angles()} beyond the servo stop +-{limit}'
        tank = sim.tank
        assert -0.3 <= truth.x <= tank.length + 0.3 and -0.3 <= truth.y <= tank.width + 0.3, \
            f'the fish left the tank: {truth}'
        assert 0.0 <= truth.depth <= tank.depth, truth


def sim_rig(make_rig, **params):
    base = dict(SIM_BASE)
    base.update(params)
    rig = make_rig(ProbedSim, namespace='aifi', parameter_overrides=overrides(**base))
    rig.tail = rig.publisher(Float64MultiArray, topics.TAIL_COMMANDS)
    rig.pump = rig.publisher(Float64, topics.BUOYANCY_COMMAND)
    rig.cog = rig.publisher(Float64, topics.COG_COMMAND)
    rig.clock = rig.collect(Clock, topics.CLOCK)   # a /clock subscriber: lockstep may start
    rig.reset = rig.probe.create_client(Trigger, topics.RESET_SERVICE)
    node = rig.node
    assert rig.spin_until(lambda: node.sim.tick > 0 and node._controllers_matched())
    return rig


def sim_ticks(rig, angles_list):
    """Publish valid tail commands; each answers one lockstep tick: spin until all are taken."""
    node = rig.node
    for angles in angles_list:
        start, seen = node.sim.tick, node.seen['tail']
        rig.tail.publish(Float64MultiArray(data=[float(a) for a in angles]))
        assert rig.spin_until(lambda: node.seen['tail'] > seen), 'tail command not taken'
        assert node.sim.tick == start + node.steps_per_tick, 'a valid command did not tick'


ANGLES = st.lists(st.floats(-3.0, 3.0), min_size=3, max_size=3)


def test_sim_node_parameters(make_rig, tank_files):
    good, bad = tank_files
    rig = sim_rig(make_rig)
    node = rig.node
    # Restored before the world is stepped: settings that may rightly hold the clock
    # (paused, or lockstep_expect naming a node that never announces itself).
    timing = {'control_rate', 'real_time_factor', 'lockstep', 'lockstep_timeout',
              'marker_rate', 'paused', 'lockstep_expect', 'use_sim_time'}
    pose = st.lists(st.floats(-1.0, 4.0), min_size=4, max_size=4)
    extras = {
        'tank_file': st.sampled_from(good + bad + ['']),
        'start_poses': st.one_of(pose, pose, st.lists(NASTY_FLOAT, max_size=9),
                                 st.just([1.5, 1.0, 1e300, 0.5]),
                                 st.lists(st.floats(0.0, 2.0), min_size=8, max_size=8)),
        'fish_namespaces': st.sampled_from([[''], ['aifi'], ['', 'b'], [], ['', '']]),
        'fish_names': st.sampled_from([[''], ['aifi'], ['x'], []]),
    }

    def reset_and_step(draw):
        rig.restore(timing)            # a runnable clock again; physical settings as set
        answer = rig.call(rig.reset, Trigger.Request())
        assert answer.success, f'accepted parameters that do not reset: {answer.message}'
        world_is_sane(node)
        sim_ticks(rig, draw(st.lists(ANGLES, min_size=10, max_size=10)))
        world_is_sane(node)

    @PROPERTY
    @given(data=st.data())
    def prop(data):
        prop.examples += 1
        check_parameter_examples(rig, data, sim_rule, extras, after=lambda: reset_and_step(
            data.draw))
    run_property(prop, 'sim_node parameters')


def test_sim_node_commands(make_rig):
    rig = sim_rig(make_rig)
    node = rig.node
    fish = node.sim.fish('aifi')
    limit = node.sim.fish_config.joint_limit
    command = st.one_of(
        st.tuples(st.just('tail'), st.lists(NASTY_FLOAT, max_size=6)),
        st.tuples(st.just('tail'), st.lists(NASTY_FLOAT, min_size=3, max_size=3)),
        st.tuples(st.just('tail'), ANGLES),
        st.tuples(st.sampled_from(['buoyancy', 'cog']), NASTY_FLOAT))

    @PROPERTY
    @given(commands=st.lists(command, min_size=1, max_size=4), last=st.lists(ANGLES, min_size=2,
                                                                             max_size=2))
    def prop(commands, last):
        prop.examples += 1
        for which, value in commands:
            targets, vertical = list(fish.joint_targets), (fish.pump_command, fish.cog_command)
            tick, seen = node.sim.tick, node.seen[which]
            if which == 'tail':
                rig.tail.publish(Float64MultiArray(data=value))
            else:
                (rig.pump if which == 'buoyancy' else rig.cog).publish(Float64(data=value))
            assert rig.spin_until(lambda: node.seen[which] > seen), f'{which} not taken'
            if which == 'tail':
                ok = len(value) == 3 and all(math.isfinite(v) for v in value)
                want = [max(-limit, min(limit, v)) for v in value] if ok else targets
                assert fish.joint_targets == want, (value, fish.joint_targets)
                # a refused command does not answer the lockstep tick
                assert node.sim.tick == tick + (node.steps_per_tick if ok else 0)
            else:
                i = 0 if which == 'buoyancy' else 1
                want = list(vertical)
                if math.isfinite(value):
                    want[i] = max(-1.0, min(1.0, value))
                assert [fish.pump_command, fish.cog_command] == want, (which, value)
                assert node.sim.tick == tick
            world_is_sane(node)
        sim_ticks(rig, last)
        world_is_sane(node)
    run_property(prop, 'sim_node commands')


# =========================================================================================
# the controllers: swim_pattern_node, behaviour_node, planner_node, tail_beat
# =========================================================================================

from aifi_behaviours.behaviour_node import BehaviourNode  # noqa: E402
from aifi_cognitive.events import EventConfig  # noqa: E402
from aifi_cognitive.planner_node import PlannerNode  # noqa: E402
from aifi_msgs_py.ros.params import settings_from_parameters  # noqa: E402
from aifi_sim.tail_beat_node import TailBeatNode  # noqa: E402
from aifi_swim_patterns.params import PARAMETER_GROUPS as SWIM_GROUPS  # noqa: E402
from aifi_swim_patterns.swim_pattern_node import SwimPatternNode  # noqa: E402
from aifi_behaviours.params import PARAMETER_GROUPS as BEHAVIOUR_GROUPS  # noqa: E402


def clock_msg(t):
    msg = Clock()
    convert.set_time(msg.clock, t)
    return msg


class Clocked:
    """A rig whose node runs on the probe's /clock."""

    def __init__(self, rig):
        self.rig = rig
        self.pub = rig.publisher(Clock, topics.CLOCK)
        self.now = 0.0

    def publish(self, t):
        self.now = t
        self.pub.publish(clock_msg(t))


def names_of(enum_cls):
    return [m.value for m in enum_cls]


def name_texts(enum_cls):
    """Known names, near misses and random text."""
    known = names_of(enum_cls)
    return st.one_of(st.sampled_from(known), st.sampled_from(
        [k.upper() for k in known] + [f' {k}' for k in known] + [k + '\n' for k in known] +
        ['', ' ', 'cruise_straight+ascent', 'keep_level', 'None', '\u00e9', 'a' * 300]), TEXT)


def groups_agree(node, groups, core_params):
    """The core's parameter dataclasses hold exactly the node's parameters."""
    for group, cls in groups.items():
        assert core_params[group] == settings_from_parameters(node, group, cls), group


class ProbedSwim(SwimPatternNode):
    def __init__(self, **kwargs):
        self.seen = collections.Counter()
        super().__init__(**kwargs)

    def _on_command(self, msg):
        try:
            super()._on_command(msg)
        finally:
            self.seen['command'] += 1

    def _tick(self, now):
        super()._tick(now)
        self.seen['tick'] += 1


def swim_rig(make_rig):
    rig = make_rig(ProbedSwim, namespace='aifi')
    rig.clock = Clocked(rig)
    rig.command = rig.publisher(String, topics.SWIM_PATTERN_COMMAND)
    rig.tails = rig.collect(Float64MultiArray, topics.TAIL_COMMANDS)
    rig.vertical = rig.collect(Float64, topics.BUOYANCY_COMMAND)
    rig.active = rig.collect(String, topics.SWIM_PATTERN_ACTIVE)
    return rig


def swim_ticks(rig, n=2):
    """Answered /clock ticks: each brings a tail command, finite and within +-pi + offset."""
    node = rig.node
    for _ in range(n):
        ticks, heard = node.seen['tick'], len(rig.tails)
        rig.clock.publish(node.ticks.now + 0.02)
        assert rig.spin_until(lambda: node.seen['tick'] > ticks and len(rig.tails) > heard), \
            'swim_pattern_node did not answer a tick'
        joints = list(rig.tails[-1].data)
        assert len(joints) == 3 and finite(*joints) and all(abs(j) <= 4.0 for j in joints), joints
    assert all(finite(m.data) and -1.0 <= m.data <= 1.0 for m in rig.vertical)
    assert all(a.data.split('+')[0] in names_of(SwimPattern) for a in rig.active)


def test_swim_pattern_node_parameters(make_rig):
    rig = swim_rig(make_rig)
    node = rig.node

    @PROPERTY
    @given(data=st.data())
    def prop(data):
        prop.examples += 1

        def after():
            groups_agree(node, SWIM_GROUPS, node.generator.params)
            node.generator.command(data.draw(st.sampled_from(names_of(SwimPattern))),
                                   node.ticks.now)
            swim_ticks(rig)
        check_parameter_examples(rig, data, after=after)
    run_property(prop, 'swim_pattern_node parameters')


def test_swim_pattern_node_commands_and_clock(make_rig):
    rig = swim_rig(make_rig)
    node = rig.node
    event = st.one_of(
        st.tuples(st.just('command'), name_texts(SwimPattern)),
        st.tuples(st.just('clock'), st.one_of(
            st.floats(0.0, 0.5),                       # ahead a little (or not at all)
            st.floats(-5.0, 0.0),                      # back: a restarted simulator
            st.sampled_from([1e6, 2.0 ** 31 - 1.0]))))  # far ahead

    @PROPERTY
    @given(events=st.lists(event, min_size=1, max_size=5))
    def prop(events):
        prop.examples += 1
        for kind, value in events:
            g = node.generator
            before = (g.tail, g.vertical, g._queued)
            if kind == 'command':
                seen = node.seen['command']
                rig.command.publish(String(data=value))
                assert rig.spin_until(lambda: node.seen['command'] > seen)
                if value not in names_of(SwimPattern):
                    assert (g.tail, g.vertical, g._queued) == before, value
            else:
                t = min(max(0.0, node.ticks.now + value), 2.0 ** 31 - 1.0) \
                    if value < 1e5 else value
                rig.clock.publish(t)
                assert rig.spin_until(lambda: abs(node.ticks.now - t) < 1e-6), t
        swim_ticks(rig)
    run_property(prop, 'swim_pattern_node commands')


class ProbedBehaviour(BehaviourNode):
    def __init__(self, **kwargs):
        self.seen = collections.Counter()
        super().__init__(**kwargs)

    def _check(self, accepted, topic, *what):
        super()._check(accepted, topic, *what)
        self.seen['reading'] += 1

    def _on_command(self, msg):
        try:
            super()._on_command(msg)
        finally:
            self.seen['command'] += 1

    def _decide(self, *now):     # (now) off ControlTicks, () off a sim-time timer
        super()._decide(*now)
        self.seen['decision'] += 1


def behaviour_rig(make_rig):
    rig = make_rig(ProbedBehaviour, namespace='aifi')
    rig.clock = Clocked(rig)
    rig.patterns = rig.collect(String, topics.SWIM_PATTERN_COMMAND)
    rig.actives = rig.collect(String, topics.BEHAVIOUR_ACTIVE)
    return rig


def behaviour_decides(rig):
    """The decision timer (sim time) still fires, and what it says is well-formed."""
    node = rig.node
    seen = node.seen['decision']
    rig.clock.publish(rig.clock.now + 0.1)
    assert rig.spin_until(lambda: node.seen['decision'] > seen), 'behaviour_node stopped deciding'
    assert all(m.data in names_of(SwimPattern) for m in rig.patterns)
    assert all(m.data in names_of(Behaviour) for m in rig.actives)
    p = node.arbiter.perception
    assert all(finite(r) and 0.0 <= r <= p.max_range for r in p.ranges.values()), p.ranges
    assert p.depth is None or (finite(p.depth) and p.depth >= 0.0)
    assert p.yaw is None or finite(p.yaw)
    assert finite(p.yaw_rate, p.forward_accel, p.depth_rate(), p.rate('left'), p.rate('right'))


def test_behaviour_node_parameters(make_rig):
    rig = behaviour_rig(make_rig)
    node = rig.node

    @PROPERTY
    @given(data=st.data())
    def prop(data):
        prop.examples += 1

        def after():
            groups_agree(node, BEHAVIOUR_GROUPS, node.arbiter.params)
            behaviour_decides(rig)
        check_parameter_examples(rig, data, after=after)
    run_property(prop, 'behaviour_node parameters')


STAMP = st.tuples(st.integers(0, 2 ** 31 - 1), st.integers(0, 2 ** 32 - 1))


def stamped(msg, stamp):
    msg.header.stamp.sec, msg.header.stamp.nanosec = stamp
    return msg


def test_behaviour_node_readings_and_commands(make_rig):
    rig = behaviour_rig(make_rig)
    node = rig.node
    ranges = {w: rig.publisher(Range, t) for w, t in topics.IR_TOPICS.items()}
    imu = rig.publisher(Imu, topics.IMU)
    pressure = rig.publisher(FluidPressure, topics.PRESSURE)
    command = rig.publisher(String, topics.BEHAVIOUR_COMMAND)
    near_stamp = st.one_of(STAMP, st.builds(lambda d: (int(rig.clock.now) + d, 0),
                                            st.integers(0, 2)))
    event = st.one_of(
        st.tuples(st.sampled_from(sorted(ranges)), NASTY_FLOAT, near_stamp),
        st.tuples(st.just('imu'), st.lists(NASTY_FLOAT, min_size=6, max_size=6), near_stamp),
        st.tuples(st.just('pressure'), st.one_of(NASTY_FLOAT, st.floats(9e4, 1.2e5)),
                  near_stamp),
        st.tuples(st.just('command'), name_texts(Behaviour), st.just(None)))

    @PROPERTY
    @given(events=st.lists(event, min_size=1, max_size=5))
    # Finite but beyond full scale, then a sound reading: taken, the depth rate between them
    # would overflow to -inf. Drawn examples find it only now and then, so CI runs it always.
    @example(events=[('pressure', 1.7976931348623157e308, (5, 0)),
                     ('imu', [0.0, 0.0, 0.0, 1.0, 0.0, 1.7976931348623157e308], (5, 0)),
                     ('pressure', 101325.0, (5, 1))])
    def prop(events):
        prop.examples += 1
        for kind, value, stamp in events:
            if kind == 'command':
                selected, seen = node.arbiter.selected, node.seen['command']
                command.publish(String(data=value))
                assert rig.spin_until(lambda: node.seen['command'] > seen)
                ok = value in names_of(Behaviour) and value != 'keep_level'
                assert node.arbiter.selected == (Behaviour(value) if ok else selected), value
                continue
            seen = node.seen['reading']
            if kind == 'imu':
                msg = Imu()
                o = msg.orientation
                o.x, o.y, o.z, o.w, msg.angular_velocity.z, msg.linear_acceleration.x = value
                imu.publish(stamped(msg, stamp))
            elif kind == 'pressure':
                pressure.publish(stamped(FluidPressure(fluid_pressure=value), stamp))
            else:
                ranges[kind].publish(stamped(Range(range=value, max_range=0.4), stamp))
            assert rig.spin_until(lambda: node.seen['reading'] > seen), kind
        behaviour_decides(rig)
    run_property(prop, 'behaviour_node readings')


class ProbedPlanner(PlannerNode):
    def __init__(self, **kwargs):
        self.seen = collections.Counter()
        super().__init__(**kwargs)

    def _on_range(self, which, msg):
        super()._on_range(which, msg)
        self.seen['reading'] += 1

    def _on_imu(self, msg):
        super()._on_imu(msg)
        self.seen['reading'] += 1

    def _decide(self, now):
        super()._decide(now)
        self.seen['decision'] += 1


def planner_rig(make_rig):
    rig = make_rig(ProbedPlanner, namespace='aifi',
                   parameter_overrides=overrides(decision_period=0.1))
    rig.clock = Clocked(rig)
    rig.commands = rig.collect(String, topics.BEHAVIOUR_COMMAND)
    rig.states = rig.collect(UInt8, topics.COGNITIVE_STATE)
    rig.rewards = rig.collect(Float64, topics.COGNITIVE_REWARD)
    rig.end_trip = rig.probe.create_client(Trigger, topics.COGNITIVE_END_TRIP_SERVICE)
    return rig


def planner_decides(rig):
    node = rig.node
    seen = node.seen['decision']
    rig.clock.publish(rig.clock.now + 0.1)
    assert rig.spin_until(lambda: node.seen['decision'] > seen and
                          len(rig.commands) >= node.decisions), 'planner_node stopped deciding'
    assert all(m.data in names_of(Behaviour) for m in rig.commands)
    assert all(0 <= m.data <= 3 for m in rig.states)
    assert all(finite(m.data) for m in rig.rewards)
    ev = node.planner.events
    for history in (ev._front, ev._left, ev._right):
        assert all(finite(v) and v >= 0.0 for v in history), list(history)
    assert np_finite(node.planner.learner.q)


def np_finite(array):
    import numpy as np
    return bool(np.all(np.isfinite(array)))


def planner_rule(rig, name, value, pending):
    """alpha in (0, 1] (its description; the learner's rule), inside the descriptor's [0, 1]."""
    return 'alpha' if name == 'alpha' and value <= 0.0 else None


def test_planner_node_parameters(make_rig):
    rig = planner_rig(make_rig)
    node = rig.node

    @PROPERTY
    @given(data=st.data())
    def prop(data):
        prop.examples += 1

        def after():
            learner = node.planner.learner
            for name in ('alpha', 'gamma', 'epsilon'):
                assert getattr(learner, name) == node.get_parameter(name).value, name
            assert node.planner.events.config == settings_from_parameters(node, 'events',
                                                                          EventConfig)
            planner_decides(rig)
        check_parameter_examples(rig, data, planner_rule, after=after)
    run_property(prop, 'planner_node parameters')


def test_planner_node_readings_and_trips(make_rig):
    rig = planner_rig(make_rig)
    node = rig.node
    ranges = {w: rig.publisher(Range, topics.IR_TOPICS[w]) for w in ('front', 'left', 'right')}
    imu = rig.publisher(Imu, topics.IMU)
    sample = st.tuples(st.just('sample'), st.lists(st.one_of(NASTY_FLOAT, st.floats(0.0, 0.5)),
                                                   min_size=3, max_size=3), STAMP)
    event = st.one_of(
        sample, sample,
        st.tuples(st.sampled_from(sorted(ranges)), NASTY_FLOAT, STAMP),
        st.tuples(st.just('imu'), NASTY_FLOAT, STAMP),
        st.tuples(st.just('end_trip'), st.none(), st.none()))

    @PROPERTY
    @given(events=st.lists(event, min_size=1, max_size=5))
    def prop(events):
        prop.examples += 1
        for kind, value, stamp in events:
            if kind == 'end_trip':
                assert rig.call(rig.end_trip, Trigger.Request()).success
                continue
            seen = node.seen['reading']
            if kind == 'imu':
                msg = Imu()
                msg.linear_acceleration.x = value
                imu.publish(stamped(msg, stamp))
                expect = 1
            elif kind == 'sample':     # the three of one stamp: one IR sample
                for which, v in zip(('front', 'left', 'right'), value):
                    ranges[which].publish(stamped(Range(range=v, max_range=0.4), stamp))
                expect = 3
            else:
                ranges[kind].publish(stamped(Range(range=value, max_range=0.4), stamp))
                expect = 1
            assert rig.spin_until(lambda: node.seen['reading'] >= seen + expect), kind
        planner_decides(rig)
    run_property(prop, 'planner_node readings')


class ProbedTailBeat(TailBeatNode):
    def __init__(self, **kwargs):
        self.seen = collections.Counter()
        super().__init__(**kwargs)

    def _tick(self, now):
        super()._tick(now)
        self.seen['tick'] += 1


def tail_beat_rig(make_rig):
    rig = make_rig(ProbedTailBeat, namespace='aifi',
                   parameter_overrides=overrides(use_sim_time=True))
    rig.clock = Clocked(rig)
    rig.tails = rig.collect(Float64MultiArray, topics.TAIL_COMMANDS)
    return rig


def tail_beat_ticks(rig, ahead=0.02):
    node = rig.node
    ticks, heard = node.seen['tick'], len(rig.tails)
    rig.clock.publish(node.ticks.now + ahead)
    assert rig.spin_until(lambda: node.seen['tick'] > ticks and len(rig.tails) > heard), \
        'tail_beat did not answer a tick'
    joints = list(rig.tails[-1].data)
    assert len(joints) == 3 and finite(*joints), joints


def test_tail_beat_parameters(make_rig):
    rig = tail_beat_rig(make_rig)
    node = rig.node

    @PROPERTY
    @given(data=st.data())
    def prop(data):
        prop.examples += 1

        def after():
            beat = node.beat()
            assert (beat.frequency, beat.phase_lag, beat.bias) == tuple(
                node.get_parameter(n).value for n in ('frequency', 'phase_lag', 'bias'))
            assert node.ticks.period == pytest.approx(
                1.0 / node.get_parameter('control_rate').value)
            tail_beat_ticks(rig)
        check_parameter_examples(rig, data, after=after)
    run_property(prop, 'tail_beat parameters')


def test_tail_beat_clock(make_rig):
    rig = tail_beat_rig(make_rig)
    node = rig.node
    jump = st.one_of(st.floats(0.0, 1.0), st.floats(-10.0, 0.0), st.sampled_from([1e6, 2e9]))

    @PROPERTY
    @given(jumps=st.lists(jump, min_size=1, max_size=4))
    def prop(jumps):
        prop.examples += 1
        for d in jumps:
            t = min(max(0.0, node.ticks.now + d), 2.0 ** 31 - 1.0)
            rig.clock.publish(t)
            assert rig.spin_until(lambda: abs(node.ticks.now - t) < 1e-6), t
        tail_beat_ticks(rig)
    run_property(prop, 'tail_beat clock')


# =========================================================================================
# bag_recorder (parameters only, all read-only once it runs)
# =========================================================================================

from aifi_learning.recording.bag_writer import INCOMPLETE_SUFFIX  # noqa: E402
from aifi_learning.recording.recorder_node import BagRecorderNode  # noqa: E402


def test_bag_recorder_parameters(ros_context, tmp_path, monkeypatch):
    """Random start-up values either start a recorder (then every set is refused, read-only,
    and its bag is finished on destroy) or are refused with a ValueError naming the fault,
    leaving nothing behind; never another exception."""
    work = tmp_path / 'cwd'
    work.mkdir()
    monkeypatch.chdir(work)                       # relative outputs land here
    (work / 'a_file').write_text('x')
    (work / 'full').mkdir()
    (work / 'full' / 'x').write_text('x')
    (work / 'empty').mkdir()
    safe_name = st.text(alphabet='abcdefghij0123456789._- ', min_size=0, max_size=12)
    new_bag = st.builds(lambda n, i: str(tmp_path / 'bags' / f'{n}{i}'), safe_name,
                        st.integers(0, 10 ** 9))
    output = st.one_of(new_bag, new_bag, new_bag, new_bag, safe_name,
                       st.sampled_from(['', ' ', 'a_file', 'full', 'empty', '.']),
                       st.one_of([s for t, s in _OF_TYPE.items() if t != T.PARAMETER_STRING]))
    good_topics = st.lists(st.sampled_from(['/clock', 'imu', '~/x', 'ir/front']),
                           min_size=1, max_size=3)
    topics_value = st.one_of(good_topics, good_topics, good_topics,
                             st.lists(TEXT, min_size=1, max_size=3),
                             st.one_of([s for t, s in _OF_TYPE.items()
                                        if t != T.PARAMETER_STRING_ARRAY]))
    period = values_for(_period_descriptor())
    counter = collections.Counter()

    @PROPERTY
    @given(values=st.fixed_dictionaries({'output': output}, optional={
        'topics': topics_value, 'discovery_period': period}),
        later=st.lists(st.tuples(st.sampled_from(['output', 'topics', 'discovery_period', '']),
                                 st.one_of(list(_OF_TYPE.values()))), max_size=2))
    def prop(values, later):
        prop.examples += 1
        before = set(work.iterdir()) | set((tmp_path / 'bags').glob('*'))
        try:
            node = BagRecorderNode(context=ros_context, parameter_overrides=overrides(**values))
        except ValueError as exc:
            counter['refused'] += 1
            assert str(exc).strip()
            after = set(work.iterdir()) | set((tmp_path / 'bags').glob('*'))
            assert not [p for p in after - before if INCOMPLETE_SUFFIX in p.name], after - before
            return
        counter['started'] += 1
        try:
            snap = snapshot(node, parameter_table(node))
            for name, value in later:
                try:
                    result = node.set_parameters([Parameter(name, value=value)])[0]
                except ParameterNotDeclaredException:
                    continue
                assert not result.successful and result.reason, (name, value)
            assert snapshot(node, parameter_table(node)) == snap
        finally:
            node.destroy_node()
        assert node.bag_path is not None and node.bag_path.is_dir()
    run_property(prop, 'bag_recorder parameters')
    print(dict(counter))
    assert counter['started'] and counter['refused']


def _period_descriptor():
    from rcl_interfaces.msg import FloatingPointRange, ParameterDescriptor
    return ParameterDescriptor(type=T.PARAMETER_DOUBLE, floating_point_range=[
        FloatingPointRange(from_value=0.01, to_value=60.0)])


# =========================================================================================
# regressions: the bugs the properties found, as plain tests
# =========================================================================================

@pytest.mark.parametrize('node_class', [SimNode, SwimPatternNode, BehaviourNode, PlannerNode,
                                        TailBeatNode, BagRecorderNode])
def test_a_parameter_named_empty_is_refused_and_not_declared(ros_context, tmp_path, node_class):
    """rclpy 7.1.6 lets a parameter named '' past its undeclared check; every node refused
    nothing and declared it. Now each names it in the refusal."""
    kwargs = {'parameter_overrides': overrides(output=str(tmp_path / 'bag'))} \
        if node_class is BagRecorderNode else {}
    node = node_class(context=ros_context, **kwargs)
    try:
        result = node.set_parameters([Parameter('', value=False)])[0]
        assert not result.successful and "'' is not a parameter" in result.reason
        assert not node.has_parameter('')
    finally:
        node.destroy_node()


def test_planner_refuses_alpha_zero_with_the_reason_and_stays_alive(make_rig):
    """alpha = 0 is inside the descriptor's [0, 1] but the learner wants (0, 1]: it was
    accepted, then the post-set callback raised (the parameter service's caller got no
    answer and the executor the exception: the node died), the parameter left at 0."""
    rig = planner_rig(make_rig)
    node = rig.node
    for value in (0.0, 1.0 + 5e-7):
        answer = rig.call(rig.set_all, SetParametersAtomically.Request(
            parameters=[Parameter('alpha', value=value).to_parameter_msg()]))
        assert not answer.result.successful and 'alpha' in answer.result.reason
        assert node.get_parameter('alpha').value == 0.5 == node.planner.learner.alpha
    assert node.set_parameters([Parameter('alpha', value=1.0)])[0].successful
    assert node.planner.learner.alpha == 1.0
    planner_decides(rig)


def test_planner_save_every_has_a_range(ros_context):
    node = PlannerNode(context=ros_context)
    try:
        assert not node.set_parameters([Parameter('save_every', value=-5)])[0].successful
        assert node.set_parameters([Parameter('save_every', value=0)])[0].successful
    finally:
        node.destroy_node()


def test_tail_beat_control_rate_is_read_only(ros_context):
    """It was accepted at run time and changed nothing (the tick period is fixed at start)."""
    node = TailBeatNode(context=ros_context,
                        parameter_overrides=overrides(control_rate=100.0))
    try:
        assert node.ticks.period == pytest.approx(0.01)
        result = node.set_parameters([Parameter('control_rate', value=20.0)])[0]
        assert not result.successful and 'read-only' in result.reason
    finally:
        node.destroy_node()


def test_a_binary_tank_file_is_refused_naming_the_file(ros_context, tmp_path):
    """Its UnicodeDecodeError passed as the reason ("'utf-8' codec can't decode byte ..."),
    which named neither the parameter nor the file."""
    binary = tmp_path / 'tank.yaml'
    binary.write_bytes(bytes(range(256)))
    node = SimNode(context=ros_context)
    try:
        result = node.set_parameters([Parameter('tank_file', value=str(binary))])[0]
        assert not result.successful and f'tank file {binary}: not a text file' in result.reason
    finally:
        node.destroy_node()


def test_bag_recorder_closes_after_warning_about_a_missing_topic(ros_context, tmp_path):
    """close() warned (a topic never found) and then said 'info' from the same line:
    rclpy raised 'Logger severity cannot be changed between calls' out of destroy_node."""
    for i in range(2):   # the second recorder in the process hit it at once
        node = BagRecorderNode(context=ros_context, parameter_overrides=overrides(
            output=str(tmp_path / f'bag{i}'), topics=['/never_published']))
        node.destroy_node()
        assert node.bag_path == tmp_path / f'bag{i}' and node.bag_path.is_dir()
