"""Shaper parameters for shaper_node from what a run showed (pure).

The fork's first frequency moves while it accelerates (Shin & Rhim 2015, sec. 3, Fig. 4), so
a shaper must leave little vibration over the whole range of frequencies seen in a run, not
only at one. The paper's argument for the two-hump EI shaper (sec. 4) is exactly that: its
insensitivity band covers the range where ZV's does not. `recommend` makes that choice for any
run, and prefers the shortest shaper that suffices, because each shaper delays every move by its
duration:

1. Per mode, the range [f_lo, f_hi] [Hz] of natural frequencies seen in the run
   (`mode_ranges`: the link_state / model range, scaled to the frequency identified from the
   free decay when there is one, since the identification measures the real fork).
2. For each candidate type, the insensitivity band of its design (where the residual vibration
   stays <= the tolerance, `flexlink_shaper.sensitivity.insensitivity_range` through
   `insensitivity_band_hz`) is a ratio band [r_lo, r_hi] around the design frequency, the same
   at any frequency (the residual depends on ω t only). It covers the range if
   f_hi / f_lo <= r_hi / r_lo. The design frequency is then chosen among those whose band
   holds the range, f_d in [f_hi / r_hi, f_lo / r_lo], to minimise the worst residual over the
   range (minimax; a single frequency gets its exact zero, a wide range sits deepest inside
   the band).
3. Among the types that cover every mode's range, the one with the shortest duration wins
   (ties: the smaller worst-case residual). If none covers, the smallest worst-case residual.

`params_yaml` renders the result as a parameter file for shaper_node in any namespace
(``--params-file`` or ``ros2 param load``), through `flexlink_shaper.config.params_yaml` (one
source of truth for the names, descriptions and units).
"""

import dataclasses
import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from flexlink_shaper.config import ShaperConfig
from flexlink_shaper.config import params_yaml as config_params_yaml
from flexlink_shaper.errors import ShaperConfigError
from flexlink_shaper.sensitivity import residual_vibration
from flexlink_shaper.shapers import (
    SHAPER_TABLE,
    Shaper,
    ShaperType,
    design_multimode,
    design_shaper,
    insensitivity_band_hz,
)
from scipy.optimize import minimize_scalar

from flexlink_tools.analysis import IdentifiedMode
from flexlink_tools.errors import AnalysisError

#: Types `recommend` chooses from: every design of the core except the bypass.
CANDIDATE_TYPES: tuple[ShaperType, ...] = tuple(t for t in ShaperType if t is not ShaperType.NONE)
#: Residual vibration tolerated over the range, relative to no shaping [-]: the customary 5 %
#: of Singhose, Seering & Singer (1994, "Residual vibration reduction using vector diagrams
#: to generate shaping inputs") that the EI shaper was designed for.
DEFAULT_TOLERANCE = 0.05
#: An identified mode belongs to a model mode if their frequencies differ by less than this [-].
MATCH_RTOL = 0.25
#: Points per mode at which the worst residual over its range is evaluated [-].
_RANGE_POINTS = 201
#: Durations closer than this are a tie [s].
_TIE_S = 1e-9
#: Design frequencies tried before the refinement [-], and the widest search (ratio) [-].
_SEARCH_POINTS = 41
_SEARCH_SPAN = 4.0


@dataclass(frozen=True)
class ModeRange:
    """Frequencies one mode went through in a run.

    Attributes
    ----------
    low_hz, high_hz : float
        Lowest and highest natural frequency [Hz], 0 < low <= high.
    damping_ratio : float
        Damping ratio of the mode [-], 0 <= ζ < 1.
    source : str
        Where the range comes from, in words (for the explanation).

    Raises
    ------
    AnalysisError
        If a value is not finite or out of range.
    """

    low_hz: float
    high_hz: float
    damping_ratio: float = 0.0
    source: str = ''

    def __post_init__(self) -> None:
        if not (math.isfinite(self.low_hz) and math.isfinite(self.high_hz)
                and 0.0 < self.low_hz <= self.high_hz):
            msg = (f'frequency range must satisfy 0 < low_hz <= high_hz [Hz], got '
                   f'{self.low_hz!r} to {self.high_hz!r}')
            raise AnalysisError(msg)
        if not (math.isfinite(self.damping_ratio) and 0.0 <= self.damping_ratio < 1.0):
            msg = f'damping_ratio must be in [0, 1) [-], got {self.damping_ratio!r}'
            raise AnalysisError(msg)

    @property
    def spread(self) -> float:
        """Return high_hz / low_hz [-]: 1 for a fixed frequency."""
        return self.high_hz / self.low_hz


