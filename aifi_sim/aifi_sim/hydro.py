"""The hydrodynamic stand-in: the water's forces on each link of the fish.

Two models, chosen by ``FishConfig.hydrodynamics`` (docs/physics.md has the
equations, what each term is, what is left out, and how each compares with
real fish):

``'resistive'`` (the default until the reactive model's results are re-derived)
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
    at low speed (Fossen's linear-plus-quadratic damping of marine vehicles).
    ``tau`` is the exact integral of the normal drag of a link turning about its
    centre, int_{-L/2}^{L/2} |omega s| omega s s ds. Because C_n A_n >> C_t A_t, a
    tail link swept sideways at an angle is pushed forward: an undulating tail
    makes thrust, a bent one a turning moment. Added mass is folded into each
    link's mass and inertia, equally in all directions.

``'reactive'``
    The same quadratic drag for the separated flow (without the linear terms),
    plus the inviscid, reactive forces of Lighthill's large-amplitude
    elongated-body theory (:class:`ReactiveDynamics`): lateral added mass
    ``rho pi h^2 / 4`` per unit length acting on each link's lateral
    acceleration, a small added mass along it, and the momentum shed at the
    caudal fin's trailing edge; the skin friction is the
    laminar flat-plate law of the Reynolds number (:func:`blasius_friction`).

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
_sqrt = math.sqrt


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


# -- the reactive model ---------------------------------------------------------------------
#
# FishConfig.hydrodynamics == 'reactive': Lighthill's large-amplitude elongated-body theory
# (LAEBT; Lighthill 1971, Proc. R. Soc. Lond. B 179:125; the articulated-body form of Boyer,
# Porez and co-workers) for the inviscid part, the resistive forces above for the viscous
# part, with the skin friction a flat-plate law of the Reynolds number. See
# docs/physics.md for the equations, what each term is, and what is left out.

def lateral_added_mass(length, span, rho, coefficient=1.0):
    """Lateral added mass of a link (kg): ``m_a = C rho pi span^2 / 4`` per unit length
    (a 2-D plate of that span moving broadside) times its length."""
    return coefficient * rho * math.pi * span * span / 4.0 * length


def blasius_friction(rho, wetted_area, length, viscosity, factor=1.0):
    """``k_f`` of the laminar flat-plate skin friction ``F = -k_f sqrt|u| u``.

    Blasius: C_f = 1.328 / sqrt(Re), Re = |u| L / nu, D = 1/2 rho C_f S u^2, so
    D = 1/2 rho S 1.328 sqrt(nu / L) sqrt|u| u; ``factor`` scales it (boundary-layer
    thinning by the body's own motion, Bone & Lighthill)."""
    return factor * 0.5 * rho * wetted_area * 1.328 * math.sqrt(viscosity / length)


@dataclasses.dataclass(frozen=True)
class ReactiveLink:
    """The reactive constants of one link: lateral and axial added mass (kg), the axial
    inertia the pymunk body carries in excess (``m_lat - m_ax``, compensated by an
    explicit force), the laminar friction constant and the half length (m)."""

    m_lat: float
    m_ax: float
    k_f: float
    half_length: float


class ReactiveDynamics:
    """The reactive model's forces on a chain of links, with its resistive drag, in one pass.

    Each link carries its lateral added mass ``m_lat`` in its pymunk body (mass and
    moment), so that the large term is integrated implicitly by the solver. Along the
    link its added mass is only ``m_ax``: the excess inertia ``m_lat - m_ax`` is taken
    off by an explicit force ``(m_lat - m_ax) (a . t) t``, with ``a`` the acceleration of
    the fish's centre of mass over the last step. The centre of mass moves under the
    external (hydrodynamic) forces only, not the joints' impulses, so this feedback is
    smooth; its gain is sum(m_lat - m_ax) / sum(m + m_lat) < 1, so it converges (a
    semi-implicit split; per-link accelerations, which carry the solver's impulses,
    made it diverge). At the caudal fin's trailing edge the momentum shed into the wake and the
    pressure resultant of the section (LAEBT), with ``w``, ``u_te`` the edge's normal
    and tangential velocity and ``m_te`` the fin's added mass per unit length::

        F_te = -m_te w u_te n + 1/2 m_te w^2 t         applied at the trailing edge,

    while the edge trails (``u_te > 0``): the theory is that of a fish swimming
    forward, and with the fin leading the shed term would feed the lateral motion
    instead of damping it (a spinning fish's tail then diverged within a second).

    The skin friction ``-k_f sqrt|u| u`` (:func:`blasius_friction`) replaces the
    resistive model's linear terms; its quadratic terms are applied as in
    :func:`apply_drag`.

    With ``rotation`` (``FishConfig.added_mass_rotation``, on by default) the head and
    the rigid tail links also get the rotating-frame terms of their added mass and the
    Munk moment (Kirchhoff's equations of a body in a fluid, in the link's axes)::

        F_t += (m_lat - m_ax) omega v,   F_n += (m_lat - m_ax) omega u,
        tau += -(m_lat - m_ax) u v                       (the Munk moment).

    With the explicit axial force above the correction is then ``d/dt((m_lat - m_ax)
    u t)``: a turning link's impulse swings round with it, so the body goes where it
    points, and the Munk moment keeps the water's energy in balance (alone it did work
    that nothing took back and spun fish up). Without them the heavy head's lateral
    added mass acts as if it were isotropic whenever the fish turns: it slides on like
    a puck and its heading weathervanes back onto the old course.
    Not on the caudal fin: there the flow leaves the trailing edge and the fin's
    impulse is shed into the wake, which the trailing-edge term above models (Lighthill
    1971); the fin's potential-flow terms on top of it (measured) made a held C-bend
    turn the fish back the other way, the hand-tuned sharp turn ending at -22 deg
    instead of +55. The terms are evaluated at the start of each step; the cruise speed
    converges with the step (tests/test_reactive_hydro.py).
    """

    def __init__(self, links, m_te, dt, masses, rotation=True):
        self.links = links
        self.rotation = rotation
        self.m_te = m_te
        self.dt = dt
        self.masses = masses             # the pymunk bodies' masses (m + m_lat)
        self._total = sum(masses)
        self._previous = None            # the centre of mass's velocity a step ago
        self._constants = [(link.m_lat - link.m_ax, link.k_f) for link in links]

    def apply(self, handles, drag, current_x, current_y, angles):
        """Set every body's force and torque: the resistive ``drag`` constants
        ``(k_t, k_n, k_r)`` of each link and the reactive terms. Fills ``angles`` and
        returns the head's forward speed over ground, as :func:`apply_drag` does.

        Two passes, because the centre of mass's acceleration enters every link's force:
        the first reads each body once, the second sets its load. Written for speed (it
        runs every physics step): plain index loops, not zips of tuples, and each value
        computed once (about 10 % faster for the fish's four links)."""
        masses = self.masses
        states, cm_x, cm_y = [], 0.0, 0.0
        i = 0
        for handle in handles:
            velocity = _get_velocity(handle)
            vx = velocity.x
            vy = velocity.y
            mass = masses[i]
            cm_x += mass * vx
            cm_y += mass * vy
            angle = _get_angle(handle)
            angles[i] = angle
            states.append((vx, vy, angle, _get_angular_velocity(handle)))
            i += 1
        cm_x /= self._total
        cm_y /= self._total
        previous, self._previous = self._previous, (cm_x, cm_y)
        if previous is None:
            a_x = a_y = 0.0
        else:
            dt = self.dt
            a_x, a_y = (cm_x - previous[0]) / dt, (cm_y - previous[1]) / dt
        constants = self._constants
        rotation = self.rotation
        last = len(handles) - 1
        head_forward = None
        i = 0
        for handle in handles:
            vx, vy, angle, omega = states[i]
            k_t, k_n, k_r = drag[i]
            excess, k_f = constants[i]
            c, s = _cos(angle), _sin(angle)
            if i == 0:
                head_forward = c * vx + s * vy
            vx -= current_x
            vy -= current_y
            u = c * vx + s * vy
            v = c * vy - s * vx
            abs_u = abs(u)
            f_t = excess * (c * a_x + s * a_y) - (k_t * abs_u + k_f * _sqrt(abs_u)) * u
            f_n = -k_n * abs(v) * v
            torque = -k_r * abs(omega) * omega
            if rotation and i != last:   # (the fin's section sheds its impulse: below)
                f_t += excess * omega * v
                f_n += excess * omega * u
                torque -= excess * u * v
            if i == last and u > 0.0:   # the fin's edge trails only while it moves forward
                half = self.links[i].half_length
                m_te = self.m_te
                w = v - half * omega                        # the trailing edge's normal speed
                f_t += 0.5 * m_te * w * w
                shed = -m_te * w * u
                f_n += shed
                torque -= half * shed                       # applied half a link behind
            _set_force(handle, (c * f_t - s * f_n, s * f_t + c * f_n))
            _set_torque(handle, torque)
            i += 1
        return head_forward
