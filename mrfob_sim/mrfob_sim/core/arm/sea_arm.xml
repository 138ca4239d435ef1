<!--
  mrfob six-joint series-elastic arm (mrfob_sim.core.arm).

  Units: SI throughout. Lengths in m, masses in kg, inertias in kg m^2 (about the body's
  centre of mass, principal axes along the body frame), angles in rad, torques in N m,
  spring stiffness in N m/rad, time in s. Gravity 9.81 m/s^2 along -z.

  Each joint i is a series-elastic actuator, paper eq. (1):
    rotor hinge  joint<i>_motor  (angle theta_i), reflected inertia J_m as its armature;
    link hinge   joint<i>        (angle q_i), on the same axis;
    tendon       spring<i>       = theta_i - q_i with stiffness k: tau_s = k (theta_i - q_i),
                                   the joint-torque sensor the MR-FOB needs.
  A rotor body is a child of the link before it and carries only a token mass on its axis,
  so the rotor's kinetic energy is J_m theta_dot^2 / 2 (Spong's reduced model of a geared
  flexible joint: the gyroscopic coupling of a fast rotor is left out). The motor's mass is
  part of the link that carries it. The plant writes J_m, k and the surface pose from its
  parameters after loading (mrfob_sim.core.arm.model); the values below are the Table I
  defaults, so the file runs on its own (e.g. in MuJoCo's viewer).

  The end effector is the site "ee"; the contact surface is the plane through the site
  "surface" normal to its z axis. The actuator "surface_contact" is a site transmission of
  ee relative to surface along that normal: its length is the signed gap, its moment arm
  J^T n. The plant sets its force (ctrl, gain 1) from a penalty law of its own kernel
  (mrfob_sim.core.arm.kernels): MuJoCo's contact pipeline is off.

  Zero pose (all angles 0): the arm stretched along +x at shoulder height.
-->
<mujoco model="mrfob_sea_arm">
  <compiler angle="radian" autolimits="true"/>
  <option timestep="2.5e-4" integrator="RK4" gravity="0 0 -9.81">
    <flag contact="disable"/>
  </option>

  <default>
    <joint type="hinge" limited="false" damping="0" armature="0"/>
    <!-- Geoms are drawings only: no mass (explicit inertials), no collision. -->
    <geom contype="0" conaffinity="0" density="0" rgba="0.6 0.6 0.65 1"/>
    <default class="rotor">
      <joint armature="0.14"/>
      <geom type="cylinder" size="0.035 0.02" rgba="0.25 0.3 0.45 1"/>
    </default>
  </default>

  <worldbody>
    <geom name="pedestal" type="cylinder" pos="0 0 -0.05" size="0.08 0.05"/>
    <site name="surface" pos="0.45 0 0" zaxis="0 0 1"/>
    <geom name="surface_plate" type="box" pos="0.45 0 0" size="0.15 0.15 0.002"
          rgba="0.8 0.7 0.5 0.6"/>

    <body name="joint1_rotor" childclass="rotor">
      <joint name="joint1_motor" axis="0 0 1"/>
      <inertial pos="0 0 0" mass="1e-3" diaginertia="1e-8 1e-8 1e-8"/>
    </body>
    <body name="link1">
      <joint name="joint1" axis="0 0 1"/>
      <inertial pos="0 0 0.15" mass="2.0" diaginertia="0.016 0.016 0.004"/>
      <geom type="capsule" fromto="0 0 0 0 0 0.3" size="0.045"/>

      <body name="joint2_rotor" childclass="rotor" pos="0 0 0.3">
        <joint name="joint2_motor" axis="0 1 0"/>
        <inertial pos="0 0 0" mass="1e-3" diaginertia="1e-8 1e-8 1e-8"/>
      </body>
      <body name="link2" pos="0 0 0.3">
        <joint name="joint2" axis="0 1 0"/>
        <inertial pos="0.2 0 0" mass="0.8" diaginertia="0.0008 0.009 0.009"/>
        <geom type="capsule" fromto="0 0 0 0.35 0 0" size="0.035"/>

        <body name="joint3_rotor" childclass="rotor" pos="0.35 0 0">
          <joint name="joint3_motor" axis="0 1 0"/>
          <inertial pos="0 0 0" mass="1e-3" diaginertia="1e-8 1e-8 1e-8"/>
        </body>
        <body name="link3" pos="0.35 0 0">
          <joint name="joint3" axis="0 1 0"/>
          <inertial pos="0.16 0 0" mass="0.6" diaginertia="0.0005 0.005 0.005"/>
          <geom type="capsule" fromto="0 0 0 0.3 0 0" size="0.03"/>

          <body name="joint4_rotor" childclass="rotor" pos="0.3 0 0">
            <joint name="joint4_motor" axis="1 0 0"/>
            <inertial pos="0 0 0" mass="1e-3" diaginertia="1e-8 1e-8 1e-8"/>
          </body>
          <body name="link4" pos="0.3 0 0">
            <joint name="joint4" axis="1 0 0"/>
            <inertial pos="0.035 0 0" mass="0.35" diaginertia="0.0003 0.0004 0.0004"/>
            <geom type="capsule" fromto="0 0 0 0.07 0 0" size="0.028"/>

            <body name="joint5_rotor" childclass="rotor" pos="0.07 0 0">
              <joint name="joint5_motor" axis="0 1 0"/>
              <inertial pos="0 0 0" mass="1e-3" diaginertia="1e-8 1e-8 1e-8"/>
            </body>
            <body name="link5" pos="0.07 0 0">
              <joint name="joint5" axis="0 1 0"/>
              <inertial pos="0.035 0 0" mass="0.3" diaginertia="0.00025 0.0003 0.0003"/>
              <geom type="capsule" fromto="0 0 0 0.07 0 0" size="0.025"/>

              <body name="joint6_rotor" childclass="rotor" pos="0.07 0 0">
                <joint name="joint6_motor" axis="1 0 0"/>
                <inertial pos="0 0 0" mass="1e-3" diaginertia="1e-8 1e-8 1e-8"/>
              </body>
              <body name="link6" pos="0.07 0 0">
                <joint name="joint6" axis="1 0 0"/>
                <!-- Tool: a probe whose tip is 3 cm off the flange axis, so that joint 6
                     carries part of the contact force. -->
                <inertial pos="0.05 0.015 0" mass="0.2" diaginertia="0.0002 0.0003 0.0003"/>
                <geom type="capsule" fromto="0 0 0 0.06 0 0" size="0.02"/>
                <geom type="capsule" fromto="0.06 0 0 0.1 0.03 0" size="0.01"/>
                <site name="ee" pos="0.1 0.03 0" size="0.008"/>
              </body>
            </body>
          </body>
        </body>
      </body>
    </body>
  </worldbody>

  <tendon>
    <fixed name="spring1" stiffness="58" springlength="0">
      <joint joint="joint1_motor" coef="1"/><joint joint="joint1" coef="-1"/>
    </fixed>
    <fixed name="spring2" stiffness="58" springlength="0">
      <joint joint="joint2_motor" coef="1"/><joint joint="joint2" coef="-1"/>
    </fixed>
    <fixed name="spring3" stiffness="58" springlength="0">
      <joint joint="joint3_motor" coef="1"/><joint joint="joint3" coef="-1"/>
    </fixed>
    <fixed name="spring4" stiffness="58" springlength="0">
      <joint joint="joint4_motor" coef="1"/><joint joint="joint4" coef="-1"/>
    </fixed>
    <fixed name="spring5" stiffness="58" springlength="0">
      <joint joint="joint5_motor" coef="1"/><joint joint="joint5" coef="-1"/>
    </fixed>
    <fixed name="spring6" stiffness="58" springlength="0">
      <joint joint="joint6_motor" coef="1"/><joint joint="joint6" coef="-1"/>
    </fixed>
  </tendon>

  <actuator>
    <!-- Force [N] along the surface normal on ee; length = signed gap [m] (> 0: apart). -->
    <general name="surface_contact" site="ee" refsite="surface" gear="0 0 1 0 0 0"
             gaintype="fixed" gainprm="1" biastype="none"/>
  </actuator>
</mujoco>
