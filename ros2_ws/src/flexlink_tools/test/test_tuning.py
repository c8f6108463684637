"""tuning: the shortest shaper whose band covers the frequencies a run went through."""

import numpy as np
import pytest
import yaml
from flexlink_shaper.config import PARAMS, config_from_params
from flexlink_shaper.sensitivity import residual_vibration
from flexlink_shaper.shapers import ShaperType, design_multimode
from flexlink_sim.beam import BeamModel, BeamSpec
from flexlink_tools.analysis import IdentifiedMode
from flexlink_tools.errors import AnalysisError
from flexlink_tools.profiles import Profile, ProfileKind
from flexlink_tools.simulation import run_pipeline
from flexlink_tools.tuning import (
    UNCERTAINTY_SIGMAS,
    ModeRange,
    measured_ranges,
    mode_ranges,
    params_yaml,
    recommend,
    score_table,
    shaper_config,
)

FIG7 = Profile(ProfileKind.RAMP_HOLD, 10.576, ramp_s=1.0)


@pytest.fixture(scope='module')
def model() -> BeamModel:
    return BeamModel(BeamSpec(kappa=0.10))


def model_ranges(model, accel_mps2):
    base = model.base_frequencies_hz
    final = model.natural_frequencies_hz(accel_mps2)
    return mode_ranges(list(zip(final, base, strict=True)), final, [], n_modes=2)


def worst_residual(rec):
    c = rec.choice
    shaper = design_multimode(c.shaper_type, c.frequencies_hz, c.damping_ratios, rec.tolerance)
    return max(float(np.max(residual_vibration(shaper.amplitudes, shaper.times_s,
                                               np.linspace(m.low_hz, m.high_hz, 101),
                                               m.damping_ratio)))
               for m in rec.ranges)


def test_a_fixed_frequency_gets_zv_at_that_frequency():
    rec = recommend([ModeRange(1.2, 1.2, 0.01)])
    assert rec.choice.shaper_type is ShaperType.ZV
    assert rec.choice.frequencies_hz == pytest.approx((1.2,), rel=1e-6)
    assert rec.choice.covers
    assert rec.choice.worst_residual < 1e-5
    assert 'ZV' in rec.explanation and 'shortest' in rec.explanation


def test_a_wide_range_gets_a_robust_shaper_that_covers_it(model):
    accel = 0.5 * model.critical_accel_mps2
    rec = recommend(model_ranges(model, accel))
    assert rec.ranges[0].spread > 1.25
    assert rec.choice.shaper_type not in (ShaperType.ZV, ShaperType.MZV)
    assert rec.choice.covers
    assert worst_residual(rec) <= rec.tolerance * (1 + 1e-6)  # checked independently
    zv = next(c for c in rec.candidates if c.shaper_type is ShaperType.ZV)
    assert not zv.covers and zv.worst_residual > rec.tolerance
    assert all(c.duration_s >= rec.choice.duration_s - 1e-9
               for c in rec.candidates if c.covers)


def test_fig7_at_the_papers_tolerance_needs_more_than_one_ei_hump(model):
    """Shin & Rhim: V = 0.001, frequency 0.9436 to 1 of the base: a two-hump EI covers it."""
    rec = recommend(model_ranges(model, FIG7.accel_mps2), tolerance=0.001)
    by_type = {c.shaper_type: c for c in rec.candidates}
    assert not by_type[ShaperType.ZV].covers
    assert not by_type[ShaperType.EI].covers
    assert by_type[ShaperType.EI2].covers
    # ZVDD is as long as EI2 (1.5 periods) and, over this narrow range, leaves even less
    assert rec.choice.shaper_type in (ShaperType.EI2, ShaperType.ZVDD)
    assert rec.choice.duration_s <= by_type[ShaperType.EI2].duration_s + 1e-9
    assert worst_residual(rec) <= 0.001 * (1 + 1e-6)


