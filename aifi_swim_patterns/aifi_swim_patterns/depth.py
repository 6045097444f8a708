"""ascent, descent and level: the vertical channel (pump and centre of gravity).

The chapter lists ascent/descent among the primary swim patterns (section
6.1); Aifi changes depth with its pump (buoyancy) and its centre-of-gravity
motor (pitch). Set-points, as fractions of full travel:

    ascent:   pump = -p, cog = -c    (lighter, nose up: rises; more so when swimming)
    descent:  pump = +p, cog = +c    (heavier, nose down: sinks)
    level:    pump = 0,  cog = 0     (neutral: holds depth)

with p = ``depth.pump`` and c = ``depth.cog``. The tail is a separate
channel (see :mod:`aifi_swim_patterns.generator`).
"""

VERTICAL_SIGN = {'ascent': -1.0, 'descent': +1.0, 'level': 0.0}


def depth_setpoints(pattern, params):
    """(pump, cog) commands in [-1, 1] for the vertical pattern named ``pattern``."""
    sign = VERTICAL_SIGN[pattern]
    return sign * params.pump, sign * params.cog
