"""When to retune a shaper from online modal estimates: a hysteresis decision (pure).

A shaper designed at f_d leaves at most the tolerance V of residual vibration over its
insensitivity band [f_lo, f_hi] (`flexlink_shaper.shapers.insensitivity_band_hz`; Singer &
Seering 1990 define it at V = 5 %). An estimate f_e is measured in units of that band's half
on its side: the deviation d = (f_e - f_d) / (f_hi - f_d) above f_d, (f_e - f_d) / (f_d - f_lo)
below, so |d| = 1 is where the shaper's residual reaches V. The shaper is retuned only when

1. |d| > `band_fraction` for some mode in each of the last `consistent_moves` trusted
   estimates, on the same side, and
2. those estimates agree with each other: their spread (max - min) is within `band_fraction`
   of the half band too (a fork that keeps changing is not followed move by move).

It is then set to the mean of those estimates (frequency and damping, the damping clipped to
[0, `max_damping_ratio`]), and the history starts again from the new design. An estimate
inside the dead band clears the history, so noise around the design never adds up to a
retune: with |d| scattering below `band_fraction`, no parameter ever changes.

Estimated modes are paired with the design's modes by the nearest frequency (in ratio), each
at most once and within a factor `MATCH_RATIO`; a design mode without an estimate keeps its
value.
"""

import math
from dataclasses import dataclass, replace
from functools import lru_cache

from flexlink_common.errors import FlexlinkError
from flexlink_shaper.shapers import design_multimode, insensitivity_band_hz

#: An estimate pairs with a design mode only within this frequency ratio [-]: the first two
#: modes of a cantilever are a factor 6.3 apart, so a factor 2 never mixes them up.
MATCH_RATIO = 2.0


@dataclass(frozen=True)
class ShaperDesign:
    """The shaper in force, as shaper_status reports it.

    Attributes
    ----------
    shaper_type : str
        'zv', 'ei', ... ('none' shapes nothing; 'custom' has no design frequencies).
    frequencies_hz : tuple of float
        Design frequency per mode [Hz].
    damping_ratios : tuple of float
        Design damping ratio per mode [-] (one value: all modes).
    vibration_tolerance : float
        The EI family's V [-].
    enabled : bool
        False: commands pass unshaped.
    """

    shaper_type: str
    frequencies_hz: tuple[float, ...]
    damping_ratios: tuple[float, ...]
    vibration_tolerance: float
    enabled: bool = True

    def damping(self, mode: int) -> float:
        """Return the design damping ratio of `mode` [-]."""
        return self.damping_ratios[mode if len(self.damping_ratios) > 1 else 0]

    def fault(self) -> str:
        """Return what keeps the policy from weighing this design, or '' if nothing does.

        A design with frequencies must be one the shaper package can design (its type, and
        frequencies, damping ratios and tolerance in range, one damping or one per mode): a
        status from anything but shaper_node may report any values. One without frequencies
        ('none', 'custom') has nothing to weigh, which the policy says itself. Kept per design:
        shaper_status repeats it at its rate, and an EI design solves equations.
        """
        return _fault(self)


@dataclass(frozen=True)
class PolicyConfig:
    """Hysteresis of the retune decision; see the module docstring.

    Attributes
    ----------
    band_fraction : float
        Dead band, as a fraction of the insensitivity half band [-], > 0.
    consistent_moves : int
        Consecutive agreeing estimates outside the dead band that a retune needs [-], >= 1.
    band_tolerance : float
        Residual level V that defines the insensitivity band [-], in (0, 1).
    max_damping_ratio : float
        Largest damping ratio set on the shaper [-], in [0, 1).
    """

    band_fraction: float = 0.5
    consistent_moves: int = 2
    band_tolerance: float = 0.05
    max_damping_ratio: float = 0.3


@dataclass(frozen=True)
class Decision:
    """What to do after one estimate.

    Attributes
    ----------
    retune : bool
        True: set `frequencies_hz` and `damping_ratios` on the shaper.
    frequencies_hz, damping_ratios : tuple of float
        The design to set [Hz], [-] (the current one if `retune` is False).
    moves_used : int
        Agreeing estimates outside the dead band so far (those averaged, on a retune) [-].
    reason : str
        In words, for the log.
    """

    retune: bool
    frequencies_hz: tuple[float, ...]
    damping_ratios: tuple[float, ...]
    moves_used: int
    reason: str


#: Per agreeing estimate, per design mode: (frequency [Hz], damping [-]) or None (unpaired).
History = tuple[tuple[tuple[float, float] | None, ...], ...]


def pair_modes(design_hz: tuple[float, ...], estimated_hz: tuple[float, ...]
               ) -> tuple[int | None, ...]:
    """Return, per design mode, the index of its estimated mode (nearest in ratio) or None."""
    pairs: list[int | None] = [None] * len(design_hz)
    candidates = sorted((abs(math.log(e / d)), j, i)
                        for j, d in enumerate(design_hz) for i, e in enumerate(estimated_hz)
                        if e > 0.0 and d > 0.0)
    used: set[int] = set()
    for distance, j, i in candidates:
        if distance < math.log(MATCH_RATIO) and pairs[j] is None and i not in used:
            pairs[j] = i
            used.add(i)
    return tuple(pairs)


