<!--
  PUMA 560-like 6-DOF arm with a polishing tool and a wrist force/torque sensor.

  Source of every number below: P. Corke and B. Armstrong-Helouvry, "A search
  for consensus among model parameters reported for the PUMA 560 robot", ICRA
  1994, as tabulated in robotics-toolbox-python's Puma560
  (see docs/puma560.md). SI units (m, rad, kg, kg m^2).

  Frames (see models/README.md): standard DH, T_{i-1,i} = Rz(q_i) Tz(d_i) Tx(a_i) Rx(alpha_i).
  Body link_i is DH frame i-1 turned by q_i about its z axis (the hinge axis is
  the body's z); DH frame i sits in it at pos (a_i, 0, d_i), quat Rx(alpha_i),
  which is where link_{i+1} starts. Link i's centre of mass r_i and principal
  inertia, given in DH frame i, are mapped into the body by the same transform.
  The world frame is the DH base frame (z up, origin on the mounting surface;
  the 0.672 m shoulder height is d_1); joint angles are the DH q with no offset.

  Motor effects are KEPT, as the table's joint-side equivalents: armature = Jm G^2
  (reflected rotor inertia), damping = B G^2 (viscous friction). Coulomb
  friction is left out. Pinocchio honours armature but not damping: the computed
  torque adds the damping (plant.compensate_joint_damping).
-->
<mujoco model="puma560">
  <compiler angle="radian" autolimits="true"/>
  <option timestep="0.001" integrator="implicitfast" gravity="0 0 -9.81"/>

  <default>
    <default class="puma560">
      <joint type="hinge" axis="0 0 1"/>
      <!-- links are visual only: the tool tip is the one geom that collides -->
      <geom type="capsule" contype="0" conaffinity="0" group="2" rgba="0.75 0.75 0.78 1"/>
      <motor ctrllimited="false" gear="1"/>
      <default class="tool">
        <geom type="cylinder" rgba="0.2 0.2 0.2 1"/>
        <default class="tool_tip">
          <geom type="sphere" size="0.01" contype="1" conaffinity="0" condim="1" group="3" rgba="0.9 0.6 0.2 1"/>
        </default>
      </default>
    </default>
  </default>

  <worldbody>
    <body name="link1" childclass="puma560">
      <!-- m1: the table has no value (it does not enter tau_1, the COM being on the axis);
           10 kg is a plausible trunk mass. I_yy = 0.35 is the table's (about the joint-1 axis);
           I_xx = I_zz = 0.2 are chosen to satisfy the triangle inequality and do not enter any joint torque. -->
      <inertial pos="0 0 0.672" quat="0.70710678 0.70710678 0 0" mass="10" diaginertia="0.2 0.35 0.2"/>
      <joint name="joint1" range="-2.7925268 2.7925268" armature="0.784" damping="5.80"/>
      <geom name="link1_column" fromto="0 0 0 0 0 0.672" size="0.08"/>
      <body name="link2" pos="0 0 0.672" quat="0.70710678 0.70710678 0 0">
        <inertial pos="0.068 0.006 0.2275" mass="17.4" diaginertia="0.13 0.524 0.539"/>
        <joint name="joint2" range="-0.78539816 3.92699082" armature="2.325" damping="9.50"/>
        <geom name="link2_shoulder" fromto="0 0 0 0 0 0.2" size="0.07"/>
        <geom name="link2_upper_arm" fromto="0 0 0.2 0.4318 0 0.2" size="0.06"/>
        <body name="link3" pos="0.4318 0 0">
          <!-- the table's I_yy = 0.086 violates the triangle inequality (0.066 + 0.0125 < 0.086):
               no rigid body has it, and MuJoCo refuses it; set to 0.0785 = 0.066 + 0.0125 -->
          <inertial pos="0 0.07 0.16415" quat="0.70710678 -0.70710678 0 0" mass="4.8" diaginertia="0.066 0.0785 0.0125"/>
          <joint name="joint3" range="-3.92699082 0.78539816" armature="0.577" damping="3.98"/>
          <geom name="link3_elbow" fromto="0 0 0 0.0203 0 0.15005" size="0.05"/>
          <body name="link4" pos="0.0203 0 0.15005" quat="0.70710678 -0.70710678 0 0">
            <inertial pos="0 0 0.4508" quat="0.70710678 0.70710678 0 0" mass="0.82" diaginertia="1.8e-3 1.3e-3 1.8e-3"/>
            <joint name="joint4" range="-1.91986218 2.96705973" armature="0.191" damping="0.41"/>
            <geom name="link4_forearm" fromto="0 0 0 0 0 0.4318" size="0.04"/>
            <body name="link5" pos="0 0 0.4318" quat="0.70710678 0.70710678 0 0">
              <inertial pos="0 0 0" quat="0.70710678 -0.70710678 0 0" mass="0.34" diaginertia="0.3e-3 0.4e-3 0.3e-3"/>
              <joint name="joint5" range="-1.74532925 1.74532925" armature="0.171" damping="0.43"/>
              <geom name="link5_wrist" type="sphere" size="0.045"/>
              <body name="link6" quat="0.70710678 -0.70710678 0 0">
                <inertial pos="0 0 0.032" mass="0.09" diaginertia="0.15e-3 0.15e-3 0.04e-3"/>
                <joint name="joint6" range="-4.64257581 4.64257581" armature="0.194" damping="0.22"/>
                <geom name="link6_flange" fromto="0 0 0 0 0 0.056" size="0.03"/>
                <!-- polishing tool (this project's choice): mounted at the flange, 56 mm along z6;
                     0.3 kg, a 100 mm shank and a 10 mm ball tip. ft_sensor: the wrist F/T site
                     (tool side of the mount); tool_com: accelerometer at the tool's centre of mass -->
                <body name="tool" pos="0 0 0.056" childclass="tool">
                  <inertial pos="0 0 0.05" mass="0.3" diaginertia="3e-4 3e-4 6e-5"/>
                  <site name="ft_sensor" size="0.01"/>
                  <site name="tool_com" pos="0 0 0.05" size="0.005"/>
                  <geom name="tool_shank" fromto="0 0 0 0 0 0.1" size="0.015"/>
                  <geom name="tool_tip" class="tool_tip" pos="0 0 0.11"/>
                  <site name="tool_tip" pos="0 0 0.12" size="0.003"/>
                </body>
              </body>
            </body>
          </body>
        </body>
      </body>
    </body>
  </worldbody>

  <actuator>
    <motor name="joint1" class="puma560" joint="joint1"/>
    <motor name="joint2" class="puma560" joint="joint2"/>
    <motor name="joint3" class="puma560" joint="joint3"/>
    <motor name="joint4" class="puma560" joint="joint4"/>
    <motor name="joint5" class="puma560" joint="joint5"/>
    <motor name="joint6" class="puma560" joint="joint6"/>
  </actuator>

  <sensor>
    <force name="ft_force" site="ft_sensor"/>
    <torque name="ft_torque" site="ft_sensor"/>
    <accelerometer name="ft_accel" site="tool_com"/>
  </sensor>

  <keyframe>
    <!-- named poses of the toolbox: qz zero, qr ready, qs stretched, qn nominal -->
    <key name="qz" qpos="0 0 0 0 0 0"/>
    <key name="qr" qpos="0 1.5707963 -1.5707963 0 0 0"/>
    <key name="qs" qpos="0 0 -1.5707963 0 0 0"/>
    <key name="qn" qpos="0 0.78539816 3.14159265 0 0.78539816 0"/>
  </keyframe>
</mujoco>
