"""``aifi evaluate`` (issue 14 item 4): a deployed planner over a folder of tank files."""

import json
import os
import shutil
import subprocess
import sys

import pytest

from aifi_learning.experiments.scoring.tank_matrix import run_duration, starts_for, tank_files
from aifi_sim.tank import MATRIX_DIR, load_tank


def test_the_shipped_matrix_spans_the_issues_conditions():
    tanks = {p.stem: load_tank(p) for p in tank_files()}
    sizes = [(t.length, t.width) for t in tanks.values()]
    assert (2.0, 1.4) in sizes and (6.0, 4.0) in sizes
    assert any(t.moving_obstacles for t in tanks.values())
    assert any(o.__class__.__name__ == 'BoxObstacle' for t in tanks.values()
               for o in t.static_obstacles)
    currents = [t.current for t in tanks.values() if t.current != (0.0, 0.0)]
    assert len(currents) >= 3 and max(abs(complex(*c)) for c in currents) <= 0.05 + 1e-9


def test_starts_lie_in_open_water_and_runs_last_about_two_laps():
    for path in tank_files():
        tank = load_tank(path)
        for x, y, _, depth in starts_for(tank, 4):
            assert tank.contains(x, y, margin=0.3)
            assert all(o.distance(x, y) >= 0.35 for o in tank.static_obstacles)
            assert all(o.distance(x, y) >= 0.35 for o in tank.moving_obstacles)
    assert run_duration(load_tank(MATRIX_DIR / 'small.yaml')) == pytest.approx(40 + 2 * 6.8 / 0.25)


def _one_tank(tmp_path, name):
    """A folder holding the matrix's tank ``name`` alone."""
    folder = tmp_path / 'tanks'
    folder.mkdir()
    shutil.copy(MATRIX_DIR / f'{name}.yaml', folder)
    return folder


def _evaluate(tmp_path, *args, env=None):
    return subprocess.run([sys.executable, '-m', 'aifi_learning.cli', 'evaluate',
                           '--out', str(tmp_path / 'out'), *args],
                          capture_output=True, text=True, timeout=600, env=env)


def test_evaluate_writes_its_table_and_figure_and_exits_by_the_verdict(tmp_path):
    folder = _one_tank(tmp_path, 'small')
    done = _evaluate(tmp_path, '--tanks', str(folder), '--starts', '1', '--laps', '1')
    assert done.returncode == 0, done.stdout + done.stderr
    summary = json.loads((tmp_path / 'out' / 'evaluation.json').read_text())
    (run,) = summary['runs']
    assert run['tank'] == 'small' and run['passed'] and run['bumps'] == 0
    assert run['lap_s'] is not None and run['wall_found_s'] is not None
    assert summary['via'] == 'in-process' and summary['command'].startswith('aifi evaluate')
    assert summary['folder'] == str(folder)   # the user's own folder, as given
    assert '| small |' in done.stdout and (tmp_path / 'out' / 'evaluation_tracks.png').stat().st_size
    table = (tmp_path / 'out' / 'evaluation.md').read_text().splitlines()
    from aifi_learning.reporting import task_blocks
    block = task_blocks.block_tank_matrix({'evaluation.json': summary, 'provenance': {}})
    assert table and block[:len(table)] == table and block[len(table)] == ''
    # a planner that only wanders (a zero table: greedy WD everywhere) laps nowhere: the
    # run fails and so does the command
    from aifi_cognitive.q_learning import QLearner, save_q_table
    wander = save_q_table(tmp_path / 'zero.json', QLearner(4, 4))
    done = _evaluate(tmp_path, '--tanks', str(folder), '--starts', '1', '--laps', '1',
                     '--q-table', str(wander))
    assert done.returncode == 1, done.stdout
    assert not json.loads((tmp_path / 'out' / 'evaluation.json').read_text())['runs'][0]['passed']


