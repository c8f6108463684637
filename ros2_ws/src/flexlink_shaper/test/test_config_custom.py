"""Unit tests of shaper_type custom: a given impulse sequence in the node configurations."""

import array
import dataclasses
import math

import numpy as np
import pytest
from flexlink_shaper.config import (
    CUSTOM,
    PARAMS_BY_NAME,
    SHAPER_TYPES,
    ShaperConfig,
    build_schedule,
    build_shaper,
    check_field,
    config_from_params,
    design_damping_ratios,
    design_frequencies_hz,
    design_text,
)
from flexlink_shaper.errors import ShaperConfigError
from flexlink_shaper.shapers import MAX_IMPULSES, UNITY_GAIN_TOL, Shaper, design_multimode
from flexlink_shaper.trajectory_config import TrajectoryShaperConfig, build_shaper_of
from numpy.testing import assert_allclose, assert_array_equal

#: A three-impulse sequence with a negative impulse, as a designer elsewhere may give one
#: (not any design of the core): amplitudes [-] summing to 1, times [s].
AMPLITUDES = (0.6, -0.2, 0.6)
TIMES_S = (0.0, 0.17, 0.41)
CUSTOM_PARAMS = {'shaper_type': CUSTOM, 'custom_amplitudes': AMPLITUDES,
                 'custom_times_s': TIMES_S}


def test_custom_is_the_given_sequence_as_is():
    config = config_from_params(CUSTOM_PARAMS)
    shaper = build_shaper(config)
    assert_array_equal(shaper.amplitudes, AMPLITUDES)  # as given: their sum is 1.0 exactly
    assert_array_equal(shaper.times_s, TIMES_S)
    assert build_schedule(config) is None
    assert build_shaper(dataclasses.replace(config, enabled=False)) == Shaper.identity()
    # frequencies_hz and damping are not the design's: the status reports none
    assert design_frequencies_hz(config) == () and design_damping_ratios(config) == ()
    assert design_text(config) == 'custom (3 impulses given)'
    assert CUSTOM in SHAPER_TYPES and CUSTOM in PARAMS_BY_NAME['shaper_type'].constraints


def test_custom_ignores_the_design_parameters():
    """An EI2 damping the table refuses is the design's business, not a custom sequence's."""
    base = config_from_params(CUSTOM_PARAMS)
    other = dataclasses.replace(base, frequencies_hz=(0.5, 7.0), damping_ratios=(0.05,),
                                vibration_tolerance=0.2)
    assert build_shaper(other) is build_shaper(base)  # one cached object: no handover
    with pytest.raises(ShaperConfigError, match=r'^vibration_tolerance must be in \[1e-06, 0.1\]'):
        dataclasses.replace(other, shaper_type='ei2')


def test_ros_array_values_are_taken():
    config = config_from_params({'shaper_type': CUSTOM,
                                 'custom_amplitudes': array.array('d', [0.5, 0.5]),
                                 'custom_times_s': [0.0, 0.3]})
    assert config.custom_amplitudes == (0.5, 0.5) and config.custom_times_s == (0.0, 0.3)


@pytest.mark.parametrize(('changes', 'match'), [
    ({'custom_amplitudes': ()}, '^custom_amplitudes must have at least one entry'),
    ({'custom_times_s': ()}, '^custom_times_s must have at least one entry'),
    ({'custom_amplitudes': (0.5, 0.5)},
     '^custom_times_s must have as many entries as custom_amplitudes, both at least one, got 3 '
     'and 2'),
    ({'custom_amplitudes': (0.6, math.nan, 0.4)}, r'^custom_amplitudes\[1\] must be finite'),
    ({'custom_amplitudes': (0.6, math.inf, 0.4)}, r'^custom_amplitudes\[1\] must be finite'),
    ({'custom_times_s': (0.0, math.nan, 0.4)}, r'^custom_times_s\[1\] must be finite'),
    ({'custom_amplitudes': ('a', 0.5, 0.5)}, r'^custom_amplitudes\[0\] must be a number'),
    ({'custom_amplitudes': 'abc'}, '^custom_amplitudes must be a sequence'),
    ({'custom_times_s': (0.1, 0.2, 0.4)}, '^custom_times_s must start at 0 and strictly ascend'),
    ({'custom_times_s': (0.0, 0.3, 0.2)}, '^custom_times_s must start at 0 and strictly ascend'),
    ({'custom_times_s': (0.0, 0.3, 0.3)}, '^custom_times_s must start at 0 and strictly ascend'),
    ({'custom_times_s': (0.0, -0.1, 0.2)}, r'^custom_times_s\[1\] must be in \[0.0, 60.0\] \[s\]'),
    ({'custom_times_s': (0.0, 0.2, 61.0)}, r'^custom_times_s\[2\] must be in \[0.0, 60.0\] \[s\]'),
    ({'custom_amplitudes': (0.6, -0.2, 0.7)}, '^custom_amplitudes must sum to 1 within 1e-09'),
    ({'custom_amplitudes': (0.6, -0.2, 0.6 + 1e-8)}, '^custom_amplitudes must sum to 1'),
    ({'custom_times_s': (0.0, 0.2, 5.5)}, "^max_delay_s must be >= the shaper duration: "
                                          "shaper_type 'custom' as custom_times_s gives it "
                                          'lasts 5.5 s'),
    ({'schedule': True}, "^schedule must be false with shaper_type 'custom'"),
    ({'shaper_type': 'Custom'}, r"^shaper_type must be one of \('none', .*'ei3', 'custom'\)"),
])
def test_invalid_custom_sequences_are_refused_naming_the_parameter(changes, match):
    base = config_from_params(CUSTOM_PARAMS)
    with pytest.raises(ShaperConfigError, match=match):
        dataclasses.replace(base, **changes)
    with pytest.raises(ShaperConfigError, match=match):  # the same, built from parameters
        config_from_params({**CUSTOM_PARAMS, **changes})


