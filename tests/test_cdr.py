"""aifi_msgs_py.cdr reads the same fields as rclpy's deserialization, for any frame_id length
(alignment), either byte order, and refuses bytes that are not such a message."""

import random
import struct

import pytest

from aifi_msgs_py import cdr, convert

rclpy = pytest.importorskip('rclpy')
from rclpy.serialization import deserialize_message, serialize_message  # noqa: E402
from sensor_msgs.msg import FluidPressure, Imu, Range  # noqa: E402


def _stamped(msg_type, rng, frame_length):
    msg = msg_type()
    msg.header.stamp.sec = rng.randrange(0, 2**31)
    msg.header.stamp.nanosec = rng.randrange(0, 10**9)
    msg.header.frame_id = 'f' * frame_length
    return msg


@pytest.mark.parametrize('frame_length', range(0, 17))
def test_fields_match_rclpys_deserialization(frame_length):
    rng = random.Random(frame_length)
    for _ in range(50):
        r = _stamped(Range, rng, frame_length)
        r.radiation_type, r.field_of_view, r.min_range, r.max_range = 1, 0.35, 0.02, 0.4
        r.range, r.variance = rng.uniform(-1.0, 1.0), rng.random()
        data = serialize_message(r)
        r = deserialize_message(data, Range)
        assert cdr.range_fields(data) == (r.header.stamp.sec, r.header.stamp.nanosec, r.range)

        m = _stamped(Imu, rng, frame_length)
        convert.quaternion_from_rpy(rng.uniform(-1, 1), rng.uniform(-1, 1), rng.uniform(-3, 3),
                                    m.orientation)
        m.angular_velocity.x, m.angular_velocity.y, m.angular_velocity.z = (
            rng.uniform(-5, 5) for _ in range(3))
        m.linear_acceleration.x, m.linear_acceleration.y, m.linear_acceleration.z = (
            rng.uniform(-20, 20) for _ in range(3))
        m.orientation_covariance[4] = rng.random()   # neighbours of the fields read
        m.angular_velocity_covariance[8] = rng.random()
        data = serialize_message(m)
        imu = convert.imu_from_msg(deserialize_message(data, Imu))
        assert cdr.imu_fields(data) == (imu.stamp, imu.yaw, imu.angular_velocity[2],
                                        imu.linear_acceleration[0])
        assert cdr.imu_acceleration_x(data) == imu.linear_acceleration[0]

        p = _stamped(FluidPressure, rng, frame_length)
        p.fluid_pressure, p.variance = rng.uniform(0.0, 2e5), rng.random()
        data = serialize_message(p)
        p = deserialize_message(data, FluidPressure)
        assert cdr.pressure_fields(data) == (convert.time_to_stamp(p.header.stamp),
                                             p.fluid_pressure)


def test_big_endian_bytes_are_read_too():
    # header: encapsulation CDR_BE; stamp 7 s 5 ns; frame_id 'ab' (3 bytes with the NUL)
    body = struct.pack('>iII3s', 7, 5, 3, b'ab\0') + b'\1'   # radiation_type: 16 bytes, aligned
    body += struct.pack('>5f', 0.35, 0.02, 0.4, 0.25, 0.0)
    assert cdr.range_fields(b'\0\0\0\0' + body) == (7, 5, 0.25)


@pytest.mark.parametrize('data', [b'', b'\0\1\0\0', b'\0\1\0\0' + b'\0' * 11,
                                  b'\0\1\0\0' + struct.pack('<iII', 0, 0, 1000)])
def test_bytes_that_are_not_the_message_are_refused(data):
    for read in (cdr.range_fields, cdr.imu_fields, cdr.imu_acceleration_x, cdr.pressure_fields):
        with pytest.raises(ValueError):
            read(data)
