"""``aifi bench``: how fast the simulator, the node graph and the learning protocols run.

One command, every figure measured in one run (each the median of ``repeats`` runs
where it is cheap enough to repeat); a table, then a JSON object on the last line:

* ``sim_rtf`` — simulated seconds per wall second of the core alone: one fish,
  200 Hz physics with the default (reactive) hydrodynamics, every sensor sampled
  at its rate and every reading drained (what ``sim_node`` would publish), a
  scripted tail beat at 50 Hz.
* ``sim_rtf_resistive`` — the same with the resistive hydrodynamics
  (``FishConfig(hydrodynamics='resistive')``, docs/physics.md).
* ``sim_physics_rtf`` — the same core and loop as ``sim_rtf`` with no sensor
  sampled (``Simulator(sample_sensors=False)``): the physics stepping alone
  (links, servos, reactive hydrodynamics, depth model, the tail beat's commands).
* ``bare_chain_rtf`` — the reference: a bare pymunk chain of the fish's four
  links on pivot joints with per-link Python drag (:func:`aifi_sim.hydro.apply_drag`)
  and nothing else (no servos, sensors, reactive terms or depth model).
* ``physics_vs_bare`` — ``sim_physics_rtf / bare_chain_rtf``: the like-for-like
  comparison (neither samples a sensor), the one the target of 0.67 is set on
  ("the simulator core within 0.67 of a bare pymunk chain with per-link Python
  drag"). ``sim_vs_bare`` — ``sim_rtf / bare_chain_rtf``: the full core with
  every sensor against the same chain, reported without a target (sampling every
  sensor adds more than half again the physics' wall time, and the chain has none).

  Each repeat runs ``sim_rtf``, ``sim_physics_rtf`` and ``bare_chain_rtf`` back to
  back, so that the two ratios are medians of ratios measured side by side (a
  shared machine's load drifts between repeats).
* ``two_fish_apart_rtf`` — two fish lying still far apart in one tank, the physics
  alone (no sensor, no tail beat): the reference of the next figure.
  ``held_apart_vs_apart`` — the same two fish lying across each other in plan, 0.5 m
  apart in depth, against it, side by side each repeat: what the contacts cost while
  shapes overlap in plan on different levels (chipmunk then calls the contact handler's
  ``pre_solve`` for each pair of overlapping shapes at every physics step,
  :mod:`aifi_sim.contacts`). The worst case: a school on levels overlaps in plan only
  while two fish cross.
* ``graph_rtf_composed`` / ``graph_rtf_processes`` — the full four-node graph
  (``sim_node``, ``swim_pattern_node``, ``behaviour_node``, ``planner_node``
  deployed on the shipped Q-table) in lockstep, exactly as ``aifi launch
  [--composed] --duration S`` runs it (the launcher in a subprocess, on a ROS
  domain of its own); the real-time factor is the launcher's own, from unpause to
  the end of ``--duration`` (bring-up not counted).
* ``graph_peak_rss_mb_composed`` — the composed process's peak resident memory
  (``wait4``'s ``ru_maxrss``); ``graph_peak_rss_mb_processes`` — the sum over the
  four node processes of their peak (``VmHWM`` in ``/proc/<pid>/status``, read
  until each exits; the launcher's own process not counted).
* ``ros_hop_us_composed`` / ``ros_hop_us_processes`` — one message hop between
  two nodes (std_msgs/Float64 ping-pong, RELIABLE depth 10, EventsExecutor): half
  a round trip, in one process and between two processes.
* ``q_300_trips_s`` — wall seconds of the 300-trip Q-learning run in-process
  (:func:`aifi_learning.experiments.training.border_learning.learn_border`,
  ``BorderLearningConfig()``).
* ``pg_protocol_s`` — wall seconds of the chapter's sharp-turn protocol (50
  episodes, m = 30, k = 3) in-process on every core
  (:func:`aifi_learning.experiments.training.swim_learning.learn_swim_pattern`).
* ``pg_protocol_ros_s`` (only with ``--full``: about 5 minutes) — the same through
  the graph, ``aifi learn-sharp-turn --via-ros`` (sim_node + swim_pattern_node
  composed, tuned by the policy_gradient_tuner client).

The learning runs are measured once (they are long; their own RNG makes them
reproducible, not their wall time). Numbers are measured, never asserted by
tests; docs/performance.md carries the table with the targets (rendered by ``aifi docs``).
"""

