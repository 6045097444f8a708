"""cruise_straight, cruise_turn_left/right, cruise_veer_left/right: the travelling body wave.

The tail's midline follows the carangiform body wave (Lighthill; the form
used for Aifi's patterns in Liu and Hu's robotic-fish work)

    y(x, t) = (c1 x + c2 x^2) sin(k x - omega t),   omega = 2 pi f,

with x measured backward from the first tail joint and y to the fish's
right. The wave is sampled at the joints and the tail tip, x_0 = 0,
x_i = L_1 + ... + L_i, and each link is laid along the chord between its
ends:

    theta_i = atan((y(x_i) - y(x_{i-1})) / L_i),     (link i's angle to the head)
    phi_i   = theta_i - theta_{i-1},  theta_0 = 0,   (joint i's angle)

A cruise turn adds the same offset to every joint, toward the turn
(positive joint angles swing the tail right and turn the fish right). The
amplitude ramps up over the first tail beat, so the wave starts without a
sideways kick. The generator moves the offset gradually when the fish
changes between the cruise patterns (``generator.turn_offset_rate`` into a
tight turn, ``generator.offset_rate`` otherwise): the wave keeps its phase
and only the mean bend of the tail changes.
"""

import math

# Aifi's tail links behind the head (m): see aifi_sim.config.FishConfig.
TAIL_LINKS = (0.08, 0.07, 0.07)


def body_wave_angles(t, params, links=TAIL_LINKS, ramp=True):
    """Joint angles (rad) of the body wave at time ``t`` since the pattern started.

    ``ramp``: grow the amplitude over the first beat (a fresh start); off
    when a running wave continues on new parameters.
    """
    omega = 2 * math.pi * params.frequency
    envelope = min(1.0, t * params.frequency) if ramp else 1.0
    angles = []
    x_prev, y_prev, theta_prev = 0.0, 0.0, 0.0
    for length in links:
        x = x_prev + length
        y = envelope * (params.c1 * x + params.c2 * x * x) * math.sin(
            params.wave_number * x - omega * t)
        theta = math.atan2(y - y_prev, length)
        angles.append(theta - theta_prev)
        x_prev, y_prev, theta_prev = x, y, theta
    return angles


def turn_offset(turn, turn_params, veer=False):
    """The joint offset (rad) of a cruise pattern: ``turn`` -1 (left), 0 (straight) or +1
    (right); ``veer`` takes the small ``veer_offset`` instead of ``offset``."""
    if not turn:
        return 0.0
    return turn * (turn_params.veer_offset if veer else turn_params.offset)


def cruise_angles(t, params, turn=0, turn_params=None, ramp=True, veer=False, offset=None):
    """The cruise wave plus the turn's offset on every joint (see :func:`turn_offset`);
    ``offset`` (rad), when given, is used instead (the generator's gradually moving one)."""
    if offset is None:
        offset = turn_offset(turn, turn_params, veer)
    return [a + offset for a in body_wave_angles(t, params, ramp=ramp)]
