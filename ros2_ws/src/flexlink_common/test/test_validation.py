"""The suite's one bounds type and its checks, and the parameter table's use of them."""

import math
from dataclasses import dataclass

import numpy as np
import pytest
from flexlink_common.errors import ConfigError, FlexlinkError
from flexlink_common.param_table import (
    ParamSpec,
    check_bounds,
    check_table,
    markdown_table,
    table_mismatches,
)
from flexlink_common.validation import (
    Bounds,
    broadcast,
    checked,
    checked_int,
    checked_name_list,
    checked_sequence,
    finite_float,
    name_list,
)


class MyError(ConfigError):
    pass


@pytest.mark.parametrize(('conditions', 'inside', 'outside', 'text'), [
    ({'above': 0.0}, [1e-300, 5.0, 1e300], [0.0, -1.0], '(0.0, inf) [m]'),
    ({'at_least': 0.0, 'below': 1.0}, [0.0, 0.5], [1.0, -1e-12], '[0.0, 1.0) [m]'),
    ({'at_most': 2.0}, [-1e300, 2.0], [2.0000001], '(-inf, 2.0] [m]'),
])
def test_bounds_of_conditions(conditions, inside, outside, text) -> None:
    bounds = Bounds.of('m', **conditions)
    assert str(bounds) == text
    assert all(v in bounds for v in inside)
    assert not any(v in bounds for v in outside)


def test_bounds_of_refuses_two_conditions_on_one_end() -> None:
    with pytest.raises(ValueError, match='one lower and one upper'):
        Bounds.of('m', above=0.0, at_least=1.0)


def test_checks_raise_the_callers_error_naming_the_field() -> None:
    bounds = Bounds(0.0, 1.0, low_open=True, unit='Hz')
    assert checked('f_hz', 0.5, bounds, MyError) == 0.5
    for bad in (0.0, 2.0, math.nan, math.inf, 'x', True):
        with pytest.raises(MyError, match=r'^f_hz must be'):
            checked('f_hz', bad, bounds, MyError)
    with pytest.raises(ConfigError, match=r'^f_hz\[1\] must be in \(0.0, 1.0\] \[Hz\]'):
        checked_sequence('f_hz', [0.5, 3.0], bounds)
    with pytest.raises(MyError, match=r'^x must be finite'):
        finite_float('x', math.nan, '-', MyError)
    assert checked_sequence('f_hz', [0.5, 0.7], bounds, max_length=2) == (0.5, 0.7)
    with pytest.raises(ConfigError, match=r'^f_hz must have at most 2 entries, got 3$'):
        checked_sequence('f_hz', [7.0, 0.5, 0.5], bounds, max_length=2)  # before entry 0
    assert issubclass(MyError, FlexlinkError) and issubclass(MyError, ValueError)


def test_checked_int_takes_integers_only() -> None:
    bounds = Bounds.of('-', at_least=1, at_most=8)
    assert checked_int('n', np.int64(3), bounds) == 3
    for bad, why in ((2.0, 'an integer'), (True, 'an integer'), (0, 'in'), (9, 'in')):
        with pytest.raises(ConfigError, match=f'^n must be {why}'):
            checked_int('n', bad, bounds)


def test_broadcast_repeats_one_entry_or_checks_the_length() -> None:
    assert broadcast('z', (0.1,), 'f', 3) == (0.1, 0.1, 0.1)
    assert broadcast('z', (1, 2), 'f', 2) == (1, 2)
    with pytest.raises(MyError, match=r'^z must have 1 or len\(f\)=3 entries'):
        broadcast('z', (1, 2), 'f', 3, MyError)


@dataclass(frozen=True)
class Rates:
    rate_hz: float = 100.0
    gain: float = 1.0


TABLE = (ParamSpec('rate_hz', 100.0, 'Rate.', 'Hz', 0.0, 1e4, min_open=True),
         ParamSpec('gain', 1.0, 'Gain.', '', -1.0, 1.0))


def test_a_table_row_states_its_range_as_bounds() -> None:
    assert TABLE[0].bounds == Bounds(0.0, 1e4, low_open=True, unit='Hz')
    assert TABLE[1].bounds == Bounds(-1.0, 1.0, unit='-')
    assert ParamSpec('free', 1.0, 'Free.').bounds is None
    check_bounds(TABLE, Rates(), MyError)
    with pytest.raises(MyError, match=r'^rate_hz must be in \(0.0, 10000.0\] \[Hz\], got 0.0'):
        check_bounds(TABLE, Rates(rate_hz=0.0), MyError)
    with pytest.raises(MyError, match=r'^gain must be'):
        check_bounds(TABLE, Rates(gain=math.nan), MyError)
    with pytest.raises(MyError, match=r"^gain must be a number \[-\], got '1.0'"):
        check_bounds(TABLE, Rates(gain='1.0'), MyError)  # the row's default says: a number
    assert '| `rate_hz` | `100.0` | (0.0, 10000.0] |' in markdown_table(TABLE)