def test_fig7_at_five_percent_a_centred_zv_beats_zv_at_the_base_frequency(model):
    """ZV's 5 % band (+-3.2 %) just holds the 6 % spread when centred on it."""
    rec = recommend(model_ranges(model, FIG7.accel_mps2))
    assert rec.choice.shaper_type is ShaperType.ZV
    c = rec.choice
    tuned = design_multimode('zv', c.frequencies_hz, c.damping_ratios)
    base = design_multimode('zv', model.base_frequencies_hz)
    none = run_pipeline(model, FIG7).residual_p2p_m
    tuned_residual = run_pipeline(model, FIG7, tuned).residual_p2p_m
    assert tuned_residual < run_pipeline(model, FIG7, base).residual_p2p_m
    assert tuned_residual <= 0.05 * none


def test_an_impossible_range_gets_the_closest_and_says_so():
    rec = recommend([ModeRange(1.0, 5.0)])
    assert not rec.choice.covers
    assert rec.choice.worst_residual == min(c.worst_residual for c in rec.candidates)
    assert 'No shaper covers' in rec.explanation


def test_tolerances_beyond_the_ei_family_skip_it():
    rec = recommend([ModeRange(1.0, 1.5)], tolerance=0.15)
    types = {c.shaper_type for c in rec.candidates}
    assert ShaperType.EI in types and ShaperType.EI2 not in types
    for bad in (0.0, 1.0, float('nan')):
        with pytest.raises(AnalysisError, match=r'^tolerance'):
            recommend([ModeRange(1.0, 1.5)], tolerance=bad)
    with pytest.raises(AnalysisError):
        recommend([])


def test_identified_modes_rescale_the_seen_range():
    seen = [(0.9, 1.0), (6.0, 6.2)]
    final = [0.9, 6.0]
    found = [IdentifiedMode(0.99 * 0.9, 0.02, 1e-3, 1e-4, 1e-3)]
    first, second = mode_ranges(seen, final, found, n_modes=2)
    assert (first.low_hz, first.high_hz) == pytest.approx((0.99 * 0.9, 0.99 * 1.0))
    assert first.damping_ratio == 0.02 and 'identified' in first.source
    assert (second.low_hz, second.high_hz, second.damping_ratio) == (6.0, 6.2, 0.0)
    assert len(mode_ranges(seen, final, found, n_modes=1)) == 1
    (only,) = mode_ranges([], [], found, n_modes=2)
    assert only.low_hz == only.high_hz == pytest.approx(0.891)
    with pytest.raises(AnalysisError, match='no frequency information'):
        mode_ranges([], [], [], n_modes=1)
    with pytest.raises(AnalysisError, match=r'^frequency range'):
        ModeRange(2.0, 1.0)


def test_yaml_is_a_valid_params_file_for_shaper_node(model):
    rec = recommend(model_ranges(model, FIG7.accel_mps2), tolerance=0.001)
    document = yaml.safe_load(params_yaml(rec))
    params = document['/**']['ros__parameters']
    # a file for a running node (ros2 param load): no read-only entry at its default
    assert list(params) == [spec.name for spec in PARAMS if not spec.read_only]
    config = config_from_params(params)
    assert config == shaper_config(rec)
    assert config.shaper_type == rec.choice.shaper_type.value
    assert config.frequencies_hz == pytest.approx(rec.choice.frequencies_hz, rel=1e-15)
    assert config.vibration_tolerance == 0.001
    assert all(isinstance(v, float) for v in params['frequencies_hz'] + params['damping_ratios'])


def test_a_long_shaper_raises_max_delay_so_the_node_accepts_it():
    rec = recommend([ModeRange(0.15, 0.3)])  # slow and wide: a long robust shaper
    assert rec.choice.duration_s > 5.0
    params = yaml.safe_load(params_yaml(rec))['/**']['ros__parameters']
    assert params['max_delay_s'] >= rec.choice.duration_s
    assert isinstance(params['max_delay_s'], float)
    config_from_params(params)


