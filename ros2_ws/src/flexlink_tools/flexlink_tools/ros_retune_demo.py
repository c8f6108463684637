"""The auto-retune scenario: a panel goes on the fork mid-run, the identifier retunes the shaper.

One closed-loop run (:func:`flexlink_tools.ros_pipeline.run_closed_loop`) of `MOVES` equal
trapezoid moves, `MOVE_PERIOD_S` apart, through command_generator -> shaper_node -> sim_node,
with identifier_node listening (``auto_retune`` on or off). shaper_node starts as a ZV shaper at
the bare fork's first frequency. After move `CHANGE_AFTER_MOVE` has rung out, sim_node's live
``payload_kg`` goes from 0 to `PAYLOAD_KG` (a panel is put on the fork): the first frequency
drops, the fixed shaper's residual grows, and the identifier's estimates move the shaper.

The fork is damped at `DAMPING_RATIO` (more than the paper's 1 %) so that each move starts
from rest: after `MOVE_PERIOD_S` the previous move's vibration has decayed to exp(-ζ ω T), under
0.5 % at the loaded frequency, and the residual of a move is its own.

Residual of a move: peak-to-peak of the tip deflection over its free-vibration window (the
window the identifier uses: from the shaped command's return to rest, `WINDOW_S` long), cut
from the bag by the same :class:`flexlink_tools.move_windows.MoveWindows`. The reference is the
pure-core twin (:func:`flexlink_tools.simulation.run_pipeline`) of one move of the loaded fork
under a ZV shaper at its true first frequency and damping, cut the same way.
"""

import dataclasses
import json
import math
import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from flexlink_shaper.shapers import design_multimode
from flexlink_sim.config import SimConfig, beam_model_from_config
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.parameter_client import AsyncParameterClient
from rclpy.task import Future

from flexlink_tools.bag_reader import TopicSeries, accel_arrays, link_state_arrays, read_bag
from flexlink_tools.errors import BagError
from flexlink_tools.move_windows import MoveWindows, Window, WindowConfig
from flexlink_tools.profiles import Profile, ProfileKind
from flexlink_tools.ros_pipeline import PipelineError, RunSpec, run_closed_loop
from flexlink_tools.simulation import run_pipeline

MOVES = 6
CHANGE_AFTER_MOVE = 2  # the panel goes on after this many moves [-]
PAYLOAD_KG = 2.0  # the panel's share carried by the fork [kg]
DAMPING_RATIO = 0.05  # modal damping of the demo's fork [-]
MOVE_PERIOD_S = 20.0  # start to start [s]
ACCEL_MPS2 = 5.0  # plateau of each trapezoid [m/s^2]
RAMP_S, HOLD_S = 0.5, 1.0  # each trapezoid's ramps and plateau [s]
WINDOW_S = 6.0  # free vibration per move, for the identifier and the residual [s]
SIM_RATE_HZ = 200.0  # sim_node's step and link_state rate: the identifier keeps up [Hz]
RATE_HZ = 100.0  # command rate [Hz]
CHANGE_DELAY_S = 2.0  # the panel goes on this long after the window of its move [s]
#: payload_kg unanswered this long is sent again (the same value, so the same effect) [s]; a
#: parameter service answers on the loopback in milliseconds
RESEND_S = 2.0
RETURN_FACTOR = 2.0  # back within this factor of the tuned shaper's residual [-]
RETURN_MOVES = 3  # ... within this many moves after the change [-]
TOPICS = 'cmd_accel_raw cmd_accel link_state shaper_status modal_estimate'


@dataclass(frozen=True)
class MoveRow:
    """One move of the run."""

    index: int
    payload_kg: float
    design_hz: float  # first design frequency of the shaper in force during the move [Hz]
    residual_p2p_m: float
    estimate_hz: float  # NaN if the window was not accepted
    rejection: str
    retuned: bool


