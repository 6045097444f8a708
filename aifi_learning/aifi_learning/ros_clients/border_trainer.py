"""The q_learning_trainer through ROS: ``aifi learn-border --via-ros``.

The same learning as :mod:`aifi_learning.experiments.training.border_learning` (its reference
semantics: trips of ``steps`` decisions, ``starts`` 'continue' or 'random',
the per-trip RMS of Figure 6.6 from the overhead camera, the same
:class:`~aifi_learning.experiments.training.border_learning.TripRecord` list, ``trips.csv``,
``q_table.json`` and figures), but the planner is ``planner_node`` in learn
mode inside the full node graph (sim_node in lockstep, swim_pattern_node,
behaviour_node, planner_node), composed in this process by
:func:`run_via_ros` with :class:`~aifi_learning.launch.composed_graph.ComposedGraph`.
The trainer only talks ROS (:class:`BorderTripClient`), so the same client
drives a graph in other processes.

One trip, through standard interfaces only:

1. ``<ns>/sim_node/set_parameters_atomically``: ``seed`` (the trip's seed,
   ``seed * 100_003 + trip`` as in-process), ``start_poses`` (the trip's start)
   and ``paused`` true; then ``<ns>/reset``: the fish at its start, at rest,
   held at the reset world's tick 0 (simulated time t0, read from the answer);
   then behaviour_node's ``seed`` (``set_parameters_atomically``) := the trip's
   seed, and ``<ns>/behaviour_node/reset`` and ``<ns>/swim_pattern_node/reset``:
   the controller starts afresh, wander seeded as in-process, where each trip
   gets a new controller;
2. ``<ns>/cognitive/end_trip`` (planner_node): no update bridges two trips,
   the event history is forgotten, the trip's first decision is taken at
   once (on ``cognitive/state`` and ``behaviour/command``) and the planner's
   decision timer restarts, so decisions fall at t0, t0 + period, ... as
   in-process;
3. ``paused`` false; spin until the planner has published ``steps``
   decisions on ``<ns>/cognitive/state`` (``steps + 1`` when learning: the
   last one only takes the reward and update of the trip's last action, as
   :func:`aifi_learning.harness.border_trips.run_trip` does), the simulated time has
   reached t0 + steps * period and the camera's sample of that tick has
   arrived on ``<ns>/ground_truth/odom`` (evaluation only: the trip's RMS,
   its end pose);
4. ``paused`` true, and (learning) ``<ns>/cognitive/save``: the planner saves
   its table (``q_table`` = ``<out>/q_table.json``) and takes no decision (the
   next trip's ``end_trip`` ends this one); the trainer reads the table back for
   the record's greedy policy.

The two paths swim the same trips and learn the same table, decision for
decision (tests/test_border_ros.py), with these exceptions:

* **bumps**: in-process the simulator's collision count; through ROS
  nothing reports collisions, so ``bumps`` is the number of bump rewards
  (-3 on ``cognitive/reward``), i.e. the bumps the fish *felt* (IR at bump
  range, accelerometer spike), which can differ from the contacts.
* a 'continue' start is the camera's end pose of the trip before, which
  reaches the trainer as a message (a quaternion): the next trip starts a
  float's rounding away, the tracks part slowly, and over a long run a
  decision will fall differently.

Checkpoints: with ``out``, after every trip the trainer writes
``checkpoint.json`` (format ``aifi-border-learning-ros-checkpoint``: the
configuration, the records, the next start, the start generator's state,
and the text of ``q_table.json`` as the planner saved it after the trip),
and ``trips.csv``. A run interrupted at any point resumes at the first trip
not in the checkpoint with no trip lost or counted twice: the table is put
back from the checkpoint first (the planner also saves at shutdown, so the
file may hold part of the interrupted trip). It is bit-exact, as the
in-process trainer's is: planner_node saves its epsilon-greedy generator's
state (Algorithm 6.2 line 3) in the table (``rng``), the checkpoint holds
that table as it was at the trip's end, and the resumed planner is started
with ``continue_exploration``, its draws going on from there. (A checkpoint
whose table holds no ``rng`` resumes with a warning, the planner seeded with
:func:`~aifi_learning.experiments.training.border_learning.resume_seed`,
``seed + 1_000_003 * trips_done``, so that it does not replay the first
random draws.) The start generator's state is checkpointed and restored (a
corrupt one refused by its name, ``starts_rng``). A checkpoint of the
in-process trainer (same file name, other format) is refused, and vice
versa.
"""

import json
import time

