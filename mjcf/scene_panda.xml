<!--
  The throwing scene of the Panda (panda.xml), for viewing:
    python -m mujoco.viewer --mjcf=mjcf/scene_panda.xml

  simthrow builds this same scene in code (simthrow.model.scene.build_scene); tests/test_scene.py
  checks that the two compile to the same model (ball, grip, masses, geometry, staging). Numbers:
  - ball: a free 0.1 kg sphere of radius 0.03 m, centred on attachment_site in the reference configuration
    (attachment_site (flange frame F) at q = 0); it collides with nothing, so the landing is its centre crossing z = 0;
  - grip: a weld from wrist_roll_link to the ball, relative pose from q = 0. solref time constant
    0.004 s = 4 timesteps of 1 ms, solimp 0.9999 (MuJoCo's largest impedance): see
    docs/validation.md. build_scene derives the time constant from the timestep simulated
    (4 timesteps, at least 4 ms); this file is the 1 ms case;
  - staging in units of the chain's reach R = 1.319 m (the joint anchors' path from the base to the flange): a visual-only floor of
    half-size 5 R, a directional light 5 R up, and the camera "side" 7 R back along -y, looking
    along +y at (1.25 R, 0, 0.5 R).
-->
<mujoco model="panda scene">
  <include file="panda.xml"/>

  <visual>
    <headlight diffuse="0.5 0.5 0.5" ambient="0.3 0.3 0.3"/>
    <global offwidth="1920" offheight="1080"/>
  </visual>

  <asset>
    <!-- 64-pixel faces: a smooth gradient needs no more, and it compiles in under a millisecond. -->
    <texture name="skybox" type="skybox" builtin="gradient" rgb1="0.3 0.5 0.7" rgb2="0 0 0" width="64"
      height="384"/>
    <texture name="groundplane" type="2d" builtin="checker" rgb1="0.2 0.3 0.4" rgb2="0.1 0.2 0.3"
      width="512" height="512"/>
    <material name="groundplane" texture="groundplane" texrepeat="10 10" reflectance="0.1"/>
  </asset>

  <worldbody>
    <light name="sun" pos="0 0 6.596" dir="-0.1 0.3 -1" type="directional"/>
    <geom name="floor" type="plane" size="6.596 6.596 0.05" material="groundplane" contype="0" conaffinity="0"/>
    <camera name="side" pos="1.649 -9.235 0.66" xyaxes="1 0 0 0 0 1" fovy="45"/>
    <body name="ball" pos="0.088 0 0.926">
      <freejoint name="ball_joint"/>
      <geom name="ball" type="sphere" size="0.03" mass="0.1" rgba="0.9 0.1 0.1 1" contype="0" conaffinity="0"/>
    </body>
  </worldbody>

  <equality>
    <weld name="grip" body1="wrist_roll_link" body2="ball" solref="0.004 1" solimp="0.9999 0.9999 0.001 0.5 2"/>
  </equality>
</mujoco>
