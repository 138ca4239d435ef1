# Preset "two_joints": written by `ros2 run mrfob_tools presets` from
# joint1: fig7.yaml controller 3, joint2: fig7.yaml controller 2; do not edit by hand.
# two series-elastic joints in the ros2_control profile (joint_state): joint1 as the
# validation preset (Fig. 7, MR-FOB f_r = f_m), joint2 the same actuator and environment
# with the MR-FOB f_r = 0; JointState on /joint_states, effort commands on
# /effort_controller/commands
# Use: ros2 run <pkg> <node> --ros-args --params-file <this file>; add
#   -p timing:=lockstep (and -p use_sim_time:=true for controller and reference)
# for a lockstep run. The torque limits are left at the nodes' defaults (50 N m).
actuator:
  ros__parameters:
    rate_hz: 2000.0  # [Hz]
    h: 0.0001  # [s]
    coupling: split_extrapolate
    joints: [joint1, joint2]
    interface: joint_state
    joint1.J_m: 0.14  # [kg m^2]
    joint1.k: 58.0  # [N m/rad]
    joint1.friction_model: stribeck
    joint1.friction_preset: validation
    joint2.J_m: 0.14  # [kg m^2]
    joint2.k: 58.0  # [N m/rad]
    joint2.friction_model: stribeck
    joint2.friction_preset: validation

environment:
  ros__parameters:
    rate_hz: 2000.0  # [Hz]
    h: 0.0001  # [s]
    coupling: split_extrapolate
    joints: [joint1, joint2]
    joint1.k: 58.0  # [N m/rad]
    joint1.damping: d_e
    joint1.J_e: 0.001  # [kg m^2]
    joint1.k_e: 5.0  # [N m/rad]
    joint1.d_e: 0.1414213562373095  # [N m s/rad]
    joint1.schedule_t: [15.0]  # [s]
    joint1.schedule_J_e: [1.0]  # [kg m^2]
    joint1.schedule_k_e: [100.0]  # [N m/rad]
    joint1.schedule_d_e: [20.0]  # [N m s/rad]
    joint2.k: 58.0  # [N m/rad]
    joint2.damping: d_e
    joint2.J_e: 0.001  # [kg m^2]
    joint2.k_e: 5.0  # [N m/rad]
    joint2.d_e: 0.1414213562373095  # [N m s/rad]
    joint2.schedule_t: [15.0]  # [s]
    joint2.schedule_J_e: [1.0]  # [kg m^2]
    joint2.schedule_k_e: [100.0]  # [N m/rad]
    joint2.schedule_d_e: [20.0]  # [N m s/rad]
