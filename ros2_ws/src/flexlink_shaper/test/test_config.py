"""Unit tests of the shaper node configuration and its PARAMS table."""

import array
import dataclasses
import math

import pytest
from flexlink_common.param_table import table_mismatches
from flexlink_shaper.config import (
    MAX_ARRAY_LENGTH,
    MAX_PARAMETER_ENTRIES,
    PARAMS,
    PARAMS_BY_NAME,
    ShaperConfig,
    build_shaper,
    check_field,
    config_from_params,
)
from flexlink_shaper.errors import ShaperConfigError
from flexlink_shaper.shapers import (
    DAMPING_RATIO_BOUNDS,
    SHAPER_TABLE,
    VIBRATION_TOLERANCE_BOUNDS,
    Shaper,
    ShaperType,
    design_multimode,
)
from numpy.testing import assert_allclose


def test_params_match_config_fields():
    """Same names, same order, same defaults; float defaults are floats (rclpy is strict)."""
    assert table_mismatches(PARAMS, ShaperConfig) == []
    assert set(PARAMS_BY_NAME) == {f.name for f in dataclasses.fields(ShaperConfig)}


def test_defaults_are_valid_and_design_the_papers_shaper():
    config = config_from_params({})
    assert config == ShaperConfig()
    assert config.shaper_type == ShaperType.EI2.value
    assert config.frequencies_hz == (1.46,)
    shaper = build_shaper(config)
    assert shaper == design_multimode('ei2', [1.46], [0.0], 0.05)
    assert shaper.duration_s <= config.max_delay_s


def test_structural_parameters_are_read_only():
    read_only = {spec.name for spec in PARAMS if spec.read_only}
    # Rates and the QoS depth are live (the node re-creates its timers and topics); the
    # safety limit on the delay, the executor, the message type and the shaped channels (they
    # fix the topics and the channel count) are fixed at start-up.
    assert read_only == {'max_delay_s', 'executor', 'command_type', 'shaped_channels'}


def test_bounds_come_from_the_core():
    assert PARAMS_BY_NAME['vibration_tolerance'].min_value == VIBRATION_TOLERANCE_BOUNDS.low
    assert PARAMS_BY_NAME['vibration_tolerance'].max_value == VIBRATION_TOLERANCE_BOUNDS.high
    assert PARAMS_BY_NAME['damping_ratios'].max_value == DAMPING_RATIO_BOUNDS.high
    for spec in PARAMS:  # every descriptor range contains the default
        values = spec.default if isinstance(spec.default, tuple) else (spec.default,)
        for value in values:
            if spec.min_value is not None:
                assert value >= spec.min_value
            if spec.max_value is not None:
                assert value <= spec.max_value


@pytest.mark.parametrize(('changes', 'match'), [
    ({'shaper_type': 'foo'}, r"^shaper_type must be one of \('none', 'zv', 'zvd'"),
    ({'shaper_type': 3}, '^shaper_type must be one of'),
    ({'frequencies_hz': ()}, '^frequencies_hz must have at least one entry'),
    ({'frequencies_hz': (1.46, 0.0)}, r'^frequencies_hz\[1\] must be in \(0.0, 1000.0\] \[Hz\]'),
    ({'frequencies_hz': (-1.0,)}, r'^frequencies_hz\[0\] must be in'),
    ({'frequencies_hz': (math.nan,)}, r'^frequencies_hz\[0\] must be finite'),
    ({'frequencies_hz': ('a',)}, r'^frequencies_hz\[0\] must be a number'),
    ({'frequencies_hz': 'abc'}, '^frequencies_hz must be a sequence'),
    ({'damping_ratios': (1.0,)}, r'^damping_ratios\[0\] must be in \[0.0, 1.0\) \[-\]'),
    ({'damping_ratios': (-0.01,)}, r'^damping_ratios\[0\] must be in'),
    ({'damping_ratios': (0.0, 0.0)},
     r'^damping_ratios must have 1 or len\(frequencies_hz\)=1 entries, got 2'),
    ({'damping_ratios': (0.35,)}, r"^damping_ratios\[0\] must be <= 0.3 \[-\] for shaper_type "
                                  r"'ei2'"),
    ({'vibration_tolerance': 0.0}, r'^vibration_tolerance must be in \(0.0, 1.0\)'),
    ({'vibration_tolerance': 1.0}, '^vibration_tolerance must be in'),
    ({'vibration_tolerance': 0.5}, r"^vibration_tolerance must be in \[1e-06, 0.1\] \[-\] for "
                                   r"shaper_type 'ei2'"),
    ({'enabled': 'yes'}, '^enabled must be a bool'),
    ({'enabled': 1}, '^enabled must be a bool'),
    ({'max_delay_s': 0.0}, r'^max_delay_s must be in \(0.0, 60.0\]'),
    ({'max_delay_s': 0.5}, '^max_delay_s must be >= the shaper duration'),
    ({'frequencies_hz': (0.1,)}, '^max_delay_s must be >= the shaper duration'),
    ({'output_rate_hz': 0.0}, '^output_rate_hz must be in'),
    ({'output_rate_hz': math.inf}, '^output_rate_hz must be finite'),
    ({'max_interp_gap_s': -0.1}, r'^max_interp_gap_s must be in \[0.0, 10.0\] \[s\]'),
    ({'qos_depth': 0}, r'^qos_depth must be in \[1, 10000\]'),
    ({'qos_depth': 2.5}, '^qos_depth must be an integer'),
    ({'qos_depth': True}, '^qos_depth must be an integer'),
    ({'status_rate_hz': -1.0}, '^status_rate_hz must be in'),
])
def test_invalid_values_are_rejected_with_the_parameter_name(changes, match):
    with pytest.raises(ShaperConfigError, match=match):
        dataclasses.replace(ShaperConfig(), **changes)
    with pytest.raises(ValueError, match=match):  # also a ValueError, for generic callers
        config_from_params(changes)


