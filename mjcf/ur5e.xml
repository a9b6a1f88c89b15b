<mujoco model="ur5e">
  <!--
    Universal Robots UR5e, 6 hinge joints, simple geometry (no meshes), no contacts.

    The arm only: simthrow.model.scene.build_scene adds the ball, its grip, a floor, a light and a
    camera; scene_ur5e.xml writes that scene for the viewer.

    Kinematics: UR's published DH parameters for the UR5e ("DH Parameters for calculations of
    kinematics and dynamics", Universal Robots support article):
      d1 = 0.1625, a2 = -0.425, a3 = -0.3922, d4 = 0.1333, d5 = 0.0997, d6 = 0.0996 [m],
      alpha = (pi/2, 0, 0, pi/2, -pi/2, 0), theta offsets all 0.
    Dynamics: link masses and centres of mass from the same article (CoM given there in the DH
    frame of each link, converted here to the body frames below). UR states that the UR5e inertia
    tensors are negligible and publishes none, so the inertias below are uniform-cylinder
    approximations of each link (a modelling choice, not UR data).

    Frames: the world frame is UR's base frame (the frame the controller reports poses in), with
    the base standing on z = 0. Body frames and joint axes follow mujoco_menagerie's
    universal_robots_ur5e model (which is rotated by pi about z inside the base body); the offsets
    along the parallel joint axes of joints 2-4 (0.138 - 0.131 + 0.1263) add up to d4 exactly.
    At q = 0 the flange (attachment_site) is at (a2 + a3, -(d4 + d6), d1 - d5)
    = (-0.8172, -0.2329, 0.0628), and the site frame is UR's tool0 (DH frame 6).
  -->
  <compiler angle="radian" autolimits="true"/>

  <!-- RK4 at 1 ms, as in the study arms: free flight (constant acceleration) is integrated exactly,
    and the validated landing matches the analytic one to a few hundredths of a millimetre. MuJoCo's
    default (Euler, 2 ms) puts several millimetres of error into the flight alone. -->
  <option timestep="0.001" integrator="RK4"/>

  <default>
    <!-- simthrow needs no contacts: no geom collides with anything. -->
    <geom contype="0" conaffinity="0"/>
    <!-- UR5e datasheet: working range +-360 deg on every joint. -->
    <joint axis="0 1 0" range="-6.283185307 6.283185307"/>
    <!-- Motors measure the torque a trajectory needs; forcerange records the rated joint torque
      (UR support article "Max. joint torques": size 3 joints 150 Nm, size 1 joints 28 Nm) but
      does not clip it (forcelimited="false"). -->
    <motor gear="1" ctrllimited="false" forcelimited="false"/>

    <!-- Armature: reflected rotor inertia, order of magnitude for a ~100:1 strain-wave gear
      (menagerie uses 0.1 on every UR5e joint); damping: small viscous friction. Both are
      modelling choices, UR publishes neither. -->
    <default class="size3">
      <joint armature="0.1" damping="1"/>
      <motor forcerange="-150 150"/>
      <!-- The elbow cannot turn much beyond +-pi: the upper arm is in the way (ur_description
        and menagerie limit it to +-pi for the same reason). -->
      <default class="size3_elbow">
        <joint range="-3.141592654 3.141592654"/>
      </default>
    </default>
    <default class="size1">
      <joint armature="0.05" damping="0.5"/>
      <motor forcerange="-28 28"/>
    </default>

    <default class="link">
      <geom type="cylinder" material="urblue"/>
      <default class="tube">
        <geom type="capsule" material="linkgray"/>
      </default>
    </default>
  </default>

  <asset>
    <material name="black" specular="0.5" shininess="0.25" rgba="0.033 0.033 0.033 1"/>
    <material name="linkgray" specular="0.5" shininess="0.25" rgba="0.82 0.82 0.82 1"/>
    <material name="urblue" specular="0.5" shininess="0.25" rgba="0.49 0.678 0.8 1"/>
  </asset>

  <worldbody>
    <!-- quat: pi about z, so that the menagerie body frames below give UR's base frame as world. -->
    <body name="base_link" quat="0 0 0 1" childclass="link">
      <!-- Not part of the DH table; 2.9 kg makes the total 20.6 kg, the UR5e datasheet weight.
        Inertia: solid cylinder r = 0.075 m, h = 0.1 m. -->
      <inertial mass="2.9" pos="0 0 0.05" diaginertia="0.006494 0.006494 0.008156"/>
      <geom name="base" fromto="0 0 0 0 0 0.1" size="0.075" material="black"/>

      <!-- d1 = 0.1625 -->
      <body name="shoulder_link" pos="0 0 0.1625">
        <!-- UR: m = 3.761 kg, CoM [0, -0.02561, 0.00193] in DH frame 1.
          Inertia: cylinder r = 0.06 m, L = 0.15 m about z. -->
        <inertial mass="3.761" pos="0 0.00193 -0.02561" diaginertia="0.01044 0.01044 0.00677"/>
        <joint name="shoulder_pan_joint" class="size3" axis="0 0 1"/>
        <geom name="shoulder_pan_housing" fromto="0 0 -0.0625 0 0 0.06" size="0.06"/>
        <geom name="shoulder_lift_housing" fromto="0 0.06 0 0 0.19 0" size="0.06"/>

        <!-- Along the joint-2 axis: 0.138 (menagerie); rotated so the link runs along body z. -->
        <body name="upper_arm_link" pos="0 0.138 0" quat="1 0 1 0">
          <!-- UR: m = 8.058 kg, CoM [0.2125, 0, 0.11336] in DH frame 2.
            Inertia: cylinder r = 0.06 m, L = 0.425 m about z. -->
          <inertial mass="8.058" pos="0 -0.02464 0.2125" diaginertia="0.1285 0.1285 0.0145"/>
          <joint name="shoulder_lift_joint" class="size3"/>
          <geom name="upper_arm_tube" class="tube" fromto="0 -0.025 0.07 0 -0.025 0.355"
              size="0.045"/>
          <geom name="elbow_housing" fromto="0 -0.155 0.425 0 -0.02 0.425" size="0.05"/>

          <!-- |a2| = 0.425 along the link; -0.131 along the joint axis (menagerie). -->
          <body name="forearm_link" pos="0 -0.131 0.425">
            <!-- UR: m = 2.846 kg, CoM [0.15, 0, 0.0265] in DH frame 3.
              Inertia: cylinder r = 0.045 m, L = 0.3922 m about z. -->
            <inertial mass="2.846" pos="0 0.0195 0.2422" diaginertia="0.03792 0.03792 0.002882"/>
            <joint name="elbow_joint" class="size3_elbow"/>
            <geom name="forearm_tube" class="tube" fromto="0 0.02 0.06 0 0.02 0.33" size="0.035"/>
            <geom name="wrist_1_housing" fromto="0 -0.01 0.3922 0 0.08 0.3922" size="0.04"/>

            <!-- |a3| = 0.3922 along the link. -->
            <body name="wrist_1_link" pos="0 0 0.3922" quat="1 0 1 0">
              <!-- UR: m = 1.37 kg, CoM [0, -0.0018, 0.01634] in DH frame 4.
                Inertia: cylinder r = 0.045 m, L = 0.12 m about z. -->
              <inertial mass="1.37" pos="0 0.1245 0.01634" diaginertia="0.002338 0.002338 0.001387"/>
              <joint name="wrist_1_joint" class="size1"/>
              <geom name="wrist_1_neck" class="tube" fromto="0 0.06 0 0 0.1263 0" size="0.035"/>
              <geom name="wrist_2_housing" fromto="0 0.1263 -0.045 0 0.1263 0.045" size="0.04"/>

              <!-- d4 = 0.138 - 0.131 + 0.1263 = 0.1333 -->
              <body name="wrist_2_link" pos="0 0.1263 0">
                <!-- UR: m = 1.3 kg, CoM [0, 0.0018, 0.01634] in DH frame 5.
                  Inertia: cylinder r = 0.045 m, L = 0.1 m about y. -->
                <inertial mass="1.3" pos="0 0.01634 0.0979" diaginertia="0.001741 0.001316 0.001741"/>
                <joint name="wrist_2_joint" class="size1" axis="0 0 1"/>
                <geom name="wrist_2_neck" class="tube" fromto="0 0 0.045 0 0 0.0997" size="0.035"/>
                <geom name="wrist_3_housing" fromto="0 -0.04 0.0997 0 0.06 0.0997" size="0.04"/>

                <!-- d5 = 0.0997 -->
                <body name="wrist_3_link" pos="0 0 0.0997">
                  <!-- UR: m = 0.365 kg, CoM [0, 0, -0.001159] in DH frame 6.
                    Inertia: disk r = 0.045 m, L = 0.04 m about y. -->
                  <inertial mass="0.365" pos="0 0.098441 0"
                      diaginertia="0.0002334 0.0003696 0.0002334"/>
                  <joint name="wrist_3_joint" class="size1"/>
                  <!-- ISO 9409-1-50-4-M6 tool flange, diameter 63 mm. -->
                  <geom name="flange" fromto="0 0.06 0 0 0.0996 0" size="0.0315" material="black"/>
                  <!-- d6 = 0.0996; frame = UR tool0 (DH frame 6), z out of the flange. -->
                  <site name="attachment_site" pos="0 0.0996 0" quat="-1 1 0 0"/>
                </body>
              </body>
            </body>
          </body>
        </body>
      </body>
    </body>
  </worldbody>

  <actuator>
    <motor name="shoulder_pan_joint" class="size3" joint="shoulder_pan_joint"/>
    <motor name="shoulder_lift_joint" class="size3" joint="shoulder_lift_joint"/>
    <motor name="elbow_joint" class="size3" joint="elbow_joint"/>
    <motor name="wrist_1_joint" class="size1" joint="wrist_1_joint"/>
    <motor name="wrist_2_joint" class="size1" joint="wrist_2_joint"/>
    <motor name="wrist_3_joint" class="size1" joint="wrist_3_joint"/>
  </actuator>

  <keyframe>
    <!-- Upper arm vertical, forearm horizontal, tool pointing down. -->
    <key name="home" qpos="0 -1.5708 1.5708 -1.5708 -1.5708 0"/>
  </keyframe>
</mujoco>
