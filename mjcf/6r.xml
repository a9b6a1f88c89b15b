<!--
  Wrist-partitioned 6R throwing arm of the source study (spec section 2).

  Geometry: joint 1 yaws about the vertical axis at the base (origin, on the landing plane z = 0); a
  fixed 0.1 m post puts the shoulder (joint 2) at z = 0.1. Joints 2, 3 and 5 pitch about -y (at
  q1 = q4 = 0), so a positive rotation swings a hanging link's tip toward +x; joints 4 and 6 roll about
  the link they sit on (axis along the hanging link, pointing to its tip). At q = 0 the arm hangs
  straight down. Shoulder->elbow 0.5, elbow->joint 4 0.3, joint 4->joint 5 0.1, joint 5->joint 6 0.1,
  joint 6->ball 0.1 m; so L2 = 0.5, L34 = elbow->joint 5 = 0.4, L56 = joint 5->ball = 0.2. Joint 6's
  axis passes through the ball centre, so q6 never moves the ball. With q4 = q5 = q6 = 0 this is the
  RRR arm.

  Masses (plausible; the study is purely kinematic): yawing base with post 1.0 kg, upper arm 2.0 kg,
  forearm 0.8 kg, wrist links 0.4 / 0.3 / 0.2 kg, capsules whose inertias the compiler derives from
  shape and mass.

  Contacts: none (contype = conaffinity = 0 on every geom). The arm swings below the base plane
  during the wind-up, and the landing is measured as the ball centre crossing z = 0.

  This file is the arm only, as mujoco_menagerie keeps a robot apart from its scene: the thrown ball
  (a free 0.1 kg sphere of radius 0.03 m on ball_site), its weld "grip", the floor, a light and a
  camera are added by simthrow.model.scene.build_scene, and written out for the viewer in
  scene_6r.xml (python -m mujoco.viewer --mjcf=mjcf/scene_6r.xml).
-->
<mujoco model="6r">
  <compiler angle="radian" autolimits="true"/>

  <!-- RK4 integrates the free flight (constant acceleration) exactly; 1 ms steps. -->
  <option timestep="0.001" integrator="RK4" gravity="0 0 -9.81"/>

  <default>
    <geom contype="0" conaffinity="0"/>
    <default class="6r">
      <joint type="hinge" axis="0 -1 0" armature="0.01" damping="0"/>
      <geom type="capsule" rgba="0.3 0.65 0.35 1"/>
      <motor gear="1"/>
      <default class="roll">
        <joint axis="0 0 -1"/>
      </default>
    </default>
  </default>

  <custom>
    <!-- Joint speed limits [rad/s], one per chain joint in order: pi rad/s (180 deg/s), spec section 2. -->
    <numeric name="velocity_limit"
      data="3.141592653589793 3.141592653589793 3.141592653589793 3.141592653589793 3.141592653589793 3.141592653589793"/>
  </custom>

  <worldbody>
    <body name="base_link" childclass="6r">
      <joint name="base_joint" axis="0 0 1" range="-6.283185307179586 6.283185307179586"/>
      <geom name="post" type="cylinder" fromto="0 0 0 0 0 0.1" size="0.04" mass="1" rgba="0.3 0.3 0.3 1"/>
      <body name="upper_arm_link" pos="0 0 0.1">
        <!-- +-150 deg -->
        <joint name="shoulder_joint" range="-2.6179938779914944 2.6179938779914944"/>
        <geom name="upper_arm" fromto="0 0 0 0 0 -0.5" size="0.03" mass="2.0"/>
        <body name="forearm_link" pos="0 0 -0.5">
          <joint name="elbow_joint" range="-2.6179938779914944 2.6179938779914944"/>
          <geom name="forearm" fromto="0 0 0 0 0 -0.3" size="0.025" mass="0.8"/>
          <body name="wrist_1_link" pos="0 0 -0.3">
            <joint name="wrist_1_joint" class="roll" range="-6.283185307179586 6.283185307179586"/>
            <geom name="wrist_1" fromto="0 0 0 0 0 -0.1" size="0.022" mass="0.4"/>
            <body name="wrist_2_link" pos="0 0 -0.1">
              <joint name="wrist_2_joint" range="-2.6179938779914944 2.6179938779914944"/>
              <geom name="wrist_2" fromto="0 0 0 0 0 -0.1" size="0.02" mass="0.3"/>
              <body name="wrist_3_link" pos="0 0 -0.1">
                <joint name="wrist_3_joint" class="roll" range="-6.283185307179586 6.283185307179586"/>
                <geom name="wrist_3" fromto="0 0 0 0 0 -0.07" size="0.018" mass="0.2"/>
                <site name="ball_site" pos="0 0 -0.1" size="0.01"/>
              </body>
            </body>
          </body>
        </body>
      </body>
    </body>
  </worldbody>

  <actuator>
    <motor name="base_joint" joint="base_joint" class="6r"/>
    <motor name="shoulder_joint" joint="shoulder_joint" class="6r"/>
    <motor name="elbow_joint" joint="elbow_joint" class="6r"/>
    <motor name="wrist_1_joint" joint="wrist_1_joint" class="6r"/>
    <motor name="wrist_2_joint" joint="wrist_2_joint" class="6r"/>
    <motor name="wrist_3_joint" joint="wrist_3_joint" class="6r"/>
  </actuator>

  <keyframe>
    <key name="home" qpos="0 0 0 0 0 0"/>
  </keyframe>
</mujoco>
