"""The names of the executors a flexlink node can spin with (its ``executor`` parameter).

Pure, so that the nodes' configurations can check the parameter without importing rclpy;
`flexlink_common.ros_executor` builds the executor a name stands for.
"""

#: ``single_threaded``: rclpy's SingleThreadedExecutor; ``events``: rclpy.experimental's
#: EventsExecutor.
EXECUTORS = ('single_threaded', 'events')
