<!--
  1-DOF contact case of the paper (section 4.2): a 1 kg slider on a prismatic
  joint presses a compliant surface along +x (the surface normal n points into
  the surface, i.e. along +x).

  Sources:
    - real mass m_r = 1 kg (slider 0.95 kg + tool 0.05 kg), paper section 4.2;
    - unmodelled friction F_f = -sign(v) (1.2 |v| + 4) N, eq. (43): joint damping
      1.2 N s/m and frictionloss 4 N;
    - the surface stiffness k_e(t) is not set here: fuzzy_foaic.plants.surface rewrites
      the surface geom's solref once per control period so that contact force /
      penetration = k_e(t) in N/m (see models/README.md).
  Frames: world x is the surface normal n; the joint coordinate q is the
  slider's x position [m]; the surface face is at x = 0.
-->
<mujoco model="onedof">
  <compiler angle="radian" autolimits="true"/>
  <option timestep="0.001" integrator="implicitfast" gravity="0 0 -9.81"/>

  <default>
    <default class="onedof">
      <joint type="slide" axis="1 0 0" damping="1.2" frictionloss="4" armature="0"/>
      <geom contype="0" conaffinity="0" group="2" rgba="0.5 0.5 0.5 1"/>
      <default class="tool_tip">
        <geom type="sphere" size="0.01" contype="1" conaffinity="0" condim="1" group="3" rgba="0.9 0.6 0.2 1"/>
      </default>
      <default class="surface">
        <!-- priority: the surface's solref/solimp govern the contact; constant impedance d = 0.99 -->
        <geom type="box" contype="0" conaffinity="1" condim="1" priority="1"
              solimp="0.99 0.99 0.001 0.5 2" solref="-4000 0" rgba="0.3 0.5 0.8 1"/>
      </default>
    </default>
  </default>

  <worldbody>
    <light name="top" pos="0 0 1" dir="0 0 -1"/>
    <geom name="surface" class="surface" pos="0.05 0 0" size="0.05 0.1 0.1"/>
    <body name="slider" pos="0 0 0">
      <joint name="slide" class="onedof" range="-0.5 0.2"/>
      <inertial pos="-0.05 0 0" mass="0.95" diaginertia="1e-3 1e-3 1e-3"/>
      <geom name="carriage" class="onedof" type="box" pos="-0.05 0 0" size="0.03 0.03 0.03"/>
      <body name="tool" pos="-0.01 0 0">
        <inertial pos="0 0 0" mass="0.05" diaginertia="1e-5 1e-5 1e-5"/>
        <site name="ft_sensor" pos="0 0 0" size="0.005"/>
        <geom name="tool_tip" class="tool_tip" pos="0 0 0"/>
        <site name="tool_tip" pos="0.01 0 0" size="0.003"/>
      </body>
    </body>
  </worldbody>

  <actuator>
    <motor name="slide" joint="slide" gear="1" ctrllimited="false"/>
  </actuator>

  <sensor>
    <force name="ft_force" site="ft_sensor"/>
    <accelerometer name="ft_accel" site="ft_sensor"/>
  </sensor>

  <keyframe>
    <key name="home" qpos="-0.002"/>
  </keyframe>
</mujoco>
