# Preset "arm": written by `ros2 run mrfob_tools presets` from the arm
# experiment (mrfob_tools/arm/protocol.py, controller 'PD + MR-FOB, f_r = f_m');
# do not edit by hand.
# the six-joint SEA arm on MuJoCo (docs/arm.md) under an MR-FOB per joint (f_r = f_m, Table
# I values at every joint), the outer loop pushing on the surface with the arm experiment's
# force steps and sine; soft surface (2000 N/m) switching to stiff (50000 N/m) at 10 s;
# JointState on /joint_states (motor side as <joint>_motor), effort commands on
# /effort_controller/commands, 2 kHz
# Use: ros2 run <pkg> <node> --ros-args --params-file <this file>; add
#   -p timing:=lockstep (and -p use_sim_time:=true for the controller) for a
# lockstep run. The torque limits are the arm's motors' (30 N m).
controller:
  ros__parameters:
    rate_hz: 2000.0  # [Hz]
    joints: [joint1, joint2, joint3, joint4, joint5, joint6]
    interface: joint_state
    joint1.mode: mrfob
    joint1.J_r: 0.15400000000000003  # [kg m^2]
    joint1.f_r: 0.26  # [N m s/rad]
    joint1.omega_q: 125.66370614359172  # [rad/s]
    joint1.P: 5.0  # [-]
    joint1.D: 0.1  # [s]
    joint1.omega_d: 628.3185307179587  # [rad/s]
    joint1.derivative_on: error
    joint1.velocity: given
    joint1.omega_v: 1256.6370614359173  # [rad/s]
    joint1.tau_max: 30.0  # [N m]
    joint1.model.f_m: 0.26  # [N m s/rad]
    joint1.model.f_c: 0.401  # [N m]
    joint1.model.f_s: 0.439  # [N m]
    joint1.model.v_s: 0.01  # [rad/s]
    joint1.model.v_eps: 0.001  # [rad/s]
    joint1.J_m: 0.14  # [kg m^2]
    joint1.k: 58.0  # [N m/rad]
    joint1.allow_non_passive: false
    joint1.theta_source: joint1_motor
    joint2.mode: mrfob
    joint2.J_r: 0.15400000000000003  # [kg m^2]
    joint2.f_r: 0.26  # [N m s/rad]
    joint2.omega_q: 125.66370614359172  # [rad/s]
    joint2.P: 5.0  # [-]
    joint2.D: 0.1  # [s]
    joint2.omega_d: 628.3185307179587  # [rad/s]
    joint2.derivative_on: error
    joint2.velocity: given
    joint2.omega_v: 1256.6370614359173  # [rad/s]
    joint2.tau_max: 30.0  # [N m]
    joint2.model.f_m: 0.26  # [N m s/rad]
    joint2.model.f_c: 0.401  # [N m]
    joint2.model.f_s: 0.439  # [N m]
    joint2.model.v_s: 0.01  # [rad/s]
    joint2.model.v_eps: 0.001  # [rad/s]
    joint2.J_m: 0.14  # [kg m^2]
    joint2.k: 58.0  # [N m/rad]
    joint2.allow_non_passive: false
    joint2.theta_source: joint2_motor
    joint3.mode: mrfob
    joint3.J_r: 0.15400000000000003  # [kg m^2]
    joint3.f_r: 0.26  # [N m s/rad]
    joint3.omega_q: 125.66370614359172  # [rad/s]
    joint3.P: 5.0  # [-]
    joint3.D: 0.1  # [s]
    joint3.omega_d: 628.3185307179587  # [rad/s]
    joint3.derivative_on: error
    joint3.velocity: given
    joint3.omega_v: 1256.6370614359173  # [rad/s]
    joint3.tau_max: 30.0  # [N m]
    joint3.model.f_m: 0.26  # [N m s/rad]
    joint3.model.f_c: 0.401  # [N m]
    joint3.model.f_s: 0.439  # [N m]
    joint3.model.v_s: 0.01  # [rad/s]
    joint3.model.v_eps: 0.001  # [rad/s]
    joint3.J_m: 0.14  # [kg m^2]
    joint3.k: 58.0  # [N m/rad]
    joint3.allow_non_passive: false
    joint3.theta_source: joint3_motor
    joint4.mode: mrfob
    joint4.J_r: 0.15400000000000003  # [kg m^2]
    joint4.f_r: 0.26  # [N m s/rad]
    joint4.omega_q: 125.66370614359172  # [rad/s]
    joint4.P: 5.0  # [-]
    joint4.D: 0.1  # [s]
    joint4.omega_d: 628.3185307179587  # [rad/s]
    joint4.derivative_on: error
    joint4.velocity: given
    joint4.omega_v: 1256.6370614359173  # [rad/s]
    joint4.tau_max: 30.0  # [N m]
    joint4.model.f_m: 0.26  # [N m s/rad]
    joint4.model.f_c: 0.401  # [N m]
    joint4.model.f_s: 0.439  # [N m]
    joint4.model.v_s: 0.01  # [rad/s]
    joint4.model.v_eps: 0.001  # [rad/s]
    joint4.J_m: 0.14  # [kg m^2]
    joint4.k: 58.0  # [N m/rad]
    joint4.allow_non_passive: false
    joint4.theta_source: joint4_motor
    joint5.mode: mrfob
    joint5.J_r: 0.15400000000000003  # [kg m^2]
    joint5.f_r: 0.26  # [N m s/rad]
    joint5.omega_q: 125.66370614359172  # [rad/s]
    joint5.P: 5.0  # [-]
    joint5.D: 0.1  # [s]
    joint5.omega_d: 628.3185307179587  # [rad/s]
    joint5.derivative_on: error
    joint5.velocity: given
    joint5.omega_v: 1256.6370614359173  # [rad/s]
    joint5.tau_max: 30.0  # [N m]
    joint5.model.f_m: 0.26  # [N m s/rad]
    joint5.model.f_c: 0.401  # [N m]
    joint5.model.f_s: 0.439  # [N m]
    joint5.model.v_s: 0.01  # [rad/s]
    joint5.model.v_eps: 0.001  # [rad/s]
    joint5.J_m: 0.14  # [kg m^2]
    joint5.k: 58.0  # [N m/rad]
    joint5.allow_non_passive: false
    joint5.theta_source: joint5_motor
    joint6.mode: mrfob
    joint6.J_r: 0.15400000000000003  # [kg m^2]
    joint6.f_r: 0.26  # [N m s/rad]
    joint6.omega_q: 125.66370614359172  # [rad/s]
    joint6.P: 5.0  # [-]
    joint6.D: 0.1  # [s]
    joint6.omega_d: 628.3185307179587  # [rad/s]
    joint6.derivative_on: error
    joint6.velocity: given
    joint6.omega_v: 1256.6370614359173  # [rad/s]
    joint6.tau_max: 30.0  # [N m]
    joint6.model.f_m: 0.26  # [N m s/rad]
    joint6.model.f_c: 0.401  # [N m]
    joint6.model.f_s: 0.439  # [N m]
    joint6.model.v_s: 0.01  # [rad/s]
    joint6.model.v_eps: 0.001  # [rad/s]
    joint6.J_m: 0.14  # [kg m^2]
    joint6.k: 58.0  # [N m/rad]
    joint6.allow_non_passive: false
    joint6.theta_source: joint6_motor
