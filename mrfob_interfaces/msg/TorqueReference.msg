# Torque reference for the force controller.

std_msgs/Header header

float64 tau_ref      # desired interaction torque tau_ref [N m]
