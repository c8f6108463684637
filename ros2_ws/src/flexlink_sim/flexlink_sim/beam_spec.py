"""Physical description of the fork: geometry, material, payload, moving mass and damping.

Defaults are those of Shin and Rhim (2015), §3 and §5: L = 1.8 m, E = 69 GPa,
ρ = 2770 kg/m³, width 0.08 m, deflection ratio κ = 0.10, two elastic modes. The paper's model
carries no payload (m_p = 0).

Deflection ratio (paper eq. 30, with the g that the paper dropped): the static tip deflection
of a uniform cantilever under its own weight is ``ρ A g L⁴ / (8 E I)``, so

    κ = ρ A g L³ / (8 E I) = 3 ρ g L³ / (2 E h²)     (A = b h, I = b h³ / 12),
    h = sqrt(3 ρ g L³ / (2 E κ)).

κ is defined by the bare fork's self-weight; a payload does not enter it.
"""

import math
from dataclasses import dataclass

import numpy as np
from flexlink_common.validation import Bounds, checked, checked_int
from numpy.typing import NDArray

from flexlink_sim.errors import BeamConfigError

PAPER_LENGTH_M = 1.8
PAPER_WIDTH_M = 0.08
PAPER_KAPPA = 0.10
PAPER_YOUNGS_MODULUS_PA = 69.0e9
PAPER_DENSITY_KGPM3 = 2770.0
PAPER_GRAVITY_MPS2 = 9.81
#: The paper simulates the first two elastic modes (§5).
PAPER_NUM_MODES = 2
#: Default start of the payload: half the default length, i.e. the panel rests on the outer
#: half of the fork (the paper does not model a payload; this is our choice).
DEFAULT_PAYLOAD_START_M = 0.5 * PAPER_LENGTH_M
#: Light structural damping of an aluminium fork [-] (the paper's damped case, Fig. 6(c),
#: does not state its value).
DEFAULT_DAMPING_RATIO = 0.01
#: Highest mode count the model accepts [-]; the stable mode shapes allow more, but the time
#: step needed for higher modes is far below anything a 500 Hz node runs at.
MAX_NUM_MODES = 20
#: A damping ratio must stay below critical damping [-].
MAX_DAMPING_RATIO = 0.99
#: Most values a refusal of a wrong-length ratio list shows [values]: as many as a model has modes.
_SHOWN_VALUES = MAX_NUM_MODES

#: The range of each `BeamSpec` field checked on its own, in the order of the checks (the
#: unit is the messages'); `payload_start_m` follows, held below the length under a payload.
FIELD_BOUNDS = {
    'length_m': Bounds.of('m', above=0.0),
    'width_m': Bounds.of('m', above=0.0),
    'height_m': Bounds.of('m (0.0 = derive from kappa)', at_least=0.0),
    'youngs_modulus_pa': Bounds.of('Pa', above=0.0),
    'density_kgpm3': Bounds.of('kg/m^3', above=0.0),
    'gravity_mps2': Bounds.of('m/s^2', at_least=0.0),
    'payload_kg': Bounds.of('kg', at_least=0.0),
    'base_mass_kg': Bounds.of('kg', at_least=0.0),
}
NUM_MODES_BOUNDS = Bounds.of('-', at_least=1, at_most=MAX_NUM_MODES)
DAMPING_RATIO_BOUNDS = Bounds.of('-', at_least=0.0, at_most=MAX_DAMPING_RATIO)
#: What deriving the height from κ needs (paper eq. 30): every factor > 0.
_POSITIVE = Bounds.of('-', above=0.0)
_DERIVATION_GRAVITY = Bounds.of('m/s^2 (needed to derive height_m from kappa)', above=0.0)