@dataclass(frozen=True)
class RetuneRun:
    """The result: per-move rows and the references."""

    rows: tuple[MoveRow, ...]
    bare_hz: float
    loaded_hz: float
    reference_p2p_m: float  # twin: loaded fork, ZV at its true frequency and damping [m]
    change_s: float  # physics time of the payload change [s]
    bag: Path


def profile() -> Profile:
    """Return the repeated trapezoid of the run."""
    return Profile(ProfileKind.TRAPEZOID, ACCEL_MPS2, RAMP_S, HOLD_S, MOVES, MOVE_PERIOD_S)


def sim_config(payload_kg: float = 0.0) -> SimConfig:
    """Return the demo's fork: the paper's, damped at `DAMPING_RATIO`."""
    return SimConfig(payload_kg=payload_kg, modal_damping_ratios=(DAMPING_RATIO,),
                     publish_rate_hz=SIM_RATE_HZ)


def spec(name: str, auto_retune: bool, real_time_factor: float) -> RunSpec:
    """Return the run's RunSpec."""
    bare_hz = float(beam_model_from_config(sim_config()).base_frequencies_hz[0])
    one = profile()
    identifier = {'auto_retune': auto_retune, 'window_s': WINDOW_S, 'queue_depth': 10000}
    return RunSpec(
        name, shaper={'shaper_type': 'zv', 'frequencies_hz': [bare_hz], 'damping_ratios': [0.0]},
        generator={'profile': one.kind.value, 'accel_mps2': ACCEL_MPS2, 'ramp_s': RAMP_S,
                   'hold_s': HOLD_S, 'moves': MOVES, 'move_period_s': MOVE_PERIOD_S,
                   'rate_hz': RATE_HZ},
        sim={'modal_damping_ratios': [DAMPING_RATIO], 'publish_rate_hz': SIM_RATE_HZ},
        record_s=one.end_s + WINDOW_S + 4.0, real_time_factor=real_time_factor,
        extra_nodes=(('flexlink_tools', 'identifier_node', identifier),),
        extra_subscribers={'cmd_accel': 1, 'link_state': 1, 'shaper_status': 1},
        record_topics=TOPICS)


def change_at_s() -> float:
    """Time of the payload change after the motion start [s]."""
    return ((CHANGE_AFTER_MOVE - 1) * MOVE_PERIOD_S + 2 * RAMP_S + HOLD_S + 1.0 + WINDOW_S
            + CHANGE_DELAY_S)


def run(out: Path, auto_retune: bool = True, real_time_factor: float = 3.0,
        progress: Callable[[float], None] | None = None, name: str = 'retune',
        in_process: bool = False) -> RetuneRun:
    """Run the scenario into `out`; return the per-move table.

    ``in_process``: the run's nodes in threads of this process (`run_closed_loop`).

    Raises
    ------
    PipelineError
        If the run fails or sim_node refuses the payload.
    BagError
        If the bag lacks a topic of the run.
    """
    change = _PayloadChange(f'/{name}/sim_node')

    def during(node: Node, physics_s: float, motion_start_s: float) -> None:
        change.step(node, physics_s, physics_s >= motion_start_s + change_at_s())

    bag = run_closed_loop(spec(name, auto_retune, real_time_factor), out, progress,
                          during=during, in_process=in_process)
    result = change.future.result() if change.future is not None and change.future.done() \
        else None
    if result is None or not all(r.successful for r in result.results):
        msg = f'{name}: sim_node did not take payload_kg = {PAYLOAD_KG} kg: {result}'
        raise PipelineError(msg)
    return table(bag, change.at_s)