def test_evaluate_in_process_says_what_the_fish_was_doing_at_each_bump_episode(tmp_path):
    from aifi_learning.experiments.scoring.bump_context import context_table
    folder = _one_tank(tmp_path, 'current_along')
    done = _evaluate(tmp_path, '--tanks', str(folder), '--starts', '3', '--laps', '1',
                     '--seed', '1')
    assert done.returncode in (0, 1), done.stdout + done.stderr
    summary = json.loads((tmp_path / 'out' / 'evaluation.json').read_text())
    bumped = [r for r in summary['runs'] if r['bumps']]
    assert bumped, 'this draw bumps (a corner turn in the current): nothing to put in context'
    for run in summary['runs']:
        contexts = run['bump_context']
        assert (len(contexts) > 0) == (run['bumps'] > 0) and len(contexts) <= run['bumps']
        assert all(0.0 < c['t'] <= run['duration'] and c['part'] in ('head', 'tail') and
                   run['bump_kinds'][c['struck']] > 0 and c['phase'] for c in contexts)
    phases = summary['bump_context']
    assert sum(p['episodes'] for p in phases.values()) == \
        sum(len(r['bump_context']) for r in summary['runs'])
    table = (tmp_path / 'out' / 'evaluation.md').read_text()
    assert '\n'.join(context_table(phases)) in table and '\n'.join(context_table(phases)) in \
        done.stdout


def test_evaluate_refuses_a_folder_without_tanks_and_a_bad_tank_naming_it(tmp_path):
    done = _evaluate(tmp_path, '--tanks', str(tmp_path))
    assert done.returncode != 0 and 'no tank files' in done.stderr
    (tmp_path / 'bad.yaml').write_text('tank: {length: -1}\n')
    done = _evaluate(tmp_path, '--tanks', str(tmp_path))
    assert done.returncode != 0 and 'bad.yaml' in done.stderr and 'tank.length' in done.stderr
    assert not (tmp_path / 'out' / 'evaluation.json').exists()


@pytest.mark.parametrize('args, said', [
    (('--fish', '0'), 'argument --fish: 0 must be at least 1'),
    (('--laps', '0'), 'argument --laps: 0 must be a finite number above 0'),
    (('--laps', 'nan'), 'argument --laps: nan must be'),
    (('--seeds', '1', '-1'), 'argument --seeds: -1 is outside the seed range'),
    (('--seed', '2147483648'), 'argument --seed: 2147483648 is outside the seed range'),
    (('--fish', '2', '--duration', 'nan'), 'argument --duration: nan must be'),
    # a school of inf seconds ran for ever
    (('--fish', '2', '--duration', 'inf'), 'argument --duration: inf must be a finite number'),
])
def test_evaluate_refuses_a_count_a_length_or_a_seed_out_of_range_naming_it(tmp_path, args, said):
    """Each once ran: ``--fish 0`` the one-fish matrix, ``--laps 0`` 40 s runs, a negative seed
    one run in-process and another through the graph (which folds it into sim_node's range)."""
    done = _evaluate(tmp_path, '--tanks', str(_one_tank(tmp_path, 'small')), *args)
    assert done.returncode == 2 and said in done.stderr, done.stderr
    assert not (tmp_path / 'out').exists()


@pytest.mark.parametrize('flag, given, recorded, named, bads', [
    ('--sensor', ['ir_field_of_view=0.6'], ('sensors', {'ir_field_of_view': 0.6}),
     "the simulator's `ir_field_of_view` = 0.6",
     (('ir_field_of_view=3', 'ir_field_of_view'), ('cone=0.5', 'cone'),
      ('ir_noise=x', 'ir_noise'))),
    ('--behaviour', ['follow_wall.bearing_window=10', 'avoid_obstacle.settle_time=1'],
     ('behaviour', {'follow_wall.bearing_window': 10.0, 'avoid_obstacle.settle_time': 1.0}),
     "behaviour_node's `follow_wall.bearing_window` = 10",
     (('follow_wall.bearing_window=-1', 'bearing_window'), ('follow_wall.nope=1', 'nope'),
      ('nope.gain=1', 'nope.gain'), ('follow_wall.gain=x', 'gain'),
      # the task's, set by planner_node: a behaviour_node value alone would part the paths
      ('follow_wall.appointed_distance=0.3', 'appointed_distance')))])
