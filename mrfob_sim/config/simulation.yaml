# Preset "simulation": written by `ros2 run mrfob_tools presets` from
# mrfob_tools/config/scenarios/fig4b.yaml (controller 0); do not edit by hand.
# paper Section IV (Figs. 4-5): Table I simulation column, LuGre friction of eq. (18), stiff
# environment J_e = 1, k_e = 1000 (critically damped), 10 kHz, omega_q = 2 pi 100 rad/s, PD
# + MR-FOB with J_r = 1.1 J_m, f_r = 0, chirp reference 0 -> 15 Hz at 15 s
# Use: ros2 run <pkg> <node> --ros-args --params-file <this file>; add
#   -p timing:=lockstep (and -p use_sim_time:=true for controller and reference)
# for a lockstep run. The torque limits are left at the nodes' defaults (50 N m).
actuator:
  ros__parameters:
    rate_hz: 10000.0  # [Hz]
    h: 0.0001  # [s]
    J_m: 0.14  # [kg m^2]
    k: 58.0  # [N m/rad]
    friction_model: lugre
    friction_preset: simulation
    coupling: split_extrapolate

environment:
  ros__parameters:
    rate_hz: 10000.0  # [Hz]
    h: 0.0001  # [s]
    k: 58.0  # [N m/rad]
    coupling: split_extrapolate
    damping: d_e
    J_e: 1.0  # [kg m^2]
    k_e: 1000.0  # [N m/rad]
    d_e: 63.245553203367585  # [N m s/rad]
