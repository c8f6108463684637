"""A run's vibration measures and the modes identified from its free decay (pure).

`analyze_run` joins the two halves: `flexlink_tools.metrics` (residual vibration, settling,
peaks, frequency range: the definitions ``simulate`` and ``analyze`` share) and
`flexlink_tools.identification` (frequency, damping and drift of the modes from the free
vibration in the residual window). This module also re-exports both halves' public names, so
``from flexlink_tools.analysis import ...`` keeps working for every caller.
"""

from dataclasses import dataclass

import numpy as np

from flexlink_tools.errors import AnalysisError
from flexlink_tools.identification import (
    MAX_IDENTIFIED_DAMPING,
    MIN_AMPLITUDE_SNR,
    MIN_PERIODS,
    MIN_SAMPLES,
    IdentifiedMode,
    ModalFit,
    check_segment,
    identify_modes,
    matrix_pencil_poles,
)
from flexlink_tools.metrics import (
    COVER_TOL_S,
    HOLD_RTOL,
    MIN_WINDOW_PERIODS,
    RESIDUAL_WINDOW_S,
    SETTLING_BAND_FRACTION,
    RunMetrics,
    RunRecord,
    checked_series,
    command_end_s,
    motion_start_s,
    residual_p2p_m,
    run_metrics,
    settling_time_s,
)

__all__ = [
    'COVER_TOL_S', 'HOLD_RTOL', 'MAX_IDENTIFIED_DAMPING', 'MIN_AMPLITUDE_SNR', 'MIN_PERIODS',
    'MIN_SAMPLES', 'MIN_WINDOW_PERIODS', 'RESIDUAL_WINDOW_S', 'SETTLING_BAND_FRACTION',
    'IdentifiedMode', 'ModalFit', 'RunAnalysis', 'RunMetrics', 'RunRecord', 'analyze_run',
    'check_segment', 'checked_series', 'command_end_s', 'identify_modes',
    'matrix_pencil_poles', 'motion_start_s', 'residual_p2p_m', 'run_metrics',
    'settling_time_s',
]


@dataclass(frozen=True)
class RunAnalysis:
    """`RunMetrics` plus the modes identified from the free decay.

    Attributes
    ----------
    metrics : RunMetrics
        Residual, settling, peaks, frequency range.
    fit : ModalFit or None
        Free-decay fit over the residual window (at least one mode); None if it failed.
    fit_error : str
        Why the identification failed, one line ('' if it did not).
    """

    metrics: RunMetrics
    fit: ModalFit | None
    fit_error: str


def analyze_run(record: RunRecord, n_modes: int = 2, short_ok: bool = False) -> RunAnalysis:
    """Measure a run and identify its modes from the free decay after the window start.

    Parameters
    ----------
    record : RunRecord
        The run. The free decay is the residual window: the shaped command holds its final
        value there, and a record that goes on may hold something else (e.g. sim_node's
        command timeout after the controller has stopped publishing).
    n_modes : int, optional
        Modes to look for, >= 1; default 2 (the paper's first two).
    short_ok : bool, optional
        Accept a record that ends inside the residual window (`run_metrics`): the measures
        and the identification use the part it holds, ``metrics.window_note`` says so.

    Returns
    -------
    RunAnalysis
        If the identification fails, ``fit`` is None and ``fit_error`` says why; the metrics
        use the fit's offset as the final static deflection when the record has none.

    Raises
    ------
    AnalysisError
        If an array is invalid or the record does not cover the residual window.
    """
    metrics = run_metrics(record, short_ok=short_ok)  # validates the record and window first
    t = np.asarray(record.time_s, dtype=np.float64)
    tip = np.asarray(record.tip_deflection_m, dtype=np.float64)
    decay = ((t >= metrics.window_start_s - COVER_TOL_S)
             & (t <= metrics.window_end_s + COVER_TOL_S))
    fit: ModalFit | None = None
    error = ''
    try:
        fit = identify_modes(t[decay], tip[decay], n_modes)
    except AnalysisError as err:
        error = str(err)
    if fit is not None and record.final_static_tip_m is None:
        metrics = run_metrics(record, fit.offset_m, short_ok=short_ok)
    return RunAnalysis(metrics, fit, error)
