"""Evaluation from the overhead camera: border laps and the RMS error to the desired path."""

import math

import pytest

from aifi_learning.experiments.scoring.evaluation import (border_lap, desired_path_error,
                                                         trip_rms_error)
from aifi_msgs_py.readings import GroundTruth
from aifi_sim.tank import Tank


def sample(t, x, y, yaw):
    return GroundTruth(stamp=t, x=x, y=y, depth=0.5, yaw=yaw, pitch=0.0, vx=0.0, vy=0.0,
                       vz=0.0, yaw_rate=0.0)


def lap_track(tank, inset, step=0.05, speed=0.2):
    """Counter-clockwise round the inset rectangle, at ``speed``."""
    corners = [(inset, inset), (tank.length - inset, inset),
               (tank.length - inset, tank.width - inset), (inset, tank.width - inset)]
    track, t = [], 0.0
    for (x0, y0), (x1, y1) in zip(corners, corners[1:] + corners[:1]):
        length = math.hypot(x1 - x0, y1 - y0)
        yaw = math.atan2(y1 - y0, x1 - x0)
        for i in range(int(length / step)):
            f = i * step / length
            track.append(sample(t, x0 + f * (x1 - x0), y0 + f * (y1 - y0), yaw))
            t += step / speed
    return track


def test_a_lap_round_the_desired_path_is_a_lap_with_no_error():
    tank = Tank()
    track = lap_track(tank, 0.31)
    assert border_lap(track, tank) is None  # the heading turned 270 deg: not yet a lap
    track += [sample(track[-1].stamp + 0.25, 0.31, 0.31, 0.0),
              sample(track[-1].stamp + 0.5, 0.35, 0.31, 0.0)]
    assert border_lap(track, tank) == pytest.approx(track[-2].stamp, abs=0.3)
    assert trip_rms_error(track, tank, 0.31) == pytest.approx(0.0, abs=1e-9)


def test_the_error_counts_distance_and_heading_against_the_nearest_side():
    tank = Tank()
    # 0.1 m inside the bottom side's line, heading 90 deg off its direction (east).
    distance, heading = desired_path_error(sample(0, 1.5, 0.41, math.pi / 2), tank, 0.31)
    assert distance == pytest.approx(0.1) and heading == pytest.approx(math.pi / 2)
    track = [sample(0, 1.5, 0.41, 0.0), sample(1, 1.5, 0.21, 0.0)]
    assert trip_rms_error(track, tank, 0.31) == pytest.approx(0.1)
    # Clockwise (wall on the left) is all heading error.
    assert desired_path_error(sample(0, 1.5, 0.31, math.pi), tank, 0.31)[1] == \
        pytest.approx(math.pi)


def test_a_lap_time_is_at_the_clock_s_resolution_whichever_way_the_stamps_came():
    """In-process camera stamps are float sums of ticks, the graph's whole nanoseconds: the
    same lap must time the same (a float sum's 24.799999999999997 against 24.8)."""
    tank = Tank()
    summed = lap_track(tank, 0.31, step=0.02, speed=0.2)
    summed += [sample(summed[-1].stamp + 0.1, 0.31, 0.31, 0.0),
               sample(summed[-1].stamp + 0.2, 0.35, 0.31, 0.0)]
    stamped = [sample(round(o.stamp, 9), o.x, o.y, o.yaw) for o in summed]
    assert any(o.stamp != p.stamp for o, p in zip(summed, stamped))   # the sums are inexact
    assert border_lap(summed, tank) == border_lap(stamped, tank) is not None
    assert border_lap(summed, tank) == round(border_lap(summed, tank), 9)
