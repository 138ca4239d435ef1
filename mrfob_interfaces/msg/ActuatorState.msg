# State of the series-elastic actuator, eq. (1) of the MR-FOB paper:
#   J_m theta'' = tau_m - tau_e - tau_frc,   tau_e = k (theta - q)
# Published by the (simulated or real) actuator at every control period.

std_msgs/Header header

float64 theta        # motor angle theta at the output shaft [rad]
float64 theta_dot    # motor velocity theta' [rad/s]
float64 tau_e        # spring (interaction) torque tau_e = k (theta - q) [N m]
float64 tau_m        # motor torque applied over the period that ended at this stamp, after
                     # clamping and command timeout [N m]
bool command_timeout # that period ran with tau_m = 0 because no command came in time
bool saturated       # that period's command was clamped to the torque limit tau_max
bool environment_lost # no environment state arrived for too long (realtime: environment_timeout,
                     # the period ran with tau_m = 0; lockstep: the step waits, state re-sent)
float64 loop_latency # realtime: time from the stamp of the state the newest command of the
                     # period was computed from to that command's arrival here (one full
                     # state -> controller -> command loop) [s]; NaN if no command with a
                     # state_stamp came in the period, and always NaN in lockstep (wall time
                     # there would make runs differ)
