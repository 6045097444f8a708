"""A new user's first hour with the ``aifi`` command.

Every command that takes a tank takes a shipped tank's name as well as a
path; ``aifi launch --composed`` honours ``--quiet`` and ``--log-dir``; Ctrl-C
on a learning command stops it with one line saying what was saved and how to
resume (exit 130, no traceback); every option says what it does and its default.
"""

import argparse
import json
import os
import signal
import subprocess
import sys
import time

import pytest

from aifi_learning import cli
from aifi_sim.tank import load_tank, resolve_tank_file, shipped_tanks
from rostest_utils import ros_subprocess_env

AIFI = [sys.executable, '-m', 'aifi_learning.cli']


def _subcommands():
    parser = cli.build_parser()
    action = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    return action.choices


# Each command with a --tank option, run as briefly as it runs, on a shipped tank's name.
TANK_RUNS = {
    'launch': ['--composed', '--quiet', '--duration', '1'],
    'demo': ['--duration', '1'],
    'learn-border': ['--trips', '1', '--steps', '2'],
    'lap': ['--duration', '2'],
    'lap-seeds': ['--duration', '2', '--seeds', '0', '1'],
}


def test_every_command_with_a_tank_option_is_run_below_on_a_shipped_name():
    with_tank = {name for name, parser in _subcommands().items()
                 if any('--tank' in a.option_strings for a in parser._actions)}
    assert with_tank == set(TANK_RUNS)


def test_a_shipped_name_is_its_file_and_a_path_stays_a_path(tmp_path):
    assert {'default', 'border_obstacle', 'cruise_lane'} <= set(shipped_tanks())
    for name in shipped_tanks():
        assert resolve_tank_file(name) == resolve_tank_file(f'{name}.yaml')
        assert load_tank(name).source == str(resolve_tank_file(name))
    mine = tmp_path / 'border_obstacle.yaml'     # a user's own file wins over the shipped one
    mine.write_text('tank: {length: 2.0, width: 1.4}\n')
    assert load_tank(str(mine)).length == 2.0
    with pytest.raises(ValueError, match='no_such_tank.*border_obstacle'):
        load_tank('no_such_tank')


@pytest.mark.slow
@pytest.mark.parametrize('command', sorted(TANK_RUNS))
def test_every_tank_command_takes_a_shipped_tank_name(command, tmp_path):
    argv = [command, '--tank', 'border_obstacle', *TANK_RUNS[command]]
    if command != 'launch':
        argv += ['--out', str(tmp_path / 'out')]
    else:
        argv += ['--log-dir', str(tmp_path / 'logs')]
    result = subprocess.run(AIFI + argv, env=ros_subprocess_env(), cwd=tmp_path,
                            stdin=subprocess.DEVNULL, capture_output=True, text=True,
                            timeout=240)
    assert result.returncode == 0, result.stdout + result.stderr
    assert 'cannot read' not in result.stderr
    if command in ('demo', 'launch'):
        assert 'border_obstacle.yaml' in result.stdout + result.stderr


@pytest.mark.slow
@pytest.mark.parametrize('quiet', [True, False])
def test_composed_launch_writes_its_log_dir_and_is_quiet_when_asked(quiet, tmp_path):
    logs = tmp_path / 'logs'
    argv = ['launch', '--composed', '--duration', '2', '--log-dir', str(logs)]
    result = subprocess.run(AIFI + argv + (['--quiet'] if quiet else []),
                            env=ros_subprocess_env(), stdin=subprocess.DEVNULL,
                            capture_output=True, text=True, timeout=120)
    assert result.returncode == 0, result.stdout + result.stderr
    log = (logs / 'composed.log').read_text()
    assert 'sim_node ready' in log and 'planner_node ready' in log
    echoed = result.stdout + result.stderr
    if quiet:
        assert 'sim_node ready' not in echoed
    else:
        assert '[composed]' in result.stdout and 'sim_node ready' in result.stdout
    assert '[aifi launch] graph up' in result.stderr    # the launcher still speaks


INTERRUPTED_RUNS = {   # name: (argv, the file whose arrival shows it is under way)
    'learn-border': (['learn-border', '--trips', '300'], 'checkpoint.json'),
    'learn-sharp-turn': (['learn-sharp-turn', '--workers', '2'], 'checkpoint.json'),
    # through a composed node graph: the nodes log to stderr as they run
    'learn-border-via-ros': (['learn-border', '--trips', '300', '--via-ros'], 'checkpoint.json'),
}


@pytest.mark.slow
@pytest.mark.parametrize('command', sorted(INTERRUPTED_RUNS))
def test_ctrl_c_says_in_one_line_what_was_saved_and_exits_130(command, tmp_path):
    argv, saved = INTERRUPTED_RUNS[command]
    out = tmp_path / 'out'
    # A session of its own, and SIGINT to the whole group: what a terminal's Ctrl-C does
    # (the pool's workers get it too).
    process = subprocess.Popen(AIFI + [*argv, '--out', str(out)],
                               env=ros_subprocess_env(), stdin=subprocess.DEVNULL,
                               stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                               start_new_session=True)
    try:
        deadline = time.monotonic() + 120
        while not (out / saved).exists() and time.monotonic() < deadline \
                and process.poll() is None:
            time.sleep(0.2)
        assert (out / saved).exists(), 'no checkpoint was written'
        os.killpg(process.pid, signal.SIGINT)
        stdout, stderr = process.communicate(timeout=60)
    finally:
        if process.poll() is None:
            os.killpg(process.pid, signal.SIGKILL)
            process.wait()
    assert process.returncode == 130, stdout + stderr
    lines = [line for line in stderr.splitlines() if line.strip()]
    if '--via-ros' not in argv:
        assert len(lines) == 1, stderr
    for bad in ('Traceback', 'FATAL', 'ERROR', 'Exception'):
        assert bad not in stdout + stderr
    said = [line for line in lines if line.startswith('aifi ')]
    assert said == [lines[-1]], stderr
    assert said[0].startswith(f'aifi {argv[0]}: stopped by Ctrl-C')
    assert str(out) in said[0] and 'resume' in said[0]
    json.loads((out / saved).read_text())    # whole, not half-written


def test_every_option_of_every_command_has_help_and_shows_its_default():
    for name, parser in _subcommands().items():
        if name in cli.PASS_THROUGH:
            continue
        formatter = parser._get_formatter()
        for action in parser._actions:
            if not action.option_strings or isinstance(action, argparse._HelpAction):
                continue
            assert action.help, f'aifi {name} {action.option_strings[0]} has no help'
            shown = formatter._expand_help(action) if action.help else ''
            flag = isinstance(action, (argparse._StoreTrueAction, argparse._StoreFalseAction))
            if not flag:
                assert 'default' in shown.lower(), \
                    f'aifi {name} {action.option_strings[0]}: no default in {shown!r}'


def test_the_pass_through_commands_have_their_own_help():
    for name in cli.PASS_THROUGH:
        result = subprocess.run(AIFI + [name, '--help'], env=ros_subprocess_env(),
                                capture_output=True, text=True, timeout=60)
        assert result.returncode == 0 and 'usage' in result.stdout.lower(), result.stderr
