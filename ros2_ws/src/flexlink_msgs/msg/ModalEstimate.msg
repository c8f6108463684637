# Modes of the fork identified from the free vibration after one move, published by
# flexlink_tools' identifier_node once per window (accepted or not).
#
# A window starts when the shaped command (cmd_accel) has come back to rest after a move and
# ends window_s later, or earlier when the next move starts. Its samples are the tip deflection
# of link_state [m], or one axis of a tip accelerometer (sensor_msgs/Imu) [m/s^2].

std_msgs/Header header                  # stamp: the end of the window
builtin_interfaces/Time window_start    # first instant of the free vibration
builtin_interfaces/Time window_end      # last instant of the window
string signal                           # 'tip_deflection' or 'imu.linear_acceleration.<axis>'

bool accepted                           # false: nothing below is used (see rejection)
string rejection                        # why the window was not used, '' if accepted

# Modes ascending in frequency; empty when not accepted.
float64[] frequencies                   # undamped natural frequency of each mode [Hz]
float64[] damping_ratios                # damping ratio of each mode [-]
float64[] frequency_std                 # standard error of each frequency [Hz]
float64[] damping_ratio_std             # standard error of each damping ratio [-]
float64 quality                         # 1 - misfit variance / signal variance [-], 1: exact
float64 peak_to_peak                    # max - min of the window's samples [m or m/s^2]

uint32 moves_used                       # consistent accepted windows behind the retune policy now [-]
bool retuned                            # true: this estimate sent the shaper its new parameters
uint64 windows                          # windows closed since start [-]
uint64 rejected_windows                 # of windows: not accepted [-]
uint64 bad_samples                      # samples/commands dropped (unreadable, non-finite, stamped backwards or before 0) [-]
uint64 lost_messages                    # messages the middleware reported lost [-]
uint64 retunes                          # shaper parameter changes made since start [-]
