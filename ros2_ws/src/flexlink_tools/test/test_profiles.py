import math

import numpy as np
import pytest
from flexlink_tools.errors import ToolConfigError
from flexlink_tools.generator_config import GeneratorConfig
from flexlink_tools.profiles import Profile, ProfileKind


def test_ramp_hold() -> None:
    p = Profile(ProfileKind.RAMP_HOLD, 10.0, ramp_s=2.0)
    np.testing.assert_allclose(p.accel_at([-1.0, 0.0, 1.0, 2.0, 5.0]), [0, 0, 5, 10, 10])
    assert p.end_s == 2.0
    assert p.final_accel_mps2 == 10.0


def test_trapezoid_returns_to_zero() -> None:
    p = Profile(ProfileKind.TRAPEZOID, -4.0, ramp_s=1.0, hold_s=2.0)
    np.testing.assert_allclose(p.accel_at([0.5, 1.0, 3.0, 3.5, 4.0, 9.0]),
                               [-2, -4, -4, -2, 0, 0])
    assert p.end_s == 4.0
    assert p.final_accel_mps2 == 0.0


def test_step_and_zero_ramps_are_steps() -> None:
    step = Profile(ProfileKind.STEP, 3.0)
    np.testing.assert_allclose(step.accel_at([-0.01, 0.0, 7.0]), [0, 3, 3])
    assert step.end_s == 0.0
    pulse = Profile(ProfileKind.TRAPEZOID, 3.0, ramp_s=0.0, hold_s=1.0)
    np.testing.assert_allclose(pulse.accel_at([-0.1, 0.0, 0.99, 1.0]), [0, 3, 3, 0])


@pytest.mark.parametrize(('field', 'value'), [('accel_mps2', math.nan), ('ramp_s', -1.0),
                                              ('hold_s', math.inf)])
def test_bad_profile(field: str, value: float) -> None:
    kwargs = {'accel_mps2': 1.0, field: value}
    with pytest.raises(ToolConfigError, match=f'^{field}'):
        Profile(ProfileKind.TRAPEZOID, **kwargs)


@pytest.mark.parametrize(('field', 'value'), [('profile', 'sine'), ('rate_hz', 0.0),
                                              ('accel_mps2', 1e9), ('duration_s', math.nan)])
def test_bad_generator_config(field: str, value: object) -> None:
    with pytest.raises(ToolConfigError, match=f'^{field}'):
        GeneratorConfig(**{field: value})


def test_generator_default_is_the_papers_fig7_ramp() -> None:
    p = GeneratorConfig().make_profile()
    assert p.kind is ProfileKind.RAMP_HOLD
    assert p.accel_mps2 == pytest.approx(1.078 * 9.81, rel=1e-3)


def test_repeated_trapezoid_repeats_each_move_from_rest() -> None:
    one = Profile(ProfileKind.TRAPEZOID, 2.0, ramp_s=0.5, hold_s=1.0)
    many = Profile(ProfileKind.TRAPEZOID, 2.0, ramp_s=0.5, hold_s=1.0, moves=3,
                   move_period_s=5.0)
    t = np.linspace(0.0, 4.99, 300)  # within one period
    for k in range(3):
        np.testing.assert_allclose(many.accel_at(t + 5.0 * k), one.accel_at(t))
    assert many.accel_at([-0.5]).tolist() == [0.0]
    assert many.end_s == pytest.approx(12.0)
    assert many.accel_at([13.0, 100.0]).tolist() == [0.0, 0.0]
    assert GeneratorConfig(profile='trapezoid', moves=3, move_period_s=5.0,
                           ramp_s=0.5).make_profile() == Profile(
        ProfileKind.TRAPEZOID, GeneratorConfig().accel_mps2, 0.5, 1.0, 3, 5.0)


@pytest.mark.parametrize(('kwargs', 'field'), [
    ({'kind': ProfileKind.RAMP_HOLD, 'moves': 2, 'move_period_s': 5.0}, 'moves'),
    ({'kind': ProfileKind.TRAPEZOID, 'moves': 0}, 'moves'),
    ({'kind': ProfileKind.TRAPEZOID, 'moves': 2, 'move_period_s': 2.0}, 'move_period_s'),
])
def test_bad_repeats(kwargs: dict, field: str) -> None:
    with pytest.raises(ToolConfigError, match=f'^{field}'):
        Profile(accel_mps2=1.0, **kwargs)
    if kwargs['kind'] is ProfileKind.RAMP_HOLD:
        with pytest.raises(ToolConfigError, match=r'^moves'):
            GeneratorConfig(moves=2)


def test_a_joint_trajectory_longer_than_a_trajectory_may_be_is_refused() -> None:
    """The whole motion is one message: as many points as trajectory_shaper_node shapes."""
    from flexlink_common.cdr import MAX_TRAJECTORY_POINTS

    rate_hz = 100.0
    longest_s = (MAX_TRAJECTORY_POINTS - 1) / rate_hz
    GeneratorConfig(command_type='joint_trajectory', rate_hz=rate_hz, duration_s=longest_s)
    with pytest.raises(ToolConfigError, match=(
            rf'^duration_s: a joint_trajectory of duration_s x rate_hz \+ 1 = '
            rf'{MAX_TRAJECTORY_POINTS + 1} points, more than the {MAX_TRAJECTORY_POINTS}')):
        GeneratorConfig(command_type='joint_trajectory', rate_hz=rate_hz,
                        duration_s=longest_s + 1.0 / rate_hz)
    # the other command types stream sample by sample: no such bound
    GeneratorConfig(rate_hz=10000.0, duration_s=86400.0)