import json
import math
import os
import platform
import re
import statistics
import subprocess
import sys
import tempfile
import threading
import time

from aifi_msgs_py.env import confine_dds
from aifi_sim.config import FishConfig
from aifi_sim.tail_beat import TailBeat
from aifi_sim.world import Simulator
from aifi_learning.launch.domains import own_domain

TARGETS = {'sim_rtf': ('>=', 150), 'sim_rtf_resistive': ('>=', 150),
           'physics_vs_bare': ('>=', 0.67), 'graph_rtf_composed': ('>=', 50),
           'graph_rtf_processes': ('>=', 15), 'pg_protocol_s': ('<=', 90),
           'pg_protocol_ros_s': ('<=', 900), 'q_300_trips_s': ('<=', 120)}
MEANINGS = {
    'sim_rtf': 'simulator core alone, 200 Hz physics (reactive hydrodynamics), all sensors',
    'sim_rtf_resistive': 'the same, resistive hydrodynamics',
    'sim_physics_rtf': 'the core of sim_rtf stepping with no sensor sampled',
    'bare_chain_rtf': 'bare pymunk chain of the four links, per-link Python drag only',
    'physics_vs_bare': 'sim_physics_rtf / bare_chain_rtf (like for like: no sensors in either)',
    'sim_vs_bare': 'sim_rtf / bare_chain_rtf (the core with every sensor)',
    'two_fish_apart_rtf': 'two fish lying still far apart, the physics alone',
    'held_apart_vs_apart': 'the two lying across each other in plan, 0.5 m apart in depth, '
                           '/ two_fish_apart_rtf (the contacts held apart at every step)',
    'graph_rtf_composed': 'four-node graph, lockstep, composed (aifi launch --composed)',
    'graph_rtf_processes': 'four-node graph, lockstep, one process per node (aifi launch)',
    'graph_peak_rss_mb_composed': 'peak RSS of the composed process (MB)',
    'graph_peak_rss_mb_processes': 'sum of the four node processes\' peak RSS (MB)',
    'ros_hop_us_composed': 'one message hop, two nodes in one process (us)',
    'ros_hop_us_processes': 'one message hop, two processes (us)',
    'q_300_trips_s': 'Q-learning, 300 trips of 50 decisions, in-process (s)',
    'pg_protocol_s': 'sharp turn, 50 episodes, m = 30, k = 3, in-process, every core (s)',
    'pg_protocol_ros_s': 'the same through ROS, learn-sharp-turn --via-ros (s)',
}
_RTF = re.compile(r'simulated in [\d.]+ s of wall time \(real-time factor ([\d.]+)\)')
_PIDS = re.compile(r"pids (\{.*\})")


def _ros_env(domain_id):
    env = dict(os.environ)
    confine_dds(env)
    env['ROS_DOMAIN_ID'] = str(domain_id)
    env.setdefault('PYTHONUNBUFFERED', '1')
    return env


def measure_sim_rtf(seconds=60.0, seed=0, hydrodynamics=None, sensors=True):
    """Simulated seconds per wall second of the core driven as ``sim_node`` drives it:
    tail targets and a drain of the readings at 50 Hz. ``hydrodynamics`` None is the
    default model; ``sensors`` False builds the simulator with ``sample_sensors=False``
    (the same loop; nothing to drain)."""
    fish_config = FishConfig() if hydrodynamics is None else FishConfig(
        hydrodynamics=hydrodynamics)
    sim = Simulator(seed=seed, fish_config=fish_config, sample_sensors=sensors)
    sim.drain('aifi')  # queue every reading, as the node does
    beat = TailBeat()
    steps = max(1, round(sim.physics.physics_rate / 50.0))
    start = time.perf_counter()
    while sim.time < seconds:
        sim.set_tail_targets('aifi', beat.angles(sim.time))
        sim.step(steps)
        sim.drain('aifi')
    return sim.time / (time.perf_counter() - start)


def two_fish_layout(held_apart):
    """The two fish of :func:`measure_two_fish_rtf`: 'b' square across 'a''s head 0.5 m
    above it (``held_apart``), or 1 m from it."""
    from aifi_sim.world import FishSetup
    if held_apart:
        return [FishSetup('a', 1.5, 1.0, 0.0, 0.7), FishSetup('b', 1.45, 1.0, math.pi / 2, 0.2)]
    return [FishSetup('a', 1.0, 1.0, 0.0, 0.7), FishSetup('b', 2.0, 1.0, math.pi / 2, 0.2)]


