"""``aifi bench``: how fast the simulator runs, alone and behind its node.

* ``sim_rtf`` — simulated seconds per wall second of the core alone: one
  fish, 200 Hz physics, every sensor sampled at its rate and every reading
  drained (what ``sim_node`` would publish), a scripted tail beat at 50 Hz.
* ``node_rtf`` — the same through ``sim_node`` in lockstep with the scripted
  ``tail_beat`` node, composed in one process on the EventsExecutor, with
  every topic published (sensors, camera, markers, clock).

Numbers are measured, never asserted by tests; the README carries a table.
"""

import json
import os
import platform
import statistics
import time

from aifi_sim.tail_beat import TailBeat
from aifi_sim.world import Simulator


def measure_sim_rtf(seconds=60.0, seed=0):
    sim = Simulator(seed=seed)
    sim.drain('aifi')  # queue every reading, as the node does
    beat = TailBeat()
    steps = max(1, round(sim.physics.physics_rate / 50.0))
    start = time.perf_counter()
    while sim.time < seconds:
        sim.set_tail_targets('aifi', beat.angles(sim.time))
        sim.step(steps)
        sim.drain('aifi')
    return sim.time / (time.perf_counter() - start)


def measure_node_rtf(seconds=20.0, seed=0, executor='events'):
    from aifi_learning.launch_composed import run_tail_beat
    _, wall = run_tail_beat(seconds, seed=seed, executor=executor)
    return seconds / wall


def run(sim_seconds=60.0, node_seconds=20.0, repeats=3, out=print):
    """Measure each figure ``repeats`` times and report the median (this VM's speed wanders)."""
    def median(measure, *args, **kwargs):
        return round(statistics.median(measure(*args, **kwargs) for _ in range(repeats)), 1)

    results = {
        'sim_rtf': median(measure_sim_rtf, sim_seconds),
        'node_rtf': median(measure_node_rtf, node_seconds),
        'node_rtf_single_threaded': median(measure_node_rtf, node_seconds, executor='single'),
    }
    meta = {'date': time.strftime('%Y-%m-%d'), 'python': platform.python_version(),
            'machine': platform.machine(), 'cpus': os.cpu_count(),
            'sim_seconds': sim_seconds, 'node_seconds': node_seconds, 'repeats': repeats}
    out(f'{"measure":<28}{"value":>10}  meaning')
    out(f'{"sim_rtf":<28}{results["sim_rtf"]:>10}  core alone, 200 Hz physics, all sensors')
    out(f'{"node_rtf":<28}{results["node_rtf"]:>10}  sim_node + tail_beat, lockstep, EventsExecutor')
    out(f'{"node_rtf_single_threaded":<28}{results["node_rtf_single_threaded"]:>10}  '
        'the same on SingleThreadedExecutor')
    out(json.dumps({**results, **meta}))
    return results

