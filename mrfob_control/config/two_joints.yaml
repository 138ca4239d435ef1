# Preset "two_joints": written by `ros2 run mrfob_tools presets` from
# joint1: fig7.yaml controller 3, joint2: fig7.yaml controller 2; do not edit by hand.
# two series-elastic joints in the ros2_control profile (joint_state): joint1 as the
# validation preset (Fig. 7, MR-FOB f_r = f_m), joint2 the same actuator and environment
# with the MR-FOB f_r = 0; JointState on /joint_states, effort commands on
# /effort_controller/commands
# Use: ros2 run <pkg> <node> --ros-args --params-file <this file>; add
#   -p timing:=lockstep (and -p use_sim_time:=true for controller and reference)
# for a lockstep run. The torque limits are left at the nodes' defaults (50 N m).
controller:
  ros__parameters:
    rate_hz: 2000.0  # [Hz]
    joints: [joint1, joint2]
    interface: joint_state
    joint1.mode: mrfob
    joint1.J_r: 0.154  # [kg m^2]
    joint1.f_r: 0.26  # [N m s/rad]
    joint1.omega_q: 125.66370614359172  # [rad/s]
    joint1.P: 5.0  # [-]
    joint1.D: 0.1  # [s]
    joint1.omega_d: 628.3185307179587  # [rad/s]
    joint1.derivative_on: error
    joint1.velocity: given
    joint1.omega_v: 1256.6370614359173  # [rad/s]
    joint1.model.f_m: 0.26  # [N m s/rad]
    joint1.model.f_c: 0.401  # [N m]
    joint1.model.f_s: 0.439  # [N m]
    joint1.model.v_s: 0.01  # [rad/s]
    joint1.model.v_eps: 0.001  # [rad/s]
    joint1.J_m: 0.14  # [kg m^2]
    joint1.k: 58.0  # [N m/rad]
    joint1.allow_non_passive: false
    joint2.mode: mrfob
    joint2.J_r: 0.154  # [kg m^2]
    joint2.f_r: 0.0  # [N m s/rad]
    joint2.omega_q: 125.66370614359172  # [rad/s]
    joint2.P: 5.0  # [-]
    joint2.D: 0.1  # [s]
    joint2.omega_d: 628.3185307179587  # [rad/s]
    joint2.derivative_on: error
    joint2.velocity: given
    joint2.omega_v: 1256.6370614359173  # [rad/s]
    joint2.model.f_m: 0.26  # [N m s/rad]
    joint2.model.f_c: 0.401  # [N m]
    joint2.model.f_s: 0.439  # [N m]
    joint2.model.v_s: 0.01  # [rad/s]
    joint2.model.v_eps: 0.001  # [rad/s]
    joint2.J_m: 0.14  # [kg m^2]
    joint2.k: 58.0  # [N m/rad]
    joint2.allow_non_passive: false

reference:
  ros__parameters:
    rate_hz: 2000.0  # [Hz]
    joints: [joint1, joint2]
    interface: joint_state
    joint1.profile: square
    joint1.offset: 0.6  # [N m]
    joint1.amplitude: 0.2  # [N m]
    joint1.frequency: 0.2  # [Hz]
    joint1.frequency_end: 0.0  # [Hz]
    joint1.t_end: 0.0  # [s]
    joint1.t_step: 0.0  # [s]
    joint2.profile: square
    joint2.offset: 0.6  # [N m]
    joint2.amplitude: 0.2  # [N m]
    joint2.frequency: 0.2  # [Hz]
    joint2.frequency_end: 0.0  # [Hz]
    joint2.t_end: 0.0  # [s]
    joint2.t_step: 0.0  # [s]
