# Motor torque command from the force controller to the actuator.

std_msgs/Header header

float64 tau_m        # commanded motor torque tau_m [N m]
builtin_interfaces/Time state_stamp  # header stamp of the actuator_state this command was
                                    # computed from; zero when none was (stale input)
