"""The deployed lap and the school through the node graph: the graph runners that
:func:`~aifi_learning.experiments.scoring.lap.run_lap` (``graph_lap``) and
:func:`~aifi_learning.experiments.scoring.school.run_school` (``graph_school``) are handed.

The experiments score a run and know nothing of ROS; building the graph and starting it
with the ROS clients that start a border trip is here, so that ``ros_clients`` stands on
``experiments`` and not the other way round. The command layer hands these over for
``aifi lap --via-ros``, ``aifi lap-seeds --via-ros``, ``aifi evaluate --via-ros [--fish N]``
and ``aifi report``'s lap.

A run is scored from what the graph publishes, as a scorer in another process would see
it (:class:`GraphWatch`): the overhead camera (``ground_truth/odom``), every bump
(``ground_truth/bumps``: what struck what, which obstacle or fish and which of its parts,
and how long before it each fish's IR had first seen the other) and every decision of the
behaviour layer, stamped (``behaviour/decision``). Nothing is read off the simulator
composed in the process.
"""

import dataclasses

from diagnostic_msgs.msg import DiagnosticArray
from visualization_msgs.msg import Marker

from aifi_msgs_py import convert, topics
from aifi_msgs_py.ros import qos as ros_qos
from aifi_msgs_py.readings import BUMP_KINDS
from aifi_sim.contacts import fish_contacts
from aifi_sim.world import FishSetup
from aifi_learning.experiments.scoring.bump_context import bump_contexts, decision_row
from aifi_learning.experiments.scoring.lap import SHIPPED_TABLE, lap_decisions
from aifi_learning.ros_clients.border_trainer import BorderTripClient, add_border_graph
from aifi_learning.ros_clients.school_start import SchoolStartClient

DRAIN_SPINS = 50   # executor turns, with nothing waited for, to take in the last messages


class GraphWatch:
    """The bumps and the behaviour layer's decisions of the fish under ``namespaces``, as
    ``node`` (any node of the graph's executor) hears them on ``ground_truth/bumps`` and
    ``behaviour/decision``: ``bumps[ns]`` the :class:`~aifi_msgs_py.readings.Bump` s and
    ``decisions[ns]`` the :class:`~aifi_msgs_py.readings.DecisionRecord` s, in the order
    published. A malformed message raises, naming the topic (a scorer must not miss a
    bump). Subscribe before the run starts: both topics keep their history for a late
    reader, but only so far."""

    def __init__(self, node, namespaces):
        self.bumps = {ns: [] for ns in namespaces}
        self.decisions = {ns: [] for ns in namespaces}
        qos = ros_qos.for_topic
        for ns in namespaces:
            prefix = '/' + ns.strip('/') + '/'
            node.create_subscription(
                Marker, prefix + topics.GROUND_TRUTH_BUMPS,
                lambda m, ns=ns: self.bumps[ns].append(convert.bump_from_marker(m)),
                qos(topics.GROUND_TRUTH_BUMPS))
            node.create_subscription(
                DiagnosticArray, prefix + topics.BEHAVIOUR_DECISION,
                lambda m, ns=ns: self.decisions[ns].append(convert.decision_from_msg(m)),
                qos(topics.BEHAVIOUR_DECISION))

    def drain(self, executor):
        """Take in what is on its way (the run's last tick's bump and decision)."""
        for _ in range(DRAIN_SPINS):
            executor.spin_once(timeout_sec=0.0)

    def bump_log(self, ns, since, until, zero=0.0):
        """The :class:`~aifi_msgs_py.readings.Bump` s stamped in ``(since, until]``, timed
        from ``zero``."""
        return [dataclasses.replace(b, stamp=b.stamp - zero) if zero else b
                for b in self.bumps[ns] if since < b.stamp <= until + 1e-9]

    def bump_record(self, ns, since, until, zero=0.0):
        """The bumps stamped in ``(since, until]`` as the simulator's record gives them,
        ``(time - zero, part, struck)``."""
        return [(b.stamp, b.part, b.struck) for b in self.bump_log(ns, since, until, zero)]

    def decision_record(self, ns, since, until, zero=0.0):
        """The decisions stamped in ``[since, until]`` as the arbiter's observers record
        them, ``(time - zero, active, tail, manoeuvre)``."""
        return [decision_row(d, zero) for d in self.decisions[ns]
                if since - 1e-9 <= d.stamp <= until + 1e-9]


