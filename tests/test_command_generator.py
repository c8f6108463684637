"""command_generator, the installed executable: the profile on its grid, then exit 0."""

import itertools

import pytest

NS_PER_S = 1_000_000_000
TIMEOUT_S = 30.0


def test_publishes_the_profile_on_its_grid_then_exits_0(start_executable, ros_node) -> None:
    from geometry_msgs.msg import AccelStamped

    got: list = []
    ros_node.node.create_subscription(AccelStamped, 'cmd_accel_raw', got.append, 1000)
    proc = start_executable('flexlink_tools', 'command_generator', '-p', 'duration_s:=0.5',
                            '-p', 'rate_hz:=100.0', '-p', 'start_delay_s:=0.2', '-p',
                            'ramp_s:=0.2', '-p', 'accel_mps2:=2.0', '-p',
                            'wait_for_subscribers:=1')
    # spin while it runs: the samples come live
    assert ros_node.spin_until(lambda: proc.popen.poll() is not None, TIMEOUT_S), proc.log()
    assert proc.popen.returncode == 0, proc.log()
    assert 'profile done' in proc.log()
    ros_node.spin_until(lambda: len(got) >= 51, TIMEOUT_S)  # what is still in flight
    assert len(got) == 51  # duration_s * rate_hz + 1
    stamps = [m.header.stamp.sec * NS_PER_S + m.header.stamp.nanosec for m in got]
    assert all(b - a == NS_PER_S // 100 for a, b in itertools.pairwise(stamps))
    assert got[-1].accel.linear.x == 2.0


GENERATOR_ARGS = ('-p', 'duration_s:=1.0', '-p', 'rate_hz:=100.0', '-p', 'start_delay_s:=0.2',
                  '-p', 'profile:=trapezoid', '-p', 'ramp_s:=0.2', '-p', 'hold_s:=0.3',
                  '-p', 'accel_mps2:=2.0', '-p', 'wait_for_subscribers:=1')


def _run(start_executable, ros_node, msg_type, topic: str, command_type: str) -> list:
    got: list = []
    ros_node.node.create_subscription(msg_type, topic, got.append, 1000)
    proc = start_executable('flexlink_tools', 'command_generator', *GENERATOR_ARGS,
                            '-p', f'command_type:={command_type}')
    assert ros_node.spin_until(lambda: proc.popen.poll() is not None, TIMEOUT_S), proc.log()
    assert proc.popen.returncode == 0, proc.log()
    return got


def test_twist_stamped_carries_the_exact_velocity(start_executable, ros_node) -> None:
    import numpy as np
    from geometry_msgs.msg import TwistStamped

    got = _run(start_executable, ros_node, TwistStamped, 'cmd_vel_raw', 'twist_stamped')
    ros_node.spin_until(lambda: len(got) >= 101, TIMEOUT_S)
    assert len(got) == 101
    v = np.array([m.twist.linear.x for m in got])
    # the trapezoid's velocity: a ramp 0 -> 2 m/s^2 over 0.2 s gives 0.2 m/s, the hold 0.6 m/s
    # more, the ramp down 0.2 m/s: 1.0 m/s, held; at 0.1 s, 2 * 0.1^2 / (2 * 0.2) = 0.05 m/s
    assert v[10] == pytest.approx(0.05, rel=1e-12)
    assert v[20] == pytest.approx(0.2, rel=1e-12)
    assert v[-1] == pytest.approx(1.0, rel=1e-12)
    assert np.all(np.diff(v) >= 0.0)


def test_joint_trajectory_is_the_whole_motion(start_executable, ros_node) -> None:
    import numpy as np
    from trajectory_msgs.msg import JointTrajectory

    got = _run(start_executable, ros_node, JointTrajectory, 'joint_trajectory_raw',
               'joint_trajectory')
    ros_node.spin_until(lambda: bool(got), TIMEOUT_S)
    assert len(got) == 1
    msg = got[0]
    assert list(msg.joint_names) == ['fork_axis'] and len(msg.points) == 101
    t = np.array([p.time_from_start.sec + p.time_from_start.nanosec * 1e-9 for p in msg.points])
    x, v, a = (np.array([getattr(p, f)[0] for p in msg.points])
               for f in ('positions', 'velocities', 'accelerations'))
    assert np.allclose(np.diff(t), 0.01, atol=1e-12)
    assert a[20] == pytest.approx(2.0) and a[-1] == 0.0
    # consistent: the positions are the velocities' integral, the velocities the accelerations'
    np.testing.assert_allclose(np.diff(v), (a[1:] + a[:-1]) / 2 * 0.01, atol=1e-12)
    dx = np.diff(x)
    trapezoid = (v[1:] + v[:-1]) / 2 * 0.01
    np.testing.assert_allclose(dx, trapezoid, atol=2.0 * 0.01**3)  # the rule's error: a' h^3/12
    assert v[-1] == pytest.approx(1.0, rel=1e-12)


def test_every_sample_is_the_profile_at_its_time(start_executable, ros_node) -> None:
    """Past a block of samples evaluated at once too: each one equals the profile's own value."""
    from flexlink_tools.command_generator_node import SAMPLE_BLOCK
    from flexlink_tools.profiles import Profile, ProfileKind
    from geometry_msgs.msg import AccelStamped

    rate_hz, duration_s = 1000.0, 1.5
    n = round(rate_hz * duration_s) + 1
    assert n > SAMPLE_BLOCK  # the samples span two blocks
    got: list = []
    ros_node.node.create_subscription(AccelStamped, 'cmd_accel_raw', got.append, 2 * n)
    proc = start_executable('flexlink_tools', 'command_generator', '-p',
                            f'duration_s:={duration_s}', '-p', f'rate_hz:={rate_hz}', '-p',
                            'start_delay_s:=0.2', '-p', 'profile:=trapezoid', '-p',
                            'ramp_s:=0.5', '-p', 'hold_s:=0.3', '-p', 'accel_mps2:=2.0',
                            '-p', 'wait_for_subscribers:=1')
    assert ros_node.spin_until(lambda: proc.popen.poll() is not None, TIMEOUT_S), proc.log()
    assert proc.popen.returncode == 0, proc.log()
    ros_node.spin_until(lambda: len(got) >= n, TIMEOUT_S)  # acknowledged: queued here
    assert len(got) == n
    profile = Profile(ProfileKind.TRAPEZOID, 2.0, 0.5, 0.3)
    period_ns = NS_PER_S // 1000
    expected = [float(profile.accel_at(k * period_ns / NS_PER_S)) for k in range(n)]
    assert [m.accel.linear.x for m in got] == expected
