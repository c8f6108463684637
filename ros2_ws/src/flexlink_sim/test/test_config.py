"""Simulator configuration: PARAMS table consistency, defaults, validation messages."""

import array
import dataclasses
import math

import pytest
from flexlink_sim.beam import BeamModel, BeamSpec
from flexlink_sim.config import (
    PARAMS,
    PARAMS_BY_NAME,
    SimConfig,
    beam_model_from_config,
    beam_spec_from_config,
    config_from_params,
)
from flexlink_sim.errors import BeamConfigError
from numpy.testing import assert_array_equal

# Unit suffix of a parameter name -> the unit its table row must state.
SUFFIX_UNITS = {
    '_m': 'm',
    '_pa': 'Pa',
    '_kgpm3': 'kg/m^3',
    '_mps2': 'm/s^2',
    '_kg': 'kg',
    '_hz': 'Hz',
    '_s': 's',
}
NUMERIC_PARAMS = [p for p in PARAMS if not isinstance(p.default, bool | str)]


def test_params_and_config_fields_match_one_to_one():
    field_names = [f.name for f in dataclasses.fields(SimConfig)]
    assert [p.name for p in PARAMS] == field_names
    assert len(PARAMS_BY_NAME) == len(PARAMS)
    defaults = SimConfig()
    for param in PARAMS:
        assert getattr(defaults, param.name) == param.default
        assert param.description


def test_beam_fields_of_config_are_those_of_the_beam_spec():
    beam_fields = {f.name for f in dataclasses.fields(BeamSpec)}
    assert beam_fields <= set(PARAMS_BY_NAME)
    assert beam_spec_from_config(SimConfig()) == BeamSpec()


@pytest.mark.parametrize('param', PARAMS, ids=lambda p: p.name)
def test_defaults_are_typed_and_inside_bounds(param):
    default = param.default
    if isinstance(default, bool | str):
        assert param.min_value is None and param.max_value is None
        return
    values = default if isinstance(default, tuple) else (default,)
    for value in values:
        if param.name != 'num_modes':
            # rclpy rejects ints for DOUBLE parameters: float defaults must be floats.
            assert type(value) is float
        assert param.min_value <= value <= param.max_value
    assert param.min_value < param.max_value


@pytest.mark.parametrize('param', PARAMS, ids=lambda p: p.name)
def test_units_follow_name_suffixes(param):
    suffix = next((s for s in SUFFIX_UNITS if param.name.endswith(s)), None)
    if suffix is None:
        assert param.unit == ''
    else:
        assert param.unit == SUFFIX_UNITS[suffix]


def test_structural_parameters_are_read_only():
    read_only = {p.name for p in PARAMS if p.read_only}
    # The time base (clock source, its rate, lockstep) is fixed at start-up: the node anchors
    # its simulated time to it. The physics lag (input_delay_s) is live: a raise holds the
    # physics, a cut lets the published clock wait, so time never runs back.
    # The message type and the axis joint fix the input topic.
    assert read_only == {'num_modes', 'publish_rate_hz', 'clock_rate_hz', 'publish_clock',
                         'lockstep', 'command_type', 'axis_joint'}


def test_an_unknown_command_type_is_refused_by_name():
    with pytest.raises(BeamConfigError, match=r'^command_type must be one of'):
        config_from_params({'command_type': 'wrench'})


def test_empty_params_give_defaults_and_the_paper_model():
    config = config_from_params({})
    assert config == SimConfig()
    built = beam_model_from_config(config)
    reference = BeamModel(BeamSpec())
    assert_array_equal(built.base_frequencies_hz, reference.base_frequencies_hz)


def test_values_are_normalised():
    config = config_from_params(
        {'length_m': 2, 'modal_damping_ratios': array.array('d', [0.02, 0.03])}
    )
    assert type(config.length_m) is float and config.length_m == 2.0
    assert config.modal_damping_ratios == (0.02, 0.03)


@pytest.mark.parametrize('param', NUMERIC_PARAMS, ids=lambda p: p.name)
def test_out_of_bounds_values_are_rejected_with_name_first(param):
    is_array = isinstance(param.default, tuple)
    span = param.max_value - param.min_value
    for bad in (param.min_value - max(1, span), param.max_value + max(1, span)):
        value = (bad,) if is_array else bad
        with pytest.raises(BeamConfigError, match=f'^{param.name} must be'):
            config_from_params({param.name: value})


@pytest.mark.parametrize('param', NUMERIC_PARAMS, ids=lambda p: p.name)
def test_non_finite_and_non_numeric_values_are_rejected(param):
    is_array = isinstance(param.default, tuple)
    for bad in (math.nan, math.inf, 'abc', '1.0', True):
        value = (bad,) if is_array else bad
        with pytest.raises(BeamConfigError, match=f'^{param.name}'):
            config_from_params({param.name: value})


@pytest.mark.parametrize(
    ('params', 'name'),
    [
        ({'publish_clock': 1}, 'publish_clock'),
        ({'num_modes': 2.0}, 'num_modes'),
        ({'modal_damping_ratios': 'abc'}, 'modal_damping_ratios'),
        ({'modal_damping_ratios': ()}, 'modal_damping_ratios'),
        ({'modal_damping_ratios': (0.1, 0.2, 0.3)}, 'modal_damping_ratios'),
        ({'payload_kg': 1.0, 'payload_start_m': 1.8}, 'payload_start_m'),
        ({'gravity_mps2': 0.0}, 'gravity_mps2'),
        ({'no_such_param': 1.0}, 'no_such_param'),
    ],
)
def test_inconsistent_or_unknown_values_are_rejected(params, name):
    with pytest.raises(BeamConfigError, match=f'^{name}'):
        config_from_params(params)


def test_a_wrong_ratio_count_shows_the_values_only_while_they_fit_a_line():
    with pytest.raises(BeamConfigError, match=(
            r'^modal_damping_ratios must hold 1 or num_modes = 2 values, got 3: '
            r'\(0.1, 0.2, 0.3\)$')):
        config_from_params({'modal_damping_ratios': (0.1, 0.2, 0.3)})
    with pytest.raises(BeamConfigError, match=(
            r'^modal_damping_ratios must hold 1 or num_modes = 2 values, got 100000$')):
        BeamSpec(modal_damping_ratios=(0.01,) * 100_000)
    # more than any model has modes: refused before each value is checked
    with pytest.raises(BeamConfigError, match=(
            r'^modal_damping_ratios must hold at most 20 values \(one per mode\), got 100000$')):
        config_from_params({'modal_damping_ratios': ['not a number'] * 100_000})


def test_message_states_value_unit_and_range():
    with pytest.raises(BeamConfigError) as caught:
        config_from_params({'length_m': -1.0})
    message = str(caught.value)
    assert message.startswith('length_m')
    assert '-1.0' in message and ' m' in message and '0.05' in message and '20.0' in message


def test_replace_revalidates():
    config = SimConfig()
    with pytest.raises(BeamConfigError, match=r'^kappa'):
        dataclasses.replace(config, kappa=-0.1)
