"""planner_node: the cognitive layer (level MDP + Q-learning) as a node.

A thin adapter over :class:`~aifi_cognitive.planner.LevelPlanner`. It feeds
the event extractor from ``ir/front``, ``ir/left``, ``ir/right`` (a sample
when all three of one stamp have arrived) and the accelerometer on
``imu``; every ``decision_period`` simulated seconds (counted off ``/clock`` by
:class:`~aifi_msgs_py.ros.ticks.ControlTicks`, not a sim-time timer) it takes one step of
Algorithm 6.2 and publishes the chosen behaviour on ``behaviour/command``,
the state on ``cognitive/state`` and the reward of the previous action on
``cognitive/reward``, then answers the tick on ``lockstep/answer`` (the lockstep
protocol, docs/lockstep.md: a decision at tick n sees the IR samples
stamped up to n and none later; behaviour_node takes it from its first decision
after n).

Modes: ``learn`` (epsilon-greedy, updates by equation 6.15, saves the table
every ``save_every`` decisions and at shutdown) and ``deploy`` (greedy on a
saved table, never writes). The table is ``q_table`` (JSON, see
:mod:`aifi_cognitive.q_learning`), written atomically. A corrupt file, or a
missing one in ``deploy`` mode, stops the node at start-up with an error
naming the file; a corrupt file is never overwritten. Learning
hyperparameters default to the chapter's alpha = 0.5, gamma = 0.3,
epsilon = 0.01 (Figure 6.5); ``initial_q``, ``ties`` and ``alpha_schedule``
are those of :class:`~aifi_cognitive.q_learning.QLearner` (``initial_q`` only
fills a table learned from scratch, by default with zeros as ``aifi learn-border``
starts; ``alpha_schedule`` defaults to
``visits``, alpha falling as 1/n after each entry's first update, as
``aifi learn-border`` learns). The node never reads the overhead camera.

Coordination. The events' appointed distance (bv2 of section 6.5.2) is not a
planner parameter: it is the behaviour layer's ``follow_wall.appointed_distance``,
declared once by ``behaviour_node``. The node follows it from
``coordination_source`` (``behaviour_node`` in its own namespace by default)
through ``/parameter_events``, after asking it once with ``get_parameters`` at
start-up (:class:`~aifi_msgs_py.ros.remote_params.RemoteParameters`), and uses the
shared default (:data:`aifi_msgs_py.coordination.APPOINTED_DISTANCE_DEFAULT`) until it has heard.

Coordination from the cognitive layer. The node also *sets* coordination parameters on
the coordination source, through its ``set_parameters`` service
(:class:`~aifi_msgs_py.ros.remote_params.RemoteParameterSetter`), so that the behaviour
layer stays their one owner and checks every value: the task's (``task.*``: the
appointed distance and the depth; 0 leaves one as it is) at start-up and whenever they
change, and keep-level's set-point at every decision of the vertical MDP. Each change
is logged with its reason; a refusal is a warning with behaviour_node's reason. A change
takes effect at behaviour_node's first decision after it has handled the request, not on
a given tick: the lockstep covers topics, not services (docs/lockstep.md).

The vertical MDP (``vertical.mode`` ``learn`` or ``deploy``;
:class:`~aifi_cognitive.vertical.VerticalPlanner`) runs beside the level one, on the same
decision ticks, from ``pressure`` and ``ir/down`` (and the accelerometer's strikes):
each decision publishes its state on ``cognitive/vertical_state`` and reward on
``cognitive/vertical_reward`` and sends the action's set-point as
``keep_level.desired_depth``. Its table is ``vertical.q_table``, saved with the level one.

Trips. The service ``cognitive/end_trip`` (std_srvs/Trigger, under the
fish's namespace like the topics; ``topics.COGNITIVE_END_TRIP_SERVICE``)
ends the trip in progress and begins the next, as
:func:`aifi_learning.harness.border_trips.run_trip` does in-process:
:meth:`LevelPlanner.end_trip` (no update bridges the two trips; the event
history is forgotten, since the fish has been put somewhere else), the
table saved (learn mode with a file), then the new trip's first decision
at once and the decision ticks restarted, so that later decisions fall
every ``decision_period`` after the trip's start rather than on the
node's old phase. Call it right after the simulator's ``reset`` (best with
the simulator ``paused``, so the first decision is taken on the reset
world's tick 0). The answer's message starts
``trip started at t = <simulated time> s, decision <n>`` (n counts every
decision the node has published, the new trip's first included), then says
whether and where the table was saved.
"""

