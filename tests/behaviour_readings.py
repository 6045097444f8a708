"""What the behaviour tests hand the behaviours: one set of readings, and where the right IR
sits on the fish."""

from aifi_behaviours.perception import Perception

SHOULDER = 0.06  # the right IR sits this far right of the head's centre line


def seen(front=0.4, left=0.4, right=0.4, t=0.0, yaw=0.0):
    """A Perception holding one reading of each IR and of the compass, at ``t``."""
    p = Perception()
    for which, value in (('front', front), ('left', left), ('right', right)):
        p.add_ir(which, t, value)
    p.add_imu(t, yaw)
    return p
