# Preset "six_joints": written by `ros2 run mrfob_tools presets` from
# joint1: fig7.yaml controller 3, joint2: fig7.yaml controller 3, joint3: fig7.yaml controller 3, joint4: fig7.yaml controller 3, joint5: fig7.yaml controller 3, joint6: fig7.yaml controller 3; do not edit by hand.
# six series-elastic joints in the ros2_control profile (joint_state), each as the
# validation preset (Fig. 7, MR-FOB f_r = f_m) with its own actuator and environment: the
# real-time load of a six-joint arm with one JointState in and one effort command out per
# period
# Use: ros2 run <pkg> <node> --ros-args --params-file <this file>; add
#   -p timing:=lockstep (and -p use_sim_time:=true for controller and reference)
# for a lockstep run. The torque limits are left at the nodes' defaults (50 N m).
actuator:
  ros__parameters:
    rate_hz: 2000.0  # [Hz]
    h: 0.0001  # [s]
    coupling: split_extrapolate
    joints: [joint1, joint2, joint3, joint4, joint5, joint6]
    interface: joint_state
    joint1.J_m: 0.14  # [kg m^2]
    joint1.k: 58.0  # [N m/rad]
    joint1.friction_model: stribeck
    joint1.friction_preset: validation
    joint2.J_m: 0.14  # [kg m^2]
    joint2.k: 58.0  # [N m/rad]
    joint2.friction_model: stribeck
    joint2.friction_preset: validation
    joint3.J_m: 0.14  # [kg m^2]
    joint3.k: 58.0  # [N m/rad]
    joint3.friction_model: stribeck
    joint3.friction_preset: validation
    joint4.J_m: 0.14  # [kg m^2]
    joint4.k: 58.0  # [N m/rad]
    joint4.friction_model: stribeck
    joint4.friction_preset: validation
    joint5.J_m: 0.14  # [kg m^2]
    joint5.k: 58.0  # [N m/rad]
    joint5.friction_model: stribeck
    joint5.friction_preset: validation
    joint6.J_m: 0.14  # [kg m^2]
    joint6.k: 58.0  # [N m/rad]
    joint6.friction_model: stribeck
    joint6.friction_preset: validation

environment:
  ros__parameters:
    rate_hz: 2000.0  # [Hz]
    h: 0.0001  # [s]
    coupling: split_extrapolate
    joints: [joint1, joint2, joint3, joint4, joint5, joint6]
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
    joint3.k: 58.0  # [N m/rad]
    joint3.damping: d_e
    joint3.J_e: 0.001  # [kg m^2]
    joint3.k_e: 5.0  # [N m/rad]
    joint3.d_e: 0.1414213562373095  # [N m s/rad]
    joint3.schedule_t: [15.0]  # [s]
    joint3.schedule_J_e: [1.0]  # [kg m^2]
    joint3.schedule_k_e: [100.0]  # [N m/rad]
    joint3.schedule_d_e: [20.0]  # [N m s/rad]
    joint4.k: 58.0  # [N m/rad]
    joint4.damping: d_e
    joint4.J_e: 0.001  # [kg m^2]
    joint4.k_e: 5.0  # [N m/rad]
    joint4.d_e: 0.1414213562373095  # [N m s/rad]
    joint4.schedule_t: [15.0]  # [s]
    joint4.schedule_J_e: [1.0]  # [kg m^2]
    joint4.schedule_k_e: [100.0]  # [N m/rad]
    joint4.schedule_d_e: [20.0]  # [N m s/rad]
    joint5.k: 58.0  # [N m/rad]
    joint5.damping: d_e
    joint5.J_e: 0.001  # [kg m^2]
    joint5.k_e: 5.0  # [N m/rad]
    joint5.d_e: 0.1414213562373095  # [N m s/rad]
    joint5.schedule_t: [15.0]  # [s]
    joint5.schedule_J_e: [1.0]  # [kg m^2]
    joint5.schedule_k_e: [100.0]  # [N m/rad]
    joint5.schedule_d_e: [20.0]  # [N m s/rad]
    joint6.k: 58.0  # [N m/rad]
    joint6.damping: d_e
    joint6.J_e: 0.001  # [kg m^2]
    joint6.k_e: 5.0  # [N m/rad]
    joint6.d_e: 0.1414213562373095  # [N m s/rad]
    joint6.schedule_t: [15.0]  # [s]
    joint6.schedule_J_e: [1.0]  # [kg m^2]
    joint6.schedule_k_e: [100.0]  # [N m/rad]
    joint6.schedule_d_e: [20.0]  # [N m s/rad]