def height_from_kappa_m(
    kappa: float,
    length_m: float,
    youngs_modulus_pa: float,
    density_kgpm3: float,
    gravity_mps2: float,
) -> float:
    """Return the section height that gives deflection ratio `kappa` (paper eq. 30).

    Parameters
    ----------
    kappa : float
        Deflection ratio κ = static tip deflection under self-weight / L [-], > 0.
    length_m : float
        Beam length L [m], > 0.
    youngs_modulus_pa : float
        Young's modulus E [Pa], > 0.
    density_kgpm3 : float
        Density ρ [kg/m³], > 0.
    gravity_mps2 : float
        Gravitational acceleration g [m/s²], > 0.

    Returns
    -------
    float
        Height h = sqrt(3 ρ g L³ / (2 E κ)) [m]; independent of the width.

    Raises
    ------
    BeamConfigError
        If any argument is not finite and > 0.
    """
    kappa = checked('kappa', kappa, _POSITIVE, BeamConfigError)
    length_m = checked('length_m', length_m, FIELD_BOUNDS['length_m'], BeamConfigError)
    youngs_modulus_pa = checked('youngs_modulus_pa', youngs_modulus_pa,
                                FIELD_BOUNDS['youngs_modulus_pa'], BeamConfigError)
    density_kgpm3 = checked('density_kgpm3', density_kgpm3, FIELD_BOUNDS['density_kgpm3'],
                            BeamConfigError)
    gravity_mps2 = checked('gravity_mps2', gravity_mps2, _DERIVATION_GRAVITY, BeamConfigError)
    return math.sqrt(
        3.0 * density_kgpm3 * gravity_mps2 * length_m**3 / (2.0 * youngs_modulus_pa * kappa)
    )


