"""The deployed lap and the school through the node graph: the graph runners that
:func:`~aifi_learning.experiments.scoring.lap.run_lap` (``graph_lap``) and
:func:`~aifi_learning.experiments.scoring.school.run_school` (``graph_school``) are handed.

The experiments score a run and know nothing of ROS; building the graph and starting it
with the ROS clients that start a border trip is here, so that ``ros_clients`` stands on
``experiments`` and not the other way round. The command layer hands these over for
``aifi lap --via-ros``, ``aifi lap-seeds --via-ros``, ``aifi evaluate --via-ros [--fish N]``
and ``aifi report``'s lap.
"""

from aifi_sim.world import FishSetup
from aifi_learning.experiments.scoring.bump_context import bump_contexts
from aifi_learning.experiments.scoring.lap import SHIPPED_TABLE, lap_decisions
from aifi_learning.harness.in_process_fish import StackTrace
from aifi_learning.ros_clients.border_trainer import BorderTripClient, add_border_graph
from aifi_learning.ros_clients.school_start import SchoolStartClient


def lap_via_ros(q_table, tank_file, start, duration, seed, domain_id, swim_parameters=None,
                record=None, sim_parameters=None):
    """The lap through the node graph, started as a border trip is
    (:meth:`~aifi_learning.ros_clients.border_trainer.BorderTripClient.run_trip`): the
    world paused and reset, the controllers reset, the planner's first decision taken at
    t = 0, then the world let go. So the graph swims the in-process lap decision for
    decision (tests/test_lap.py); a graph started running would decide a period late.

    What the fish was doing at each bump (the fourth of what it returns,
    :func:`~aifi_learning.experiments.scoring.bump_context.bump_contexts`) is read, as the bumps
    are, off the nodes composed in this process: the simulator's bump record and the
    decisions of behaviour_node's arbiter (its ``observers``), timed from the trip's start.
    A graph in other processes publishes its bumps (``ground_truth/bumps``) but not its
    decisions with a stamp, so a recording of one gives the bumps without this context."""
    from aifi_learning.launch.composed_graph import ComposedGraph
    from aifi_learning.launch.domains import own_domain

    steps, period = lap_decisions(duration)
    x, y, yaw, depth = start
    setup = FishSetup(x=x, y=y, yaw=yaw, depth=depth)
    with own_domain(domain_id) as domain, ComposedGraph(domain_id=domain) as graph:
        sim, _, behaviour, _ = add_border_graph(
            graph, mode='deploy', q_table=q_table, seed=seed, start=setup, tank_file=tank_file,
            decision_period=period, swim_parameters=swim_parameters,
            sim_parameters=sim_parameters)
        trace = StackTrace()
        behaviour.arbiter.observers.append(trace.decided)
        if record is not None:
            # Last, so that its first discovery (in its constructor) sees every publisher;
            # stamped on simulated time, as rosbag2 stamps receive times on the node's clock.
            from aifi_learning.recording.recorder_node import BagRecorderNode
            recorder = graph.add(BagRecorderNode, parameters={'output': str(record)},
                                 sim_time=True)
        client = BorderTripClient(graph.node('lap_recorder'), graph.executor)
        client.wait_until_ready()
        trip = client.run_trip(setup, seed, steps, period, learn=False)
        kinds, bumps = sim.sim.bump_kinds('aifi'), sim.sim.bump_record('aifi')
    if record is not None and recorder.failure is not None:
        raise recorder.failure   # the recording was lost (disk full): not a finished lap
    t0 = client.started
    decisions = [(t - t0, *rest) for t, *rest in trace.active if t >= t0]
    context = bump_contexts([(t - t0, *rest) for t, *rest in bumps], decisions)
    return trip.truth, [(i * period, s) for i, s in enumerate(trip.states)], kinds, context


def school_via_ros(tank_file, starts, duration, seed, q_table, domain_id, decision_period,
                   sim_parameters=None, levels=None, swim_parameters=None):
    """The school through the node graph: the simulator, each fish's camera track and each
    fish's decisions (read off its behaviour_node's arbiter, as :func:`lap_via_ros` does).
    ``levels``: each fish's depth level, its planner_node's ``task.desired_depth`` (the task
    set-up sets it on behaviour_node, and the school starts once it has), or None.
    ``swim_parameters``: every swim_pattern_node's start-up parameters (a learned sharp
    turn), or None for their own.

    Started as a border trip is
    (:class:`~aifi_learning.ros_clients.school_start.SchoolStartClient`: the world paused
    and reset, every fish's controllers reset, every planner's first decision taken at t0,
    then the world let go), so the graph swims the in-process school decision for decision
    (tests/test_school.py); a graph started running would decide a period late and run
    find-wall meanwhile."""
    from nav_msgs.msg import Odometry

    from aifi_behaviours.behaviour_node import BehaviourNode
    from aifi_cognitive.planner_node import PlannerNode
    from aifi_msgs_py import convert, ros_qos, topics
    from aifi_sim.sim_node import SimNode
    from aifi_swim_patterns.swim_pattern_node import SwimPatternNode
    from aifi_learning.launch.composed_graph import ComposedGraph
    from aifi_learning.launch.domains import own_domain

    names = [f'aifi{i}' for i in range(len(starts))]
    tracks = {name: [] for name in names}
    traces = {name: StackTrace() for name in names}
    with own_domain(domain_id) as domain, ComposedGraph(domain_id=domain) as graph:
        sim = graph.add(SimNode, namespace='/', parameters={
            **dict(sim_parameters or {}),
            'lockstep': True, 'paused': True, 'seed': int(seed), 'tank_file': str(tank_file),
            'fish_namespaces': ['/' + n for n in names],
            'start_poses': [float(v) for pose in starts for v in pose]})
        for i, name in enumerate(names):
            graph.add(SwimPatternNode, namespace=name, parameters=dict(swim_parameters or {}))
            behaviour = graph.add(BehaviourNode, namespace=name, parameters={'seed': int(seed)})
            behaviour.arbiter.observers.append(traces[name].decided)
            graph.add(PlannerNode, namespace=name, parameters={
                'mode': 'deploy', 'q_table': str(q_table or SHIPPED_TABLE),
                'decision_period': float(decision_period),
                **({} if levels is None else {'task.desired_depth': float(levels[i])})})
        probe = graph.node('school_recorder')
        for name in names:
            probe.create_subscription(
                Odometry, f'/{name}/{topics.GROUND_TRUTH_ODOM}',
                lambda m, name=name: tracks[name].append(convert.ground_truth_from_odom(m)),
                ros_qos.for_topic(topics.GROUND_TRUTH_ODOM))
        client = SchoolStartClient(probe, graph.executor, names, depths=levels)
        client.wait_until_ready()
        t0 = client.start()
        graph.spin_until_sim_time(t0 + duration, timeout_sec=max(600.0, 10 * duration))
    # the camera from the first tick after t0 (the reset's tick 0 is no sample in-process);
    # the decisions from t0, in the simulator's time as its contacts are
    return (sim.sim, {name: [o for o in track if t0 + 1e-3 < o.stamp <= t0 + duration + 1e-3]
                      for name, track in tracks.items()},
            {name: [d for d in trace.active if d[0] >= t0] for name, trace in traces.items()})
