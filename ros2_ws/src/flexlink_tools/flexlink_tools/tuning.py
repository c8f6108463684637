"""Shaper parameters for shaper_node from what a run showed (pure).

The fork's first frequency moves while it accelerates (Shin & Rhim 2015, sec. 3, Fig. 4), so
a shaper must leave little vibration over the whole range of frequencies seen in a run, not
only at one. The paper's argument for the two-hump EI shaper (sec. 4) is exactly that: its
insensitivity band covers the range where ZV's does not. `recommend` makes that choice for any
run, and prefers the shortest shaper that suffices, because each shaper delays every move by its
duration:

1. Per mode, the range [f_lo, f_hi] [Hz] of natural frequencies seen in the run
   (`mode_ranges`: the link_state / model range, scaled to the frequency identified from the
   free decay when there is one, since the identification measures the real fork, and
   widened to the range an identified drift went through), with the identification's
   standard errors of frequency and damping. `measured_ranges` is the strict form ``tune``
   uses: a mode the free decay did not identify is not designed for (unless asked to use the
   reported frequencies), and with no identified mode nothing is.
2. For each candidate type, the insensitivity band of its design (where the residual vibration
   stays <= the tolerance, `flexlink_shaper.sensitivity.insensitivity_range` through
   `insensitivity_band_hz`) is a ratio band [r_lo, r_hi] around the design frequency, the same
   at any frequency (the residual depends on ω t only). It covers the range if
   f_hi / f_lo <= r_hi / r_lo. The design frequency is then chosen among those whose band
   holds the range, f_d in [f_hi / r_hi, f_lo / r_lo], to minimise the worst residual over the
   range (minimax; a single frequency gets its exact zero, a wide range sits deepest inside
   the band).
3. Score (as Klipper's ``calibrate_shaper`` scores vibration against smoothing): the worst
   residual is pessimised over the uncertainty, i.e. taken over [f_lo - k σ_f, f_hi + k σ_f]
   and ζ ± k σ_ζ (k = `UNCERTAINTY_SIGMAS`, about 95 % each), and the design frequency is the
   minimax one over that widened range. A type "covers" if that worst residual stays within
   the tolerance; its score is its delay times max(1, worst / tolerance) [s], so among the
   covering types the shortest wins (ties: the smaller worst-case residual). If none covers,
   the smallest worst-case residual. `score_table` prints the scores.

`params_yaml` renders the result as a parameter file for shaper_node in any namespace
(``--params-file`` or ``ros2 param load``), through `flexlink_shaper.config.params_yaml` (one
source of truth for the names, descriptions and units).
"""

import dataclasses
import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt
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

from flexlink_tools.errors import AnalysisError
from flexlink_tools.identification import IdentifiedMode

FloatArray = npt.NDArray[np.float64]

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
#: Damping ratios per mode at which the worst residual is evaluated, across ζ ± k σ_ζ [-].
_DAMPING_POINTS = 5
#: Standard errors each side of the identified frequency range and damping that the score
#: covers [-] (2: a 95 % interval of a Gaussian estimate).
UNCERTAINTY_SIGMAS = 2.0
#: Relative slack on the tolerance for "covers" [-]: the minimax search's own precision.
_COVER_RTOL = 1e-3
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
    frequency_std_hz : float
        Standard error of the range's ends [Hz], >= 0 (0: exact, e.g. a model's range).
    damping_std : float
        Standard error of `damping_ratio` [-], >= 0.

    Raises
    ------
    AnalysisError
        If a value is not finite or out of range.
    """

    low_hz: float
    high_hz: float
    damping_ratio: float = 0.0
    source: str = ''
    frequency_std_hz: float = 0.0
    damping_std: float = 0.0

    def __post_init__(self) -> None:
        if not (math.isfinite(self.low_hz) and math.isfinite(self.high_hz)
                and 0.0 < self.low_hz <= self.high_hz):
            msg = (f'frequency range must satisfy 0 < low_hz <= high_hz [Hz], got '
                   f'{self.low_hz!r} to {self.high_hz!r}')
            raise AnalysisError(msg)
        if not (math.isfinite(self.damping_ratio) and 0.0 <= self.damping_ratio < 1.0):
            msg = f'damping_ratio must be in [0, 1) [-], got {self.damping_ratio!r}'
            raise AnalysisError(msg)
        for name in ('frequency_std_hz', 'damping_std'):
            value = getattr(self, name)
            if not (math.isfinite(value) and value >= 0.0):
                msg = f'{name} must be finite and >= 0, got {value!r}'
                raise AnalysisError(msg)

    @property
    def spread(self) -> float:
        """Return high_hz / low_hz [-]: 1 for a fixed frequency."""
        return self.high_hz / self.low_hz

    def scored(self) -> 'ModeRange':
        """Return the range widened by `UNCERTAINTY_SIGMAS` standard errors: what is scored."""
        margin_hz = UNCERTAINTY_SIGMAS * self.frequency_std_hz
        return dataclasses.replace(self, low_hz=max(self.low_hz - margin_hz, 0.5 * self.low_hz),
                                   high_hz=self.high_hz + margin_hz, frequency_std_hz=0.0)

    def damping_grid(self) -> FloatArray:
        """Return the damping ratios the score is pessimised over: ζ ± k σ_ζ in [0, 1) [-]."""
        margin = UNCERTAINTY_SIGMAS * self.damping_std
        if margin == 0.0:
            return np.array([self.damping_ratio])
        return np.linspace(max(self.damping_ratio - margin, 0.0),
                           min(self.damping_ratio + margin, 0.99), _DAMPING_POINTS)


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
        Largest residual vibration of the multi-mode shaper over all ranges widened by their
        uncertainty and over each mode's damping interval (`ModeRange.scored`,
        `ModeRange.damping_grid`) [-].
    duration_s : float
        Shaper duration [s]: the delay it adds to every move.
    score_s : float
        ``duration_s * max(1, worst_residual / tolerance)`` [s]: the delay, penalised by how
        far the shaper leaves more than the tolerance; lower is better.
    """

    shaper_type: ShaperType
    frequencies_hz: tuple[float, ...]
    damping_ratios: tuple[float, ...]
    band_ratios: tuple[tuple[float, float], ...]
    covers: bool
    worst_residual: float
    duration_s: float
    score_s: float = math.nan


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


