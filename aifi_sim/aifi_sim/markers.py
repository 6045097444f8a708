"""RViz / Foxglove markers of the tank, its obstacles and the fish (visualization_msgs).

Frame ``tank`` (see :mod:`aifi_msgs_py.readings`). Namespaces: ``tank``
(walls as a line strip at the surface and at the bottom), ``obstacles``
(cylinders: posts, boxes, moving obstacles), ``fish`` (one cube per link,
at the fish's depth), ``fish_other`` for the other fish in the tank.
"""

from geometry_msgs.msg import Point
from visualization_msgs.msg import Marker, MarkerArray

from aifi_msgs_py.convert import quaternion_from_rpy
from aifi_sim.tank import BoxObstacle, CircleObstacle

FRAME = 'tank'


def _marker(ns, ident, kind, stamp, rgba):
    m = Marker()
    m.header.frame_id = FRAME
    m.header.stamp = stamp
    m.ns, m.id, m.type, m.action = ns, ident, kind, Marker.ADD
    m.color.r, m.color.g, m.color.b, m.color.a = rgba
    m.pose.orientation.w = 1.0
    return m


def tank_markers(sim, fish_name, stamp):
    """A MarkerArray of the whole tank as ``fish_name`` would want it drawn."""
    tank = sim.tank
    out = MarkerArray()
    for ident, z in enumerate((0.0, -tank.depth)):
        walls = _marker('tank', ident, Marker.LINE_STRIP, stamp, (0.2, 0.4, 0.9, 1.0))
        walls.scale.x = 0.02
        walls.points = [Point(x=x, y=y, z=z) for x, y in (
            (0, 0), (tank.length, 0), (tank.length, tank.width), (0, tank.width), (0, 0))]
        out.markers.append(walls)
    ident = 0
    for obstacle in tank.static_obstacles:
        if isinstance(obstacle, CircleObstacle):
            m = _marker('obstacles', ident, Marker.CYLINDER, stamp, (0.6, 0.6, 0.6, 1.0))
            m.scale.x = m.scale.y = 2 * obstacle.radius
        elif isinstance(obstacle, BoxObstacle):
            m = _marker('obstacles', ident, Marker.CUBE, stamp, (0.6, 0.6, 0.6, 1.0))
            m.scale.x, m.scale.y = obstacle.length, obstacle.width
            m.pose.orientation = quaternion_from_rpy(0.0, 0.0, obstacle.yaw)
        else:  # pragma: no cover
            continue
        m.scale.z = tank.depth
        m.pose.position.x, m.pose.position.y, m.pose.position.z = obstacle.x, obstacle.y, -tank.depth / 2
        out.markers.append(m)
        ident += 1
    for body, mover, _ in sim.movers:
        m = _marker('obstacles', ident, Marker.CYLINDER, stamp, (0.9, 0.5, 0.1, 1.0))
        m.scale.x = m.scale.y = 2 * mover.radius
        m.scale.z = 0.15
        m.pose.position.x, m.pose.position.y = body.position
        m.pose.position.z = -tank.depth / 2
        out.markers.append(m)
        ident += 1
    for name in sim.entries:
        own = name == fish_name
        ns = 'fish' if own else 'fish_other'
        depth = sim.fish(name).depth
        for i, (x, y, angle, length, width) in enumerate(sim.link_poses(name)):
            m = _marker(ns if own else f'{ns}/{name}', i, Marker.CUBE, stamp,
                        (1.0, 0.3, 0.2, 1.0) if own else (0.8, 0.8, 0.2, 1.0))
            m.scale.x, m.scale.y, m.scale.z = length, width, 0.8 * sim.fish_config.head_height
            m.pose.position.x, m.pose.position.y, m.pose.position.z = x, y, -depth
            m.pose.orientation = quaternion_from_rpy(0.0, 0.0, angle)
            out.markers.append(m)
    return out