def test_evaluate_records_its_settings_and_refuses_bad_ones_naming_them(
        tmp_path, flag, given, recorded, named, bads):
    """``--sensor name=value`` (the simulator's) and ``--behaviour group.name=value``
    (behaviour_node's): recorded and named in the table, for one fish a run and for a
    school; a bad one refused by name before anything runs."""
    folder = _one_tank(tmp_path, 'small')
    settings = [a for text in given for a in (flag, text)]
    key, value = recorded
    done = _evaluate(tmp_path, '--tanks', str(folder), '--starts', '1', '--laps', '0.2',
                     *settings)
    assert done.returncode in (0, 1), done.stderr
    summary = json.loads((tmp_path / 'out' / 'evaluation.json').read_text())
    assert summary[key] == value and named in done.stdout
    (tmp_path / 'out' / 'evaluation.json').unlink()
    for bad, what in bads:
        done = _evaluate(tmp_path, '--tanks', str(folder), flag, bad)
        assert done.returncode != 0 and what in done.stderr, done.stderr
        assert not (tmp_path / 'out' / 'evaluation.json').exists()
    done = _evaluate(tmp_path, '--tanks', str(folder), '--fish', '2', '--duration', '5',
                     *settings)
    assert done.returncode in (0, 1), done.stderr
    summary = json.loads((tmp_path / 'out' / 'school.json').read_text())
    assert summary[key] == value and named in done.stdout


LEARNED_TURN = {'sharp_turn.bend_duration': 1.2, 'sharp_turn.return_duration': 0.3}


def _spied_runs_and_a_summary(tmp_path, monkeypatch):
    """(the swim parameters of every matrix run and every school from now on, a main job
    summary.json whose learned sharp turn is ``LEARNED_TURN``)."""
    from aifi_learning.experiments.scoring import school, tank_matrix
    swum = []

    def spy_lap(*args, **kwargs):
        swum.append(('lap', kwargs.get('swim_parameters')))
        return tank_matrix_run_lap(*args, **kwargs)

    def spy_school(*args, **kwargs):
        swum.append(('school', kwargs.get('swim_parameters')))
        return run_school(*args, **kwargs)
    tank_matrix_run_lap, run_school = tank_matrix.run_lap, school.run_school
    monkeypatch.setattr(tank_matrix, 'run_lap', spy_lap)
    monkeypatch.setattr(school, 'run_school', spy_school)
    summary = tmp_path / 'summary.json'
    summary.write_text(json.dumps({'stages': {'sharp_turn': {'learned': LEARNED_TURN}}}))
    return swum, summary


def test_evaluate_swims_a_main_jobs_learned_sharp_turn_and_says_so(tmp_path, monkeypatch,
                                                                   capsys):
    """``aifi evaluate --swim-from``: every run of the matrix, and every school, swims the
    summary's learned sharp turn (the reflex must work "whatever angle the learned turn
    reaches"); the results record it and the tables name it. Without it, the hand-tuned
    turn."""
    from aifi_learning.cli import main as aifi
    swum, summary = _spied_runs_and_a_summary(tmp_path, monkeypatch)
    folder = _one_tank(tmp_path, 'small')
    out = tmp_path / 'out'
    assert aifi(['evaluate', '--tanks', str(folder), '--starts', '2', '--laps', '0.2',
                 '--seeds', '1', '2', '--swim-from', str(summary), '--out', str(out)]) in (0, 1)
    assert swum == [('lap', LEARNED_TURN)] * 4
    data = json.loads((out / 'evaluation.json').read_text())
    assert data['swim_from'] == str(summary) and data['swim_parameters'] == LEARNED_TURN
    said = f'with the learned sharp turn of `{summary}`) failed'
    assert said in capsys.readouterr().out and said in (out / 'evaluation.md').read_text()
    assert aifi(['evaluate', '--tanks', str(folder), '--fish', '2', '--duration', '2',
                 '--swim-from', str(summary), '--out', str(out)]) in (0, 1)
    assert swum[4:] == [('school', LEARNED_TURN)]
    data = json.loads((out / 'school.json').read_text())
    assert data['swim_from'] == str(summary) and data['swim_parameters'] == LEARNED_TURN
    assert f'The fish swam with the learned sharp turn of `{summary}`.' in \
        (out / 'school.md').read_text()
    assert aifi(['evaluate', '--tanks', str(folder), '--starts', '1', '--laps', '0.2',
                 '--out', str(tmp_path / 'plain')]) in (0, 1)
    assert swum[5:] == [('lap', {})]
    plain = json.loads((tmp_path / 'plain' / 'evaluation.json').read_text())
    assert plain['swim_from'] is None and plain['swim_parameters'] == {}
    assert 'learned sharp turn' not in (tmp_path / 'plain' / 'evaluation.md').read_text()


