"""The sweep's figure: each shaper's residual and delay relative to EI2, on synthetic rows."""

import math

import numpy as np
import pytest

PNG_MAGIC = b'\x89PNG\r\n\x1a\n'


@pytest.fixture(scope='module')
def sweep(script_module):
    return script_module('sweep_schedule')


@pytest.fixture(scope='module')
def rows(sweep) -> list[dict]:
    """One row per cell of the sweep's grid, residuals [m] and delays [s] drawn at random."""
    rng = np.random.default_rng(6)
    out = []
    for profile, payload, accel in sweep.grid_labels()[0]:
        for ramp_s in sweep.RAMPS_S:
            residual_m = {c: float(10.0 ** rng.uniform(-6.0, -3.0)) for c in sweep.COLUMNS}
            delay_s = {c: float(rng.uniform(0.2, 2.0)) for c in sweep.COLUMNS}
            delay_s['none'] = 0.0
            row = {'profile': profile, 'ramp_s': ramp_s, 'accel_fraction': accel,
                   'payload_fraction': payload, 'residual_m': residual_m, 'delay_s': delay_s}
            row['goal'] = all(sweep.goal_parts(residual_m, delay_s, 'sched ZV'))
            row['goal_mode1'] = all(sweep.goal_parts(residual_m, delay_s, 'sched ZV1'))
            out.append(row)
    return out


def test_ratios_are_each_row_over_its_ei2(sweep, rows) -> None:
    delay, residual = sweep.relative_to_ei2(rows, 'sched ZV')
    for r, d, x in zip(rows, delay, residual, strict=True):
        assert d == pytest.approx(r['delay_s']['sched ZV'] / r['delay_s']['EI2'], rel=1e-12)
        assert x == pytest.approx(r['residual_m']['sched ZV'] / r['residual_m']['EI2'],
                                  rel=1e-12)
    assert sweep.relative_to_ei2(rows, 'EI2') == ([1.0] * len(rows), [1.0] * len(rows))


def test_goal_parts_are_the_regions_bounds(sweep) -> None:
    residual = {'ZV': 1e-3, 'EI2': 1e-5, 'x': 2e-5}
    delay = {'EI2': 1.2, 'x': 0.4}
    assert sweep.goal_parts(residual, delay, 'x') == (True, True, True)  # 2x, a third: in
    assert sweep.goal_parts({**residual, 'x': 2.01e-5}, delay, 'x')[1] is False
    assert sweep.goal_parts(residual, {**delay, 'x': 0.401}, 'x')[2] is False
    assert sweep.goal_parts({**residual, 'ZV': 1e-5}, delay, 'x')[0] is False


def test_the_figure_plots_those_ratios(sweep, rows) -> None:
    figure = sweep.draw_sweep(rows)
    try:
        scatter = figure.axes[0]
        assert scatter.get_yscale() == 'log' and 'EI2' in scatter.get_xlabel()
        points = scatter.collections[:len(sweep.SCATTER)]
        for column, collection in zip(sweep.SCATTER, points, strict=True):
            delay, residual = sweep.relative_to_ei2(rows, column)
            np.testing.assert_allclose(collection.get_offsets(),
                                       np.column_stack([delay, residual]), rtol=1e-12)
            inside = sum(sweep.goal_parts(r['residual_m'], r['delay_s'], column)[1:]
                         == (True, True) for r in rows)
            assert f'{inside} of {len(rows)} in the goal region' in collection.get_label()
        moves, ramps = sweep.grid_labels()
        for axes, column in zip(figure.axes[1:], sweep.HEATMAPS, strict=False):
            cells = axes.get_images()[0].get_array()
            assert cells.shape == (len(moves), len(ramps))
            for r in rows:
                i = moves.index((r['profile'], r['payload_fraction'], r['accel_fraction']))
                j = ramps.index(r['ramp_s'])
                ratio = r['residual_m'][column] / r['residual_m']['EI2']
                assert cells[i, j] == pytest.approx(math.log10(ratio), rel=1e-12)
            framed = sum(1 for patch in axes.patches if not patch.get_fill())
            assert framed == sum(r[sweep.HEATMAPS[column]] for r in rows)
    finally:
        from matplotlib import pyplot as plt
        plt.close(figure)


def test_plot_sweep_writes_a_png_also_of_a_part_of_the_grid(sweep, rows, tmp_path) -> None:
    path = tmp_path / 'quick.png'
    sweep.plot_sweep(rows[:4], str(path))  # as --quick: most cells of the heat maps empty
    data = path.read_bytes()
    assert data.startswith(PNG_MAGIC)
    assert len(data) > 50_000  # a scatter and two heat maps, not an empty canvas
