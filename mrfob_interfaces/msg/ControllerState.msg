# Internal state of the force controller (PD + friction compensation) at one tick.

std_msgs/Header header

float64 tau_ref      # torque reference tau_ref [N m]
float64 tau_e        # measured interaction torque tau_e [N m]
float64 tau_err      # tracking error tau_err = tau_ref - tau_e [N m]
float64 u            # feedback part of the force control law (PD output incl. feed-forward) [N m]
float64 tau_frc_hat  # friction estimate / compensation torque tau_frc_hat [N m]
float64 tau_m        # commanded motor torque tau_m = u + tau_frc_hat, after clamping [N m]
float64 theta_dot    # velocity used by the observer (measured or estimated) [rad/s]

string mode          # compensation in force: none | model | mrfob | dob
float64 j_r          # MR-FOB reference inertia J_r in force [kg m^2]
float64 f_r          # MR-FOB reference viscous friction f_r in force [N m s/rad]
float64 omega_q      # MR-FOB low-pass cut-off omega_q in force [rad/s]

bool stale_input     # true when no actuator state arrived for too long (tau_m forced to 0)
bool saturated       # true when tau_m was clamped to the torque limit
uint64 tick          # controller tick counter since start [1]
bool environment_lost # the actuator state in use flags environment_lost (realtime: tau_m forced to 0)
string fault         # why this tick commanded 0 N m without using its input: 'stale input',
                     # 'environment lost', or what was wrong with this joint's input ('' when
                     # the input was used)