def _identified_range(mode: IdentifiedMode, source: str) -> ModeRange:
    """Return the range an identified mode went through (its drift), with its errors."""
    return ModeRange(mode.frequency_low_hz, mode.frequency_high_hz, mode.damping_ratio,
                     source, mode.range_std_hz, mode.damping_std)


def _drift_words(mode: IdentifiedMode) -> str:
    """Return ', drifting L to H Hz during the free vibration' for a drifting mode, else ''."""
    if not mode.drifts:
        return ''
    return (f', drifting {mode.frequency_low_hz:.4g} to {mode.frequency_high_hz:.4g} Hz during '
            'the free vibration')


def _matched_range(
    low_hz: float, high_hz: float, final_hz: float, mode: IdentifiedMode
) -> ModeRange:
    """Return the seen range scaled by identified / final, joined with the identified drift."""
    scale = mode.frequency_hz / final_hz
    return ModeRange(min(low_hz * scale, mode.frequency_low_hz),
                     max(high_hz * scale, mode.frequency_high_hz), mode.damping_ratio,
                     f'run range scaled by the identified {mode.frequency_hz:.4g} Hz / '
                     f'reported {final_hz:.4g} Hz{_drift_words(mode)}',
                     mode.range_std_hz * scale, mode.damping_std)


def _match(identified: Sequence[IdentifiedMode], final_hz: float) -> IdentifiedMode | None:
    """Return the identified mode within `MATCH_RTOL` of `final_hz` closest to it, or None."""
    match = [m for m in identified if abs(m.frequency_hz / final_hz - 1.0) < MATCH_RTOL]
    return min(match, key=lambda m: abs(m.frequency_hz - final_hz)) if match else None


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
    level), joined with the range the identified mode drifted through, and the identified
    damping and standard errors are used; otherwise the seen range with damping 0 (see
    `measured_ranges` for the form that refuses that). With no seen ranges (a record without
    natural frequencies), each identified mode is the range it went through (one frequency
    without a drift).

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
        return tuple(_identified_range(m, 'identified' + _drift_words(m))
                     for m in sorted(identified, key=lambda m: m.frequency_hz)[:n_modes])
    out = []
    for (low_hz, high_hz), final_hz in list(zip(seen_ranges_hz, final_frequencies_hz,
                                                strict=True))[:n_modes]:
        mode = _match(identified, final_hz)
        if mode is not None:
            out.append(_matched_range(low_hz, high_hz, final_hz, mode))
        else:
            out.append(ModeRange(low_hz, high_hz, 0.0, 'run range (not identified)'))
    return tuple(out)


