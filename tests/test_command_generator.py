"""command_generator, the installed executable: the profile on its grid, then exit 0."""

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
    ros_node.spin_until(lambda: len(got) >= 51, 2.0)  # what is still in flight
    assert len(got) == 51  # duration_s * rate_hz + 1
    stamps = [m.header.stamp.sec * NS_PER_S + m.header.stamp.nanosec for m in got]
    assert all(b - a == NS_PER_S // 100 for a, b in zip(stamps, stamps[1:], strict=False))
    assert got[-1].accel.linear.x == 2.0