@pytest.mark.parametrize('fish', ['1', '2'])
def test_evaluate_refuses_a_summary_without_a_learned_turn_before_any_run(tmp_path, fish):
    folder = _one_tank(tmp_path, 'small')
    summary = tmp_path / 'summary.json'
    summary.write_text('{"stages": {"sharp_turn": {"learned": {"sharp_turn.nope": 1.0}}}}')
    done = _evaluate(tmp_path, '--tanks', str(folder), '--fish', fish, '--swim-from',
                     str(summary))
    assert done.returncode == 2 and 'summary.json' in done.stderr \
        and 'sharp_turn.nope' in done.stderr, done.stderr
    assert not (tmp_path / 'out').exists()


@pytest.mark.ros
def test_evaluate_through_the_graph_scores_the_same_way(tmp_path, ros_domain_id):
    folder = _one_tank(tmp_path, 'small')
    done = _evaluate(tmp_path, '--tanks', str(folder), '--starts', '1', '--laps', '1',
                     '--via-ros')
    assert done.returncode == 0, done.stdout + done.stderr
    summary = json.loads((tmp_path / 'out' / 'evaluation.json').read_text())
    assert summary['via'] == 'ros' and summary['runs'][0]['passed']
    # a context through the graph too (read off the composed behaviour_node): no bumps here
    assert summary['runs'][0]['bump_context'] == [] and summary['bump_context'] == {}


@pytest.mark.ros
def test_evaluate_with_several_fish_runs_them_together_through_the_graph(tmp_path, ros_domain_id):
    folder = _one_tank(tmp_path, 'large')
    done = _evaluate(tmp_path, '--tanks', str(folder), '--fish', '2', '--duration', '20',
                     '--via-ros')
    _check_school(tmp_path, done, 'ros')


def test_evaluate_with_several_fish_runs_them_together_in_process(tmp_path):
    folder = _one_tank(tmp_path, 'large')
    done = _evaluate(tmp_path, '--tanks', str(folder), '--fish', '2', '--duration', '20')
    _check_school(tmp_path, done, 'in-process')


def test_evaluate_puts_each_fish_on_its_own_level_and_refuses_levels_that_do_not_fit(tmp_path):
    folder = _one_tank(tmp_path, 'small')
    done = _evaluate(tmp_path, '--tanks', str(folder), '--fish', '2', '--duration', '10',
                     '--levels')
    assert done.returncode in (0, 1), done.stdout + done.stderr
    summary = json.loads((tmp_path / 'out' / 'school.json').read_text())
    (run,) = summary['runs']
    assert run['levels'] == summary['levels'][0] and len(run['levels']) == 2
    assert [f['start'][3] for f in run['fish']] == run['levels']
    assert 'Each fish on a depth level of its own' in done.stdout
    for args, said in ((('--fish', '4'), '4 fish need levels'), ((), 'needs --fish N > 1')):
        refused = _evaluate(tmp_path / 'no', '--tanks', str(folder), '--levels', *args)
        assert refused.returncode == 2 and said in refused.stderr, refused.stderr
        assert not (tmp_path / 'no').exists()


