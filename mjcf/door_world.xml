<!--
  Two rooms (9 m x 6 m in total) split by a wall at x = 0 with a 1 m doorway at y in [-0.5, 0.5],
  closed by a hinged pull door that opens towards the start room (x < 0), and the robot from
  door_robot.xml. The door hinge is on the -y jamb; the handle sits near the free edge on the
  start-room face. Equalities: "latch" holds the door shut until the first grasp; "grasp" is a
  ball-joint-like connect between the end-effector site and the handle site, toggled by the env
  through eq_active. Only the contact pairs listed in <contact> are ever checked. The solver's 3
  iterations (8 line-search): along the scripted expert's episodes CPU MuJoCo converges within 2
  in every substep, and under vmap MJX iterates until its slowest env converges, which float32
  seldom does (benchmarks/RESULTS.md, door env v3).
-->
<mujoco model="door_world">
  <compiler angle="degree" autolimits="true"/>
  <option timestep="0.025" integrator="implicitfast" iterations="3" ls_iterations="8"/>
  <size memory="2M"/>

  <visual>
    <global offwidth="640" offheight="480"/>
    <headlight ambient="0.4 0.4 0.4" diffuse="0.6 0.6 0.6"/>
  </visual>

  <asset>
    <texture name="grid" type="2d" builtin="checker" width="256" height="256"
             rgb1="0.55 0.55 0.5" rgb2="0.45 0.45 0.42"/>
    <material name="floor" texture="grid" texrepeat="9 6" texuniform="false"/>
    <material name="wall" rgba="0.8 0.78 0.72 1"/>
    <material name="door" rgba="0.55 0.35 0.2 1"/>
    <material name="goal" rgba="0.1 0.8 0.2 0.5"/>
  </asset>

  <include file="door_robot.xml"/>

  <default>
    <!-- lateral friction 1, no torsional or rolling friction (paper's physics table) -->
    <pair condim="3" friction="1 1 0 0 0"/>
    <default class="static">
      <geom contype="0" conaffinity="0" group="1" friction="1 0.005 0" material="wall"/>
    </default>
  </default>

  <worldbody>
    <light pos="0 0 6" dir="0 0 -1" directional="true"/>
    <geom name="floor" class="static" type="plane" size="4.5 3 0.1" material="floor"/>
    <geom name="wall_north" class="static" type="box" size="4.6 0.05 0.75" pos="0 3.05 0.75"/>
    <geom name="wall_south" class="static" type="box" size="4.6 0.05 0.75" pos="0 -3.05 0.75"/>
    <geom name="wall_west" class="static" type="box" size="0.05 3 0.75" pos="-4.55 0 0.75"/>
    <geom name="wall_east" class="static" type="box" size="0.05 3 0.75" pos="4.55 0 0.75"/>
    <geom name="wall_mid_north" class="static" type="box" size="0.1 1.25 1" pos="0 1.75 1"/>
    <geom name="wall_mid_south" class="static" type="box" size="0.1 1.25 1" pos="0 -1.75 1"/>
    <site name="goal" pos="2.5 1.0 0.01" size="0.5 0.005" type="cylinder" material="goal"/>

    <body name="door" pos="-0.12 -0.5 0">
      <joint name="door_hinge" type="hinge" axis="0 0 1" range="0 120" damping="8"
             armature="0.2"/>
      <inertial pos="0 0.49 1" mass="15" diaginertia="6.2 5 1.2"/>
      <geom name="door_panel" class="static" type="box" size="0.02 0.49 1" pos="0 0.49 1"
            material="door"/>
      <geom name="handle" type="capsule" fromto="-0.07 0.78 0.85 -0.07 0.92 0.85" size="0.015"
            contype="0" conaffinity="0" rgba="0.9 0.9 0.2 1"/>
      <geom name="handle_post" type="capsule" fromto="-0.02 0.85 0.85 -0.07 0.85 0.85"
            size="0.01" contype="0" conaffinity="0" rgba="0.9 0.9 0.2 1"/>
      <site name="handle" pos="-0.07 0.85 0.85" size="0.02" rgba="0 0 1 1"/>
    </body>
  </worldbody>

  <!-- The pairs that can touch. Base sphere: every wall and the door. Arm (door_robot.xml):
       upper arm, forearm and hand against the door and the doorway's walls, whose edges can meet
       a capsule's middle; only the forearm and the hand against the flat outer walls (a segment
       first enters a flat wall at an end, and the upper arm's outer end is the forearm's inner
       one; its shoulder end stays behind the base sphere); the three against the base sphere,
       and the hand against the upper arm when elbow and wrist fold back. -->
  <contact>
    <pair name="base_wall_north" geom1="base_collision" geom2="wall_north"/>
    <pair name="base_wall_south" geom1="base_collision" geom2="wall_south"/>
    <pair name="base_wall_west" geom1="base_collision" geom2="wall_west"/>
    <pair name="base_wall_east" geom1="base_collision" geom2="wall_east"/>
    <pair name="base_wall_mid_north" geom1="base_collision" geom2="wall_mid_north"/>
    <pair name="base_wall_mid_south" geom1="base_collision" geom2="wall_mid_south"/>
    <pair name="base_door" geom1="base_collision" geom2="door_panel"/>
    <pair name="upper_arm_door" geom1="upper_arm" geom2="door_panel"/>
    <pair name="upper_arm_wall_mid_north" geom1="upper_arm" geom2="wall_mid_north"/>
    <pair name="upper_arm_wall_mid_south" geom1="upper_arm" geom2="wall_mid_south"/>
    <pair name="upper_arm_base" geom1="upper_arm" geom2="base_collision"/>
    <pair name="forearm_door" geom1="forearm" geom2="door_panel"/>
    <pair name="forearm_wall_mid_north" geom1="forearm" geom2="wall_mid_north"/>
    <pair name="forearm_wall_mid_south" geom1="forearm" geom2="wall_mid_south"/>
    <pair name="forearm_wall_north" geom1="forearm" geom2="wall_north"/>
    <pair name="forearm_wall_south" geom1="forearm" geom2="wall_south"/>
    <pair name="forearm_wall_west" geom1="forearm" geom2="wall_west"/>
    <pair name="forearm_wall_east" geom1="forearm" geom2="wall_east"/>
    <pair name="forearm_base" geom1="forearm" geom2="base_collision"/>
    <pair name="hand_door" geom1="hand_collision" geom2="door_panel"/>
    <pair name="hand_wall_mid_north" geom1="hand_collision" geom2="wall_mid_north"/>
    <pair name="hand_wall_mid_south" geom1="hand_collision" geom2="wall_mid_south"/>
    <pair name="hand_wall_north" geom1="hand_collision" geom2="wall_north"/>
    <pair name="hand_wall_south" geom1="hand_collision" geom2="wall_south"/>
    <pair name="hand_wall_west" geom1="hand_collision" geom2="wall_west"/>
    <pair name="hand_wall_east" geom1="hand_collision" geom2="wall_east"/>
    <pair name="hand_base" geom1="hand_collision" geom2="base_collision"/>
    <pair name="hand_upper_arm" geom1="hand_collision" geom2="upper_arm"/>
  </contact>

  <equality>
    <joint name="latch" joint1="door_hinge" polycoef="0 0 0 0 0" solref="0.02 1"/>
    <connect name="grasp" site1="ee" site2="handle" active="false" solref="0.02 1"/>
  </equality>

  <keyframe>
    <key name="home" qpos="-2.5 0 0  0 -1.2 2.4 0.4 0  0"/>
  </keyframe>
</mujoco>
