# State of the (virtual) environment  J_e q'' + d_e q' + k_e q = tau_e.

std_msgs/Header header

float64 q            # joint (environment) angle q [rad]
float64 q_dot        # joint velocity q' [rad/s]
float64 j_e          # environment inertia J_e in force [kg m^2]
float64 d_e          # environment damping d_e in force [N m s/rad]
float64 k_e          # environment stiffness k_e in force [N m/rad]