import copy
import dataclasses
from pathlib import Path

from rcl_interfaces.msg import SetParametersResult
from rclpy.node import Node
from sensor_msgs.msg import FluidPressure, Imu, Range
from std_msgs.msg import Float64, String, UInt8
from std_srvs.srv import Trigger

from aifi_msgs_py import cdr, topics
from aifi_msgs_py.ros import qos as ros_qos
from aifi_msgs_py.enums import LevelAction
from aifi_msgs_py.ros.runtime import destroyed_if_it_fails, warn_undecodable
from aifi_msgs_py.ros.ticks import ControlTicks
from aifi_msgs_py.ros.params import ParameterValueError, default_to_sim_time, serve_setting_groups
from aifi_msgs_py.ros.remote_params import (RemoteParameterSetter, RemoteParameters,
                                             resolve_node_name)
from aifi_msgs_py import coordination as coordination_names
from aifi_cognitive.events import LEVEL_STATE_NAMES, N_LEVEL_STATES
from aifi_cognitive.mdp import (N_VERTICAL_STATES, VERTICAL_STATE_NAMES, VerticalAction,
                                optimistic_initial_q)
from aifi_cognitive.params import FOLLOWED, NOT_DECLARED, PLANNER_NODE_GROUPS
from aifi_cognitive.planner import LevelPlanner
from aifi_cognitive.q_learning import QLearner, load_q_table, save_q_table
from aifi_cognitive.vertical import VerticalPlanner

_RATES = ('alpha', 'gamma', 'epsilon')   # the learner's, changeable at run time
VERTICAL_STREAM = 1   # the vertical learner's generator: numpy's default_rng([seed, 1])


