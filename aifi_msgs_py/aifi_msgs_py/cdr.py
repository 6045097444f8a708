"""The few fields a controller reads, straight from a serialized sensor message (plain Python).

The behaviour and cognitive nodes subscribe to the IR, IMU and pressure topics with
``raw=True`` and read the fields they use from the CDR bytes with :mod:`struct`,
instead of having rclpy build a whole message for each sample (an ``Imu`` is ten
Python objects and three numpy arrays; building one cost about 20 us, more than the
rest of the callback). The layout is plain CDR (XCDR1, what rmw_fastrtps writes for
ROS 2 messages): a 4-byte encapsulation header (byte 1: 1 little-endian, 0 big),
then the fields in order, each aligned to its size counted from the end of that
header; a string is a uint32 length (the terminating NUL included) and its bytes.

Every reader returns what the corresponding :mod:`aifi_msgs_py.convert` function
would give for the deserialized message (``tests/test_msgs_py.py`` checks them
against rclpy's own deserialization), and raises :class:`ValueError` for bytes
that are not such a message.
"""

import math
import struct

_NS = 1_000_000_000
_ENDIAN = {0: '>', 1: '<'}
_STRUCTS = {}


def _s(fmt):
    packer = _STRUCTS.get(fmt)
    if packer is None:
        packer = _STRUCTS[fmt] = struct.Struct(fmt)
    return packer


def _header(data):
    """(endian prefix, sec, nanosec, body offset after header.frame_id) of a stamped message."""
    try:
        endian = _ENDIAN[data[1] & 1]
        sec, nanosec, length = _s(endian + 'iII').unpack_from(data, 4)
    except (IndexError, struct.error) as exc:
        raise ValueError(f'not a serialized stamped message ({exc})') from None
    return endian, sec, nanosec, 12 + length        # offset in the body (after the 4 bytes)


def _align(offset, size):
    return (offset + size - 1) & ~(size - 1)


def range_fields(data):
    """``(sec, nanosec, range)`` of a serialized sensor_msgs/Range."""
    endian, sec, nanosec, at = _header(data)
    at = _align(at + 1, 4)                          # radiation_type (uint8), then float32s
    try:
        (value,) = _s(endian + 'f').unpack_from(data, 4 + at + 12)   # fov, min, max, range
    except struct.error as exc:
        raise ValueError(f'not a serialized sensor_msgs/Range ({exc})') from None
    return sec, nanosec, value


def imu_fields(data):
    """``(stamp, yaw, angular_velocity.z, linear_acceleration.x)`` of a serialized
    sensor_msgs/Imu (stamp in s; yaw as :func:`aifi_msgs_py.convert.imu_from_msg`)."""
    endian, sec, nanosec, at = _header(data)
    at = _align(at, 8)
    try:
        x, y, z, w = _s(endian + '4d').unpack_from(data, 4 + at)
        at += 32 + 72                               # orientation, its covariance
        (wz,) = _s(endian + 'd').unpack_from(data, 4 + at + 16)
        at += 24 + 72                               # angular_velocity, its covariance
        (ax,) = _s(endian + 'd').unpack_from(data, 4 + at)
    except struct.error as exc:
        raise ValueError(f'not a serialized sensor_msgs/Imu ({exc})') from None
    yaw = math.atan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))   # convert.rpy_from_quaternion
    return sec + nanosec / _NS, yaw, wz, ax


def imu_acceleration_x(data):
    """``linear_acceleration.x`` of a serialized sensor_msgs/Imu."""
    endian, _, _, at = _header(data)
    at = _align(at, 8) + 32 + 72 + 24 + 72
    try:
        return _s(endian + 'd').unpack_from(data, 4 + at)[0]
    except struct.error as exc:
        raise ValueError(f'not a serialized sensor_msgs/Imu ({exc})') from None


def pressure_fields(data):
    """``(stamp, fluid_pressure)`` of a serialized sensor_msgs/FluidPressure (stamp in s)."""
    endian, sec, nanosec, at = _header(data)
    try:
        (value,) = _s(endian + 'd').unpack_from(data, 4 + _align(at, 8))
    except struct.error as exc:
        raise ValueError(f'not a serialized sensor_msgs/FluidPressure ({exc})') from None
    return sec + nanosec / _NS, value
