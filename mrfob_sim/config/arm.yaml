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
arm:
  ros__parameters:
    rate_hz: 2000.0  # [Hz]
    h: 0.00025  # [s]
    contact_pose: [-0.28, -0.35, 1.56, -1.07, 1.16, -0.58]  # [rad]
    surface_tilt: 0.3490658503988659  # [rad]
    surface_offset: 0.0  # [m]
    surface.k_e: 2000.0  # [N/m]
    surface.d_e: 31.634843848345113  # [N s/m]
    surface.schedule_t: [10.0]  # [s]
    surface.schedule_k_e: [50000.0]  # [N/m]
    surface.schedule_d_e: [158.17421924172558]  # [N s/m]
    joint1.J_m: 0.14  # [kg m^2]
    joint1.k: 58.0  # [N m/rad]
    joint1.tau_max: 30.0  # [N m]
    joint1.friction_model: stribeck
    joint1.friction_preset: validation
    joint2.J_m: 0.14  # [kg m^2]
    joint2.k: 58.0  # [N m/rad]
    joint2.tau_max: 30.0  # [N m]
    joint2.friction_model: stribeck
    joint2.friction_preset: validation
    joint3.J_m: 0.14  # [kg m^2]
    joint3.k: 58.0  # [N m/rad]
    joint3.tau_max: 30.0  # [N m]
    joint3.friction_model: stribeck
    joint3.friction_preset: validation
    joint4.J_m: 0.14  # [kg m^2]
    joint4.k: 58.0  # [N m/rad]
    joint4.tau_max: 30.0  # [N m]
    joint4.friction_model: stribeck
    joint4.friction_preset: validation
    joint5.J_m: 0.14  # [kg m^2]
    joint5.k: 58.0  # [N m/rad]
    joint5.tau_max: 30.0  # [N m]
    joint5.friction_model: stribeck
    joint5.friction_preset: validation
    joint6.J_m: 0.14  # [kg m^2]
    joint6.k: 58.0  # [N m/rad]
    joint6.tau_max: 30.0  # [N m]
    joint6.friction_model: stribeck
    joint6.friction_preset: validation

outer_loop:
  ros__parameters:
    rate_hz: 2000.0  # [Hz]
    contact_pose: [-0.28, -0.35, 1.56, -1.07, 1.16, -0.58]  # [rad]
    surface_tilt: 0.3490658503988659  # [rad]
    mass_scale: [1.0, 1.0, 1.0, 1.0, 1.0, 1.0]  # [-]
    hold.K_t: 200.0  # [N/m]
    hold.D_t: 5.0  # [N s/m]
    hold.K_r: 1.0  # [N m/rad]
    hold.D_r: 0.02  # [N m s/rad]
    push.step_levels: [5.0, 11.0, 5.0]  # [N]
    push.step_duration: 2.0  # [s]
    push.sine_offset: 8.0  # [N]
    push.sine_amplitude: 3.0  # [N]
    push.sine_frequency: 0.5  # [Hz]
    push.sine_duration: 4.0  # [s]
