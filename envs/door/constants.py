"""Names, limits and task numbers of the door env: the one place for them.

Ids are never written here; `DoorEnv` resolves them from these names when it is built, so the
MJCF can change without silently shifting indices.
"""

import math

WORLD_XML = "door_world.xml"
# The env's behaviour version, for results to quote; bumped with each change that alters what
# an agent sees or is paid (CHANGELOG.md lists them).
ENV_VERSION = 3

# Joints (qpos order is checked at construction).
BASE_JOINTS = ("base_x", "base_y", "base_yaw")
ARM_JOINTS = (
    "arm_shoulder_yaw",
    "arm_shoulder_pitch",
    "arm_elbow",
    "arm_wrist_pitch",
    "arm_wrist_roll",
)
DOOR_JOINT = "door_hinge"
BASE_ACTUATORS = ("base_x_vel", "base_y_vel", "base_yaw_vel")
ARM_ACTUATORS = tuple(f"{j}_vel" for j in ARM_JOINTS)

BASE_BODY = "base"
DOOR_BODY = "door"
EE_SITE = "ee"
HANDLE_SITE = "handle"
GOAL_SITE = "goal"
DEPTH_CAMERA = "depth_camera"
LATCH_EQ = "latch"
GRASP_EQ = "grasp"
HOME_KEY = "home"

# Geoms whose contact with the door panel does not count as a collision while grasping.
GRASP_GEOMS = ("hand_collision", "forearm")
DOOR_GEOM = "door_panel"
# Geom group holding the floor, the walls and the door panel: the only targets of depth rays.
STATIC_GEOM_GROUP = 1

# Differential drive: wheel radius and axle track (m), wheel speed limit (rad/s).
WHEEL_RADIUS_M = 0.1
AXLE_TRACK_M = 0.54
WHEEL_MAX_RAD_S = 10.0
BASE_MAX_SPEED_M_S = WHEEL_RADIUS_M * WHEEL_MAX_RAD_S
BASE_MAX_YAW_RATE_RAD_S = 2.0 * BASE_MAX_SPEED_M_S / AXLE_TRACK_M
# Arm joint speed limits (rad/s), in ARM_JOINTS order.
ARM_MAX_RAD_S = (1.5, 1.5, 1.5, 2.0, 2.0)
# Normalisers for actuator forces in the observation: wheel torque (N m) and arm joint torques.
WHEEL_MAX_TORQUE_NM = 40.0
ARM_MAX_TORQUE_NM = (60.0, 60.0, 40.0, 15.0, 10.0)

# Timing: one env step is 0.1 s of world time, split into substeps of the model's timestep.
CONTROL_DT_S = 0.1
MAX_EPISODE_STEPS = 1000

# Task.
START_XY = (-2.5, 0.0)
GOAL_XY = (2.5, 1.0)
DOORWAY_XY = (0.0, 0.0)  # the point paths to the goal pass through while in the start room
SUCCESS_RADIUS_M = 0.5
GRASP_RADIUS_M = 0.1
DOOR_OPEN_RAD = math.radians(90.0)
DOOR_MAX_RAD = math.radians(120.0)
TIP_OVER_RAD = math.radians(30.0)
ENERGY_THRESHOLD = 0.05  # of the normalised joint speed

# Reward weights (paper): 30 success + 2 progress - 0.001 energy - 0.01 collision.
REWARD_WEIGHTS = {"success": 30.0, "progress": 2.0, "energy": -0.001, "collision": -0.01}
STAGE_BONUS = REWARD_WEIGHTS["success"] / 2.0  # optional, paid when the phase advances

# Observation normalisers.
POSITION_SCALE_M = 4.5  # one isotropic scale for every position, so distances stay Euclidean
DEPTH_MAX_M = 5.0
# Depth is stored as uint8: 0 at the camera to DEPTH_LEVELS at DEPTH_MAX_M or beyond (no hit).
DEPTH_LEVELS = 255
# Depth image side (pixels) unless asked otherwise: the cheapest resolution measured on an H100
# (benchmarks/RESULTS.md, "Door env"); the paper's 64x64 halves the env's throughput.
DEFAULT_DEPTH_RESOLUTION = 16

# HRL4IN interface (spec hrl4in.md, door_env.md).
SUBGOAL_TOLERANCE_M = 0.05
OPTION_LENGTH = 50
# The authors' door (Gibson) script, run_train_gibson.sh; the paper's table says init 0.8, 0.8, 0.1.
SUBGOAL_INIT_STD_M = (0.6, 0.6, 0.1)
SUBGOAL_MIN_STD_M = (0.05, 0.05, 0.05)
# Arm geometry bounding what the end effector reaches (door_robot.xml: shoulder to the ee site).
SHOULDER_HEIGHT_M = 0.75
ARM_REACH_M = 0.92
# The HL's relative subgoal mean lies in ±this: one option's reach, 5 m of base travel
# (50 x 0.1 s x 1 m/s) + the arm's 0.92 m in xy, the ee's 0-1.67 m height span in z. The authors'
# ±2 over a sensor normalised by (3, 3, 0.65) m (train_hrl_gibson.py, iGibson's
# jr_interactive_nav.yaml) is ±6 m xy, ±1.3 m z: their arena's half-width x 2 and the ee's span.
# HAC (spec hac.md): absolute ee subgoals in the room's box, the floor of door_world.xml in x, y
# and the arm's height span in z, judged per axis within SUBGOAL_TOLERANCE_M.
ROOM_X_M = (-4.5, 4.5)
ROOM_Y_M = (-3.0, 3.0)
EE_Z_M = (0.0, SHOULDER_HEIGHT_M + ARM_REACH_M)
SUBGOAL_HALF_RANGE_M = (
    OPTION_LENGTH * CONTROL_DT_S * BASE_MAX_SPEED_M_S + ARM_REACH_M,
    OPTION_LENGTH * CONTROL_DT_S * BASE_MAX_SPEED_M_S + ARM_REACH_M,
    SHOULDER_HEIGHT_M + ARM_REACH_M,
)
