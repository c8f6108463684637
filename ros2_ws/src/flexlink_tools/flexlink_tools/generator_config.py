"""Parameters of the command generator node, the stand-in for a robot controller (pure)."""

from dataclasses import dataclass

from flexlink_common.cdr import MAX_TRAJECTORY_POINTS
from flexlink_common.param_table import ParamSpec, check_table, field_defaults

from flexlink_tools.errors import ToolConfigError
from flexlink_tools.profiles import Profile, ProfileKind


@dataclass(frozen=True)
class GeneratorConfig:
    """What the generator publishes, and when; see `PARAMS`.

    Raises
    ------
    ToolConfigError
        If a value is not what its `PARAMS` row allows (`check_table`), the profile refuses
        the combination (`Profile`), or a joint_trajectory would have more points than
        `flexlink_common.cdr.MAX_TRAJECTORY_POINTS`; the message starts with the parameter
        name.
    """

    profile: str = ProfileKind.RAMP_HOLD.value
    accel_mps2: float = 10.576  # 1.078 g: the paper's Fig. 7 ramp (Shin & Rhim 2015, sec. 5)
    ramp_s: float = 1.0
    hold_s: float = 1.0
    moves: int = 1
    move_period_s: float = 10.0
    rate_hz: float = 100.0
    start_delay_s: float = 0.5
    duration_s: float = 15.0
    wait_for_subscribers: int = 0
    command_type: str = 'accel_stamped'
    axis_joint: str = 'fork_axis'

    def __post_init__(self) -> None:
        check_table(PARAMS, self, ToolConfigError)
        self.make_profile()  # the profile's own checks (moves of a trapezoid, no overlap)
        points = round(self.duration_s * self.rate_hz) + 1
        if self.command_type == 'joint_trajectory' and points > MAX_TRAJECTORY_POINTS:
            msg = (f'duration_s: a joint_trajectory of duration_s x rate_hz + 1 = {points} '
                   f'points, more than the {MAX_TRAJECTORY_POINTS} a trajectory may have (the '
                   f'whole motion is one message); shorten duration_s or lower rate_hz')
            raise ToolConfigError(msg)

    def make_profile(self) -> Profile:
        """Return the acceleration profile these parameters describe."""
        return Profile(ProfileKind(self.profile), self.accel_mps2, self.ramp_s, self.hold_s,
                       self.moves, self.move_period_s)


#: What the generator publishes: accel_stamped (AccelStamped on cmd_accel_raw, the profile),
#: twist_stamped and twist (TwistStamped / Twist on cmd_vel_raw, linear.x the profile's exact
#: integral), joint_trajectory (one JointTrajectory of the whole move on joint_trajectory_raw).
COMMAND_TYPES = ('accel_stamped', 'twist_stamped', 'twist', 'joint_trajectory')

_DEFAULTS = field_defaults(GeneratorConfig)

PARAMS: tuple[ParamSpec, ...] = (
    ParamSpec('profile', _DEFAULTS['profile'], 'Acceleration profile.', '', read_only=True,
              choices=tuple(k.value for k in ProfileKind)),
    ParamSpec('accel_mps2', _DEFAULTS['accel_mps2'], 'Plateau acceleration, > 0 toward the tip.',
              'm/s^2', -100.0, 100.0, read_only=True),
    ParamSpec('ramp_s', _DEFAULTS['ramp_s'], 'Ramp duration (0: steps).', 's', 0.0, 60.0,
              read_only=True),
    ParamSpec('hold_s', _DEFAULTS['hold_s'], 'Plateau duration of the trapezoid.', 's',
              0.0, 3600.0, read_only=True),
    ParamSpec('moves', _DEFAULTS['moves'], 'How many times the trapezoid repeats.', 'moves',
              1, 100000, read_only=True),
    ParamSpec('move_period_s', _DEFAULTS['move_period_s'],
              'Start-to-start time of repeated moves (moves > 1).', 's', 0.0, 86400.0,
              read_only=True),
    ParamSpec('rate_hz', _DEFAULTS['rate_hz'], 'Publication rate of cmd_accel_raw.', 'Hz',
              0.0, 10000.0, read_only=True, min_open=True),
    ParamSpec('start_delay_s', _DEFAULTS['start_delay_s'],
              'Time from the first clock reading to the start of the motion.', 's', 0.0, 3600.0,
              read_only=True),
    ParamSpec('duration_s', _DEFAULTS['duration_s'],
              'Publishing stops this long after the start of the motion.', 's', 0.0, 86400.0,
              read_only=True),
    ParamSpec('wait_for_subscribers', _DEFAULTS['wait_for_subscribers'],
              'The motion starts (start_delay_s later) once cmd_accel_raw has this many '
              'subscribers, so that none misses its beginning.', 'subscribers', 0, 1000,
              read_only=True),
    ParamSpec('command_type', _DEFAULTS['command_type'],
              'accel_stamped: AccelStamped on cmd_accel_raw, linear.x the profile; '
              'twist_stamped, twist: TwistStamped / Twist on cmd_vel_raw, linear.x the '
              "profile's exact integral; joint_trajectory: one JointTrajectory of the whole "
              'motion on joint_trajectory_raw, a point every 1 / rate_hz with the position, '
              'velocity and acceleration of axis_joint.', '', read_only=True,
              choices=COMMAND_TYPES),
    ParamSpec('axis_joint', _DEFAULTS['axis_joint'],
              "The fork's axial joint in a joint_trajectory.", '', read_only=True),
)