def test_the_identification_uncertainty_widens_what_is_scored():
    """ZV's 5 % band is +-3.2 %: a fixed 1.46 Hz gets ZV, +-2 sigma of 2 % needs more."""
    sure = recommend([ModeRange(1.46, 1.46, 0.01)])
    unsure = recommend([ModeRange(1.46, 1.46, 0.01, frequency_std_hz=0.02 * 1.46)])
    assert sure.choice.shaper_type is ShaperType.ZV
    assert unsure.choice.shaper_type is not ShaperType.ZV and unsure.choice.covers
    zv = next(c for c in unsure.candidates if c.shaper_type is ShaperType.ZV)
    assert not zv.covers
    # checked independently over the widened range
    margin = UNCERTAINTY_SIGMAS * 0.02 * 1.46
    shaper = design_multimode(unsure.choice.shaper_type, unsure.choice.frequencies_hz,
                              unsure.choice.damping_ratios, unsure.tolerance)
    grid = np.linspace(1.46 - margin, 1.46 + margin, 101)
    assert float(np.max(residual_vibration(shaper.amplitudes, shaper.times_s, grid, 0.01))) \
        <= unsure.tolerance * 1.001


def test_the_residual_is_pessimised_over_the_damping_interval():
    plain = recommend([ModeRange(1.0, 1.0, 0.05)], types=[ShaperType.ZV])
    unsure = recommend([ModeRange(1.0, 1.0, 0.05, damping_std=0.02)], types=[ShaperType.ZV])
    assert unsure.choice.damping_ratios == plain.choice.damping_ratios == (0.05,)  # designed at
    zv = design_multimode('zv', [1.0], [0.05])
    worst = max(float(residual_vibration(zv.amplitudes, zv.times_s, 1.0, zeta))
                for zeta in (0.01, 0.09))  # the ends of 0.05 +- 2 sigma
    assert unsure.choice.worst_residual == pytest.approx(worst, rel=1e-6)
    assert plain.choice.worst_residual < 1e-6 < unsure.choice.worst_residual


def test_scores_weigh_delay_against_the_residual_and_the_table_shows_the_choice():
    rec = recommend([ModeRange(1.2, 1.3, 0.01, frequency_std_hz=0.005)])
    for c in rec.candidates:
        assert c.score_s == pytest.approx(c.duration_s * max(1.0, c.worst_residual
                                                             / rec.tolerance))
    table = score_table(rec).splitlines()
    assert len(table) == len(rec.candidates) + 1
    chosen = [row for row in table if row.endswith('<- chosen')]
    assert len(chosen) == 1 and chosen[0].startswith(rec.choice.shaper_type.value.upper())
    assert rec.choice.score_s == min(c.score_s for c in rec.candidates if c.covers)
    assert 'standard errors' in rec.explanation


def test_measured_ranges_design_only_for_identified_modes():
    seen, final = [(0.9, 1.0), (6.0, 6.2)], [0.9, 6.0]
    found = [IdentifiedMode(0.891, 0.02, 1e-3, 1e-4, 1e-3)]
    ranges, notes = measured_ranges(seen, final, found, n_modes=2)
    assert len(ranges) == 1 and ranges[0].low_hz == pytest.approx(0.891)
    assert ranges[0].frequency_std_hz == pytest.approx(1e-4 * 0.99)
    assert len(notes) == 1 and 'mode 2 (reported 6 Hz) was not identified' in notes[0]
    with pytest.raises(AnalysisError, match=r'no mode identified .*\(pure noise\).*--use-'):
        measured_ranges(seen, final, [], n_modes=2, why_not='pure noise')
    with pytest.raises(AnalysisError, match='match none of the reported'):
        measured_ranges(seen, final, [IdentifiedMode(3.0, 0.02, 1e-3, 1e-4, 1e-3)], 2)


def test_a_drifting_mode_is_its_whole_range():
    drifting = IdentifiedMode(1.4745, 0.01, 4e-3, 2e-4, 1e-4, drift_hz_per_s=0.003,
                              drift_std_hz_per_s=1e-4, span_s=10.0, drift_counted=True)
    (only,) = mode_ranges([], [], [drifting], n_modes=1)
    assert (only.low_hz, only.high_hz) == pytest.approx((1.4595, 1.4895))
    assert only.frequency_std_hz == pytest.approx(np.hypot(2e-4, 5e-4))
    (joined,), _ = measured_ranges([(1.6, 1.61)], [1.61], [drifting], 1)
    scale = 1.4745 / 1.61
    assert joined.low_hz == pytest.approx(min(1.6 * scale, 1.4595))
    assert joined.high_hz == pytest.approx(max(1.61 * scale, 1.4895))
    assert 'drifting' in joined.source