from rcl_interfaces.srv import SetParametersAtomically
from rosgraph_msgs.msg import Clock
from nav_msgs.msg import Odometry
from std_msgs.msg import Float64, String, UInt8
from std_srvs.srv import Trigger

from aifi_msgs_py import convert, topics
from aifi_msgs_py.ros import qos as ros_qos
from aifi_msgs_py.ros.calls import RESEND_AFTER_S, call_until_answered
from aifi_msgs_py.ros.remote_params import parameter_msg
from aifi_msgs_py.enums import LevelAction
from aifi_msgs_py.files import atomic_write
from aifi_sim.world import FishSetup
from aifi_cognitive.q_learning import load_q_table
from aifi_learning.experiments.training.border_learning import (TripsState, read_trip_checkpoint,
                                                                resume_seed, trip_checkpoint,
                                                                trip_seed, write_trips_csv)
from aifi_learning.experiments.training.checkpoints import refused
from aifi_learning.harness.border_trips import TripResult

CHECKPOINT_FORMAT = 'aifi-border-learning-ros-checkpoint'
DEFAULT_TIMEOUT = 30.0   # wall s without an answer or without simulated time moving
BUMP_REWARD = -3.0
_BEHAVIOUR_ACTION = {a.behaviour.value: a for a in LevelAction}


class BorderRosError(RuntimeError):
    """A trip that cannot be run through ROS: a refusal, or a node that stopped answering."""


def wait_for_services(executor, clients, timeout):
    """Spin ``executor`` until every service client in ``clients`` has its server;
    :class:`BorderRosError` naming the missing ones after ``timeout`` wall s."""
    deadline = time.monotonic() + timeout
    while True:
        missing = [c.srv_name for c in clients if not c.service_is_ready()]
        if not missing:
            return
        if time.monotonic() > deadline:
            raise BorderRosError(f'not there after {timeout:g} s: {", ".join(missing)}')
        executor.spin_once(timeout_sec=0.05)


def call_service(executor, client, request, what, timeout, resend=False):
    """``client``'s answer to ``request`` (``what`` it is for, in the error), spinning
    ``executor``; :class:`BorderRosError` if none within ``timeout`` wall s. ``resend``:
    the request may be sent again while its answer is late, as a lost answer is
    (:mod:`aifi_msgs_py.ros.calls`); only for one whose effect does not depend on how
    often it arrives, such as getting or setting parameters."""
    answer = call_until_answered(executor, client, request, timeout,
                                 resend_after=RESEND_AFTER_S if resend else None)
    if answer is None:
        raise BorderRosError(f'{client.srv_name}: no answer to {what} within {timeout:g} s')
    return answer


def trigger(executor, client, what, timeout):
    """Call the ``Trigger`` service of ``client`` (to ``what``); its answer's message, or
    :class:`BorderRosError` if it refuses or does not answer within ``timeout`` wall s."""
    answer = call_service(executor, client, Trigger.Request(), what, timeout)
    if not answer.success:
        raise BorderRosError(f'{client.srv_name} refused to {what}: {answer.message}')
    return answer.message or ''


def set_parameters(executor, client, values, what, timeout):
    """Set ``values`` (``{name: value}``) at once through ``client``, a node's
    ``set_parameters_atomically`` (``what`` they are for, in the error);
    :class:`BorderRosError` if the node refuses or does not answer."""
    response = call_service(executor, client, SetParametersAtomically.Request(
        parameters=[parameter_msg(k, v) for k, v in values.items()]), what, timeout,
        resend=True)
    if not response.result.successful:
        raise BorderRosError(f'{client.srv_name} refused {what}: {response.result.reason}')