class PlannerNode(Node):

    FOLLOWED = FOLLOWED
    NOT_DECLARED = NOT_DECLARED

    @destroyed_if_it_fails
    def __init__(self, **kwargs):
        super().__init__('planner_node', **kwargs)
        default_to_sim_time(self)
        self.settings = serve_setting_groups(self, PLANNER_NODE_GROUPS, self._apply_settings,
                                             skip=NOT_DECLARED)
        own = self.settings['']
        self.path = Path(own.q_table) if own.q_table else None
        learner = self._load_or_create(own)
        self.planner = LevelPlanner(learner, self.settings['events'], learn=(own.mode == 'learn'))
        vertical = self.settings['vertical']
        self.vertical_path = Path(vertical.q_table) if vertical.q_table else None
        self.vertical = self._vertical_planner(own, vertical)
        self.add_on_set_parameters_callback(self._check_learner)
        self.coordination = self._follow(own.coordination_source)
        self.coordinator = self._coordinate(own.coordination_source)
        qos = ros_qos.for_topic
        self._ir = {}
        for which in ('front', 'left', 'right'):
            topic = topics.IR_TOPICS[which]
            # raw: the stamp and range read off the CDR bytes (aifi_msgs_py.cdr), no message built
            self.create_subscription(Range, topic, lambda m, w=which: self._on_range(w, m),
                                     qos(topic), raw=True)
        self.create_subscription(Imu, topics.IMU, self._on_imu, qos(topics.IMU), raw=True)
        if self.vertical is not None:
            self.create_subscription(FluidPressure, topics.PRESSURE, self._on_pressure,
                                     qos(topics.PRESSURE), raw=True)
            self.create_subscription(Range, topics.IR_DOWN, self._on_down, qos(topics.IR_DOWN),
                                     raw=True)
            self.vertical_state_pub = self.create_publisher(
                UInt8, topics.COGNITIVE_VERTICAL_STATE, qos(topics.COGNITIVE_VERTICAL_STATE))
            self.vertical_reward_pub = self.create_publisher(
                Float64, topics.COGNITIVE_VERTICAL_REWARD, qos(topics.COGNITIVE_VERTICAL_REWARD))
        self.command_pub = self.create_publisher(String, topics.BEHAVIOUR_COMMAND,
                                                 qos(topics.BEHAVIOUR_COMMAND))
        self.state_pub = self.create_publisher(UInt8, topics.COGNITIVE_STATE,
                                               qos(topics.COGNITIVE_STATE))
        self.reward_pub = self.create_publisher(Float64, topics.COGNITIVE_REWARD,
                                                qos(topics.COGNITIVE_REWARD))
        self.decisions = 0
        self.last_decision_time = None
        # From /clock itself, not a sim-time timer: rclpy 7.1.6's EventsExecutor can dispatch
        # such a timer twice for one tick and then miss a decision (aifi_msgs_py.ros.ticks).
        self.ticks = ControlTicks(self, own.decision_period, self._decide, answer=True)
        self.create_service(Trigger, topics.COGNITIVE_END_TRIP_SERVICE, self._on_end_trip)
        self.create_service(Trigger, topics.COGNITIVE_SAVE_SERVICE, self._on_save)
        self.get_logger().info(f'planner_node ready: {own.mode}, table '
                               f'{self.path or "in memory"} ({learner.updates} updates so far)'
                               + ('' if self.vertical is None else
                                  f'; vertical MDP {vertical.mode}, table '
                                  f'{self.vertical_path or "in memory"}'))
        self._set_up_task()

    # -- the table ----------------------------------------------------------------

    def _load_or_create(self, own):
        return _table(self.path, (N_LEVEL_STATES, len(LevelAction)), own.mode, 'mode deploy',
                      own.seed, own.alpha_schedule, own.initial_q,
                      {name: getattr(own, name) for name in _RATES}, ties=own.ties,
                      resume_rng=own.continue_exploration and own.mode == 'learn')

    def _vertical_planner(self, own, vertical):
        """The vertical MDP's planner, or None when ``vertical.mode`` is off."""
        if vertical.mode == 'off':
            return None
        # Its own stream: seeded with the level learner's seed, the two would draw the same
        # numbers and explore on the same decisions whenever both learn.
        learner = _table(self.vertical_path, (N_VERTICAL_STATES, len(VerticalAction)),
                         vertical.mode, 'vertical.mode deploy', [own.seed, VERTICAL_STREAM],
                         own.alpha_schedule,
                         optimistic_initial_q(vertical.gamma),
                         dict(alpha=own.alpha, gamma=vertical.gamma, epsilon=vertical.epsilon),
                         resume_rng=own.continue_exploration and vertical.mode == 'learn')
        return VerticalPlanner(learner, self._vertical_events(self.settings),
                               self.settings['vertical_task'], learn=(vertical.mode == 'learn'))

    @staticmethod
    def _vertical_events(settings):
        """The vertical events' thresholds, measured from the task's depth (``task.desired_depth``,
        or the shared default when it is 0)."""
        depth = settings['task'].desired_depth
        return dataclasses.replace(
            settings['vertical_events'],
            desired_depth=depth if depth > 0 else coordination_names.DESIRED_DEPTH_DEFAULT)

    def save(self):
        """Write the tables (learn mode with a file only); atomic, so never half-written.
        Returns the level table's path (None if not written)."""
        meta = {'decisions': self.decisions, 'node': self.get_fully_qualified_name()}
        if self.vertical is not None and self.vertical.learn and self.vertical_path is not None:
            save_q_table(self.vertical_path, self.vertical.learner,
                         state_names=VERTICAL_STATE_NAMES,
                         action_names=[a.name for a in VerticalAction],
                         meta={**meta, 'task_depth': self.vertical.task_depth}, with_rng=True)
        if self.path is None or not self.planner.learn:
            return None
        return save_q_table(self.path, self.planner.learner, state_names=LEVEL_STATE_NAMES,
                            action_names=[a.name for a in LevelAction], meta=meta,
                            with_rng=True)

    def destroy_node(self):
        try:
            self.save()
        finally:
            super().destroy_node()

    # -- parameters -----------------------------------------------------------------

    def _check_learner(self, params):
        """The learner's own check (alpha = 0 is inside the descriptor's [0, 1] but not
        (0, 1]): refused here, or the post-set callback would raise after the set."""
        learner = copy.copy(self.planner.learner)
        try:
            for p in params:
                if p.name in _RATES:
                    setattr(learner, p.name, p.value)
        except (ValueError, TypeError) as exc:
            return SetParametersResult(successful=False, reason=str(exc))
        return SetParametersResult(successful=True)

    def _apply_settings(self, settings):
        task_changed = settings['task'] != self.settings['task']
        self.settings = settings
        if self.vertical is not None:
            learner = self.vertical.learner
            learner.gamma, learner.epsilon = settings['vertical'].gamma, settings['vertical'].epsilon
            self.vertical.events.task = settings['vertical_task']
            self.vertical.events.config = self._vertical_events(settings)
        if task_changed:
            self._set_up_task()
        learner = self.planner.learner
        for name in _RATES:
            if getattr(learner, name) != getattr(settings[''], name):
                setattr(learner, name, getattr(settings[''], name))
        # the event thresholds from the parameters, the appointed distance as followed
        events = dataclasses.replace(
            settings['events'], appointed_distance=self.planner.events.config.appointed_distance)
        if events != self.planner.events.config:
            self.planner.events.config = events

    def _follow(self, source):
        """Follow ``source``'s appointed distance (None for ``''``: the default holds)."""
        if not source:
            return None
        try:
            full = resolve_node_name(self, source)
        except ValueError as exc:
            raise ParameterValueError(f'coordination_source: {exc}', 'coordination_source') \
                from None
        return RemoteParameters(self, full, list(FOLLOWED.values()), self._on_coordination)

    def _coordinate(self, source):
        """The setter of the coordination source's parameters (None for ``''``)."""
        if not source:
            return None
        return RemoteParameterSetter(self, resolve_node_name(self, source))

    def _set_up_task(self):
        """Send the task's coordination parameters (``task.*``, the non-zero ones)."""
        task = self.settings['task']
        wanted = {coordination_names.APPOINTED_DISTANCE: task.appointed_distance}
        if self.vertical is None:   # else the vertical MDP sets the depth at each decision
            wanted[coordination_names.DESIRED_DEPTH] = task.desired_depth
        for name, value in wanted.items():
            if value > 0:
                if self.coordinator is None:
                    self.get_logger().warn(f'task: {name} = {value} not set: no '
                                           'coordination_source', once=True)
                else:
                    self.coordinator.set(name, float(value), 'task set-up')

    def _on_coordination(self, name, value):
        """The coordination source's appointed distance, for bv2 from the next decision."""
        if self.planner.events.config.appointed_distance != value:
            self.planner.events.set_appointed_distance(value)   # ValueError if out of range
            self.get_logger().info(f'events: appointed distance {value} m '
                                   f'({self.coordination.source} {name})')

    # -- sensing and deciding ------------------------------------------------------------

    def _on_range(self, which, data):
        try:
            sec, nanosec, value = cdr.range_fields(data)
        except ValueError as exc:
            return warn_undecodable(self, topics.IR_TOPICS[which], exc)
        self._ir[which] = ((sec, nanosec), value)
        if len(self._ir) == 3 and len({s for s, _ in self._ir.values()}) == 1:
            if not self.planner.observe_ir(self._ir['front'][1], self._ir['left'][1],
                                           self._ir['right'][1]):
                self.get_logger().warn('dropped a malformed IR sample', throttle_duration_sec=5.0)
            self._ir = {}

    def _on_imu(self, data):
        try:
            forward = cdr.imu_acceleration_x(data)
        except ValueError as exc:
            return warn_undecodable(self, topics.IMU, exc)
        self.planner.observe_accel(forward)
        if self.vertical is not None:
            self.vertical.events.add_accel(forward)

    def _on_pressure(self, data):
        try:
            self.vertical.events.add_pressure(cdr.pressure_fields(data)[1])
        except ValueError as exc:
            warn_undecodable(self, topics.PRESSURE, exc)

    def _on_down(self, data):
        try:
            self.vertical.events.add_down(cdr.range_fields(data)[2])
        except ValueError as exc:
            warn_undecodable(self, topics.IR_DOWN, exc)

    def _on_end_trip(self, request, response):
        self.planner.end_trip()
        if self.vertical is not None:
            self.vertical.end_trip()
        saved = self._save_answering(response, 'trip ended, but the table could not be saved')
        if not response.success:
            return response
        self.ticks.begin_out_of_turn()   # what follows belongs to this tick (lockstep)
        now = self.ticks.now if self.ticks.sim_time else \
            self.get_clock().now().nanoseconds * 1e-9
        self._decide(now)        # the new trip's first decision at once
        self.ticks.restart()     # and the next one decision_period from now
        response.message = f'trip started at t = {now:.3f} s, decision {self.decisions}; {saved}'
        return response

    def _on_save(self, request, response):
        """``cognitive/save``: write the tables now, taking no decision (a trip has ended and
        the next is not begun: ``end_trip`` would decide, and draw, for a trip that never
        runs)."""
        response.message = self._save_answering(response, 'the table could not be saved')
        return response

    def _save_answering(self, response, failure):
        """:meth:`save` for a service: ``response.success`` says whether it went; returns what
        became of the table (the failure, logged, names ``failure`` and the error)."""
        try:
            saved = self.save()
        except OSError as exc:
            response.success = False
            response.message = f'{failure}: {exc}'
            self.get_logger().error(response.message)
            return response.message
        response.success = True
        if saved is not None:
            return f'table saved to {saved}'
        return 'table not saved (' + ('deploy mode' if not self.planner.learn
                                      else 'no q_table file') + ')'

    def _decide(self, now):
        """One step of Algorithm 6.2 at (simulated) time ``now``, s."""
        step = self.planner.decide()
        self.decisions += 1
        self.last_decision_time = now
        self.command_pub.publish(String(data=step.action.behaviour.value))
        self.state_pub.publish(UInt8(data=step.state))
        if step.reward is not None:
            self.reward_pub.publish(Float64(data=float(step.reward)))
        if self.vertical is not None:
            self._decide_vertical()
        save_every = self.settings[''].save_every
        if self.planner.learn and save_every > 0 and self.decisions % save_every == 0:
            self.save()


    def _decide_vertical(self):
        """One step of Algorithm 6.2 on the vertical MDP; its set-point to keep-level."""
        step = self.vertical.decide()
        self.vertical_state_pub.publish(UInt8(data=step.state))
        if step.reward is not None:
            self.vertical_reward_pub.publish(Float64(data=float(step.reward)))
        if self.coordinator is not None:
            self.coordinator.set(coordination_names.DESIRED_DEPTH, round(step.set_point, 6),
                                 f'vertical {step.action.name} in '
                                 f'{VERTICAL_STATE_NAMES[step.state]}')