@dataclass(frozen=True)
class BeamSpec:
    """Validated physical description of one fork (a clamped-free Euler-Bernoulli beam).

    Coordinates: x runs along the fork from the clamped base (x = 0) to the free tip (x = L).
    The lateral deflection v is positive along gravity (downward sag is positive).

    Attributes
    ----------
    length_m : float
        Length L [m], > 0.
    width_m : float
        Section width b [m], > 0.
    height_m : float
        Section height h [m], >= 0; 0.0 means: derive it from `kappa` (see
        `resolved_height_m`).
    kappa : float
        Deflection ratio κ [-], > 0; used only when `height_m` is 0.0.
    youngs_modulus_pa : float
        Young's modulus E [Pa], > 0.
    density_kgpm3 : float
        Density ρ [kg/m³], > 0.
    gravity_mps2 : float
        Gravitational acceleration g [m/s²], >= 0 (> 0 when height comes from κ).
    payload_kg : float
        Mass of the share of the panel carried by this fork m_p [kg], >= 0. It rests
        uniformly on x_p <= x <= L, moves laterally with the fork and is accelerated axially
        through it (load assumed to act on the neutral axis).
    payload_start_m : float
        Inner end of the payload x_p [m], 0 <= x_p < L when `payload_kg` > 0 (not checked
        against L when there is no payload).
    base_mass_kg : float
        Extra rigid mass moving with the base (carriage) [kg], >= 0; enters only the
        conversion of a base force into acceleration.
    num_modes : int
        Number of assumed cantilever modes N [-], 1 <= N <= 20.
    modal_damping_ratios : tuple of float
        Modal damping ratios ζₙ [-], 0 <= ζ <= 0.99: one per mode, or one for all.

    Raises
    ------
    BeamConfigError
        On construction, if any field violates the bounds above; the message starts with
        the field name.
    """

    length_m: float = PAPER_LENGTH_M
    width_m: float = PAPER_WIDTH_M
    height_m: float = 0.0
    kappa: float = PAPER_KAPPA
    youngs_modulus_pa: float = PAPER_YOUNGS_MODULUS_PA
    density_kgpm3: float = PAPER_DENSITY_KGPM3
    gravity_mps2: float = PAPER_GRAVITY_MPS2
    payload_kg: float = 0.0
    payload_start_m: float = DEFAULT_PAYLOAD_START_M
    base_mass_kg: float = 0.0
    num_modes: int = PAPER_NUM_MODES
    modal_damping_ratios: tuple[float, ...] = (DEFAULT_DAMPING_RATIO,)

    def __post_init__(self) -> None:
        for name, bounds in FIELD_BOUNDS.items():
            checked(name, getattr(self, name), bounds, BeamConfigError)
        end_m = float(self.length_m) if self.payload_kg > 0.0 else None
        checked('payload_start_m', self.payload_start_m, Bounds.of('m', at_least=0.0, below=end_m),
                BeamConfigError)
        checked_int('num_modes', self.num_modes, NUM_MODES_BOUNDS, BeamConfigError)
        self._check_damping()
        if self.height_m == 0.0:
            # Validates kappa and gravity (> 0) for the derivation.
            self.resolved_height_m  # noqa: B018

    def _check_damping(self) -> None:
        """Check the damping tuple's length and each ratio's range.

        Raises
        ------
        BeamConfigError
            If the length is neither 1 nor `num_modes`, or a ratio is outside [0, 0.99].
        """
        ratios = tuple(self.modal_damping_ratios)
        if len(ratios) not in (1, self.num_modes):
            # the values only while they fit a line: a parameter may hold a million of them
            shown = f': {ratios!r}' if len(ratios) <= _SHOWN_VALUES else ''
            msg = (f'modal_damping_ratios must hold 1 or num_modes = {self.num_modes} values, '
                   f'got {len(ratios)}{shown}')
            raise BeamConfigError(msg)
        for ratio in ratios:
            checked('modal_damping_ratios', ratio, DAMPING_RATIO_BOUNDS, BeamConfigError)

    @property
    def resolved_height_m(self) -> float:
        """Section height h [m]: `height_m`, or derived from `kappa` when that is 0.0."""
        if self.height_m > 0.0:
            return float(self.height_m)
        return height_from_kappa_m(
            self.kappa,
            self.length_m,
            self.youngs_modulus_pa,
            self.density_kgpm3,
            self.gravity_mps2,
        )

    @property
    def area_m2(self) -> float:
        """Cross-section area A = b h [m²]."""
        return float(self.width_m) * self.resolved_height_m

    @property
    def second_moment_m4(self) -> float:
        """Second moment of area about the bending axis I = b h³ / 12 [m⁴]."""
        return float(self.width_m) * self.resolved_height_m**3 / 12.0

    @property
    def flexural_rigidity_nm2(self) -> float:
        """Bending stiffness E I [N·m²]."""
        return float(self.youngs_modulus_pa) * self.second_moment_m4

    @property
    def mass_per_length_kgpm(self) -> float:
        """Fork mass per unit length ρ A [kg/m]."""
        return float(self.density_kgpm3) * self.area_m2

    @property
    def beam_mass_kg(self) -> float:
        """Mass of the fork ρ A L [kg]."""
        return self.mass_per_length_kgpm * float(self.length_m)

    @property
    def total_moving_mass_kg(self) -> float:
        """Mass accelerated by the base force: fork + payload + carriage [kg]."""
        return self.beam_mass_kg + float(self.payload_kg) + float(self.base_mass_kg)

    @property
    def deflection_ratio(self) -> float:
        """Actual κ = ρ A g L³ / (8 E I) [-] of the resolved section (paper eq. 30)."""
        return (
            self.mass_per_length_kgpm
            * float(self.gravity_mps2)
            * float(self.length_m) ** 3
            / (8.0 * self.flexural_rigidity_nm2)
        )

    @property
    def damping_ratios(self) -> NDArray[np.float64]:
        """Damping ratio per mode ζₙ [-], shape (N,) (a single value is repeated)."""
        ratios = np.asarray(self.modal_damping_ratios, dtype=float)
        return np.broadcast_to(ratios, (self.num_modes,)).copy()
