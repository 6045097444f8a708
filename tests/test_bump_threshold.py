"""The accelerometer's bump threshold sits between free swimming and a head-on bump.

On the simulator core with the default hydrodynamics and swim patterns, the IMU's
forward specific force fed to the cognitive layer's EventExtractor at its default
``bump_deceleration`` (aifi_learning.experiments.physics.bump_threshold; `aifi physics`
writes the same measurement to physics.json): no free swim counts a bump, a head-on
bump at cruise speed does. Fixed seeds; the swims do not depend on them (noise only).
"""

import json
import math

import pytest

from aifi_cognitive.events import EventConfig, EventExtractor
from aifi_learning.commands.physics import _finite
from aifi_learning.experiments.physics import bump_threshold as bt

PROTOCOL = bt.BumpProtocol(seeds=(1, 2, 3))


def _bumps(samples, threshold=None):
    config = EventConfig() if threshold is None else EventConfig(bump_deceleration=threshold)
    extractor = EventExtractor(config)
    for _, forward in samples:
        assert extractor.add_accel(forward)
    return extractor.bumps


@pytest.fixture(scope='module')
def swims():
    return bt.swimming(PROTOCOL)


@pytest.fixture(scope='module')
def hits():
    return bt.bumps(PROTOCOL)


def test_every_pattern_is_swum_from_rest_cruising_and_switching(swims):
    names = [s.name for s in swims]
    for pattern in bt.TAIL_PATTERNS:
        assert f'{pattern} from rest' in names
    for cruise in bt.CRUISE_PATTERNS:
        assert f'{cruise}, switching to each' in names
    assert sum(name.startswith('random switching') for name in names) == len(PROTOCOL.seeds)
    switching = [s for s in swims if s.name.startswith('random switching')]
    assert len({tuple(bt.random_schedule(s.seed, 10.0)) for s in switching}) == len(switching)
    for swim in swims:   # the IMU at 50 Hz all along
        assert len(swim.samples) > 40 * PROTOCOL.swim_time, swim.name


def test_no_free_swim_counts_a_bump(swims):
    threshold = EventConfig().bump_deceleration
    for swim in swims:
        assert _bumps(swim.samples) == 0, (
            f'{swim.name} (seed {swim.seed}) reaches {swim.min_forward:.2f} m/s^2 at '
            f't = {swim.at:.2f} s, below -{threshold}: free swimming counts as a bump')
    worst = min(s.min_forward for s in swims)
    # Not vacuous: the sharp turns and the switching do decelerate the head, and an
    # extractor just under their extreme counts it.
    assert worst < -2.0
    assert _bumps(min(swims, key=lambda s: s.min_forward).samples, 0.95 * abs(worst)) >= 1


@pytest.mark.parametrize('target, approach, distance', [
    ('wall', 'cruise', 0.5), ('wall', 'cruise', 1.0), ('wall', 'cruise', 2.0),
    ('post', 'cruise', 1.0), ('wall', 'burst', 0.4), ('post', 'burst', 0.4)])
def test_a_head_on_bump_at_swimming_speed_counts(target, approach, distance):
    h = bt.hit(target, approach, 90.0, distance, PROTOCOL)
    assert h.contact_time is not None, 'the fish met nothing'
    assert h.forward_speed > (0.15 if approach == 'cruise' else 0.5)
    before = [s for s in h.samples if s[0] < h.contact_time - 1e-9]
    assert _bumps(before) == 0   # swimming up to it is not a bump
    assert _bumps(h.samples) >= 1, (
        f'{h.label()}: not below -{EventConfig().bump_deceleration} m/s^2')


def test_the_threshold_separates_the_measured_extremes(swims, hits):
    threshold = EventConfig().bump_deceleration
    strong = [h for h in hits if bt.at_swimming_speed(h, PROTOCOL)]
    assert len(strong) >= 5
    worst = min(s.min_forward for s in swims)
    assert abs(worst) < threshold < abs(max(h.min_forward for h in strong))
    assert all(h.felt(threshold) for h in strong)
    assert all(h.ir_felt for h in hits if h.head_on)   # the front IR sees them all too


def test_the_rule_and_the_summary(swims, hits):
    assert bt.propose_threshold(-5.0, -13.3) == 8.0   # sqrt(66.5) = 8.15
    assert bt.propose_threshold(-5.0, -4.0) is None    # overlapping: nothing separates
    assert bt.propose_threshold(-5.0, -5.2) == pytest.approx(math.sqrt(26.0))
    worst = min(swims, key=lambda s: s.min_forward)
    weakest = max(h.min_forward for h in hits if bt.at_swimming_speed(h, PROTOCOL))
    measurement = bt.BumpMeasurement(swims, hits, worst.min_forward, worst.name, weakest,
                                     bt.propose_threshold(worst.min_forward, weakest),
                                     EventConfig().bump_deceleration)
    summary = json.loads(json.dumps(_finite(measurement.summary(PROTOCOL)), allow_nan=False))
    assert summary['separates'] and summary['threshold'] == EventConfig().bump_deceleration
    assert len(summary['hits']) == len(hits) and 'samples' not in summary['hits'][0]
    assert all(isinstance(label, str) for label in summary['unfelt'])
