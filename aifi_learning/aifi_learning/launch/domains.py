"""The ROS domain of a graph a command builds for itself (``aifi lap --via-ros``,
``aifi learn-border --via-ros``, ``aifi learn-swim --via-ros``, ``aifi report``,
``aifi bench``).

Such a graph runs in lockstep on its own ``/clock``; two of them on one domain hear each
other's clock and wreck each other's runs ("simulated time jumped back ... simulator
restarted?"). So each takes a domain no other graph on this host is using
(``domain_coordinator``, which holds it for as long as the graph runs), unless the user
chose one: an explicit ``domain_id``, or ``ROS_DOMAIN_ID`` in the environment (to watch the
graph from another terminal). ``aifi launch`` is not one of these: it is the user's graph,
on the user's domain.
"""

import contextlib
import os


@contextlib.contextmanager
def own_domain(domain_id=None):
    """Yield ``domain_id``; else the domain ``ROS_DOMAIN_ID`` names; else a free one, held
    until the block ends."""
    if domain_id is not None:
        yield int(domain_id)
        return
    preset = os.environ.get('ROS_DOMAIN_ID', '').strip()
    if preset:
        try:
            chosen = int(preset)
        except ValueError:
            raise ValueError(f'ROS_DOMAIN_ID = {preset!r} is not a domain number') from None
        yield chosen
        return
    import domain_coordinator
    failure = None
    with domain_coordinator.domain_id() as free:
        try:
            yield free
        except BaseException as exc:
            # Not thrown on into domain_id(): it takes an OSError at its yield for a port in
            # use and tries the next, so a disk-full error in the block ended as
            # "RuntimeError: generator didn't stop after throw()".
            failure = exc
    if failure is not None:
        raise failure


def check_side_by_side(graphs):
    """Refuse ``graphs`` > 1 graphs at once on the domain ``ROS_DOMAIN_ID`` names: on one
    domain they hear each other's ``/clock``. Unset, each takes a free domain of its own."""
    preset = os.environ.get('ROS_DOMAIN_ID', '').strip()
    if graphs > 1 and preset:
        raise ValueError(f'ROS_DOMAIN_ID = {preset} puts all {graphs} graphs on one domain, '
                         "where they hear each other's /clock and wreck each other's runs: "
                         'unset it (each graph then takes a free domain of its own) or run '
                         'one graph at a time (--workers 1)')
