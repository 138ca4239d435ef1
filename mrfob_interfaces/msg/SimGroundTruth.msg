# Simulation ground truth that a real actuator cannot measure, for energy analysis
# (eqs. 19-20 of the MR-FOB paper).

std_msgs/Header header

float64 tau_frc      # true friction torque tau_frc acting on the motor [N m]
float64 z            # LuGre bristle deflection z (0 for static models) [rad]
float64 e_frc        # energy dissipated by friction E_frc = int theta' tau_frc dt [J]