def _check_school(tmp_path, done, via):
    assert done.returncode in (0, 1), done.stdout + done.stderr
    summary = json.loads((tmp_path / 'out' / 'school.json').read_text())
    assert summary['via'] == via
    (run,) = summary['runs']
    # what the fish were doing at their contacts, on both paths: each contact once a fish
    assert sum(run['contact_phases'].values()) == 2 * run['fish_bumps']
    assert [f['name'] for f in run['fish']] == ['aifi0', 'aifi1'] and run['duration'] == 20.0
    # each bump once: at least half the two fish's own counts (both feel a rigid contact),
    # at most all of them (a fin touch is no bump for the fin's owner)
    felt = sum(f['bump_kinds']['fish'] for f in run['fish'])
    assert (felt + 1) // 2 <= run['fish_bumps'] <= felt
    assert sum(run['contact_kinds'].values()) == run['fish_bumps']
    assert done.returncode == (1 if summary['fish_bumps'] else 0)
    assert '| large | 2 | 20 s |' in done.stdout
    # the command's own table is the docs block's, drawn from the same summary
    from aifi_learning.reporting import task_blocks
    table = (tmp_path / 'out' / 'school.md').read_text().splitlines()
    block = task_blocks.block_school({'school.json': summary, 'provenance': {}})
    assert table and block[:len(table)] == table and block[len(table)] == ''


def test_evaluate_over_several_seeds_runs_each_once_a_seed_and_counts_per_tank(tmp_path):
    folder = _one_tank(tmp_path, 'small')
    done = _evaluate(tmp_path, '--tanks', str(folder), '--starts', '2', '--laps', '1',
                     '--seeds', '1', '2')
    assert done.returncode in (0, 1), done.stdout + done.stderr
    summary = json.loads((tmp_path / 'out' / 'evaluation.json').read_text())
    assert summary['seeds'] == [1, 2] and summary['total'] == 4
    assert [(r['seed'], tuple(r['start'])) for r in summary['runs']] == \
        [(seed, tuple(start)) for seed in (1, 2) for start in starts_for(
            load_tank(MATRIX_DIR / 'small.yaml'), 2)]
    small = summary['per_tank']['small']
    assert small['runs'] == 4
    assert small['failed'] == sum(not r['passed'] for r in summary['runs'])
    assert sum(small['bump_kinds'].values()) == sum(r['bumps'] for r in summary['runs'])
    assert f'{small["failed"]} of 4 runs (in-process, seeds 1, 2) failed' in done.stdout
    # the command's own table is the docs block's, drawn from the same summary
    from aifi_learning.reporting import task_blocks
    table = (tmp_path / 'out' / 'evaluation.md').read_text().splitlines()
    block = task_blocks.block_tank_matrix_seeds({'evaluation_seeds.json': summary,
                                                 'provenance': {}})
    assert table and block[:len(table)] == table and block[len(table)] == ''
    assert done.returncode == (0 if small['failed'] == 0 else 1)
    # one seed is one draw: seed 1's runs are those of --seed 1
    alone = _evaluate(tmp_path, '--tanks', str(folder), '--starts', '2', '--laps', '1',
                      '--seed', '1')
    runs = json.loads((tmp_path / 'out' / 'evaluation.json').read_text())['runs']
    assert alone.returncode in (0, 1)
    assert [(r['bumps'], r['lap_s']) for r in runs] == \
        [(r['bumps'], r['lap_s']) for r in summary['runs'] if r['seed'] == 1]


def test_evaluate_on_several_workers_runs_the_same_runs(tmp_path):
    """``--workers 2``: the in-process runs (and schools) on two processes, the same runs,
    bump for bump, in the same order. Through the graph on the one domain ROS_DOMAIN_ID
    names (as this test session sets it), it is refused, naming it."""
    folder = _one_tank(tmp_path, 'small')
    results = {}
    for workers in ('1', '2'):
        out = tmp_path / f'matrix{workers}'
        done = _evaluate(tmp_path, '--tanks', str(folder), '--starts', '2', '--laps', '0.3',
                         '--seeds', '1', '2', '--workers', workers, '--out', str(out))
        assert done.returncode in (0, 1), done.stderr
        assert done.stdout.count(' from (') == 4        # a progress line a run
        school = tmp_path / f'school{workers}'
        done = _evaluate(tmp_path, '--tanks', str(folder), '--fish', '2', '--duration', '3',
                         '--seeds', '3', '4', '--workers', workers, '--out', str(school))
        assert done.returncode in (0, 1), done.stderr
        runs = json.loads((school / 'school.json').read_text())['runs']
        results[workers] = (json.loads((out / 'evaluation.json').read_text())['runs'],
                            [{k: v for k, v in r.items() if k != 'wall_s'} for r in runs])
    assert results['1'] == results['2']
    assert [r['seed'] for r in results['2'][0]] == [1, 1, 2, 2]
    assert [r['seed'] for r in results['2'][1]] == [3, 4]
    for extra in ((), ('--fish', '2')):
        done = _evaluate(tmp_path / 'graph', '--tanks', str(folder), '--via-ros',
                         '--workers', '2', *extra, env={**os.environ, 'ROS_DOMAIN_ID': '7'})
        assert done.returncode == 2 and 'ROS_DOMAIN_ID = 7' in done.stderr, done.stderr
        assert not (tmp_path / 'graph').exists()


