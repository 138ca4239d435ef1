# Preset "simulation": written by `ros2 run mrfob_tools presets` from
# mrfob_tools/config/scenarios/fig4b.yaml (controller 0); do not edit by hand.
# paper Section IV (Figs. 4-5): Table I simulation column, LuGre friction of eq. (18), stiff
# environment J_e = 1, k_e = 1000 (critically damped), 10 kHz, omega_q = 2 pi 100 rad/s, PD
# + MR-FOB with J_r = 1.1 J_m, f_r = 0, chirp reference 0 -> 15 Hz at 15 s
# Use: ros2 run <pkg> <node> --ros-args --params-file <this file>; add
#   -p timing:=lockstep (and -p use_sim_time:=true for controller and reference)
# for a lockstep run. The torque limits are left at the nodes' defaults (50 N m).
controller:
  ros__parameters:
    rate_hz: 10000.0  # [Hz]
    mode: mrfob
    J_r: 0.154  # [kg m^2]
    f_r: 0.0  # [N m s/rad]
    omega_q: 628.3185307179587  # [rad/s]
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
    rate_hz: 10000.0  # [Hz]
    profile: chirp
    offset: 0.0  # [N m]
    amplitude: 1.0  # [N m]
    frequency: 0.0  # [Hz]
    frequency_end: 15.0  # [Hz]
    t_end: 15.0  # [s]
    t_step: 0.0  # [s]