@dataclass(frozen=True)
class Candidate:
    """One shaper type, designed for the ranges.

    Attributes
    ----------
    shaper_type : ShaperType
        The type.
    frequencies_hz : tuple of float
        Design frequency per mode [Hz].
    damping_ratios : tuple of float
        Design damping ratio per mode [-] (the mode's, capped at the type's limit).
    band_ratios : tuple of (float, float)
        Insensitivity band per mode as (r_lo, r_hi) of the design frequency [-]; NaN if empty.
    covers : bool
        True if every mode's band contains its whole range.
    worst_residual : float
        Largest residual vibration of the multi-mode shaper over all ranges [-].
    duration_s : float
        Shaper duration [s]: the delay it adds to every move.
    """

    shaper_type: ShaperType
    frequencies_hz: tuple[float, ...]
    damping_ratios: tuple[float, ...]
    band_ratios: tuple[tuple[float, float], ...]
    covers: bool
    worst_residual: float
    duration_s: float


@dataclass(frozen=True)
class Recommendation:
    """The chosen shaper, the alternatives and why.

    Attributes
    ----------
    choice : Candidate
        The chosen design.
    tolerance : float
        Residual tolerance used [-]; also the EI family's V.
    ranges : tuple of ModeRange
        The ranges designed for.
    candidates : tuple of Candidate
        Every type considered, shortest first.
    explanation : str
        Why, in plain words.
    """

    choice: Candidate
    tolerance: float
    ranges: tuple[ModeRange, ...]
    candidates: tuple[Candidate, ...]
    explanation: str


def mode_ranges(
    seen_ranges_hz: Sequence[tuple[float, float]],
    final_frequencies_hz: Sequence[float],
    identified: Sequence[IdentifiedMode],
    n_modes: int,
) -> tuple[ModeRange, ...]:
    """Combine the frequency range seen in a run with the modes identified from its decay.

    For each of the first `n_modes` modes: if an identified mode lies within `MATCH_RTOL` of
    the mode's final frequency (the one reported where the decay was identified), the seen
    range is scaled by identified / final (the model's shape of the range, the real fork's
    level) and the identified damping is used; otherwise the seen range with damping 0. With
    no seen ranges (a record without natural frequencies), each identified mode is a range of
    one frequency.

    Parameters
    ----------
    seen_ranges_hz : sequence of (float, float)
        Per mode, min and max natural frequency over the run [Hz]; may be empty.
    final_frequencies_hz : sequence of float
        Per mode, the natural frequency at the end of the run [Hz]; same length.
    identified : sequence of IdentifiedMode
        Modes identified from the free decay.
    n_modes : int
        How many modes to shape, >= 1.

    Returns
    -------
    tuple of ModeRange
        At most `n_modes` ranges, ascending.

    Raises
    ------
    AnalysisError
        If there is neither a seen range nor an identified mode.
    """
    if n_modes < 1:
        msg = f'n_modes must be >= 1, got {n_modes!r}'
        raise AnalysisError(msg)
    if not seen_ranges_hz:
        if not identified:
            msg = 'no frequency information: the run has no natural frequencies and no ' \
                  'mode was identified from its free vibration'
            raise AnalysisError(msg)
        return tuple(ModeRange(m.frequency_hz, m.frequency_hz, m.damping_ratio, 'identified')
                     for m in sorted(identified, key=lambda m: m.frequency_hz)[:n_modes])
    out = []
    for (low_hz, high_hz), final_hz in list(zip(seen_ranges_hz, final_frequencies_hz,
                                                strict=True))[:n_modes]:
        match = [m for m in identified if abs(m.frequency_hz / final_hz - 1.0) < MATCH_RTOL]
        if match:
            mode = min(match, key=lambda m: abs(m.frequency_hz - final_hz))
            scale = mode.frequency_hz / final_hz
            out.append(ModeRange(low_hz * scale, high_hz * scale, mode.damping_ratio,
                                 f'run range scaled by the identified {mode.frequency_hz:.4g} '
                                 f'Hz / reported {final_hz:.4g} Hz'))
        else:
            out.append(ModeRange(low_hz, high_hz, 0.0, 'run range (not identified)'))
    return tuple(out)