@dataclass(frozen=True)
class Mode:
    mode: str = 'fast'
    gain: float = 1.0


MODE_TABLE = (ParamSpec('mode', 'fast', 'Mode.', choices=('fast', 'exact')),
              ParamSpec('gain', 1.0, 'Gain.', '', -1.0, 1.0))


def test_a_table_row_states_its_choices_and_check_table_holds_a_config_to_them() -> None:
    assert MODE_TABLE[0].constraints == 'one of fast, exact'
    assert "| `mode` | `'fast'` | one of fast, exact |" in markdown_table(MODE_TABLE)
    assert ParamSpec('mode', 'a', 'Mode.', choices=('a',), constraints='a only').constraints \
        == 'a only'
    check_table(MODE_TABLE, Mode(mode='exact'), MyError)
    with pytest.raises(MyError, match=r"^mode must be one of \('fast', 'exact'\), got 'slow'"):
        check_table(MODE_TABLE, Mode(mode='slow'), MyError)
    with pytest.raises(MyError, match=r'^gain must be in \[-1.0, 1.0\] \[-\], got 2.0'):
        check_table(MODE_TABLE, Mode(gain=2.0), MyError)


@dataclass(frozen=True)
class Design:
    kind: str = 'zv'
    frequencies_hz: tuple[float, ...] = (1.0, 2.0)


def test_table_mismatches_names_every_disagreement_with_the_fields() -> None:
    good = (ParamSpec('kind', 'zv', 'Kind.'), ParamSpec('frequencies_hz', (1.0, 2.0), 'F.'))
    assert table_mismatches(good, Design) == []
    assert table_mismatches(TABLE, Rates) == []
    reordered = table_mismatches(good[::-1], Design)
    assert len(reordered) == 1 and reordered[0].startswith("names ['frequencies_hz', 'kind']")
    assert table_mismatches(good[:1], Design)[0].startswith('names')
    other = (good[0], ParamSpec('frequencies_hz', (1.0, 3.0), 'F.'))
    assert table_mismatches(other, Design) == \
        ['frequencies_hz: default (1.0, 3.0), the field (1.0, 2.0)']
    ints = (good[0], ParamSpec('frequencies_hz', (1, 2), 'F.'))  # equal, but integers
    assert table_mismatches(ints, Design) == ['frequencies_hz: default (1, 2) is not of floats']
    assert table_mismatches((ParamSpec('kind', 'zv', ''), good[1]), Design) == \
        ['kind: no description']
    assert table_mismatches((ParamSpec('rate_hz', 100, 'Rate.'), TABLE[1]), Rates) == \
        ['rate_hz: default 100, the field 100.0']


def test_name_lists_split_on_commas_and_spaces_and_name_each_once() -> None:
    assert name_list(' axial,wrist  elbow ,') == ('axial', 'wrist', 'elbow')
    assert name_list('') == ()
    assert checked_name_list('joints', 'a, b', 'joint', MyError) == 'a, b'
    with pytest.raises(MyError, match=r"^joints must name each joint once, got 'a' twice"):
        checked_name_list('joints', 'a b a', 'joint', MyError)
    with pytest.raises(MyError, match=r'^joints must be a string of joint names, got'):
        checked_name_list('joints', ['a'], 'joint', MyError)
    # the first repeated name of a long list, shown in its first 40 characters
    long = 'x' * 100
    names = ' '.join([*(f'a{i}' for i in range(50_000)), long, 'a7', long])
    with pytest.raises(MyError, match=r"^joints must name each joint once, got 'a7' twice$"):
        checked_name_list('joints', names, 'joint', MyError)
    with pytest.raises(MyError, match=rf"^joints must name each joint once, got '{'x' * 40}"
                                      r"\.\.\.' twice$"):
        checked_name_list('joints', f'{long} b {long}', 'joint', MyError)


def test_overrides_keep_every_string_a_string() -> None:
    """rcl reads ``-p name:=value`` as YAML: a string that reads as a number stays a string."""
    from flexlink_common.param_table import override_args

    args = override_args({'output_dir': '123', 'topics': "a: b {x} it's", 'rate': 2.0,
                          'moves': 3, 'on': True, 'freqs': (1.0, 2)})
    assert args == ['-p', "output_dir:='123'", '-p', "topics:='a: b {x} it''s'",
                    '-p', 'rate:=2.0', '-p', 'moves:=3', '-p', 'on:=true',
                    '-p', 'freqs:=[1.0, 2.0]']


def test_a_message_lists_few_names_each_short() -> None:
    from flexlink_common.validation import listed_names

    assert listed_names(['a', 'b']) == "['a', 'b']"
    names = [f'joint_{i}' for i in range(5000)]
    assert listed_names(names) == f'{names[:8]} and 4992 more'
    assert listed_names(['z' * 50]) == f"['{'z' * 40}...']"
