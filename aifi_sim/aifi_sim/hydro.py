"""The hydrodynamic stand-in: anisotropic quadratic drag on each link.

Resistive-force model (Taylor 1952; Lighthill's "resistive" limit) for a
chain of slender links moving in the level plane. For a link of length L,
side height h and top width w, with velocity relative to the water resolved
into the link's own axes, tangential ``u`` (along the link) and normal ``v``
(across it), and angular velocity ``omega``::

    F_t   = -(b_t + 1/2 rho C_t A_t |u|) u     A_t = (pi/4) w h  (frontal area)
    F_n   = -(b_n + 1/2 rho C_n A_n |v|) v     A_n = L h        (side area)
    tau   = -1/2 rho C_n h L^4 / 32 |omega| omega

applied at the link's centre. The linear terms b_t, b_n (the fish's
``linear_drag_*`` shared among its links by length) stand for skin friction
at low speed, where quadratic drag alone would let a gliding fish coast for
minutes (Fossen's linear-plus-quadratic damping of marine vehicles). ``tau``
is the exact integral of the normal
drag of a link turning about its centre, int_{-L/2}^{L/2} |omega s| omega s
s ds, which a force at the centre alone would miss. Because C_n A_n >> C_t
A_t, a tail link swept sideways at an angle is pushed forward: an undulating
tail makes thrust, a bent one makes a turning moment, with no explicit
thrust model. Added mass is folded into each link's mass and inertia (see
:class:`aifi_sim.config.FishConfig`), as DESIGN.md section 5 asks: explicit
added-mass forces make such simulations unstable.

This module also holds the vertical drag of the depth model (same quadratic
law, with the fish's top area).
"""

import dataclasses
import math

from pymunk._chipmunk import lib as _cp

_get_velocity = _cp.cpBodyGetVelocity
_get_angle = _cp.cpBodyGetAngle
_get_angular_velocity = _cp.cpBodyGetAngularVelocity
_set_force = _cp.cpBodySetForce
_set_torque = _cp.cpBodySetTorque
_cos = math.cos
_sin = math.sin


@dataclasses.dataclass(frozen=True)
class LinkDrag:
    """Drag constants of one link: F_t = -(b_t + k_t|u|)u, F_n = -(b_n + k_n|v|)v, tau = -k_r|w|w."""

    k_t: float
    k_n: float
    k_r: float
    b_t: float = 0.0
    b_n: float = 0.0


def link_drag(length, height, width, rho, c_n, c_t, b_t=0.0, b_n=0.0):
    """The :class:`LinkDrag` constants of a link (the formulas of the module docstring)."""
    frontal_area = math.pi / 4 * width * height
    side_area = length * height
    return LinkDrag(
        k_t=0.5 * rho * c_t * frontal_area,
        k_n=0.5 * rho * c_n * side_area,
        k_r=0.5 * rho * c_n * height * length ** 4 / 32.0,
        b_t=b_t, b_n=b_n)


def apply_drag(links, current_x, current_y, angles):
    """Set the drag force and torque of every ``(body handle, k_t, k_n, k_r, b_t, b_n)`` in ``links``.

    Fills ``angles`` (a list as long as ``links``) with each body's angle and
    returns the first body's forward speed over ground, both of which the
    servo loop and the depth model need in the same step: reading them here
    saves a second round of calls.

    This runs on every physics step and is most of the simulator's cost, so
    it calls chipmunk through pymunk's cffi handles (``body._body``, pinned
    pymunk 7.4) instead of the attribute wrappers, which cost several times
    more per access. Force and torque are *assigned*, not added: chipmunk
    zeroes both after every step and nothing else applies a force to a link,
    so the drag is the only load on the body at this point.
    """
    head_forward = None
    i = 0
    for handle, k_t, k_n, k_r, b_t, b_n in links:
        velocity = _get_velocity(handle)
        angle = _get_angle(handle)
        angles[i] = angle
        i += 1
        c = _cos(angle)
        s = _sin(angle)
        vx = velocity.x
        vy = velocity.y
        if head_forward is None:
            head_forward = c * vx + s * vy
        vx -= current_x
        vy -= current_y
        u = c * vx + s * vy
        v = c * vy - s * vx
        f_t = -(b_t + k_t * abs(u)) * u
        f_n = -(b_n + k_n * abs(v)) * v
        _set_force(handle, (c * f_t - s * f_n, s * f_t + c * f_n))
        w = _get_angular_velocity(handle)
        _set_torque(handle, -k_r * abs(w) * w)
    return head_forward


def quadratic_drag(k, velocity):
    """-k |v| v: the scalar drag of the depth model."""
    return -k * abs(velocity) * velocity