def _design_frequency_hz(
    unit: Shaper, mode: ModeRange, band: tuple[float, float]
) -> float:
    """Return the design frequency [Hz] that minimises the worst residual over `mode`'s range.

    `unit` is the design at 1 Hz; at f_d its times scale by 1 / f_d. The search runs over the
    design frequencies whose band covers the range, [f_hi / r_hi, f_lo / r_lo], or over the
    range itself if none does: a grid, then a bounded Brent refinement around its best point.
    """
    grid_hz = np.linspace(mode.low_hz, mode.high_hz, _RANGE_POINTS)

    def worst(design_hz: float) -> float:
        return float(np.max(residual_vibration(unit.amplitudes, unit.times_s / design_hz,
                                               grid_hz, mode.damping_ratio)))

    r_lo, r_hi = band
    if math.isnan(r_lo) or mode.spread > r_hi / r_lo:
        low, high = mode.low_hz, mode.high_hz
    else:
        low, high = mode.high_hz / r_hi, mode.low_hz / r_lo  # r_hi = inf: low = 0
        low = max(low, high / _SEARCH_SPAN)
    if high <= low:
        return low
    trial = np.geomspace(low, high, _SEARCH_POINTS)
    best = int(np.argmin([worst(float(f)) for f in trial]))
    bracket = (float(trial[max(best - 1, 0)]), float(trial[min(best + 1, trial.size - 1)]))
    found = minimize_scalar(worst, bounds=bracket, method='bounded',
                            options={'xatol': 1e-9 * bracket[1]})
    return float(found.x) if worst(float(found.x)) <= worst(float(trial[best])) \
        else float(trial[best])


def _design(
    shaper_type: ShaperType, ranges: Sequence[ModeRange], tolerance: float
) -> Candidate:
    """Design `shaper_type` for `ranges` (minimax design frequency, see the module docstring).

    Raises
    ------
    ShaperConfigError
        If the type cannot be designed at this tolerance (EI family's V range).
    """
    limit = SHAPER_TABLE[shaper_type].max_damping_ratio
    freqs, zetas, bands = [], [], []
    for mode in ranges:
        zeta = min(mode.damping_ratio, limit)
        unit = design_shaper(shaper_type, 1.0, zeta, tolerance)
        band = insensitivity_band_hz(unit, 1.0, zeta, tolerance)
        bands.append(band)
        freqs.append(_design_frequency_hz(unit, mode, band))
        zetas.append(zeta)
    covers = all(not math.isnan(lo) and m.spread <= hi / lo
                 for (lo, hi), m in zip(bands, ranges, strict=True))
    shaper = design_multimode(shaper_type, freqs, zetas, tolerance)
    worst = max(float(np.max(shaper.residual(np.linspace(m.low_hz, m.high_hz, _RANGE_POINTS),
                                             m.damping_ratio)))
                for m in ranges)
    return Candidate(shaper_type, tuple(freqs), tuple(zetas), tuple(bands), covers, worst,
                     shaper.duration_s)


def recommend(
    ranges: Sequence[ModeRange],
    tolerance: float = DEFAULT_TOLERANCE,
    types: Sequence[ShaperType] = CANDIDATE_TYPES,
) -> Recommendation:
    """Choose the shortest shaper whose insensitivity band covers every mode's range.

    Parameters
    ----------
    ranges : sequence of ModeRange
        Frequencies each mode went through, at least one.
    tolerance : float, optional
        Residual vibration allowed over the ranges [-], 0 < V < 1 (also the EI family's V);
        default `DEFAULT_TOLERANCE`.
    types : sequence of ShaperType, optional
        Types to choose from; default `CANDIDATE_TYPES`. Types that cannot be designed at
        `tolerance` (the EI family's V limits) are skipped.

    Returns
    -------
    Recommendation

    Raises
    ------
    AnalysisError
        If `ranges` is empty, `tolerance` is not in (0, 1), or no type can be designed.
    """
    if not ranges:
        msg = 'ranges must hold at least one mode'
        raise AnalysisError(msg)
    if not (math.isfinite(tolerance) and 0.0 < tolerance < 1.0):
        msg = f'tolerance must be in (0, 1) [-], got {tolerance!r}'
        raise AnalysisError(msg)
    candidates = []
    for shaper_type in types:
        try:
            candidates.append(_design(shaper_type, ranges, tolerance))
        except ShaperConfigError:
            continue  # e.g. EI2 at V > 0.1: not available at this tolerance
    if not candidates:
        msg = f'no shaper type can be designed at tolerance {tolerance!r}'
        raise AnalysisError(msg)
    candidates.sort(key=lambda c: (round(c.duration_s / _TIE_S), c.worst_residual))
    covering = [c for c in candidates if c.covers]
    choice = covering[0] if covering else min(candidates, key=lambda c: c.worst_residual)
    return Recommendation(choice, tolerance, tuple(ranges), tuple(candidates),
                          _explain(choice, tuple(ranges), tolerance, candidates))