class BorderTripClient:
    """Runs border trips on the graph under ``namespace`` through ROS (module docstring)."""

    def __init__(self, node, executor, namespace='/aifi', timeout=DEFAULT_TIMEOUT):
        self.node, self.executor, self.timeout = node, executor, float(timeout)
        ns = '/' + namespace.strip('/') + '/'
        self.namespace = ns.rstrip('/')
        self.sim_params = node.create_client(SetParametersAtomically,
                                             ns + 'sim_node/set_parameters_atomically')
        self.reset = node.create_client(Trigger, ns + topics.RESET_SERVICE)
        self.behaviour_params = node.create_client(SetParametersAtomically,
                                                   ns + 'behaviour_node/set_parameters_atomically')
        self.end_trip = node.create_client(Trigger, ns + topics.COGNITIVE_END_TRIP_SERVICE)
        self.save = node.create_client(Trigger, ns + topics.COGNITIVE_SAVE_SERVICE)
        self.controller_resets = [node.create_client(Trigger, ns + name) for name in (
            topics.BEHAVIOUR_RESET_SERVICE, topics.SWIM_PATTERN_RESET_SERVICE)]
        self.clock = None
        self.started = None   # the simulated time the last trip started at (s)
        self.states, self.rewards, self.commands, self.odometry = [], [], [], []
        qos = ros_qos.for_topic

        def on_clock(msg):
            self.clock = convert.time_to_stamp(msg.clock)
        node.create_subscription(Clock, topics.CLOCK, on_clock, qos(topics.CLOCK))
        node.create_subscription(UInt8, ns + topics.COGNITIVE_STATE,
                                 lambda m: self.states.append((self.clock, m.data)),
                                 qos(topics.COGNITIVE_STATE))
        node.create_subscription(Float64, ns + topics.COGNITIVE_REWARD,
                                 lambda m: self.rewards.append(m.data),
                                 qos(topics.COGNITIVE_REWARD))
        node.create_subscription(String, ns + topics.BEHAVIOUR_COMMAND,
                                 lambda m: self.commands.append(m.data),
                                 qos(topics.BEHAVIOUR_COMMAND))
        # The overhead camera: evaluation only (the trip's RMS error and end pose).
        node.create_subscription(Odometry, ns + topics.GROUND_TRUTH_ODOM,
                                 lambda m: self.odometry.append(convert.ground_truth_from_odom(m)),
                                 qos(topics.GROUND_TRUTH_ODOM))

    def wait_until_ready(self):
        wait_for_services(self.executor, (self.sim_params, self.behaviour_params, self.reset,
                                          self.end_trip, self.save, *self.controller_resets),
                          self.timeout)

    # -- calls ------------------------------------------------------------------------

    def _call(self, client, request, what):
        return call_service(self.executor, client, request, what, self.timeout)

    def _set_sim(self, what, **values):
        self._set(self.sim_params, what, values)

    def _set(self, client, what, values):
        set_parameters(self.executor, client, values, what, self.timeout)

    def _end_trip(self):
        return trigger(self.executor, self.end_trip, 'end the trip', self.timeout)

    def _spin_until(self, done, what):
        """Spin until ``done()``; a fault when simulated time stands still for ``timeout``."""
        last_clock, last_move = self.clock, time.monotonic()
        while not done():
            self.executor.spin_once(timeout_sec=0.01)
            now = time.monotonic()
            if self.clock != last_clock:
                last_clock, last_move = self.clock, now
            elif now - last_move > self.timeout:
                raise BorderRosError(f'{what}: simulated time stood at {self.clock} s for '
                                     f'{self.timeout:g} s (a node of {self.namespace} stopped)')

    # -- one trip -------------------------------------------------------------------------

    def run_trip(self, start, seed, steps=50, decision_period=1.0, learn=True):
        """One trip from ``start`` (FishSetup) with simulator seed ``seed``: a TripResult.

        ``bumps`` is the number of bump rewards (-3) of the trip (see the module
        docstring). The world is left paused at the trip's end.
        """
        self._set_sim('the trip start', seed=int(seed), paused=True,
                      start_poses=[start.x, start.y, start.yaw, start.depth])
        answer = self._call(self.reset, Trigger.Request(), 'reset')
        t0 = topics.reset_reply_time(answer.message)
        if not answer.success or t0 is None:
            raise BorderRosError(f'{self.reset.srv_name} refused to reset: {answer.message}')
        # wander seeded with the trip's seed, as in-process (applied at the reset below)
        self._set(self.behaviour_params, 'the wander seed', {'seed': int(seed)})
        for client in self.controller_resets:
            trigger(self.executor, client, 'reset', self.timeout)
        t_end = t0 + steps * decision_period
        self.clock, self.started = t0, t0
        for record in (self.states, self.rewards, self.commands, self.odometry):
            record.clear()
        self._end_trip()
        self._spin_until(lambda: self.states and self.commands, 'the first decision')
        for _ in range(5):   # let behaviour_node take the command before the world moves
            self.executor.spin_once(timeout_sec=0.0)
        self._set_sim('paused := false', paused=False)
        decisions = steps + (1 if learn else 0)
        self._spin_until(lambda: (len(self.states) >= decisions and
                                  len(self.commands) >= decisions and
                                  len(self.rewards) >= decisions - 1 and
                                  self.clock >= t_end - 1e-6 and self.odometry and
                                  self.odometry[-1].stamp >= t_end - 1e-3),
                         f'trip from t = {t0:.3f} s')
        self._set_sim('paused := true', paused=True)
        if learn:
            # The table as the trip left it, with no decision taken for a trip that never
            # runs (end_trip would take one, and an epsilon draw with it).
            trigger(self.executor, self.save, 'save', self.timeout)
        late = [t - (t0 + i * decision_period) for i, (t, _) in enumerate(self.states[:decisions])]
        self.lateness = max(late)  # simulated s the decisions came after their due time
        rewards = list(self.rewards[:decisions - 1])
        truth = [o for o in self.odometry if t0 + 1e-3 < o.stamp <= t_end + 1e-3]
        return TripResult(start=start,
                          actions=[int(_BEHAVIOUR_ACTION[c]) for c in self.commands[:steps]],
                          states=[s for _, s in self.states[:steps]], rewards=rewards,
                          bumps=sum(1 for r in rewards if r == BUMP_REWARD), truth=truth)


