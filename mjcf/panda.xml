<mujoco model="panda">
  <!--
    Franka Emika Panda (FER), 7 hinge joints, bare flange (no hand), simple geometry (no meshes),
    no contacts.

    The arm only: simthrow.model.scene.build_scene adds the ball, its grip, a floor, a light and a
    camera; scene_panda.xml writes that scene for the viewer.

    Kinematics: Franka's published DH parameters, Craig (modified DH) convention (Franka Control
    Interface documentation, "Robot and interface specifications"), one body per Craig frame:
      joint  a [m]    d [m]  alpha [rad]
        1    0        0.333   0
        2    0        0      -pi/2
        3    0        0.316   pi/2
        4    0.0825   0       pi/2
        5   -0.0825   0.384  -pi/2
        6    0        0       pi/2
        7    0.088    0       pi/2
      flange 0        0.107   0
    Body frames, joint axes and zero pose match mujoco_menagerie's franka_emika_panda model
    (link1 ... link7 there); joint i turns about z of body i. At q = 0 the flange
    (attachment_site, Franka's frame F) is at (0.088, 0, 0.926), z pointing down.
    Joint names here are descriptive; the Franka index of each joint is given next to it.

    Dynamics: masses, centres of mass and barycentric inertia tensors (in the link frame) of links
    1-7 from C. Gaz, M. Cognetti, A. Oliva, P. Robuffo Giordano, A. De Luca, "Dynamic
    Identification of the Franka Emika Panda Robot With Retrieval of Feasible Parameters Using
    Penalty-Based Optimization", IEEE RA-L 4(4), 2019, supplementary material, tables VIII-IX.
    (Link 1 only turns about its z axis, so its large identified Ixx, Iyy and its CoM height never
    enter the joint torques.)
  -->
  <compiler angle="radian" autolimits="true"/>

  <!-- RK4 at 1 ms, as in the study arms: free flight (constant acceleration) is integrated exactly,
    and the validated landing matches the analytic one to a few hundredths of a millimetre. MuJoCo's
    default (Euler, 2 ms) puts several millimetres of error into the flight alone. -->
  <option timestep="0.001" integrator="RK4"/>

  <default>
    <!-- simthrow needs no contacts: no geom collides with anything. -->
    <geom contype="0" conaffinity="0"/>
    <joint axis="0 0 1"/>
    <!-- Motors measure the torque a trajectory needs; forcerange records Franka's tau_j_max
      ("Robot and interface specifications": 87 Nm on joints 1-4, 12 Nm on joints 5-7) but does
      not clip it (forcelimited="false"). -->
    <motor gear="1" ctrllimited="false" forcelimited="false"/>

    <!-- Armature (reflected rotor inertia) and viscous damping are modelling choices, Franka
      publishes neither (menagerie uses armature 0.1 on every joint). -->
    <default class="big">
      <joint armature="0.1" damping="1"/>
      <motor forcerange="-87 87"/>
    </default>
    <default class="small">
      <joint armature="0.05" damping="0.5"/>
      <motor forcerange="-12 12"/>
    </default>

    <default class="link">
      <geom type="cylinder" material="white"/>
      <default class="tube">
        <geom type="capsule"/>
      </default>
    </default>
  </default>

  <asset>
    <material name="white" specular="0.5" shininess="0.25" rgba="0.9 0.92 0.93 1"/>
    <material name="black" specular="0.5" shininess="0.25" rgba="0.25 0.25 0.25 1"/>
  </asset>

  <worldbody>
    <body name="base_link" childclass="link">
      <!-- Franka link 0. Not identified by Gaz et al. (it does not move); 1.938 kg makes the total
        18.0 kg, the arm weight in the Panda datasheet. Inertia: solid cylinder r = 0.08 m,
        h = 0.14 m. -->
      <inertial mass="1.938" pos="0 0 0.07" diaginertia="0.006273 0.006273 0.006208"/>
      <geom name="base" fromto="0 0 0 0 0 0.14" size="0.08" material="black"/>

      <!-- Franka link 1: d1 = 0.333 -->
      <body name="shoulder_link" pos="0 0 0.333">
        <inertial mass="4.970684" pos="3.875e-3 2.081e-3 0"
            fullinertia="7.0337e-1 7.0661e-1 9.117e-3 -1.39e-4 6.772e-3 1.9169e-2"/>
        <!-- Franka joint 1 -->
        <joint name="shoulder_pan_joint" class="big" range="-2.8973 2.8973"/>
        <geom name="column" fromto="0 0 -0.193 0 0 -0.06" size="0.06"/>
        <geom name="shoulder_lift_housing" fromto="0 -0.065 0 0 0.065 0" size="0.06"/>

        <!-- Franka link 2: alpha1 = -pi/2 -->
        <body name="upper_arm_link" quat="1 -1 0 0">
          <inertial mass="0.646926" pos="-3.141e-3 -2.872e-2 3.495e-3"
              fullinertia="7.962e-3 2.811e-2 2.5995e-2 -3.925e-3 1.0254e-2 7.04e-4"/>
          <!-- Franka joint 2 -->
          <joint name="shoulder_lift_joint" class="big" range="-1.7628 1.7628"/>
          <geom name="upper_arm_lower" class="tube" fromto="0 -0.06 0 0 -0.2 0" size="0.055"/>

          <!-- Franka link 3: alpha2 = pi/2, d3 = 0.316 -->
          <body name="upper_arm_roll_link" pos="0 -0.316 0" quat="1 1 0 0">
            <inertial mass="3.228604" pos="2.7518e-2 3.9252e-2 -6.6502e-2"
                fullinertia="3.7242e-2 3.6155e-2 1.083e-2 -4.761e-3 -1.1396e-2 -1.2805e-2"/>
            <!-- Franka joint 3 -->
            <joint name="upper_arm_roll_joint" class="big" range="-2.8973 2.8973"/>
            <geom name="upper_arm_upper" class="tube" fromto="0 0 -0.2 0 0 0" size="0.055"/>
            <geom name="elbow_offset" class="tube" fromto="0 0 0 0.0825 0 0" size="0.055"/>
            <geom name="elbow_housing" fromto="0.0825 -0.06 0 0.0825 0.06 0" size="0.06"
                material="black"/>

            <!-- Franka link 4: alpha3 = pi/2, a3 = 0.0825 -->
            <body name="forearm_link" pos="0.0825 0 0" quat="1 1 0 0">
              <inertial mass="3.587895" pos="-5.317e-2 1.04419e-1 2.7454e-2"
                  fullinertia="2.5853e-2 1.9552e-2 2.8323e-2 7.796e-3 -1.332e-3 8.641e-3"/>
              <!-- Franka joint 4 -->
              <joint name="elbow_joint" class="big" range="-3.0718 -0.0698"/>
              <geom name="forearm_lower" class="tube" fromto="0 0 0 -0.0825 0.1 0" size="0.05"/>

              <!-- Franka link 5: alpha4 = -pi/2, a4 = -0.0825, d5 = 0.384 -->
              <body name="forearm_roll_link" pos="-0.0825 0.384 0" quat="1 -1 0 0">
                <inertial mass="1.225946" pos="-1.1953e-2 4.1065e-2 -3.8437e-2"
                    fullinertia="3.5549e-2 2.9474e-2 8.627e-3 -2.117e-3 -4.037e-3 2.29e-4"/>
                <!-- Franka joint 5 -->
                <joint name="forearm_roll_joint" class="small" range="-2.8973 2.8973"/>
                <geom name="forearm_upper" class="tube" fromto="0 0 -0.29 0 0 -0.06" size="0.05"/>
                <geom name="wrist_housing" fromto="0 -0.06 0 0 0.06 0" size="0.055" material="black"/>

                <!-- Franka link 6: alpha5 = pi/2 -->
                <body name="wrist_link" quat="1 1 0 0">
                  <inertial mass="1.666555" pos="6.0149e-2 -1.4117e-2 -1.0517e-2"
                      fullinertia="1.964e-3 4.354e-3 5.433e-3 1.09e-4 -1.158e-3 3.41e-4"/>
                  <!-- Franka joint 6 -->
                  <joint name="wrist_pitch_joint" class="small" range="-0.0175 3.7525"/>
                  <geom name="wrist_offset" class="tube" fromto="0 0 0 0.088 0 0" size="0.045"/>

                  <!-- Franka link 7: alpha6 = pi/2, a6 = 0.088 -->
                  <body name="wrist_roll_link" pos="0.088 0 0" quat="1 1 0 0">
                    <inertial mass="0.735522" pos="1.0517e-2 -4.252e-3 6.1597e-2"
                        fullinertia="1.2516e-2 1.0027e-2 4.815e-3 -4.28e-4 -1.196e-3 -7.41e-4"/>
                    <!-- Franka joint 7 -->
                    <joint name="wrist_roll_joint" class="small" range="-2.8973 2.8973"/>
                    <geom name="wrist_roll_housing" fromto="0 0 -0.03 0 0 0.097" size="0.045"/>
                    <!-- DIN ISO 9409-1-A50 flange, diameter 63 mm. -->
                    <geom name="flange" fromto="0 0 0.097 0 0 0.107" size="0.0315" material="black"/>
                    <!-- Flange frame F: d = 0.107 after joint 7, z out of the flange. -->
                    <site name="attachment_site" pos="0 0 0.107"/>
                  </body>
                </body>
              </body>
            </body>
          </body>
        </body>
      </body>
    </body>
  </worldbody>

  <actuator>
    <motor name="shoulder_pan_joint" class="big" joint="shoulder_pan_joint"/>
    <motor name="shoulder_lift_joint" class="big" joint="shoulder_lift_joint"/>
    <motor name="upper_arm_roll_joint" class="big" joint="upper_arm_roll_joint"/>
    <motor name="elbow_joint" class="big" joint="elbow_joint"/>
    <motor name="forearm_roll_joint" class="small" joint="forearm_roll_joint"/>
    <motor name="wrist_pitch_joint" class="small" joint="wrist_pitch_joint"/>
    <motor name="wrist_roll_joint" class="small" joint="wrist_roll_joint"/>
  </actuator>

  <keyframe>
    <!-- Franka's usual "ready" pose. -->
    <key name="home" qpos="0 0 0 -1.57079 0 1.57079 -0.7853"/>
  </keyframe>
</mujoco>