def _explain(
    choice: Candidate, ranges: tuple[ModeRange, ...], tolerance: float,
    candidates: Sequence[Candidate],
) -> str:
    """Say in plain words what the run showed, what was chosen and why."""
    seen = '; '.join(
        f'mode {i + 1} between {m.low_hz:.4g} and {m.high_hz:.4g} Hz '
        f'(spread {100.0 * (m.spread - 1.0):.2g} %, damping ratio {m.damping_ratio:.3g}; '
        f'{m.source})' for i, m in enumerate(ranges))
    name = choice.shaper_type.value.upper()
    freqs = ', '.join(f'{f:.4g}' for f in choice.frequencies_hz)
    r_lo, r_hi = choice.band_ratios[0]
    lines = [f'In this run the natural frequencies moved: {seen}.']
    if choice.covers:
        others = [c for c in candidates if c is not choice and c.covers]
        narrower = [c for c in candidates if not c.covers and c.duration_s < choice.duration_s]
        lines.append(
            f'Chosen: {name} at {freqs} Hz. Its insensitivity band, where it leaves at most '
            f'{100.0 * tolerance:.3g} % of the unshaped vibration, spans '
            f'{100.0 * (1.0 - r_lo):.3g} % below to {100.0 * (r_hi - 1.0):.3g} % above the '
            f'design frequency, wide enough for the whole range (worst residual '
            f'{100.0 * choice.worst_residual:.2g} %), and it delays each move by '
            f'{choice.duration_s:.3g} s, the shortest of the shapers that cover it.')
        if narrower:
            lines.append('Shorter shapers would leave more at the ends of the range: '
                         + ', '.join(f'{c.shaper_type.value.upper()} '
                                     f'{100.0 * c.worst_residual:.2g} %' for c in narrower)
                         + '.')
        if others:
            lines.append('Longer ones would add delay for nothing: '
                         + ', '.join(f'{c.shaper_type.value.upper()} {c.duration_s:.3g} s'
                                     for c in others) + '.')
    else:
        lines.append(
            f'No shaper covers the whole range at {100.0 * tolerance:.3g} %. {name} at {freqs} '
            f'Hz comes closest: it leaves up to {100.0 * choice.worst_residual:.2g} % of the '
            f'unshaped vibration at the ends of the range and delays each move by '
            f'{choice.duration_s:.3g} s. Allow a larger tolerance, or move with less '
            'acceleration so the frequency moves less.')
    return '\n'.join(lines)


def shaper_config(recommendation: Recommendation) -> ShaperConfig:
    """Return the validated shaper_node configuration of a recommendation.

    ``max_delay_s`` is raised to the next whole second above the duration if the default
    would refuse the shaper.

    Raises
    ------
    ShaperConfigError
        If the node's configuration refuses the design (should not happen for a design the
        core produced).
    """
    choice = recommendation.choice
    default = ShaperConfig()
    changes: dict[str, object] = {
        'shaper_type': choice.shaper_type.value,
        'frequencies_hz': choice.frequencies_hz,
        'damping_ratios': choice.damping_ratios,
        'vibration_tolerance': recommendation.tolerance,
    }
    if choice.duration_s > default.max_delay_s:
        changes['max_delay_s'] = float(math.ceil(choice.duration_s))
    return dataclasses.replace(default, **changes)  # type: ignore[arg-type]


def params_yaml(recommendation: Recommendation) -> str:
    """Render a parameter file for shaper_node with the recommended parameters.

    Every parameter of `flexlink_shaper.config.PARAMS` is written, the recommended ones as
    their new values, the others at their defaults (`flexlink_shaper.config.params_yaml`).

    Raises
    ------
    ShaperConfigError
        If the node's configuration refuses the design.
    """
    return config_params_yaml(shaper_config(recommendation))
