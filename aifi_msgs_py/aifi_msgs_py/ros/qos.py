"""The :mod:`aifi_msgs_py.topics` QoS specs as ``rclpy`` profiles (for nodes)."""

from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

from aifi_msgs_py import topics


def profile(spec):
    """Return the ``QoSProfile`` for a :class:`~aifi_msgs_py.topics.QosSpec`."""
    return QoSProfile(
        history=HistoryPolicy.KEEP_LAST,
        depth=spec.depth,
        reliability=(ReliabilityPolicy.RELIABLE if spec.reliable
                     else ReliabilityPolicy.BEST_EFFORT),
        durability=(DurabilityPolicy.TRANSIENT_LOCAL if spec.transient_local
                    else DurabilityPolicy.VOLATILE))


def for_topic(name):
    """Return the profile of topic ``name`` (see ``topics.TOPIC_QOS``)."""
    return profile(topics.TOPIC_QOS[name])