def test_a_sum_within_the_tolerance_is_taken_and_made_exact():
    """A sum off by rounding passes; the shaper is normalised as every one, so unity gain."""
    amps = (0.6, -0.2, 0.6 + 0.5 * UNITY_GAIN_TOL)
    got = build_shaper(config_from_params({**CUSTOM_PARAMS, 'custom_amplitudes': amps}))
    assert_allclose(got.amplitudes, amps, rtol=0.0, atol=UNITY_GAIN_TOL)
    assert float(np.sum(got.amplitudes)) == pytest.approx(1.0, abs=1e-15)


def test_refusals_on_their_own_come_from_check_field():
    """What is wrong whatever the other parameters are is refused alone (also in a request)."""
    for name, value, match in (('custom_amplitudes', (1.0, math.nan), 'custom_amplitudes'),
                               ('custom_times_s', (0.0, -1.0), 'custom_times_s'),
                               ('shaper_type', 'bogus', 'shaper_type')):
        with pytest.raises(ShaperConfigError, match=f'^{match}'):
            check_field(name, value)
    # lengths, sum and ascent depend on the pair: only the configuration checks them
    assert check_field('custom_amplitudes', (0.2, 0.2)) == (0.2, 0.2)
    assert check_field('custom_times_s', (0.3, 0.1)) == (0.3, 0.1)
    assert check_field('shaper_type', CUSTOM) == CUSTOM


def test_the_sequence_is_checked_whatever_the_type():
    """Held valid under any type, so that switching shaper_type alone to custom always works."""
    with pytest.raises(ShaperConfigError, match=r'^custom_amplitudes must sum to 1'):
        ShaperConfig(custom_amplitudes=(0.5, 0.6), custom_times_s=(0.0, 0.2))
    designed = ShaperConfig(custom_amplitudes=AMPLITUDES, custom_times_s=TIMES_S)
    assert build_shaper(designed) == design_multimode('ei2', [1.46], [0.0], 0.05)
    assert_array_equal(build_shaper(dataclasses.replace(designed, shaper_type=CUSTOM))
                       .times_s, TIMES_S)


def test_type_and_both_arrays_change_together_not_one_at_a_time():
    """A new sequence of another length must come as a whole (a ros2 param load request)."""
    current = config_from_params(CUSTOM_PARAMS)
    two = {'custom_amplitudes': (0.5, 0.5), 'custom_times_s': (0.0, 0.342)}
    assert_array_equal(build_shaper(dataclasses.replace(current, **two)).times_s, (0.0, 0.342))
    for name, value in two.items():
        with pytest.raises(ShaperConfigError, match=r'^custom_times_s must have as many'):
            dataclasses.replace(current, **{name: value})
    # from a design to a custom sequence of a new length in one request
    designed = ShaperConfig()
    switched = dataclasses.replace(designed, shaper_type=CUSTOM, **two)
    assert build_shaper(switched).amplitudes.tolist() == [0.5, 0.5]
    # and with the schedule on, only together with schedule false
    scheduled = ShaperConfig(schedule=True)
    with pytest.raises(ShaperConfigError, match=r'^schedule must be false'):
        dataclasses.replace(scheduled, shaper_type=CUSTOM, **two)
    assert not dataclasses.replace(scheduled, shaper_type=CUSTOM, schedule=False, **two).schedule


def test_trajectory_shaper_takes_custom_too():
    config = TrajectoryShaperConfig(**CUSTOM_PARAMS)
    assert_array_equal(build_shaper_of(config).amplitudes, AMPLITUDES)
    with pytest.raises(ShaperConfigError, match=r'^custom_amplitudes must sum to 1'):
        dataclasses.replace(config, custom_amplitudes=(0.6, -0.2, 0.5))
    with pytest.raises(ShaperConfigError, match=r'^max_delay_s must be >= the shaper duration'):
        dataclasses.replace(config, max_delay_s=0.4)


def test_shaper_given_checks_on_its_own():
    """The core's check, named as the caller asks; it never normalises."""
    with pytest.raises(ShaperConfigError, match=r'^--amplitudes must sum to 1'):
        Shaper.given([0.5, 0.6], [0.0, 0.1], ('--amplitudes', '--times-s'))
    with pytest.raises(ShaperConfigError, match=r'^--times-s must start at 0'):
        Shaper.given([0.5, 0.5], [0.1, 0.2], ('--amplitudes', '--times-s'))
    with pytest.raises(ShaperConfigError, match=r'^times_s must have as many entries'):
        Shaper.given([1.0], [0.0, 0.1])
    assert Shaper.given(np.array([1.0]), [0.0]) == Shaper.identity()
    n = MAX_IMPULSES
    assert Shaper.given(np.full(n, 1.0 / n), np.arange(n) * 0.01).amplitudes.size == n
    with pytest.raises(ShaperConfigError, match=(
            rf'^--amplitudes must have at most {n} entries \(impulses; .*\), got {n + 1}$')):
        Shaper.given(np.full(n + 1, 1.0 / (n + 1)), np.arange(n + 1) * 0.01,
                     ('--amplitudes', '--times-s'))