def measure_two_fish_rtf(seconds=60.0, held_apart=False):
    """Simulated seconds per wall second of two fish lying still in one tank (no sensor
    sampled, no tail beat), stepped as ``sim_node`` steps the physics: far apart, or
    (``held_apart``) the second lying across the first's head 0.5 m above it, every step a
    contact of shapes overlapping in plan that the contacts hold apart."""
    sim = Simulator(fish=two_fish_layout(held_apart), seed=0, sample_sensors=False)
    steps = max(1, round(sim.physics.physics_rate / 50.0))
    start = time.perf_counter()
    while sim.time < seconds:
        sim.step(steps)
    took = time.perf_counter() - start
    if held_apart and sim.bumps('a') + sim.bumps('b'):
        raise RuntimeError('the fish held apart in depth bumped: not the case measured')
    return sim.time / took


def measure_bare_chain_rtf(seconds=60.0):
    """Simulated seconds per wall second of a bare pymunk chain: the fish's four links on
    pivot joints, 200 Hz, per-link Python drag (:func:`aifi_sim.hydro.apply_drag`) and
    nothing else: the floor any simulator of this fish in Python stands on."""
    import pymunk
    from aifi_sim import hydro
    config = FishConfig()
    lengths = (config.head_length,) + tuple(config.link_lengths)
    heights = (config.head_height,) + tuple(config.link_heights)
    widths = (config.head_width,) + tuple(config.link_widths)
    masses = (config.head_mass,) + tuple(config.link_masses)
    space = pymunk.Space()
    bodies, x = [], 0.0
    for length, width, mass in zip(lengths, widths, masses):
        body = pymunk.Body(mass, pymunk.moment_for_box(mass, (length, width)))
        body.position = (x - length / 2, 0.0)
        space.add(body, pymunk.Poly.create_box(body, (length, width)))
        if bodies:
            space.add(pymunk.PivotJoint(bodies[-1], body, (x, 0.0)))
        bodies.append(body)
        x -= length
    links = []
    for body, l, h, w in zip(bodies, lengths, heights, widths):
        d = hydro.link_drag(l, h, w, config.water_density, config.normal_drag_coefficient,
                            config.tangential_drag_coefficient)
        links.append((body._body, d.k_t, d.k_n, d.k_r, d.b_t, d.b_n))
    angles = [0.0] * len(links)
    dt, steps = 1.0 / 200.0, int(round(seconds * 200.0))
    bodies[-1].angular_velocity = 2.0   # something to damp
    start = time.perf_counter()
    for _ in range(steps):
        hydro.apply_drag(links, 0.0, 0.0, angles)
        space.step(dt)
    return steps * dt / (time.perf_counter() - start)


def _vm_hwm_kb(pid):
    try:
        with open(f'/proc/{pid}/status') as handle:
            for line in handle:
                if line.startswith('VmHWM:'):
                    return int(line.split()[1])
    except OSError:
        pass
    return None