def measured_ranges(
    seen_ranges_hz: Sequence[tuple[float, float]],
    final_frequencies_hz: Sequence[float],
    identified: Sequence[IdentifiedMode],
    n_modes: int,
    why_not: str = '',
) -> tuple[tuple[ModeRange, ...], tuple[str, ...]]:
    """Return `mode_ranges` of the identified modes only, and a note per mode left out.

    A reported mode that no identified mode matches is not designed for: its frequency would
    come from the model, not from the fork (the note says so). Identified modes are matched
    to the reported ones as `mode_ranges` does; without reported ones they are used as they
    are.

    Parameters
    ----------
    seen_ranges_hz, final_frequencies_hz, identified, n_modes
        As for `mode_ranges`.
    why_not : str, optional
        Why the identification failed, if it did (for the message).

    Returns
    -------
    (tuple of ModeRange, tuple of str)
        The ranges, ascending, at least one; the notes on the reported modes left out.

    Raises
    ------
    AnalysisError
        If no mode was identified, or none matches a reported one: nothing is designed.
    """
    if not identified:
        reason = f' ({why_not})' if why_not else ''
        msg = (f'no mode identified from the free vibration{reason}: nothing designed; pass '
               "--use-reported to design from link_state's reported frequencies instead")
        raise AnalysisError(msg)
    if not seen_ranges_hz:
        return mode_ranges(seen_ranges_hz, final_frequencies_hz, identified, n_modes), ()
    ranges, notes = [], []
    for i, ((low_hz, high_hz), final_hz) in enumerate(list(zip(
            seen_ranges_hz, final_frequencies_hz, strict=True))[:n_modes]):
        mode = _match(identified, final_hz)
        if mode is None:
            notes.append(f'mode {i + 1} (reported {final_hz:.4g} Hz) was not identified from '
                         'the free vibration: not shaped (--use-reported shapes it at the '
                         'reported frequencies)')
        else:
            ranges.append(_matched_range(low_hz, high_hz, final_hz, mode))
    if not ranges:
        found = ', '.join(f'{m.frequency_hz:.4g}' for m in identified)
        msg = (f'the identified modes ({found} Hz) match none of the reported ones '
               f"({', '.join(f'{f:.4g}' for f in final_frequencies_hz[:n_modes])} Hz, within "
               f'{100.0 * MATCH_RTOL:g} %): nothing designed; pass --use-reported to design '
               "from link_state's reported frequencies instead")
        raise AnalysisError(msg)
    return tuple(ranges), tuple(notes)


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
    # deferred: scipy.optimize costs ~0.7 s of start-up; a CLI's --help tunes nothing
    from scipy.optimize import minimize_scalar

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
    scored = [m.scored() for m in ranges]
    freqs, zetas, bands = [], [], []
    for mode in scored:
        zeta = min(mode.damping_ratio, limit)
        unit = design_shaper(shaper_type, 1.0, zeta, tolerance)
        band = insensitivity_band_hz(unit, 1.0, zeta, tolerance)
        bands.append(band)
        freqs.append(_design_frequency_hz(unit, mode, band))
        zetas.append(zeta)
    shaper = design_multimode(shaper_type, freqs, zetas, tolerance)
    worst = max(float(np.max(shaper.residual(np.linspace(m.low_hz, m.high_hz, _RANGE_POINTS),
                                             float(zeta))))
                for m in scored for zeta in m.damping_grid())
    covers = worst <= tolerance * (1.0 + _COVER_RTOL) and all(
        not math.isnan(lo) and m.spread <= hi / lo
        for (lo, hi), m in zip(bands, scored, strict=True))
    score = shaper.duration_s * max(1.0, worst / tolerance)
    return Candidate(shaper_type, tuple(freqs), tuple(zetas), tuple(bands), covers, worst,
                     shaper.duration_s, score)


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
    covering = sorted((c for c in candidates if c.covers),
                      key=lambda c: (round(c.score_s / _TIE_S), c.worst_residual))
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
    uncertain = [m for m in ranges if m.frequency_std_hz or m.damping_std]
    name = choice.shaper_type.value.upper()
    freqs = ', '.join(f'{f:.4g}' for f in choice.frequencies_hz)
    r_lo, r_hi = choice.band_ratios[0]
    lines = [f'In this run the natural frequencies moved: {seen}.']
    if uncertain:
        lines.append(
            f'Scored over each range widened by {UNCERTAINTY_SIGMAS:g} standard errors of the '
            'identification and over its damping interval: '
            + '; '.join(f'{s.low_hz:.4g} to {s.high_hz:.4g} Hz, damping ratio '
                        f'{s.damping_grid()[0]:.3g} to {s.damping_grid()[-1]:.3g}'
                        for s in (m.scored() for m in ranges)) + '.')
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


def score_table(recommendation: Recommendation) -> str:
    """Return the candidates as a table: design, delay, pessimised residual, score, choice.

    One row per candidate, shortest first; the chosen one is marked ``<- chosen``.
    """
    rows = [('shaper', 'design frequencies [Hz]', 'delay [s]', 'worst residual [%]',
             'within tolerance', 'score [s]', '')]
    for c in recommendation.candidates:
        rows.append((c.shaper_type.value.upper(), ', '.join(f'{f:.5g}' for f in c.frequencies_hz),
                     f'{c.duration_s:.4f}', f'{100.0 * c.worst_residual:.3g}',
                     'yes' if c.covers else 'no', f'{c.score_s:.4f}',
                     '<- chosen' if c is recommendation.choice else ''))
    widths = [max(len(row[i]) for row in rows) for i in range(len(rows[0]))]
    return '\n'.join('  '.join(cell.ljust(width) for cell, width in zip(row, widths, strict=True))
                     .rstrip() for row in rows)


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
