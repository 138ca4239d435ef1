# Motor torque command from the force controller to the actuator.

std_msgs/Header header

float64 tau_m        # commanded motor torque tau_m [N m]