def bump_kinds(bump_record):
    """``{'wall', 'obstacle', 'fish'}``: how many of ``bump_record`` struck each, as
    :meth:`Simulator.bump_kinds <aifi_sim.world.Simulator.bump_kinds>` counts them."""
    kinds = dict.fromkeys(BUMP_KINDS, 0)
    for _, _, struck in bump_record:
        kinds[struck] += 1
    return kinds


def lap_via_ros(q_table, tank_file, start, duration, seed, domain_id, swim_parameters=None,
                record=None, sim_parameters=None, behaviour_parameters=None):
    """The lap through the node graph, started as a border trip is
    (:meth:`~aifi_learning.ros_clients.border_trainer.BorderTripClient.run_trip`): the
    world paused and reset, the controllers reset, the planner's first decision taken at
    t = 0, then the world let go. So the graph swims the in-process lap decision for
    decision (tests/test_lap.py); a graph started running would decide a period late.

    The bumps and what the fish was doing at each (the third and fourth of what it
    returns, :func:`~aifi_learning.experiments.scoring.bump_context.bump_contexts`) are
    what the graph published (:class:`GraphWatch`), timed from the trip's start."""
    from aifi_learning.launch.composed_graph import ComposedGraph
    from aifi_learning.launch.domains import own_domain

    steps, period = lap_decisions(duration)
    x, y, yaw, depth = start
    setup = FishSetup(x=x, y=y, yaw=yaw, depth=depth)
    with own_domain(domain_id) as domain, ComposedGraph(domain_id=domain) as graph:
        add_border_graph(
            graph, mode='deploy', q_table=q_table, seed=seed, start=setup, tank_file=tank_file,
            decision_period=period, swim_parameters=swim_parameters,
            sim_parameters=sim_parameters, behaviour_parameters=behaviour_parameters)
        if record is not None:
            # Last, so that its first discovery (in its constructor) sees every publisher;
            # stamped on simulated time, as rosbag2 stamps receive times on the node's clock.
            from aifi_learning.recording.recorder_node import BagRecorderNode
            recorder = graph.add(BagRecorderNode, parameters={'output': str(record)},
                                 sim_time=True)
        client = BorderTripClient(graph.node('lap_recorder'), graph.executor)
        watch = GraphWatch(client.node, ['aifi'])
        client.wait_until_ready()
        trip = client.run_trip(setup, seed, steps, period, learn=False)
        watch.drain(graph.executor)
    if record is not None and recorder.failure is not None:
        raise recorder.failure   # the recording was lost (disk full): not a finished lap
    t0 = client.started
    t_end = t0 + steps * period
    log = watch.bump_log('aifi', t0, t_end, zero=t0)
    context = bump_contexts(log, watch.decision_record('aifi', t0, t_end, zero=t0))
    return (trip.truth, [(i * period, s) for i, s in enumerate(trip.states)],
            bump_kinds([(b.stamp, b.part, b.struck) for b in log]), context)


