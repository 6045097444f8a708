"""RViz / Foxglove markers of the tank, its obstacles and the fish (visualization_msgs).

Frame ``tank`` (see :mod:`aifi_msgs_py.readings`). Namespaces: ``tank``
(walls as a line strip at the surface and at the bottom), ``obstacles``
(cylinders: posts, boxes, moving obstacles), ``fish`` (one cube per link,
at the fish's depth), ``fish_other`` for the other fish in the tank,
``desired_path`` (the border exploration task's dashed line of Figure 6.5:
the border inset by ``desired_path_inset``, at ``desired_path_depth``).
"""

from geometry_msgs.msg import Point
from visualization_msgs.msg import Marker, MarkerArray

from aifi_msgs_py.convert import quaternion_from_rpy, set_time
from aifi_sim.tank import BoxObstacle, CircleObstacle

FRAME = 'tank'


def _marker(ns, ident, kind, rgba):
    m = Marker()
    m.header.frame_id = FRAME
    m.ns, m.id, m.type, m.action = ns, ident, kind, Marker.ADD
    m.color.r, m.color.g, m.color.b, m.color.a = rgba
    m.pose.orientation.w = 1.0
    return m


def desired_path_marker(tank, inset, depth, dash=0.1):
    """The desired path as a dashed rectangle (a LINE_LIST of ``dash``-long segments)."""
    m = _marker('desired_path', 0, Marker.LINE_LIST, (0.1, 0.8, 0.3, 1.0))
    m.scale.x = 0.01
    corners = ((inset, inset), (tank.length - inset, inset),
               (tank.length - inset, tank.width - inset), (inset, tank.width - inset))
    for (x0, y0), (x1, y1) in zip(corners, corners[1:] + corners[:1]):
        length = ((x1 - x0) ** 2 + (y1 - y0) ** 2) ** 0.5
        for k in range(int(length / (2 * dash)) + 1):
            a, b = 2 * k * dash / length, min(1.0, (2 * k + 1) * dash / length)
            if a >= 1.0:
                break
            m.points.append(Point(x=x0 + a * (x1 - x0), y=y0 + a * (y1 - y0), z=-depth))
            m.points.append(Point(x=x0 + b * (x1 - x0), y=y0 + b * (y1 - y0), z=-depth))
    return m


class TankMarkers:
    """The MarkerArray of a tank as one fish's namespace draws it, rebuilt cheaply.

    The walls and static obstacles are built once; the moving obstacles and
    the fish are marker objects whose poses are updated in place at every
    :meth:`update` (a driver publishes this several times per simulated
    second, and building ~20 markers each time cost more than the physics).
    """

    def __init__(self, sim, fish_name, desired_path_inset=0.0, desired_path_depth=0.5):
        self.sim = sim
        tank = sim.tank
        self.array = MarkerArray()
        markers = self.array.markers
        if 0.0 < desired_path_inset < min(tank.length, tank.width) / 2:
            markers.append(desired_path_marker(tank, desired_path_inset, desired_path_depth))
        for ident, z in enumerate((0.0, -tank.depth)):
            walls = _marker('tank', ident, Marker.LINE_STRIP, (0.2, 0.4, 0.9, 1.0))
            walls.scale.x = 0.02
            walls.points = [Point(x=float(x), y=float(y), z=z) for x, y in (
                (0, 0), (tank.length, 0), (tank.length, tank.width), (0, tank.width), (0, 0))]
            markers.append(walls)
        ident = 0
        for obstacle in tank.static_obstacles:
            if isinstance(obstacle, CircleObstacle):
                m = _marker('obstacles', ident, Marker.CYLINDER, (0.6, 0.6, 0.6, 1.0))
                m.scale.x = m.scale.y = 2 * obstacle.radius
            elif isinstance(obstacle, BoxObstacle):
                m = _marker('obstacles', ident, Marker.CUBE, (0.6, 0.6, 0.6, 1.0))
                m.scale.x, m.scale.y = obstacle.length, obstacle.width
                quaternion_from_rpy(0.0, 0.0, obstacle.yaw, m.pose.orientation)
            else:  # pragma: no cover
                continue
            m.scale.z = tank.depth
            m.pose.position.x, m.pose.position.y = obstacle.x, obstacle.y
            m.pose.position.z = -tank.depth / 2
            markers.append(m)
            ident += 1
        self.movers = []
        for body, mover, _ in sim.movers:
            m = _marker('obstacles', ident, Marker.CYLINDER, (0.9, 0.5, 0.1, 1.0))
            m.scale.x = m.scale.y = 2 * mover.radius
            m.scale.z = 0.15
            m.pose.position.z = -tank.depth / 2
            markers.append(m)
            self.movers.append((body, m))
            ident += 1
        self.links = []
        height = 0.8 * sim.fish_config.head_height
        for name in sim.entries:
            own = name == fish_name
            for i, (_, _, _, length, width) in enumerate(sim.link_poses(name)):
                m = _marker('fish' if own else f'fish_other/{name}', i, Marker.CUBE,
                            (1.0, 0.3, 0.2, 1.0) if own else (0.8, 0.8, 0.2, 1.0))
                m.scale.x, m.scale.y, m.scale.z = length, width, height
                markers.append(m)
                self.links.append((name, i, m))

    def update(self, stamp):
        """Move the dynamic markers to where things are, stamp every marker; return the array."""
        sim = self.sim
        for body, m in self.movers:
            m.pose.position.x, m.pose.position.y = body.position
        poses = {name: sim.link_poses(name) for name in sim.entries}
        for name, i, m in self.links:
            x, y, angle, _, _ = poses[name][i]
            m.pose.position.x, m.pose.position.y = x, y
            m.pose.position.z = -sim.fish(name).depth
            quaternion_from_rpy(0.0, 0.0, angle, m.pose.orientation)
        for m in self.array.markers:
            set_time(m.header.stamp, stamp)
        return self.array
