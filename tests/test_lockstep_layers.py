"""Through the graph each layer acts on the tick it decides, as the in-process stack does.

docs/lockstep.md, "Commands between layers": a node with an upstream holds its tick t
until the upstream has answered t, and applies the upstream's commands of t before its own
work of t. So ``planner_node``'s behaviour choice at tick n is taken by ``behaviour_node``
before its decision at n, and ``behaviour_node``'s pattern at tick m by
``swim_pattern_node`` before the tail targets of m (the pattern runs from m, not m + 1).
"""

from importlib import resources

import pytest

from aifi_behaviours.behaviour_node import BehaviourNode
from aifi_cognitive.planner_node import PlannerNode
from aifi_learning.launch.composed_graph import ComposedGraph
from swim_graph import SwimGraph

pytestmark = pytest.mark.ros
SHIPPED_TABLE = resources.files('aifi_cognitive') / 'data' / 'border_q_table.json'


def _record(events, kind, apply, when=lambda args: args[-1]):
    """``apply``, recording (``kind``, the simulated time ``when(args)`` gives) each call."""
    def recorded(*args):
        events.append((kind, round(when(args), 6)))
        return apply(*args)
    return recorded


def _taken_before_its_tick(events, command, tick):
    """Every ``command`` event comes at the time of a ``tick`` event, and before it."""
    seen_ticks = set()
    late = []
    for kind, t in events:
        if kind == tick:
            seen_ticks.add(t)
        elif kind == command and t in seen_ticks:
            late.append(t)
    return late


def test_each_layer_takes_the_layer_above_on_the_tick_it_decided(ros_domain_id):
    with ComposedGraph(domain_id=ros_domain_id) as graph:
        fish = SwimGraph(graph, start=(1.5, 1.0, -1.2, 0.5), seed=3)
        behaviour = graph.add(BehaviourNode, namespace='aifi')
        planner = graph.add(PlannerNode, namespace='aifi', parameters={
            'mode': 'deploy', 'q_table': str(SHIPPED_TABLE)})
        events = []   # (kind, simulated time) in the order they ran
        planner.ticks._on_tick = _record(events, 'plan', planner.ticks._on_tick)
        behaviour.ticks._on_tick = _record(events, 'decide', behaviour.ticks._on_tick)
        # (behaviour_node's _select(name) is not given the time: its tick's, as it runs)
        behaviour._select = _record(events, 'select', behaviour._select,
                                    when=lambda args: behaviour.ticks.now)
        swim = fish.swim
        swim._command = _record(events, 'command', swim._command)
        swim.ticks._on_tick = _record(events, 'tick', swim.ticks._on_tick)
        fish.run_for(12.0)

    plans = {t for kind, t in events if kind == 'plan'}
    selects = [t for kind, t in events if kind == 'select']
    assert len(plans) >= 10 and len(selects) >= 10, (len(plans), len(selects))
    # planner_node -> behaviour_node: each choice taken at the planner's tick, before the
    # behaviour decision of that tick.
    assert set(selects) <= plans, sorted(set(selects) - plans)
    assert _taken_before_its_tick(events, 'select', 'decide') == []
    # behaviour_node -> swim_pattern_node: each pattern applied at the behaviour's tick,
    # before the tail targets of that tick.
    decisions = {t for kind, t in events if kind == 'decide'}
    commands = [t for kind, t in events if kind == 'command']
    assert len(commands) >= 10
    assert set(commands) <= decisions, sorted(set(commands) - decisions)
    assert _taken_before_its_tick(events, 'command', 'tick') == []

