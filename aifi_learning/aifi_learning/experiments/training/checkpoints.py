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

A run resumes exactly only if its random generators go on where they were
(Q-learning's epsilon-greedy draws, Algorithm 6.2 line 3; a random start
pose), so their states are checkpointed too, as plain JSON
(numpy's by :func:`aifi_cognitive.q_learning.rng_state`, Python's by
:func:`random_state`), and read back through
:func:`aifi_cognitive.q_learning.rng_from_state` and :func:`random_generator`,
which refuse, by the
field's name, anything that is not a state the generator could be in: a
generator set from a hand-edited or corrupt state would draw, silently,
another run's numbers.
"""

import contextlib
import json
import random
from pathlib import Path

from aifi_msgs_py.files import atomic_write
from aifi_cognitive.q_learning import GENERATOR_STATE_ERRORS, whole_number_below

# (OverflowError: int() of an infinite number, a generator state out of range)
_READ_ERRORS = (OSError, ValueError, KeyError, TypeError, OverflowError)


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


def random_state(generator):
    """The state of a ``random.Random`` as JSON: ``[version, [625 ints], gauss]``."""
    version, internal, gauss = generator.getstate()
    return [version, list(internal), gauss]


def random_generator(field, saved):
    """A new ``random.Random`` in the state ``saved`` (what :func:`random_state` wrote to
    the checkpoint's ``field``); ``ValueError`` naming ``field`` if it is not one."""
    def bad(why):
        return ValueError(f'"{field}" is not a random.Random state: {why}')

    if not (isinstance(saved, list) and len(saved) == 3 and isinstance(saved[1], list)):
        raise bad('not [version, [625 whole numbers], gauss]')
    version, internal, gauss = saved
    if not all(whole_number_below(v, 2**32) for v in internal):
        raise bad('the internal state holds something other than whole numbers in '
                  '[0, 2**32)')
    if gauss is not None and not isinstance(gauss, float):
        raise bad(f'gauss = {gauss!r} is neither null nor a float')
    generator = random.Random()
    try:
        generator.setstate((version, tuple(internal), gauss))
    except GENERATOR_STATE_ERRORS as exc:
        raise bad(exc) from None
    return generator