class _PayloadChange:
    """Set sim_node's ``payload_kg`` once it is due; again while it goes unanswered.

    The client exists from the first step on, long before its call: a server that has not
    matched a new client's response reader yet drops its answer (rmw_fastrtps). A request
    unanswered after `RESEND_S` is sent again: the same value, so the same effect.
    """

    def __init__(self, sim_node: str) -> None:
        self._sim_node = sim_node
        self._client: AsyncParameterClient | None = None
        self.future: Future | None = None  # the newest request
        self._sent_s = -math.inf  # steady time of the newest request [s]
        self.at_s = math.nan  # physics time of the first request [s]

    def step(self, node: Node, physics_s: float, due: bool) -> None:
        """Make the client, send the change when `due`, or send it again."""
        if self._client is None:
            self._client = AsyncParameterClient(node, self._sim_node)
        if not due or (self.future is not None and (
                self.future.done() or time.monotonic() < self._sent_s + RESEND_S)):
            return
        if self.future is None:
            self.at_s = physics_s  # the first request sets it, if only its answer is lost
        self.future = self._client.set_parameters(
            [Parameter('payload_kg', Parameter.Type.DOUBLE, PAYLOAD_KG)])
        self._sent_s = time.monotonic()


def cut(command_t: np.ndarray, command: np.ndarray, sample_t: np.ndarray,
        samples: np.ndarray) -> list[Window]:
    """Cut the free-vibration windows of recorded streams as the identifier does."""
    cutter = MoveWindows(WindowConfig(window_s=WINDOW_S, min_window_s=WINDOW_S / 2))
    windows = []
    for t_s, a in zip(command_t, command, strict=True):
        windows += cutter.add_command(float(t_s), float(a))
    for t_s, y in zip(sample_t, samples, strict=True):
        windows += cutter.add_sample(float(t_s), float(y))
    return windows


def reference_p2p_m() -> tuple[float, float]:
    """Return the loaded fork's first frequency [Hz] and the tuned twin's residual [m]."""
    model = beam_model_from_config(sim_config(PAYLOAD_KG))
    loaded_hz = float(model.base_frequencies_hz[0])
    shaper = design_multimode('zv', (loaded_hz,), (DAMPING_RATIO,), 0.05)
    one = Profile(ProfileKind.TRAPEZOID, ACCEL_MPS2, RAMP_S, HOLD_S)
    twin = run_pipeline(model, one, shaper, command_rate_hz=RATE_HZ, sim_rate_hz=SIM_RATE_HZ)
    windows = cut(twin.command_time_s, twin.shaped_accel_mps2, twin.beam.time_s,
                  twin.beam.tip_deflection_m)
    return loaded_hz, float(np.ptp(windows[0].values))


def table(bag: Path, change_s: float) -> RetuneRun:
    """Per-move residual, shaper in force and estimate, from the run's bag."""
    series = read_bag(bag)
    shaped = accel_arrays(_one(series, 'cmd_accel'))
    link = link_state_arrays(_one(series, 'link_state'))
    status = _one(series, 'shaper_status')
    estimates = _one(series, 'modal_estimate')
    windows = cut(shaped['time_s'], shaped['accel_mps2'][:, 0], link['time_s'],
                  link['tip_deflection_m'])
    rows = []
    for k, w in enumerate(windows):
        move_start_s = w.start_s - (2 * RAMP_S + HOLD_S + 1.0)
        in_force = [m for t_s, m in zip(status.stamp_s, status.messages, strict=True)
                    if t_s <= move_start_s]
        design = (in_force[-1] if in_force else status.messages[0]).design_frequencies[0]
        est = [m for m in estimates.messages
               if abs(m.window_start.sec + m.window_start.nanosec * 1e-9 - w.start_s) < 0.05]
        accepted = bool(est and est[0].accepted)
        rows.append(MoveRow(k + 1, PAYLOAD_KG if w.start_s > change_s else 0.0, float(design),
                            float(np.ptp(w.values)) if w.values.size else math.nan,
                            float(est[0].frequencies[0]) if accepted else math.nan,
                            est[0].rejection if est else 'no estimate published',
                            bool(est and est[0].retuned)))
    bare_hz = float(beam_model_from_config(sim_config()).base_frequencies_hz[0])
    loaded_hz, reference = reference_p2p_m()
    return RetuneRun(tuple(rows), bare_hz, loaded_hz, reference, change_s, bag)


