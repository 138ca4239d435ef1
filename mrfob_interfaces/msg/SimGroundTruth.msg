# Simulation ground truth that a real actuator cannot measure, for energy analysis
# (eqs. 19-20 of the MR-FOB paper).

std_msgs/Header header

# Stamped with the start t_k of the control period it describes.

float64 tau_frc      # true friction torque tau_frc at t_k, with that period's tau_m [N m]
float64 z            # LuGre bristle deflection z (0 for static models) [rad]
float64 e_frc        # energy dissipated by friction up to t_k, E_frc = int theta' tau_frc dt [J]