def measure_graph(composed, seconds=30.0, seed=0):
    """One ``aifi launch [--composed] --duration seconds``: {'rtf', 'peak_rss_mb'}."""
    with own_domain() as domain_id, tempfile.TemporaryDirectory(prefix='aifi-bench-') as logs:
        command = [sys.executable, '-m', 'aifi_learning.launch.launcher', '--quiet', '--seed',
                   str(seed), '--duration', str(seconds), '--log-dir', logs]
        if composed:
            command.append('--composed')
        process = subprocess.Popen(command, env=_ros_env(domain_id), stdin=subprocess.DEVNULL,
                                   stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
        lines, peaks = [], {}

        def read():
            for line in process.stderr:
                lines.append(line)
                found = _PIDS.search(line)
                if found:   # processes mode: {'sim_node (/aifi)': pid, ...}
                    for pid in json.loads(found.group(1).replace("'", '"')).values():
                        peaks.setdefault(pid, 0)
        reader = threading.Thread(target=read, daemon=True)
        reader.start()
        while True:   # wait4, not poll(): its rusage is the child's peak RSS
            pid, status, usage = os.wait4(process.pid, os.WNOHANG)
            if pid:
                process.returncode = os.waitstatus_to_exitcode(status)
                break
            for pid in list(peaks):
                hwm = _vm_hwm_kb(pid)
                if hwm is not None:
                    peaks[pid] = max(peaks[pid], hwm)
            time.sleep(0.1)
        reader.join(5.0)
    text = ''.join(lines)
    found = _RTF.search(text)
    if process.returncode != 0 or not found:
        raise RuntimeError(f'aifi launch {"--composed " if composed else ""}failed:\n{text}')
    rtf = float(found.group(1))
    if composed:
        peak_kb = usage.ru_maxrss
    else:
        peak_kb = sum(peaks.values())
    return {'rtf': rtf, 'peak_rss_mb': peak_kb / 1024.0}


# -- one message hop ----------------------------------------------------------------------------

_PING, _PONG = '/aifi_bench/ping', '/aifi_bench/pong'


def _echo_node(context):
    import rclpy
    from std_msgs.msg import Float64
    node = rclpy.create_node('aifi_bench_echo', context=context)
    pub = node.create_publisher(Float64, _PONG, 10)
    node.create_subscription(Float64, _PING, pub.publish, 10)
    return node


def run_echo():
    """``python -m aifi_learning.bench --echo``: answer every ping until stdin closes."""
    import rclpy
    from rclpy.context import Context
    from aifi_msgs_py.ros.runtime import make_executor
    context = Context()
    rclpy.init(context=context)
    executor = make_executor('events', context=context)
    node = _echo_node(context)
    executor.add_node(node)
    print('ready', flush=True)
    done = threading.Event()
    threading.Thread(target=lambda: (sys.stdin.read(), done.set()), daemon=True).start()
    while not done.is_set():
        executor.spin_once(timeout_sec=0.1)
    node.destroy_node()
    rclpy.try_shutdown(context=context)


def measure_hop_us(processes, round_trips=2000):
    """Half the mean round trip of a Float64 ping-pong between two nodes (us)."""
    import rclpy
    from rclpy.context import Context
    from std_msgs.msg import Float64
    from aifi_msgs_py.ros.runtime import make_executor
    with own_domain() as domain_id:
        context = Context()
        rclpy.init(context=context, domain_id=domain_id)
        executor = make_executor('events', context=context)
        echo = None
        if processes:
            echo = subprocess.Popen([sys.executable, '-m', 'aifi_learning.bench', '--echo'],
                                    env=_ros_env(domain_id), stdin=subprocess.PIPE,
                                    stdout=subprocess.PIPE, text=True)
            echo.stdout.readline()
        else:
            executor.add_node(_echo_node(context))
        node = rclpy.create_node('aifi_bench_ping', context=context)
        executor.add_node(node)
        pub = node.create_publisher(Float64, _PING, 10)
        count = [0]
        msg = Float64()

        def on_pong(_):
            count[0] += 1
            if count[0] < total:
                pub.publish(msg)
        node.create_subscription(Float64, _PONG, on_pong, 10)
        deadline = time.monotonic() + 30.0
        while (pub.get_subscription_count() == 0 or
               node.count_publishers(_PONG) == 0) and time.monotonic() < deadline:
            executor.spin_once(timeout_sec=0.05)
        total = 200   # warm-up (discovery done, matched both ways)
        while count[0] == 0 and time.monotonic() < deadline:
            pub.publish(msg)
            executor.spin_once(timeout_sec=0.2)
        while count[0] < total and time.monotonic() < deadline:
            executor.spin_once(timeout_sec=0.1)
        count[0], total = 0, round_trips
        start = time.perf_counter()
        pub.publish(msg)
        while count[0] < total and time.monotonic() < deadline + 60.0:
            executor.spin_once(timeout_sec=0.1)
        wall = time.perf_counter() - start
        if echo is not None:
            echo.stdin.close()
            echo.wait(10.0)
        for each in executor.get_nodes():
            executor.remove_node(each)
            each.destroy_node()
        executor.shutdown()
        rclpy.try_shutdown(context=context)
    if count[0] < total:
        raise RuntimeError(f'ping-pong: {count[0]} of {total} round trips')
    return wall / total / 2 * 1e6


# -- learning runs ------------------------------------------------------------------------------

def measure_pg_protocol_s(workers=None):
    from aifi_learning.experiments.training.swim_learning import learn_swim_pattern
    _, _, wall = learn_swim_pattern(50, 30, 3, 0, workers=workers, log=lambda *_: None)
    return wall


def measure_q_300_trips_s():
    from aifi_learning.experiments.training.border_learning import (BorderLearningConfig,
                                                                    learn_border)
    start = time.perf_counter()
    learn_border(BorderLearningConfig(), out=None, log=lambda *_: None)
    return time.perf_counter() - start


def measure_pg_protocol_ros_s():
    """``aifi learn-sharp-turn --via-ros --out ''`` in a subprocess on a domain of its own."""
    with own_domain() as domain_id:
        start = time.perf_counter()
        done = subprocess.run([sys.executable, '-m', 'aifi_learning.cli', 'learn-sharp-turn',
                               '--via-ros', '--out', ''], env=_ros_env(domain_id),
                              stdin=subprocess.DEVNULL, capture_output=True, text=True)
        wall = time.perf_counter() - start
    if done.returncode != 0:
        raise RuntimeError(f'learn-sharp-turn --via-ros failed:\n{done.stdout}{done.stderr}')
    found = re.search(r'episodes of sharp_turn \(ros\) in ([\d.]+) s', done.stdout)
    return float(found.group(1)) if found else wall


# -- the command --------------------------------------------------------------------------------

def _load():
    try:
        return round(os.getloadavg()[0], 2)
    except OSError:
        return None


def run(sim_seconds=60.0, graph_seconds=120.0, repeats=3, full=False, learning=True,
        out=print):
    """Measure everything; print a table and, last, one JSON line. Returns the results."""
    def median(measure, *args, **kwargs):
        return statistics.median(measure(*args, **kwargs) for _ in range(repeats))

    load_before = _load()
    core, physics, bare = [], [], []
    for _ in range(repeats):   # side by side: each repeat's ratios under the same load
        core.append(measure_sim_rtf(sim_seconds))
        physics.append(measure_sim_rtf(sim_seconds, sensors=False))
        bare.append(measure_bare_chain_rtf(sim_seconds))
    results = {'sim_rtf': round(statistics.median(core), 1),
               'sim_rtf_resistive': round(median(
                   lambda s: measure_sim_rtf(s, hydrodynamics='resistive'), sim_seconds), 1),
               'sim_physics_rtf': round(statistics.median(physics), 1),
               'bare_chain_rtf': round(statistics.median(bare), 1),
               'physics_vs_bare': round(statistics.median(
                   p / b for p, b in zip(physics, bare)), 2),
               'sim_vs_bare': round(statistics.median(c / b for c, b in zip(core, bare)), 2)}
    apart, held = [], []
    for _ in range(repeats):
        apart.append(measure_two_fish_rtf(sim_seconds))
        held.append(measure_two_fish_rtf(sim_seconds, held_apart=True))
    results['two_fish_apart_rtf'] = round(statistics.median(apart), 1)
    results['held_apart_vs_apart'] = round(statistics.median(
        h / a for h, a in zip(held, apart)), 2)
    for mode, composed in (('composed', True), ('processes', False)):
        runs = [measure_graph(composed, graph_seconds) for _ in range(repeats)]
        results[f'graph_rtf_{mode}'] = round(statistics.median(r['rtf'] for r in runs), 1)
        results[f'graph_peak_rss_mb_{mode}'] = round(max(r['peak_rss_mb'] for r in runs), 1)
    for mode, processes in (('composed', False), ('processes', True)):
        results[f'ros_hop_us_{mode}'] = round(median(measure_hop_us, processes), 1)
    if learning:
        results['q_300_trips_s'] = round(measure_q_300_trips_s(), 1)
        results['pg_protocol_s'] = round(measure_pg_protocol_s(), 1)
    if full:
        results['pg_protocol_ros_s'] = round(measure_pg_protocol_ros_s(), 1)
    meta = {'date': time.strftime('%Y-%m-%d %H:%M'), 'python': platform.python_version(),
            'machine': platform.machine(), 'cpus': os.cpu_count(),
            'load_before': load_before, 'load_after': _load(), 'sim_seconds': sim_seconds,
            'graph_seconds': graph_seconds, 'repeats': repeats}
    out(f'{"measure":<30}{"value":>10}  {"target":<14}  meaning')
    for name, value in results.items():
        target = TARGETS.get(name)
        mark = ''
        if target is not None:
            ok = value >= target[1] if target[0] == '>=' else value <= target[1]
            mark = f'{target[0]} {target[1]}' + ('' if ok else ' NOT MET')
        out(f'{name:<30}{value:>10}  {mark:<14}  {MEANINGS.get(name, "")}')
    out(f'(load average {load_before} before, {meta["load_after"]} after; '
        f'{meta["cpus"]} cores, Python {meta["python"]})')
    out(json.dumps({**results, **meta}))
    return results


if __name__ == '__main__':
    if sys.argv[1:] == ['--echo']:
        run_echo()
    else:
        run()
