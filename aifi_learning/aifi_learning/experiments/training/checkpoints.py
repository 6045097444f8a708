"""Checkpoints of the learning runs: one error, one way to read, one way to write.

Every learning run of the project (Algorithm 6.1 on a swim pattern or on the
follow-wall gains, Q-learning of the border task in-process or through ROS)
writes its whole state after every episode or trip, so that a run stopped at
any point and started again on the same folder ends as one never stopped.
A checkpoint is one JSON object with a ``format`` naming its kind; it is
written atomically (a temporary file renamed into place), so a reader sees
the old checkpoint or the new one, never half of one.

Reading goes through :func:`read_checkpoint`, and the run's own checks of
what it read go inside :func:`reading`: anything unusable (missing parts,
wrong types, another kind of checkpoint, other settings) becomes one
:class:`CheckpointError` whose message names the file and how to go on.
Nothing is restored before everything is read.
"""

import contextlib
import json
from pathlib import Path

from aifi_msgs_py.files import atomic_write

_READ_ERRORS = (OSError, ValueError, KeyError, TypeError)


class CheckpointError(ValueError):
    """A checkpoint that cannot be resumed; the message names the file."""


def refused(path, reason, hint='resume with the same settings, or move the checkpoint away'):
    """The :class:`CheckpointError` for an unusable checkpoint at ``path``."""
    return CheckpointError(f'checkpoint {path}: {reason} ({hint})')


@contextlib.contextmanager
def reading(path):
    """Turn any error of the block (reading or checking the checkpoint at ``path``) into a
    :class:`CheckpointError` naming the file."""
    try:
        yield
    except CheckpointError:
        raise
    except _READ_ERRORS as exc:
        raise refused(path, exc) from None


def read_checkpoint(path, fmt, not_ours=''):
    """The checkpoint object at ``path``, whose ``format`` must be ``fmt`` (``not_ours`` is
    added to the message when it is not); :class:`CheckpointError` naming the file."""
    with reading(path):
        state = json.loads(Path(path).read_text())
        if not isinstance(state, dict) or state.get('format') != fmt:
            raise ValueError(f'not a {fmt} file{not_ours}')
        return state


def write_checkpoint(path, fmt, **parts):
    """Write ``{'format': fmt, **parts}`` to ``path`` atomically; returns the path."""
    return atomic_write(path, json.dumps({'format': fmt, **parts}) + '\n')
