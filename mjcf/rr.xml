<!--
  Planar RR throwing arm of the source study (spec section 2).

  Geometry: base at the origin on the landing plane z = 0; a fixed 0.1 m post puts the shoulder at
  z = 0.1. At q = 0 the arm hangs straight down; both joints pitch in the x-z plane about -y, so a
  positive rotation swings a hanging link's tip toward +x. Shoulder->elbow 0.5 m, elbow->ball 0.6 m.

  Masses (plausible, not from the study, which is purely kinematic): links are aluminium-tube-like
  capsules whose inertias the compiler derives from their shape and mass: upper arm 2.0 kg, forearm
  1.5 kg.

  Contacts: none (contype = conaffinity = 0 on every geom). The arm swings below the base plane
  during the wind-up, and the landing is measured as the ball centre crossing z = 0.

  This file is the arm only, as mujoco_menagerie keeps a robot apart from its scene: the thrown ball
  (a free 0.1 kg sphere of radius 0.03 m on ball_site), its weld "grip", the floor, a light and a
  camera are added by simthrow.model.scene.build_scene, and written out for the viewer in
  scene_rr.xml (python -m mujoco.viewer --mjcf=mjcf/scene_rr.xml).
-->
<mujoco model="rr">
  <compiler angle="radian" autolimits="true"/>

  <!-- RK4 integrates the free flight (constant acceleration) exactly; 1 ms steps. -->
  <option timestep="0.001" integrator="RK4" gravity="0 0 -9.81"/>

  <default>
    <geom contype="0" conaffinity="0"/>
    <default class="rr">
      <joint type="hinge" axis="0 -1 0" armature="0.01" damping="0"/>
      <geom type="capsule" rgba="0.85 0.45 0.15 1"/>
      <motor gear="1"/>
    </default>
  </default>

  <custom>
    <!-- Joint speed limits [rad/s], one per chain joint in order: pi rad/s (180 deg/s), spec section 2. -->
    <numeric name="velocity_limit" data="3.141592653589793 3.141592653589793"/>
  </custom>

  <worldbody>
    <body name="base_link" childclass="rr">
      <geom name="post" type="cylinder" fromto="0 0 0 0 0 0.1" size="0.04" mass="1" rgba="0.3 0.3 0.3 1"/>
      <body name="upper_arm_link" pos="0 0 0.1">
        <joint name="shoulder_joint" range="-6.283185307179586 6.283185307179586"/>
        <geom name="upper_arm" fromto="0 0 0 0 0 -0.5" size="0.03" mass="2.0"/>
        <body name="forearm_link" pos="0 0 -0.5">
          <!-- +-150 deg -->
          <joint name="elbow_joint" range="-2.6179938779914944 2.6179938779914944"/>
          <geom name="forearm" fromto="0 0 0 0 0 -0.57" size="0.025" mass="1.5"/>
          <site name="ball_site" pos="0 0 -0.6" size="0.01"/>
        </body>
      </body>
    </body>
  </worldbody>

  <actuator>
    <motor name="shoulder_joint" joint="shoulder_joint" class="rr"/>
    <motor name="elbow_joint" joint="elbow_joint" class="rr"/>
  </actuator>

  <keyframe>
    <key name="home" qpos="0 0"/>
  </keyframe>
</mujoco>