@pytest.mark.ros
def test_graphs_side_by_side_swim_the_in_process_runs(tmp_path):
    """``--via-ros --workers 2`` with ROS_DOMAIN_ID unset: two lockstep graphs at once, each
    on a free domain of its own, swim the in-process runs bump for bump, in order. (On one
    domain they would hear each other's /clock.) The current's draws bump."""
    folder = _one_tank(tmp_path, 'current_along')
    args = ('--tanks', str(folder), '--starts', '4', '--laps', '0.3', '--seeds', '1')
    alone = _evaluate(tmp_path / 'alone', *args)
    assert alone.returncode in (0, 1), alone.stderr
    env = {k: v for k, v in os.environ.items() if k != 'ROS_DOMAIN_ID'}
    both = _evaluate(tmp_path / 'both', *args, '--via-ros', '--workers', '2', env=env)
    assert both.returncode == alone.returncode, both.stderr

    def scored(which):
        runs = json.loads((tmp_path / which / 'out' / 'evaluation.json').read_text())['runs']
        return [(r['start'], r['bumps'], r['bump_kinds'], r['lap_s'], r['wall_found_s'],
                 r['bump_context'], round(r['rms_position'], 9)) for r in runs]

    assert scored('both') == scored('alone')
    assert sum(run[1] for run in scored('alone')) > 0
    school = ('--tanks', str(folder), '--fish', '2', '--duration', '12', '--seeds', '3', '4')
    alone = _evaluate(tmp_path / 'school_alone', *school)
    both = _evaluate(tmp_path / 'school_both', *school, '--via-ros', '--workers', '2', env=env)
    assert both.returncode == alone.returncode, both.stderr

    def schools(which):
        runs = json.loads((tmp_path / which / 'out' / 'school.json').read_text())['runs']
        return [{k: v for k, v in r.items() if k != 'wall_s'} for r in runs]

    assert schools('school_both') == schools('school_alone')
    assert [r['seed'] for r in schools('school_both')] == [3, 4]


def test_the_school_over_several_seeds_adds_up_per_tank(tmp_path):
    folder = _one_tank(tmp_path, 'small')
    done = _evaluate(tmp_path, '--tanks', str(folder), '--fish', '3', '--duration', '30',
                     '--seeds', '3', '4')
    summary = json.loads((tmp_path / 'out' / 'school.json').read_text())
    assert [r['seed'] for r in summary['runs']] == [3, 4] and summary['seeds'] == [3, 4]
    small = summary['per_tank']['small']
    assert small['runs'] == 2 and small['fish_bumps'] == summary['fish_bumps'] > 0
    assert small['with_bumps'] == sum(r['fish_bumps'] > 0 for r in summary['runs'])
    assert sum(small['contact_kinds'].values()) == small['fish_bumps']
    assert done.returncode == 1 and 'runs with a fish-to-fish bump' in done.stdout
    # in-process, what each of the two fish was doing at every bump
    phases = summary['contact_phases']
    assert sum(p['fish'] for p in phases.values()) == 2 * summary['fish_bumps']
    assert all(sum(r['contact_phases'].values()) == 2 * r['fish_bumps'] for r in summary['runs'])
    assert 'What each fish was doing at its fish-to-fish bumps' in done.stdout


