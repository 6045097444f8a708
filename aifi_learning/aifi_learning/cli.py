"""The ``aifi`` command: the launcher, the chapter's experiments, the main job and the tools.

A registry: each module of :data:`COMMAND_MODULES` adds its own subcommands and
their options (``add_commands(subparsers)``; see :mod:`aifi_learning.commands`).
``aifi --help`` lists them, ``aifi COMMAND --help`` gives every option with its
default.

Bad input (a bad number, a corrupt checkpoint or table, a bad tank file) ends
with one line naming it and exit status 2, changing nothing. Ctrl-C ends with
one line saying what was saved and how to resume, and exit status 130.
"""

import argparse
import importlib
import sys

from aifi_msgs_py.env import confine_dds

COMMAND_MODULES = (
    'aifi_learning.commands.launch',        # launch
    'aifi_learning.commands.report',        # report (the main job)
    'aifi_learning.commands.swim',          # learn-sharp-turn, learn-swim, explore-sharp-turn, demo
    'aifi_learning.commands.border',        # learn-border, lap
    'aifi_learning.commands.follow_wall',   # tune-follow-wall
    'aifi_learning.commands.physics',       # physics
    'aifi_learning.commands.tools',         # params-files, bench, view, gym-cma, docs
)

# Commands whose module parses its own options (listed in --help by commands.tools).
PASS_THROUGH = {'gym-cma': 'aifi_learning.gym.cma', 'docs': 'aifi_learning.reporting.results_docs'}

INTERRUPTED = 130   # the shell's status for a process ended by SIGINT


def build_parser():
    parser = argparse.ArgumentParser(
        prog='aifi', description='The Aifi robotic fish on ROS 2: launch the node graph, run '
                                 "the chapter's learning experiments, the main job and the tools.")
    subparsers = parser.add_subparsers(dest='command', required=True, metavar='COMMAND')
    for name in COMMAND_MODULES:
        importlib.import_module(name).add_commands(subparsers)
    return parser


def main(argv=None):
    confine_dds()
    argv = sys.argv[1:] if argv is None else list(argv)
    if argv[:1] and argv[0] in PASS_THROUGH:   # a command with its own parser, --help included
        return importlib.import_module(PASS_THROUGH[argv[0]]).main(argv[1:])
    args = build_parser().parse_args(argv)
    try:
        return args.func(args)
    except KeyboardInterrupt:
        print(f'aifi {args.command}: stopped by Ctrl-C; {args.on_interrupt(args)}',
              file=sys.stderr)
        return INTERRUPTED
    except (ValueError, OSError) as exc:
        # Bad input (a corrupt checkpoint or table, a bad tank file, ...): say what and where,
        # change nothing, and leave the user's files as they are.
        print(f'aifi {args.command}: {exc}', file=sys.stderr)
        return 2


if __name__ == '__main__':
    sys.exit(main())