# -- bringing up the graph ------------------------------------------------------------------

def add_border_graph(graph, mode='learn', q_table='', seed=0, start=None, tank_file='',
                     decision_period=1.0, alpha=0.5, gamma=0.3, epsilon=0.01, initial_q=0.0,
                     ties='first', alpha_schedule='visits', namespace='aifi',
                     swim_parameters=None, sim_parameters=None, continue_exploration=False,
                     behaviour_parameters=None):
    """Add sim_node (lockstep, paused; with ``sim_parameters`` too, e.g.
    ``{'sensors.ir_field_of_view': 0.9}``), swim_pattern_node (with ``swim_parameters``,
    ``{ROS parameter name: value}``), behaviour_node (with ``behaviour_parameters``, the
    same) and planner_node under ``namespace``
    to ``graph`` (a ComposedGraph); returns the nodes. ``continue_exploration``: the
    planner's epsilon-greedy draws go on from the state ``q_table`` saved."""
    from aifi_behaviours.behaviour_node import BehaviourNode
    from aifi_cognitive.planner_node import PlannerNode
    from aifi_sim.sim_node import SimNode
    from aifi_swim_patterns.swim_pattern_node import SwimPatternNode
    start = start or FishSetup()
    sim = graph.add(SimNode, namespace=namespace, parameters={
        **dict(sim_parameters or {}),
        'lockstep': True, 'paused': True, 'seed': int(seed) % 2**31, 'tank_file': tank_file,
        'start_poses': [float(start.x), float(start.y), float(start.yaw), float(start.depth)]})
    swim = graph.add(SwimPatternNode, namespace=namespace,
                     parameters=dict(swim_parameters or {}))
    behaviour = graph.add(BehaviourNode, namespace=namespace,
                          parameters={**dict(behaviour_parameters or {}),
                                      'seed': int(seed) % 2**31})
    planner = graph.add(PlannerNode, namespace=namespace, parameters={
        'mode': mode, 'q_table': str(q_table), 'seed': int(seed) % 2**31,
        'decision_period': float(decision_period), 'alpha': float(alpha),
        'gamma': float(gamma), 'epsilon': float(epsilon), 'initial_q': float(initial_q),
        'ties': ties, 'alpha_schedule': alpha_schedule, 'save_every': 0,
        'continue_exploration': bool(continue_exploration)})
    return sim, swim, behaviour, planner


def run_trips_via_ros(starts, seeds, steps=50, decision_period=1.0, mode='deploy', q_table='',
                      domain_id=None, tank_file='', **planner):
    """Trips from ``starts`` (FishSetups) with simulator ``seeds`` on one composed graph:
    a list of TripResult (the statistical comparison with the in-process path)."""
    from aifi_learning.launch.composed_graph import ComposedGraph
    from aifi_learning.launch.domains import own_domain
    with own_domain(domain_id) as domain, ComposedGraph(domain_id=domain) as graph:
        add_border_graph(graph, mode=mode, q_table=q_table, seed=seeds[0], start=starts[0],
                         tank_file=tank_file, decision_period=decision_period, **planner)
        client = BorderTripClient(graph.node('q_learning_trainer'), graph.executor)
        client.wait_until_ready()
        return [client.run_trip(start, seed, steps, decision_period, learn=(mode == 'learn'))
                for start, seed in zip(starts, seeds)]


# -- the trainer ------------------------------------------------------------------------------

