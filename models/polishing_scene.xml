<!--
  Polishing scene (paper section 4.3): the PUMA 560-like arm of puma560.xml and,
  in front of it, a compliant vertical surface whose normal is world +x (the
  paper's force-controlled direction). The surface face is the plane x = 0.75 m;
  the strokes run along y at z = 0.6 m, where the arm is well conditioned
  (Jacobian condition number ~8).

  The surface's stiffness k_e(t) is set at run time by fuzzy_foaic.plants.surface
  (solref scaled to N/m; the contact is frictionless, condim 1). The polishing
  friction (the scenario's coefficient) acts at the tool tip through two
  force-limited actuators that fuzzy_foaic.plants.friction adds to the compiled scene.
-->
<mujoco model="puma560 polishing scene">
  <include file="puma560.xml"/>

  <visual>
    <global azimuth="150" elevation="-20"/>
  </visual>

  <default>
    <default class="surface">
      <geom type="box" contype="0" conaffinity="1" condim="1" priority="1"
            solimp="0.01 0.01 0.001 0.5 2" solref="-4000 0" rgba="0.3 0.5 0.8 0.6"/>
    </default>
  </default>

  <worldbody>
    <light name="key" pos="0.5 -1 2" dir="0 0.5 -1"/>
    <geom name="floor" type="plane" size="1.5 1.5 0.05" contype="0" conaffinity="0" rgba="0.9 0.9 0.9 1"/>
    <body name="surface_mount" pos="0.77 -0.15 0.6">
      <geom name="surface" class="surface" size="0.02 0.3 0.25"/>
    </body>
  </worldbody>

  <keyframe>
    <!-- tool tip on the surface at the start of a stroke (y = -0.25 m), tool along +x -->
    <key name="home" qpos="-0.169 0.666 -3.091 -0.222 0.866 0.145"/>
  </keyframe>
</mujoco>