def school_via_ros(tank_file, starts, duration, seed, q_table, domain_id, decision_period,
                   sim_parameters=None, levels=None, swim_parameters=None,
                   behaviour_parameters=None):
    """The school through the node graph: its bumps and contacts (a :class:`SchoolScore`),
    each fish's camera track and each fish's decisions (``behaviour/decision``) before
    ``duration``, as in-process.
    ``levels``: each fish's depth level, its planner_node's ``task.desired_depth`` (the task
    set-up sets it on behaviour_node, and the school starts once it has), or None.
    ``swim_parameters``: every swim_pattern_node's start-up parameters (a learned sharp
    turn), or None for their own; ``behaviour_parameters``: every behaviour_node's, the
    same.

    Started as a border trip is
    (:class:`~aifi_learning.ros_clients.school_start.SchoolStartClient`: the world paused
    and reset, every fish's controllers reset, every planner's first decision taken at t0,
    then the world let go), so the graph swims the in-process school decision for decision
    (tests/test_school.py); a graph started running would decide a period late and run
    find-wall meanwhile."""
    from nav_msgs.msg import Odometry

    from aifi_behaviours.behaviour_node import BehaviourNode
    from aifi_cognitive.planner_node import PlannerNode
    from aifi_sim.sim_node import SimNode
    from aifi_swim_patterns.swim_pattern_node import SwimPatternNode
    from aifi_learning.launch.composed_graph import ComposedGraph
    from aifi_learning.launch.domains import own_domain

    names = [f'aifi{i}' for i in range(len(starts))]
    tracks = {name: [] for name in names}
    with own_domain(domain_id) as domain, ComposedGraph(domain_id=domain) as graph:
        graph.add(SimNode, namespace='/', parameters={
            **dict(sim_parameters or {}),
            'lockstep': True, 'paused': True, 'seed': int(seed), 'tank_file': str(tank_file),
            'fish_namespaces': ['/' + n for n in names],
            'start_poses': [float(v) for pose in starts for v in pose]})
        for i, name in enumerate(names):
            graph.add(SwimPatternNode, namespace=name, parameters=dict(swim_parameters or {}))
            graph.add(BehaviourNode, namespace=name,
                      parameters={**dict(behaviour_parameters or {}), 'seed': int(seed)})
            graph.add(PlannerNode, namespace=name, parameters={
                'mode': 'deploy', 'q_table': str(q_table or SHIPPED_TABLE),
                'decision_period': float(decision_period),
                **({} if levels is None else {'task.desired_depth': float(levels[i])})})
        probe = graph.node('school_recorder')
        watch = GraphWatch(probe, names)
        for name in names:
            probe.create_subscription(
                Odometry, f'/{name}/{topics.GROUND_TRUTH_ODOM}',
                lambda m, name=name: tracks[name].append(convert.ground_truth_from_odom(m)),
                ros_qos.for_topic(topics.GROUND_TRUTH_ODOM))
        client = SchoolStartClient(probe, graph.executor, names, depths=levels)
        client.wait_until_ready()
        t0 = client.start()
        graph.spin_until_sim_time(t0 + duration, timeout_sec=max(600.0, 10 * duration))
        watch.drain(graph.executor)
    # the camera from the first tick after t0 (the reset's tick 0 is no sample in-process);
    # the decisions from t0, in the simulator's time as its contacts are
    t_end = t0 + duration
    return (SchoolScore(watch, t0, t_end),
            {name: [o for o in track if t0 + 1e-3 < o.stamp <= t_end + 1e-3]
             for name, track in tracks.items()},
            {name: watch.decision_record(name, t0, t_end - 1e-6) for name in names})


class SchoolScore:
    """What :func:`~aifi_learning.experiments.scoring.school.run_school` reads of a school's
    run from ``t0`` to ``t_end``, as the graph published it (``watch``, a
    :class:`GraphWatch`): each fish's bumps, and its fish-to-fish contacts among them, in
    the simulator's time."""

    def __init__(self, watch, t0, t_end):
        self.watch, self.t0, self.t_end = watch, t0, t_end

    def bump_kinds(self, name):
        return bump_kinds(self.watch.bump_record(name, self.t0, self.t_end))

    def fish_contacts(self, name):
        return fish_contacts(self.watch.bump_log(name, self.t0, self.t_end))
