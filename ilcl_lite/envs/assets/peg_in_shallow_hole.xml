<!--
  Peg-in-shallow-hole (ilcl_lite, paper section V-A 3). Planar scene in the x-y plane of the
  HOLE FRAME Sigma_h: the origin is the centre of the slot's mouth, x along the hole surface,
  y along the hole axis (out of the hole). The hole is static here; the tilt theta_h of the hole
  is applied by rotating gravity (the env sets opt.gravity = -g (sin theta_h, cos theta_h, 0)),
  which is the same physics as tilting the hole in a fixed world. Units: m, kg, s, rad.
  Constants mirrored in ilcl_lite/envs/peg.py (tests/test_peg.py checks they agree).
-->
<mujoco model="peg_in_shallow_hole">
  <compiler angle="radian" autolimits="true"/>
  <option timestep="0.005" integrator="implicitfast" gravity="0 -9.81 0" cone="pyramidal">
    <flag energy="disable"/>
  </option>
  
  <visual>
    <global offwidth="640" offheight="480"/>
    <quality shadowsize="0"/>
    <headlight ambient="0.5 0.5 0.5" diffuse="0.4 0.4 0.4" specular="0 0 0"/>
  </visual>

  <default>
    <geom condim="3" solref="0.005 1" solimp="0.99 0.999 0.0005"/>
    <default class="hole">
      <geom type="box" rgba="0.55 0.55 0.58 1" friction="0.8 0.005 0.0001"/>
    </default>
    <default class="jaw_visual">
      <geom type="box" size="0.002 0.011 0.012" rgba="0.85 0.2 0.2 1" contype="0" conaffinity="0" mass="0"/>
    </default>
    <default class="jaw_pad">
      <geom type="capsule" size="0.0015" friction="1.5 0.005 0.0001" rgba="0.3 0.1 0.1 1" mass="0"/>
    </default>
  </default>

  <worldbody>
    <!-- a backdrop behind the plane, for the offscreen images only (no collisions) -->
    <geom name="backdrop" type="plane" pos="0 0 -0.03" size="0.5 0.5 0.01" rgba="0.93 0.93 0.9 1"
          contype="0" conaffinity="0"/>
    <!-- looks down -z at the plane; the env rolls it by theta_h to show the world view -->
    <camera name="side" pos="0 0.02 0.25" xyaxes="1 0 0 0 1 0" fovy="30"/>

    <!-- the hole: a slot 0.010 wide and 0.003 deep in a block whose surface is y = 0 -->
    <body name="hole">
      <geom name="hole_left" class="hole" pos="-0.0775 -0.015 0" size="0.0725 0.015 0.02"/>
      <geom name="hole_right" class="hole" pos="0.0775 -0.015 0" size="0.0725 0.015 0.02"/>
      <geom name="hole_bottom" class="hole" pos="0 -0.0165 0" size="0.005 0.0135 0.02"/>
    </body>

    <!-- the gripper: planar joints, gravity compensated, origin at the palm's lower face
         between the jaws -->
    <body name="gripper" gravcomp="1">
      <joint name="gx" type="slide" axis="1 0 0" range="-0.1 0.1"/>
      <joint name="gy" type="slide" axis="0 1 0" range="-0.01 0.13"/>
      <joint name="gth" type="hinge" axis="0 0 1" range="-1.745 1.745"/>
      <inertial pos="0 0.004 0" mass="0.3" diaginertia="2e-4 2e-4 2e-4"/>
      <geom name="palm" type="box" pos="0 0.004 0" size="0.015 0.004 0.012" rgba="0.85 0.2 0.2 1"
            mass="0" friction="0.5 0.005 0.0001"/>
      <!-- jaws: q >= 0 is the offset of the jaw's inner face from the centre line -->
      <body name="jaw_left" gravcomp="1">
        <joint name="jaw_left" type="slide" axis="-1 0 0" range="0 0.01"/>
        <inertial pos="-0.002 -0.011 0" mass="0.3" diaginertia="1e-5 1e-5 1e-5"/>
        <geom name="jaw_left_visual" class="jaw_visual" pos="-0.002 -0.011 0"/>
        <!-- collision pad: a capsule along the jaw whose inner extent is the jaw's inner face -->
        <geom name="jaw_left" class="jaw_pad" fromto="-0.0015 -0.0035 0 -0.0015 -0.0185 0"/>
      </body>
      <body name="jaw_right" gravcomp="1">
        <joint name="jaw_right" type="slide" axis="1 0 0" range="0 0.01"/>
        <inertial pos="0.002 -0.011 0" mass="0.3" diaginertia="1e-5 1e-5 1e-5"/>
        <geom name="jaw_right_visual" class="jaw_visual" pos="0.002 -0.011 0"/>
        <!-- collision pad: a capsule along the jaw whose inner extent is the jaw's inner face -->
        <geom name="jaw_right" class="jaw_pad" fromto="0.0015 -0.0035 0 0.0015 -0.0185 0"/>
      </body>
    </body>

    <!-- the peg: a thin bar 0.004 x 0.050, planar joints, body origin at the centre of its
         bottom edge (the "tip") -->
    <body name="peg">
      <joint name="px" type="slide" axis="1 0 0" range="-0.14 0.14"/>
      <joint name="py" type="slide" axis="0 1 0" range="-0.01 0.25"/>
      <joint name="pth" type="hinge" axis="0 0 1"/>
      <geom name="peg" type="box" pos="0 0.025 0" size="0.002 0.025 0.01" mass="0.01"
            rgba="0.2 0.7 0.3 1" friction="0.5 0.005 0.0001"/>
    </body>
  </worldbody>

  <contact>
    <exclude body1="jaw_left" body2="jaw_right"/>
  </contact>

  <actuator>
    <!-- the PD controller of the step: position servos with velocity damping (kv) -->
    <position name="gx" joint="gx" kp="3000" kv="104"/>
    <position name="gy" joint="gy" kp="3000" kv="104"/>
    <position name="gth" joint="gth" kp="3" kv="0.058"/>
    <position name="jaw_left" joint="jaw_left" kp="3000" kv="60"/>
    <position name="jaw_right" joint="jaw_right" kp="3000" kv="60"/>
  </actuator>
</mujoco>
