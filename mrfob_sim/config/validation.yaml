# Preset "validation": written by `ros2 run mrfob_tools presets` from
# mrfob_tools/config/scenarios/fig7.yaml (controller 3); do not edit by hand.
# paper Section V / Fig. 7 in simulation: Table I validation column, static friction of eq.
# (21), soft environment (J_e = 0.001, k_e = 5, critically damped) switching to stiff (J_e =
# 1, k_e = 100, critically damped) at 15 s, 2 kHz, omega_q = 2 pi 20 rad/s, PD + MR-FOB with
# f_r = f_m, square-wave reference 0.6 + 0.2 sgn(sin(2 pi 0.2 t))
# Use: ros2 run <pkg> <node> --ros-args --params-file <this file>; add
#   -p timing:=lockstep (and -p use_sim_time:=true for controller and reference)
# for a lockstep run. The torque limits are left at the nodes' defaults (50 N m).
actuator:
  ros__parameters:
    rate_hz: 2000.0  # [Hz]
    h: 0.0001  # [s]
    J_m: 0.14  # [kg m^2]
    k: 58.0  # [N m/rad]
    friction_model: stribeck
    friction_preset: validation
    coupling: split_extrapolate

environment:
  ros__parameters:
    rate_hz: 2000.0  # [Hz]
    h: 0.0001  # [s]
    k: 58.0  # [N m/rad]
    coupling: split_extrapolate
    damping: d_e
    J_e: 0.001  # [kg m^2]
    k_e: 5.0  # [N m/rad]
    d_e: 0.1414213562373095  # [N m s/rad]
    schedule_t: [15.0]  # [s]
    schedule_J_e: [1.0]  # [kg m^2]
    schedule_k_e: [100.0]  # [N m/rad]
    schedule_d_e: [20.0]  # [N m s/rad]