@lru_cache(maxsize=64)
def _fault(design: ShaperDesign) -> str:
    """`ShaperDesign.fault`, kept per design."""
    if not design.frequencies_hz:
        return ''
    try:
        design_multimode(design.shaper_type, design.frequencies_hz, design.damping_ratios,
                         design.vibration_tolerance)
    except FlexlinkError as err:
        return str(err)
    return ''


@lru_cache(maxsize=64)
def half_bands_hz(design: ShaperDesign, tolerance: float) -> tuple[tuple[float, float], ...]:
    """Return per mode (f_d - f_lo, f_hi - f_d) of the design's insensitivity band [Hz].

    An unbounded side takes the other side's width; an empty band (the design cannot reach
    `tolerance`), a width of 1e-9 of f_d, so that any move outside it counts.
    """
    shaper = design_multimode(design.shaper_type, design.frequencies_hz,
                              design.damping_ratios, design.vibration_tolerance)
    out = []
    for j, f_hz in enumerate(design.frequencies_hz):
        lo_hz, hi_hz = insensitivity_band_hz(shaper, f_hz, design.damping(j), tolerance)
        below, above = f_hz - lo_hz, hi_hz - f_hz
        if not math.isfinite(below) and not math.isfinite(above):
            below = above = 1e-9 * f_hz
        out.append((below if math.isfinite(below) else above,
                    above if math.isfinite(above) else below))
    return tuple(out)


def deviations(design: ShaperDesign, paired: tuple[tuple[float, float] | None, ...],
               tolerance: float) -> tuple[float, ...]:
    """Return per design mode the deviation d of its estimate (module docstring), NaN if none."""
    out = []
    bands = half_bands_hz(design, tolerance)
    for f_d, (below, above), est in zip(design.frequencies_hz, bands, paired, strict=True):
        if est is None:
            out.append(math.nan)
            continue
        out.append((est[0] - f_d) / (above if est[0] >= f_d else below))
    return tuple(out)


def decide(history: History, design: ShaperDesign, frequencies_hz: tuple[float, ...],
           damping_ratios: tuple[float, ...], config: PolicyConfig
           ) -> tuple[Decision, History]:
    """Take one trusted estimate; return the decision and the new history.

    Parameters
    ----------
    history : History
        What earlier calls returned (start with ``()``).
    design : ShaperDesign
        The shaper in force.
    frequencies_hz, damping_ratios : tuple of float
        The estimate's modes [Hz], [-], equally long.
    config : PolicyConfig
        The hysteresis.
    """
    keep = Decision(False, design.frequencies_hz,
                    tuple(design.damping(j) for j in range(len(design.frequencies_hz))), 0, '')
    if not design.enabled or design.shaper_type == 'none':
        return replace(keep, reason='the shaper is bypassed: nothing to retune'), ()
    if design.shaper_type == 'custom':
        # a custom impulse sequence is used as given: no design frequency to move
        return replace(keep, reason='a custom shaper has no design frequencies: nothing to '
                       'retune (set a designed shaper_type to let it follow the fork)'), ()
    index = pair_modes(design.frequencies_hz, frequencies_hz)
    paired = tuple(None if i is None else (frequencies_hz[i], damping_ratios[i]) for i in index)
    if all(p is None for p in paired):
        return replace(keep, reason='no estimated mode near the design frequencies '
                     f'{design.frequencies_hz} Hz'), history
    d = deviations(design, paired, config.band_tolerance)
    outside = [j for j, dj in enumerate(d) if abs(dj) > config.band_fraction]
    if not outside:
        return replace(keep, reason=f'inside the dead band (deviation {_fmt(d)} of the half '
                     'band)'), ()
    history = (*_agreeing(history, paired, design, config), paired)
    if len(history) < config.consistent_moves:
        return replace(keep, moves_used=len(history),
                     reason=f'deviation {_fmt(d)} of the half band: {len(history)} of '
                     f'{config.consistent_moves} moves'), history
    freqs, dampings = [], []
    for j, f_d in enumerate(design.frequencies_hz):
        seen = [p for p in (h[j] for h in history) if p is not None]
        if not seen:
            freqs.append(f_d)
            dampings.append(keep.damping_ratios[j])
            continue
        freqs.append(sum(f for f, _ in seen) / len(seen))
        zeta = sum(z for _, z in seen) / len(seen)
        dampings.append(min(max(zeta, 0.0), config.max_damping_ratio))
    return Decision(True, tuple(freqs), tuple(dampings), len(history),
                    f'deviation {_fmt(d)} of the half band over {len(history)} moves'), ()


def _agreeing(history: History, paired: tuple[tuple[float, float] | None, ...],
              design: ShaperDesign, config: PolicyConfig) -> History:
    """Keep the history only if the new estimate agrees with all of it (same side, close)."""
    bands = half_bands_hz(design, config.band_tolerance)
    for old in history:
        for j, (a, b) in enumerate(zip(old, paired, strict=True)):
            if a is None or b is None:
                continue
            f_d = design.frequencies_hz[j]
            if (a[0] - f_d) * (b[0] - f_d) <= 0.0:
                return ()
            width = bands[j][1] if b[0] >= f_d else bands[j][0]
            if abs(a[0] - b[0]) > config.band_fraction * width:
                return ()
    return history


def _fmt(values: tuple[float, ...]) -> str:
    return '(' + ', '.join('-' if math.isnan(v) else f'{v:+.2f}' for v in values) + ')'
