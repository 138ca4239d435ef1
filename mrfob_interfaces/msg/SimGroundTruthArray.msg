# Simulation ground truth of every simulated joint that a real actuator cannot measure, for
# energy analysis (eqs. 19-20 of the MR-FOB paper): the fields of SimGroundTruth as arrays in
# joint_names order (the joint_state profile publishes this one message per period).

std_msgs/Header header

# Stamped with the start t_k of the control period it describes.

string[] joint_names  # the simulated joints, in the order of every array below

float64[] tau_frc     # true friction torque tau_frc at t_k, with that period's tau_m [N m]
float64[] z           # LuGre bristle deflection z (0 for static models) [rad]
float64[] e_frc       # energy dissipated by friction up to t_k, E_frc = int theta' tau_frc dt [J]
