# Internal state of the force controller at one tick, for every joint it drives: the fields
# of ControllerState as arrays in joint_names order (the joint_state profile publishes this one
# message per tick, not one ControllerState per joint).

std_msgs/Header header

string[] joint_names  # the controller's joints, in the order of every array below

float64[] tau_ref     # torque reference tau_ref [N m]
float64[] tau_e       # measured interaction torque tau_e [N m]
float64[] tau_err     # tracking error tau_err = tau_ref - tau_e [N m]
float64[] u           # feedback part of the force control law (PD output incl. feed-forward) [N m]
float64[] tau_frc_hat # friction estimate / compensation torque tau_frc_hat [N m]
float64[] tau_m       # commanded motor torque tau_m = u + tau_frc_hat, after clamping [N m]
float64[] theta_dot   # velocity used by the observer (measured or estimated) [rad/s]

string[] mode         # compensation in force: none | model | mrfob | dob
float64[] j_r         # MR-FOB reference inertia J_r in force [kg m^2]
float64[] f_r         # MR-FOB reference viscous friction f_r in force [N m s/rad]
float64[] omega_q     # MR-FOB low-pass cut-off omega_q in force [rad/s]

bool[] stale_input    # no usable state for this joint this tick (tau_m forced to 0)
bool[] saturated      # tau_m was clamped to the torque limit
bool[] environment_lost # the state in use flags environment_lost (tau_m forced to 0)
string[] fault        # why the joint commanded 0 N m without using its input ('' when used)
uint64 tick           # controller tick counter since start [1]
