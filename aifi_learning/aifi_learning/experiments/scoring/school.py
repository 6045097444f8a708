"""Several simulated Aifis in one tank through the node graph (``aifi evaluate --fish N``).

The chapter's task asks the fish to "avoid the corner and other fishes" (section 6.5.2).
Here ``fish`` Aifis, each with its own swim_pattern_node, behaviour_node and planner_node
(deployed on the same table) under its own namespace, share one sim_node and tank, in
lockstep, in one executor (:class:`~aifi_learning.launch.composed_graph.ComposedGraph`).
Each sees the others only through its IRs, as moving obstacles. Scored per fish from the
simulator's bump record: bumps by what was struck (walls, obstacles, other fish) and
the first lap with the wall on the right.
"""

import dataclasses
import json
import math
import time
from pathlib import Path
from typing import List, Optional

from aifi_msgs_py import files

from aifi_sim.tank import load_tank
from aifi_learning.experiments.scoring.evaluation import border_lap
from aifi_learning.experiments.scoring.lap import SHIPPED_TABLE


@dataclasses.dataclass
class SchoolFish:
    name: str
    start: tuple
    bump_kinds: dict
    lap_s: Optional[float]
    track: list = dataclasses.field(repr=False, default=None)


@dataclasses.dataclass
class SchoolRun:
    tank: str
    duration: float
    fish: List[SchoolFish]
    wall_s: float

    @property
    def fish_bumps(self):
        """Fish-to-fish bumps, each counted once (both fish of a bump record it)."""
        return sum(f.bump_kinds['fish'] for f in self.fish) // 2


def school_starts(tank, count):
    """Open-water starts spread round the tank's middle, each heading a different way."""
    starts = []
    for i in range(count):
        a = 2 * math.pi * i / count
        x = tank.length / 2 + 0.25 * tank.length * math.cos(a)
        y = tank.width / 2 + 0.25 * tank.width * math.sin(a)
        starts.append((round(x, 3), round(y, 3), round(math.remainder(a + 2.0, 2 * math.pi), 3),
                       0.5))
    return starts


def run_school(tank_file, count=3, duration=300.0, seed=3, q_table=None, domain_id=None):
    """``count`` fish for ``duration`` simulated s; returns a :class:`SchoolRun`."""
    from nav_msgs.msg import Odometry

    from aifi_behaviours.behaviour_node import BehaviourNode
    from aifi_cognitive.planner_node import PlannerNode
    from aifi_msgs_py import convert, ros_qos, topics
    from aifi_sim.sim_node import SimNode
    from aifi_swim_patterns.swim_pattern_node import SwimPatternNode
    from aifi_learning.launch.composed_graph import ComposedGraph
    from aifi_learning.launch.domains import own_domain

    if count < 2:
        raise ValueError(f'fish = {count}: a school needs at least 2')
    tank = load_tank(tank_file)
    starts = school_starts(tank, count)
    names = [f'aifi{i}' for i in range(count)]
    tracks = {name: [] for name in names}
    started = time.perf_counter()
    with own_domain(domain_id) as domain, ComposedGraph(domain_id=domain) as graph:
        sim = graph.add(SimNode, namespace='/', parameters={
            'lockstep': True, 'seed': int(seed), 'tank_file': str(tank_file),
            'fish_namespaces': ['/' + n for n in names],
            'start_poses': [float(v) for pose in starts for v in pose]})
        for name in names:
            graph.add(SwimPatternNode, namespace=name)
            graph.add(BehaviourNode, namespace=name, parameters={'seed': int(seed)})
            graph.add(PlannerNode, namespace=name, parameters={
                'mode': 'deploy', 'q_table': str(q_table or SHIPPED_TABLE)})
        probe = graph.node('school_recorder')
        for name in names:
            probe.create_subscription(
                Odometry, f'/{name}/{topics.GROUND_TRUTH_ODOM}',
                lambda m, name=name: tracks[name].append(convert.ground_truth_from_odom(m)),
                ros_qos.for_topic(topics.GROUND_TRUTH_ODOM))
        graph.spin_until_sim_time(duration, timeout_sec=max(600.0, 10 * duration))
        simulator = sim.sim
        fish = [SchoolFish(name=name, start=start, bump_kinds=simulator.bump_kinds(name),
                           lap_s=border_lap(tracks[name], tank), track=tracks[name])
                for name, start in zip(names, starts)]
    return SchoolRun(tank=str(tank_file), duration=duration, fish=fish,
                     wall_s=time.perf_counter() - started)


def school_table(runs):
    """Markdown: per tank, the fish-to-fish bumps and each fish's other bumps and lap."""
    lines = ['| tank | fish | simulated s | fish-to-fish bumps | wall bumps (per fish) | '
             'obstacle bumps (per fish) | first lap (per fish) |', '|---|---|---|---|---|---|---|']
    for r in runs:
        laps = ' / '.join('—' if f.lap_s is None else f'{f.lap_s:.0f} s' for f in r.fish)
        lines.append(f'| {Path(r.tank).stem} | {len(r.fish)} | {r.duration:g} | {r.fish_bumps} | '
                     + ' / '.join(str(f.bump_kinds['wall']) for f in r.fish) + ' | '
                     + ' / '.join(str(f.bump_kinds['obstacle']) for f in r.fish) + f' | {laps} |')
    return '\n'.join(lines) + '\n'


def write_school(runs, out):
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    summary = {'runs': [{'tank': r.tank, 'duration': r.duration, 'fish_bumps': r.fish_bumps,
                         'wall_s': r.wall_s,
                         'fish': [{'name': f.name, 'start': f.start, 'bump_kinds': f.bump_kinds,
                                   'lap_s': f.lap_s} for f in r.fish]} for r in runs],
               'fish_bumps': sum(r.fish_bumps for r in runs)}
    files.atomic_write(out / 'school.json', json.dumps(summary, indent=1) + '\n')
    files.atomic_write(out / 'school.md', school_table(runs))
    return summary
