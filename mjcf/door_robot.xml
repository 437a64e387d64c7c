<!--
  A differential-drive mobile manipulator (JackRabbot-like) for the interactive door env.

  Base: planar slide-x / slide-y / hinge-yaw joints driven by velocity servos; the env maps the
  two wheel-velocity commands through differential-drive kinematics to world-frame servo targets
  (see envs/door/kinematics.py). Its only collision geom is one sphere (rotation-invariant
  footprint, one contact per pair, no wheel-floor contacts at all). Wheels are visuals.
  Arm: 5 revolute joints (shoulder yaw, shoulder pitch, elbow, wrist pitch, wrist roll),
  gravity-compensated, velocity servos, with the end-effector site "ee" at the gripper tip.
  The arm collides through three capsules: "upper_arm", "forearm" and the invisible
  "hand_collision", one capsule around the wrist and the gripper (on the wrist-roll axis, so the
  roll leaves it unchanged; a box gripper would cost MJX 4 contacts per pair, a capsule 2).
  Contact pairs are declared in the world file; every geom here has contype=conaffinity=0.
-->
<mujoco model="door_robot">
  <default>
    <default class="robot">
      <geom contype="0" conaffinity="0" rgba="0.3 0.3 0.35 1"/>
      <joint armature="0.05" damping="0.5"/>
      <default class="arm_link">
        <geom type="capsule" size="0.035" rgba="0.85 0.55 0.15 1"/>
      </default>
    </default>
  </default>

  <worldbody>
    <body name="base" pos="0 0 0" childclass="robot">
      <joint name="base_x" type="slide" axis="1 0 0" armature="0" damping="0"/>
      <joint name="base_y" type="slide" axis="0 1 0" armature="0" damping="0"/>
      <joint name="base_yaw" type="hinge" axis="0 0 1" armature="0" damping="0"/>
      <inertial pos="0 0 0.2" mass="30" diaginertia="1.2 1.4 1.6"/>
      <geom name="base_collision" type="sphere" size="0.3" pos="0 0 0.25" rgba="0 0 0 0"/>
      <geom name="chassis" type="box" size="0.28 0.24 0.09" pos="0 0 0.19"/>
      <geom name="wheel_left" type="cylinder" size="0.1 0.025" pos="0 0.27 0.1" euler="90 0 0"
            rgba="0.1 0.1 0.1 1"/>
      <geom name="wheel_right" type="cylinder" size="0.1 0.025" pos="0 -0.27 0.1" euler="90 0 0"
            rgba="0.1 0.1 0.1 1"/>
      <geom name="caster" type="sphere" size="0.05" pos="-0.22 0 0.05" rgba="0.1 0.1 0.1 1"/>
      <geom name="torso" type="cylinder" size="0.05 0.24" pos="0.1 0 0.51"/>
      <camera name="depth_camera" pos="0.25 0 0.45" xyaxes="0 -1 0 0 0 1" fovy="90"/>
      <body name="arm_link1" pos="0.1 0 0.75" gravcomp="1">
        <joint name="arm_shoulder_yaw" axis="0 0 1" range="-170 170"/>
        <inertial pos="0 0 0" mass="1.0" diaginertia="0.005 0.005 0.005"/>
        <geom type="sphere" size="0.06" rgba="0.85 0.55 0.15 1"/>
        <body name="arm_link2" gravcomp="1">
          <joint name="arm_shoulder_pitch" axis="0 1 0" range="-120 90"/>
          <inertial pos="0.2 0 0" mass="1.5" diaginertia="0.003 0.025 0.025"/>
          <geom name="upper_arm" class="arm_link" fromto="0 0 0 0.4 0 0"/>
          <body name="arm_link3" pos="0.4 0 0" gravcomp="1">
            <joint name="arm_elbow" axis="0 1 0" range="-150 150"/>
            <inertial pos="0.175 0 0" mass="1.0" diaginertia="0.002 0.012 0.012"/>
            <geom name="forearm" class="arm_link" fromto="0 0 0 0.35 0 0" size="0.03"/>
            <body name="arm_link4" pos="0.35 0 0" gravcomp="1">
              <joint name="arm_wrist_pitch" axis="0 1 0" range="-120 120"/>
              <inertial pos="0.05 0 0" mass="0.4" diaginertia="0.0005 0.001 0.001"/>
              <geom name="wrist" class="arm_link" fromto="0 0 0 0.1 0 0" size="0.025"/>
              <geom name="hand_collision" type="capsule" fromto="0 0 0 0.14 0 0" size="0.04"
                    rgba="0 0 0 0"/>
              <body name="arm_link5" pos="0.1 0 0" gravcomp="1">
                <joint name="arm_wrist_roll" axis="1 0 0" range="-170 170"/>
                <inertial pos="0.03 0 0" mass="0.2" diaginertia="0.0002 0.0002 0.0002"/>
                <geom name="gripper" type="box" size="0.03 0.04 0.015" pos="0.03 0 0"
                      rgba="0.2 0.2 0.2 1"/>
                <site name="ee" pos="0.07 0 0" size="0.02" rgba="1 0 0 1"/>
              </body>
            </body>
          </body>
        </body>
      </body>
    </body>
  </worldbody>

  <!-- No force limits: MJX's implicit integrator keeps a clamped servo's damping derivative
       where the C library drops it, so clamping would split MJX from CPU MuJoCo. The gains
       bound the forces instead (kv x the largest velocity error). -->
  <actuator>
    <velocity name="base_x_vel" joint="base_x" kv="800"/>
    <velocity name="base_y_vel" joint="base_y" kv="800"/>
    <velocity name="base_yaw_vel" joint="base_yaw" kv="80"/>
    <velocity name="arm_shoulder_yaw_vel" joint="arm_shoulder_yaw" kv="40"/>
    <velocity name="arm_shoulder_pitch_vel" joint="arm_shoulder_pitch" kv="40"/>
    <velocity name="arm_elbow_vel" joint="arm_elbow" kv="30"/>
    <velocity name="arm_wrist_pitch_vel" joint="arm_wrist_pitch" kv="10"/>
    <velocity name="arm_wrist_roll_vel" joint="arm_wrist_roll" kv="5"/>
  </actuator>
</mujoco>
