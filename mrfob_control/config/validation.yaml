# Preset "validation": written by `ros2 run mrfob_tools presets` from
# mrfob_tools/config/scenarios/fig7.yaml (controller 3); do not edit by hand.
# paper Section V / Fig. 7 in simulation: Table I validation column, static friction of eq.
# (21), soft environment (J_e = 0.001, k_e = 5, critically damped) switching to stiff (J_e =
# 1, k_e = 100, critically damped) at 15 s, 2 kHz, omega_q = 2 pi 20 rad/s, PD + MR-FOB with
# f_r = f_m, square-wave reference 0.6 + 0.2 sgn(sin(2 pi 0.2 t))
# Use: ros2 run <pkg> <node> --ros-args --params-file <this file>; add
#   -p timing:=lockstep (and -p use_sim_time:=true for controller and reference)
# for a lockstep run. The torque limits are left at the nodes' defaults (50 N m).
controller:
  ros__parameters:
    rate_hz: 2000.0  # [Hz]
    mode: mrfob
    J_r: 0.154  # [kg m^2]
    f_r: 0.26  # [N m s/rad]
    omega_q: 125.66370614359172  # [rad/s]
    P: 5.0  # [-]
    D: 0.1  # [s]
    omega_d: 628.3185307179587  # [rad/s]
    derivative_on: error
    velocity: given
    omega_v: 1256.6370614359173  # [rad/s]
    model.f_m: 0.26  # [N m s/rad]
    model.f_c: 0.401  # [N m]
    model.f_s: 0.439  # [N m]
    model.v_s: 0.01  # [rad/s]
    model.v_eps: 0.001  # [rad/s]
    J_m: 0.14  # [kg m^2]
    k: 58.0  # [N m/rad]
    allow_non_passive: false

reference:
  ros__parameters:
    rate_hz: 2000.0  # [Hz]
    profile: square
    offset: 0.6  # [N m]
    amplitude: 0.2  # [N m]
    frequency: 0.2  # [Hz]
    frequency_end: 0.0  # [Hz]
    t_end: 0.0  # [s]
    t_step: 0.0  # [s]
