"""The signals a flexlink node process answers, for the processes that run it and for run_node.

No ROS import: the tools that start and stop node processes use these without rclpy.
"""

import signal

#: What stops an executable: Ctrl-C, and what ``ros2 launch`` sends after its SIGINT timeout.
STOP_SIGNALS = (signal.SIGINT, signal.SIGTERM)
#: What makes a node process print every thread's Python stack to stderr and go on
#: (``faulthandler``): ``kill -USR1 PID`` on a node that hangs shows where; a supervisor whose
#: stop timed out sends it before SIGKILL, so the log says where the node was stuck.
STACKS_SIGNAL = signal.SIGUSR1