@pytest.mark.parametrize('name', ['frequencies_hz', 'damping_ratios', 'custom_amplitudes',
                                  'custom_times_s', 'schedule_accelerations_mps2',
                                  'schedule_frequencies_hz'])
def test_an_array_parameter_longer_than_the_bound_is_refused_before_its_entries(name):
    """One line naming the length, not the first bad entry of a million (`check_field`)."""
    check_field(name, [0.5] * MAX_PARAMETER_ENTRIES)
    huge = ['not a number'] * (MAX_PARAMETER_ENTRIES + 1)
    with pytest.raises(ShaperConfigError, match=(
            rf'^{name} must have at most {MAX_PARAMETER_ENTRIES} entries, '
            rf'got {MAX_PARAMETER_ENTRIES + 1}$')):
        check_field(name, huge)
    with pytest.raises(ShaperConfigError, match=rf'^{name} must have at most'):
        config_from_params({name: [0.5] * 10**6})


def test_changes_are_validated_together():
    """Lengths of frequencies_hz and damping_ratios may change together, not one at a time."""
    current = ShaperConfig(frequencies_hz=(1.46, 9.15), damping_ratios=(0.01, 0.02))
    three = {'frequencies_hz': (1.46, 9.15, 25.6), 'damping_ratios': (0.01, 0.02, 0.03)}
    candidate = dataclasses.replace(current, **three)
    assert len(build_shaper(candidate).amplitudes) > len(build_shaper(current).amplitudes)
    for name in three:
        with pytest.raises(ShaperConfigError, match=r'^damping_ratios must have 1 or'):
            dataclasses.replace(current, **{name: three[name]})
    # one damping ratio for all modes goes with any number of frequencies
    one = dataclasses.replace(current, damping_ratios=(0.02,))
    assert dataclasses.replace(one, frequencies_hz=(1.46, 9.15, 25.6)).damping_ratios == (0.02,)
    # a type change that makes the existing damping invalid is refused as a whole
    damped = ShaperConfig(shaper_type='zvd', damping_ratios=(0.5,))
    with pytest.raises(ShaperConfigError, match=r'^damping_ratios\[0\] must be <= 0.2'):
        dataclasses.replace(damped, shaper_type='ei3')
    assert dataclasses.replace(damped, shaper_type='ei3', damping_ratios=(0.1,)).shaper_type \
        == 'ei3'


def test_ros_value_types_are_normalised():
    config = config_from_params({'frequencies_hz': array.array('d', [1.46, 9.15]),
                                 'damping_ratios': [0.02], 'shaper_type': 'zv'})
    assert config.frequencies_hz == (1.46, 9.15)
    assert config.damping_ratios == (0.02,)
    assert dataclasses.replace(config, frequencies_hz=[2.0, 3.0]).frequencies_hz == (2.0, 3.0)


def test_unknown_parameter_names_are_rejected():
    with pytest.raises(ShaperConfigError, match=r"^unknown shaper parameter\(s\) \['frequency'\]"):
        config_from_params({'frequency': 1.0})


@pytest.mark.parametrize('kind', list(ShaperType))
def test_build_shaper(kind):
    config = ShaperConfig(shaper_type=kind.value, frequencies_hz=(1.46, 9.15))
    assert build_shaper(config) == design_multimode(kind, [1.46, 9.15], [0.0], 0.05)
    assert build_shaper(dataclasses.replace(config, enabled=False)) == Shaper.identity()
    if kind is ShaperType.NONE:
        assert build_shaper(config).is_identity
    assert_allclose(float(sum(build_shaper(config).amplitudes)), 1.0)


def test_ei_limits_stay_in_the_shaper_table():
    """The config holds no shaper-specific limit: changing the table changes what it accepts."""
    spec = SHAPER_TABLE[ShaperType.EI3]
    ShaperConfig(shaper_type='ei3', damping_ratios=(spec.max_damping_ratio,))
    with pytest.raises(ShaperConfigError):
        ShaperConfig(shaper_type='ei3', damping_ratios=(spec.max_damping_ratio + 0.01,))


@pytest.mark.parametrize(('command_type', 'channels', 'match'), [
    ('float64_multi_array', str(MAX_ARRAY_LENGTH), rf"below {MAX_ARRAY_LENGTH} .*got '1024'$"),
    ('float64_multi_array', '9' * 5000, rf"below {MAX_ARRAY_LENGTH} .*got '{'9' * 40}\.\.\.'$"),
    ('float64_multi_array', '٣', "got '٣'$"),  # a decimal digit that is not ASCII
    ('accel_stamped', 'y' * 1000, rf"got '{'y' * 40}\.\.\.'$"),
])
def test_a_channel_no_command_can_have_is_refused_in_one_short_line(command_type, channels,
                                                                     match):
    """An index past the longest array, or thousands of digits (which int() itself refuses)."""
    with pytest.raises(ShaperConfigError, match=f'^shaped_channels of a {command_type} .*{match}'):
        ShaperConfig(command_type=command_type, shaped_channels=channels)
    assert ShaperConfig(command_type='float64_multi_array',
                        shaped_channels=f'{"0" * 5000} {MAX_ARRAY_LENGTH - 1} 0002').channels == (
        0, 2, MAX_ARRAY_LENGTH - 1)
