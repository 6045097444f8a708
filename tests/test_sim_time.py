"""Times compared at the clock's resolution: the same readings give the same decisions
whether their stamps were summed in-process or read off messages (whole nanoseconds)."""

from aifi_msgs_py.sim_time import at_clock_resolution
from aifi_behaviours.perception import Perception

IR_PERIOD = 0.05   # 20 Hz


def _summed(count, start=0.0):
    """Tick times as a simulator loop sums them."""
    times, t = [], start
    for _ in range(count):
        times.append(t)
        t += IR_PERIOD
    return times


def _carried(times):
    """The same times as a message carries them: whole nanoseconds, sec + nanosec / 1e9."""
    out = []
    for t in times:
        total = int(round(t * 1e9))
        out.append(total // 10**9 + (total % 10**9) / 1e9)
    return out


def _right_rates(times, values):
    seen = Perception(rate_window=0.4)
    rates = []
    for t, v in zip(times, values):
        seen.add_ir('right', t, v)
        rates.append(seen.rate('right'))
    return rates


def test_the_two_ways_of_stamping_differ_in_the_last_bits_but_not_at_clock_resolution():
    summed = _summed(400)
    carried = _carried(summed)
    assert any(a != b for a, b in zip(summed, carried))
    assert [at_clock_resolution(t) for t in summed] == [at_clock_resolution(t) for t in carried]


def test_a_reading_a_window_before_the_latest_is_in_the_window():
    """16.1 - 0.4 is 15.700000000000001 in floating point: the reading stamped 15.7 was
    dropped from the rate, here the only one that says the range fell."""
    times = [round(15.7 + i * IR_PERIOD, 9) for i in range(9)]   # 15.7 ... 16.1
    values = [0.30] + [0.20] * 8
    assert abs(_right_rates(times, values)[-1] + 0.25) < 1e-9


def test_the_rate_is_the_same_whichever_way_the_stamps_came():
    summed = _summed(600)
    values = [0.2 + 0.1 * ((i * 7) % 11) / 11 for i in range(600)]   # a jagged range
    assert _right_rates(summed, values) == _right_rates(_carried(summed), values)
