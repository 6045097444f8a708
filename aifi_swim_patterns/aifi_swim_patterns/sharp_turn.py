"""sharp_turn_left, sharp_turn_right: the C-shaped bend and return (eight parameters).

A fast-start turn in three phases (times since the pattern started):

    0 <= t < T_b              joints at the bend angles  (b_1, b_2, b_3)
    T_b <= t < T_b + T_r      joints at the return angles (r_1, r_2, r_3)
    T_b + T_r <= t < + T_s    joints straight: the fish glides out of the turn

each mirrored for the side: angle = side * value, with side = -1 for a left
turn and +1 for a right one (positive joint angles bend the tail right).
The joints move between phases as fast as the servos allow, which is what
makes the bend "sharp". The pattern is finite: it is done after the glide
``T_s`` (``generator.turn_settle_time``), when the chapter reads its payoff,
the final turning angle (section 6.5.1).
"""


def sharp_turn_duration(params, settle_time):
    """Time from the pattern's start to its end (s)."""
    return params.bend_duration + params.return_duration + settle_time


def sharp_turn_angles(t, params, side):
    """Joint targets at time ``t`` since the start; ``side`` -1 left, +1 right."""
    if t < params.bend_duration:
        shape = params.bend
    elif t < params.bend_duration + params.return_duration:
        shape = params.return_stroke
    else:
        shape = (0.0, 0.0, 0.0)
    return [side * a for a in shape]