def _table(path, shape, mode, deploy, seed, alpha_schedule, initial_q, rates, ties=None,
           resume_rng=False):
    """A planner's learner: the table in ``path`` (refused by name if it is not a ``shape``
    table), with the node's ``rates`` (alpha, gamma, epsilon), ``alpha_schedule`` and ``ties``
    (None: the learner's own), its generator seeded or, with ``resume_rng``, as the file
    saved it; or, learning with no file yet, a new table at ``initial_q``. ``deploy`` names
    the setting that needs the file (in the error)."""
    if path is not None and path.exists():
        learner, _ = load_q_table(path, expect_shape=shape, seed=seed,   # QTableError naming it
                                  resume_rng=resume_rng)
        for name, value in rates.items():
            setattr(learner, name, value)
        learner.alpha_schedule = alpha_schedule
        if ties is not None:
            learner.ties = ties
        return learner
    if mode == 'deploy':
        raise FileNotFoundError(f'planner_node: {deploy} needs a Q-table; '
                                f'{path or "(no table file given)"} does not exist')
    return QLearner(*shape, seed=seed, initial_q=initial_q, alpha_schedule=alpha_schedule,
                    **({} if ties is None else {'ties': ties}), **rates)


def main(argv=None):
    from aifi_msgs_py.ros.runtime import run_nodes
    return run_nodes([PlannerNode], argv, description=__doc__.split('\n')[0],
                     setting_groups=PLANNER_NODE_GROUPS, skip=NOT_DECLARED)


if __name__ == '__main__':
    raise SystemExit(main())