def test_the_seed_tables_name_the_sensor_settings_their_runs_changed():
    from aifi_learning.reporting import task_blocks
    per_tank = {'posts': {'runs': 4, 'failed': 1, 'no_lap': 0,
                          'bump_kinds': {'wall': 0, 'obstacle': 2, 'fish': 0}}}
    data = {'per_tank': per_tank, 'total': 4, 'passed': 3, 'via': 'in-process', 'seeds': [1]}
    shipped = '\n'.join(task_blocks.block_tank_matrix_seeds({'evaluation_seeds.json': data,
                                                                 'provenance': {}}))
    assert '1 of 4 runs (in-process, seeds 1) failed' in shipped and 'simulator' not in shipped
    wide = dict(data, sensors={'ir_field_of_view': 0.9})
    lines = '\n'.join(task_blocks.block_tank_matrix_wide_ir({'evaluation_wide_ir.json': wide,
                                                                'provenance': {}}))
    assert "seeds 1 with the simulator's `ir_field_of_view` = 0.9) failed" in lines
    assert '| posts | 4 | 1 | 0 | 2 (0/2/0) |' in lines
    school = {'per_tank': {'small': {'runs': 1, 'with_bumps': 1, 'fish_bumps': 3}},
              'fish_bumps': 3, 'via': 'in-process', 'seeds': [3],
              'sensors': {'ir_field_of_view': 0.9}}
    lines = '\n'.join(task_blocks.block_school_wide_ir({'school_wide_ir.json': school,
                                                           'provenance': {}}))
    assert "3 fish-to-fish bumps (in-process, seeds 3 with the simulator's `ir_field_of_view` " \
           "= 0.9)" in lines


def test_wilson_interval_holds_the_rate_inside_zero_to_one_even_at_the_ends():
    from aifi_learning.experiments.scoring.tank_matrix import wilson_interval
    assert wilson_interval(0, 32)[0] == 0.0 and 0.10 < wilson_interval(0, 32)[1] < 0.11
    assert wilson_interval(32, 32)[1] == 1.0 and 0.89 < wilson_interval(32, 32)[0] < 0.90
    low, high = wilson_interval(5, 32)
    assert low < 5 / 32 < high and (round(low, 3), round(high, 3)) == (0.069, 0.318)
    # the interval narrows as the runs grow, about as 1/sqrt(n)
    assert (lambda a, b: (b[1] - b[0]) / (a[1] - a[0]))(
        wilson_interval(16, 32), wilson_interval(64, 128)) == pytest.approx(0.5, abs=0.03)
    with pytest.raises(ValueError, match='trials = 0'):
        wilson_interval(0, 0)


def test_the_seed_table_gives_each_tanks_bump_free_rate_and_the_chance_of_a_clean_draw():
    from aifi_learning.experiments.scoring.tank_matrix import seeds_table
    per_tank = {'posts': {'runs': 4, 'failed': 2, 'no_lap': 0,
                          'bump_kinds': {'wall': 0, 'obstacle': 2, 'fish': 0}},
                'large': {'runs': 4, 'failed': 0, 'no_lap': 0,
                          'bump_kinds': {'wall': 0, 'obstacle': 0, 'fish': 0}}}
    summary = {'per_tank': per_tank, 'total': 8, 'passed': 6, 'via': 'in-process',
               'seeds': [1, 2]}
    lines = seeds_table(summary)
    assert lines[0].endswith('| bump-free laps (95 % interval) |')
    assert lines[2] == '| posts | 4 | 2 | 0 | 2 (0/2/0) | 50% (15%–85%) |'
    assert lines[3].startswith('| large | 4 | 0 | 0 | 0 (0/0/0) | 100% (')
    from aifi_learning.experiments.scoring.tank_matrix import _chance
    assert (_chance(0.6), _chance(1 / 2500), _chance(1 / 9.6e6), _chance(1 / 3.2e11)) == \
        ('60%', 'about 1 in 2,500', 'about 1 in 1 × 10^7', 'about 1 in 3 × 10^11')
    # two starts a tank (4 runs over 2 seeds): 0.5^2 * 1^2
    assert lines[-1].endswith("one seed's 4 runs (2 starts a tank) would all be bump-free "
                              'laps with a chance of about 1 in 4.')