class RosBorderTrainer(TripsState):
    """:class:`~aifi_learning.experiments.training.border_learning.BorderTrainer`'s interface
    (``records``, ``tank``, ``learner`` after :meth:`run`, ``q_table_path``, ``last_track``,
    ``run``) over the composed node graph. See the module docstring."""

    def __init__(self, config=None, out=None, log=print, domain_id=None,
                 timeout=DEFAULT_TIMEOUT):
        super().__init__(config, out, log)
        self.domain_id, self.timeout = domain_id, timeout
        self.learner = None      # the planner's table, loaded after run()
        self.table_text = None   # q_table.json as the planner last saved it
        self.wall = 0.0
        if self.out is not None:
            self.out.mkdir(parents=True, exist_ok=True)
            if self.checkpoint_path.exists():
                self._resume()

    def _resume(self):
        path = self.checkpoint_path
        state, records, next_start, last_track = read_trip_checkpoint(
            path, CHECKPOINT_FORMAT, self.config, self._starts,
            not_ours=" (an in-process run's? resume it without --via-ros)")
        table = state.get('table')
        if records and not isinstance(table, str):
            raise refused(path, '"table" is missing')
        self.records, self.next_start = records, next_start
        self.last_track, self.table_text = last_track, table
        if table is not None:
            atomic_write(self.q_table_path, table)   # the table of the checkpointed trips only
        self.log(f'resumed {path}: {len(records)} trips done')

    def _save(self):
        if self.out is None:
            return
        state = trip_checkpoint(CHECKPOINT_FORMAT, self.config, self._starts, self.next_start,
                                self.last_track, self.records, table=self.table_text)
        atomic_write(self.checkpoint_path, json.dumps(state) + '\n')
        write_trips_csv(self.out / 'trips.csv', self.records)

    def _record(self, client, planner):
        c = self.config
        trip = len(self.records) + 1
        start = self.next_start
        result = client.run_trip(start, trip_seed(c.seed, trip), c.steps, c.decision_period)
        if self.q_table_path is not None:
            self.table_text = self.q_table_path.read_text()
            learner, _ = load_q_table(self.q_table_path)
        else:
            learner = planner.planner.learner   # in memory only: this process's planner
        self.record_trip(trip, start, result, learner.policy())
        self._save()
        return self.records[-1], client.lateness

    def run(self):
        """Bring up the composed graph and run the trips left; returns the records."""
        from aifi_learning.launch.composed_graph import ComposedGraph
        from aifi_learning.launch.domains import own_domain
        c = self.config
        done_before = len(self.records)
        if not self.done:
            # Resumed: the planner's epsilon-greedy draws go on from the state its table saved
            # at the last checkpointed trip's end (a table saved without one: reseeded).
            continuing = bool(done_before) and 'rng' in json.loads(self.table_text or '{}')
            seed = c.seed if continuing else resume_seed(c.seed, done_before)   # (c.seed at 0)
            if done_before and not continuing:
                self.log(f'warning: {self.checkpoint_path}\'s table holds no "rng" (the '
                         "epsilon-greedy generator's state): the resumed run will not be "
                         f'bit-exact with an uninterrupted one; the planner is seeded {seed}')
            started = time.perf_counter()
            with own_domain(self.domain_id) as domain, ComposedGraph(domain_id=domain) as graph:
                _, _, _, planner = add_border_graph(
                    graph, mode='learn', q_table=self.q_table_path or '', seed=seed,
                    start=self.next_start, tank_file=c.tank_file,
                    decision_period=c.decision_period, alpha=c.alpha, gamma=c.gamma,
                    epsilon=c.epsilon, initial_q=c.start_q(), ties=c.ties,
                    alpha_schedule=c.alpha_schedule, continue_exploration=continuing)
                client = BorderTripClient(graph.node('q_learning_trainer'), graph.executor,
                                          timeout=self.timeout)
                client.wait_until_ready()
                while not self.done:
                    record, late = self._record(client, planner)
                    n = len(self.records) - done_before
                    eta = (time.perf_counter() - started) / n * (c.trips - record.trip)
                    self.log(f'trip {record.trip}/{c.trips} (ROS): RMS {record.rms:.3f} '
                             f'({record.rms_position:.3f} m + {record.rms_heading:.3f} rad), '
                             f'reward {record.reward:+.0f}, bump rewards {record.bumps}, policy '
                             f'{"/".join(LevelAction(a).name for a in record.policy)}, '
                             f'decisions up to {late * 1000:.0f} ms late, ETA {eta:.0f} s')
                self.learner = planner.planner.learner.copy()
            self.wall += time.perf_counter() - started
        elif self.q_table_path is not None and self.q_table_path.exists():
            self.learner, _ = load_q_table(self.q_table_path)
        return self.records


def learn_border_via_ros(config=None, out=None, log=print, domain_id=None):
    """Run (or resume) a whole border-learning run through ROS; returns the trainer."""
    trainer = RosBorderTrainer(config, out, log, domain_id=domain_id)
    trainer.run()
    return trainer
