# Preset "six_joints": written by `ros2 run mrfob_tools presets` from
# joint1: fig7.yaml controller 3, joint2: fig7.yaml controller 3, joint3: fig7.yaml controller 3, joint4: fig7.yaml controller 3, joint5: fig7.yaml controller 3, joint6: fig7.yaml controller 3; do not edit by hand.
# six series-elastic joints in the ros2_control profile (joint_state), each as the
# validation preset (Fig. 7, MR-FOB f_r = f_m) with its own actuator and environment: the
# real-time load of a six-joint arm with one JointState in and one effort command out per
# period
# Use: ros2 run <pkg> <node> --ros-args --params-file <this file>; add
#   -p timing:=lockstep (and -p use_sim_time:=true for controller and reference)
# for a lockstep run. The torque limits are left at the nodes' defaults (50 N m).
controller:
  ros__parameters:
    rate_hz: 2000.0  # [Hz]
    joints: [joint1, joint2, joint3, joint4, joint5, joint6]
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
    joint2.f_r: 0.26  # [N m s/rad]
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
    joint3.mode: mrfob
    joint3.J_r: 0.154  # [kg m^2]
    joint3.f_r: 0.26  # [N m s/rad]
    joint3.omega_q: 125.66370614359172  # [rad/s]
    joint3.P: 5.0  # [-]
    joint3.D: 0.1  # [s]
    joint3.omega_d: 628.3185307179587  # [rad/s]
    joint3.derivative_on: error
    joint3.velocity: given
    joint3.omega_v: 1256.6370614359173  # [rad/s]
    joint3.model.f_m: 0.26  # [N m s/rad]
    joint3.model.f_c: 0.401  # [N m]
    joint3.model.f_s: 0.439  # [N m]
    joint3.model.v_s: 0.01  # [rad/s]
    joint3.model.v_eps: 0.001  # [rad/s]
    joint3.J_m: 0.14  # [kg m^2]
    joint3.k: 58.0  # [N m/rad]
    joint3.allow_non_passive: false
    joint4.mode: mrfob
    joint4.J_r: 0.154  # [kg m^2]
    joint4.f_r: 0.26  # [N m s/rad]
    joint4.omega_q: 125.66370614359172  # [rad/s]
    joint4.P: 5.0  # [-]
    joint4.D: 0.1  # [s]
    joint4.omega_d: 628.3185307179587  # [rad/s]
    joint4.derivative_on: error
    joint4.velocity: given
    joint4.omega_v: 1256.6370614359173  # [rad/s]
    joint4.model.f_m: 0.26  # [N m s/rad]
    joint4.model.f_c: 0.401  # [N m]
    joint4.model.f_s: 0.439  # [N m]
    joint4.model.v_s: 0.01  # [rad/s]
    joint4.model.v_eps: 0.001  # [rad/s]
    joint4.J_m: 0.14  # [kg m^2]
    joint4.k: 58.0  # [N m/rad]
    joint4.allow_non_passive: false
    joint5.mode: mrfob
    joint5.J_r: 0.154  # [kg m^2]
    joint5.f_r: 0.26  # [N m s/rad]
    joint5.omega_q: 125.66370614359172  # [rad/s]
    joint5.P: 5.0  # [-]
    joint5.D: 0.1  # [s]
    joint5.omega_d: 628.3185307179587  # [rad/s]
    joint5.derivative_on: error
    joint5.velocity: given
    joint5.omega_v: 1256.6370614359173  # [rad/s]
    joint5.model.f_m: 0.26  # [N m s/rad]
    joint5.model.f_c: 0.401  # [N m]
    joint5.model.f_s: 0.439  # [N m]
    joint5.model.v_s: 0.01  # [rad/s]
    joint5.model.v_eps: 0.001  # [rad/s]
    joint5.J_m: 0.14  # [kg m^2]
    joint5.k: 58.0  # [N m/rad]
    joint5.allow_non_passive: false
    joint6.mode: mrfob
    joint6.J_r: 0.154  # [kg m^2]
    joint6.f_r: 0.26  # [N m s/rad]
    joint6.omega_q: 125.66370614359172  # [rad/s]
    joint6.P: 5.0  # [-]
    joint6.D: 0.1  # [s]
    joint6.omega_d: 628.3185307179587  # [rad/s]
    joint6.derivative_on: error
    joint6.velocity: given
    joint6.omega_v: 1256.6370614359173  # [rad/s]
    joint6.model.f_m: 0.26  # [N m s/rad]
    joint6.model.f_c: 0.401  # [N m]
    joint6.model.f_s: 0.439  # [N m]
    joint6.model.v_s: 0.01  # [rad/s]
    joint6.model.v_eps: 0.001  # [rad/s]
    joint6.J_m: 0.14  # [kg m^2]
    joint6.k: 58.0  # [N m/rad]
    joint6.allow_non_passive: false

reference:
  ros__parameters:
    rate_hz: 2000.0  # [Hz]
    joints: [joint1, joint2, joint3, joint4, joint5, joint6]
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
    joint3.profile: square
    joint3.offset: 0.6  # [N m]
    joint3.amplitude: 0.2  # [N m]
    joint3.frequency: 0.2  # [Hz]
    joint3.frequency_end: 0.0  # [Hz]
    joint3.t_end: 0.0  # [s]
    joint3.t_step: 0.0  # [s]
    joint4.profile: square
    joint4.offset: 0.6  # [N m]
    joint4.amplitude: 0.2  # [N m]
    joint4.frequency: 0.2  # [Hz]
    joint4.frequency_end: 0.0  # [Hz]
    joint4.t_end: 0.0  # [s]
    joint4.t_step: 0.0  # [s]
    joint5.profile: square
    joint5.offset: 0.6  # [N m]
    joint5.amplitude: 0.2  # [N m]
    joint5.frequency: 0.2  # [Hz]
    joint5.frequency_end: 0.0  # [Hz]
    joint5.t_end: 0.0  # [s]
    joint5.t_step: 0.0  # [s]
    joint6.profile: square
    joint6.offset: 0.6  # [N m]
    joint6.amplitude: 0.2  # [N m]
    joint6.frequency: 0.2  # [Hz]
    joint6.frequency_end: 0.0  # [Hz]
    joint6.t_end: 0.0  # [s]
    joint6.t_step: 0.0  # [s]