def _one(series: Mapping[str, TopicSeries], name: str) -> TopicSeries:
    """Return the recorded topic whose base name is `name`."""
    found = [s for topic, s in series.items() if topic.rsplit('/', 1)[-1] == name]
    if not found:
        msg = f'the bag has no {name} topic: {sorted(series)}'
        raise BagError(msg)
    return found[0]


def format_table(result: RetuneRun) -> str:
    """Return the per-move table, as the demo prints it."""
    lines = [f'{"move":>4}{"payload [kg]":>14}{"shaper at [Hz]":>16}{"residual [mm]":>15}'
             f'{"vs tuned":>10}{"estimate [Hz]":>15}  note']
    for r in result.rows:
        note = 'retune' if r.retuned else (r.rejection[:60] if r.rejection else '')
        lines.append(f'{r.index:>4}{r.payload_kg:>14.1f}{r.design_hz:>16.4f}'
                     f'{1e3 * r.residual_p2p_m:>15.3f}'
                     f'{r.residual_p2p_m / result.reference_p2p_m:>9.2f}x'
                     f'{r.estimate_hz:>15.4f}  {note}')
    lines.append(f'bare fork {result.bare_hz:.4f} Hz; with the {PAYLOAD_KG} kg panel '
                 f'{result.loaded_hz:.4f} Hz (panel on at {result.change_s:.1f} s); ZV tuned '
                 f'on it leaves {1e3 * result.reference_p2p_m:.3f} mm (pure-core twin)')
    return '\n'.join(lines)



def claims(result: RetuneRun) -> list[tuple[str, bool]]:
    """Return what the scenario shows, each with whether it held."""
    before = [r for r in result.rows if r.payload_kg == 0.0]
    after = [r for r in result.rows if r.payload_kg > 0.0]
    limit = RETURN_FACTOR * result.reference_p2p_m
    return [
        ('no parameter change while the fork does not change',
         bool(before) and not any(r.retuned for r in before)),
        ('the fixed shaper leaves more than 5x the tuned residual on the loaded fork',
         len(after) > 1 and after[1].residual_p2p_m > 5.0 * result.reference_p2p_m),
        (f'the residual is back within {RETURN_FACTOR:g}x of a shaper tuned on the true '
         f'frequency within {RETURN_MOVES} moves',
         any(r.residual_p2p_m <= limit for r in after[:RETURN_MOVES])),
        ('one retune, no parameter chatter', sum(r.retuned for r in result.rows) == 1),
    ]


def demo(out: Path, real_time_factor: float,
         progress: Callable[[float], None] | None = None, in_process: bool = False) -> int:
    """``scripts/flexlink demo --auto-retune``: run, print and write the table; exit status."""
    print(f'flexlink demo --auto-retune: {MOVES} moves {MOVE_PERIOD_S:g} s apart (trapezoid '
          f'to {ACCEL_MPS2} m/s^2); a {PAYLOAD_KG} kg panel goes on the fork after move '
          f'{CHANGE_AFTER_MOVE}; identifier_node retunes shaper_node (ZV)')
    print(f'  writing to {out}')
    out.mkdir(parents=True)
    result = run(out, True, real_time_factor, progress, in_process=in_process)
    held = claims(result)
    text = '\n'.join([format_table(result), '']
                     + [f'  [{"ok" if ok else "FAILED"}] {claim}' for claim, ok in held])
    print()
    print(text)
    (out / 'summary.txt').write_text(text + '\n')
    (out / 'summary.json').write_text(json.dumps({
        'moves': [dataclasses.asdict(r) for r in result.rows],
        'reference_p2p_m': result.reference_p2p_m, 'bare_hz': result.bare_hz,
        'loaded_hz': result.loaded_hz, 'bag': str(result.bag),
        'claims': [{'claim': c, 'held': ok} for c, ok in held]}, indent=2))
    print(f'\nwrote:\n  {result.bag}\n  {out / "summary.txt"}\n  {out / "summary.json"}')
    return 0 if all(ok for _, ok in held) else 1
