"""Which robot parts the launch files start (ours only in simulation, franka_ros's otherwise),
and the defaults that follow from the arguments.

franka_control.launch sets /robot_description and runs robot_state_publisher on the robot PC;
a second one of ours, under the same node name, would replace franka's and its URDF.
"""

import pytest
import rosbag
import roslaunch.config
import roslaunch.rlutil
import rospy
from sensor_msgs.msg import CameraInfo, Image
from tf2_msgs.msg import TFMessage


def launched(package: str, launch: str, *args: str) -> tuple[set[str], set[str]]:
    """The parameter and node names ``roslaunch package launch args`` would set and start."""
    path = roslaunch.rlutil.resolve_launch_arguments([package, launch])[0]
    cfg = roslaunch.config.load_config_default([(path, list(args))], None)
    return set(cfg.params), {node.name for node in cfg.nodes}


def test_simulation_brings_its_own_robot_model_and_controller():
    params, nodes = launched("handover", "reactive.launch", "sim:=true")
    assert "/robot_description" in params
    assert {"robot_state_publisher", "sim_controller"} <= nodes


def test_on_the_lab_robot_the_model_and_its_tf_are_franka_controls():
    params, nodes = launched("handover", "reactive.launch", "sim:=false")
    assert "/robot_description" not in params
    assert not {"robot_state_publisher", "sim_controller"} & nodes


@pytest.fixture(scope="module")
def bag(tmp_path_factory) -> str:
    """A bag with one message on each camera topic: enough for the launch's input check."""
    path = str(tmp_path_factory.mktemp("bag") / "camera.bag")
    stamp = rospy.Time.from_sec(1.0)
    with rosbag.Bag(path, "w") as out:
        out.write("/camera/color/image_raw", Image(), stamp)
        out.write("/camera/aligned_depth_to_color/image_raw", Image(), stamp)
        out.write("/camera/aligned_depth_to_color/camera_info", CameraInfo(), stamp)
        out.write("/tf_static", TFMessage(), stamp)
    return path


def launch_config(*args: str):
    path = roslaunch.rlutil.resolve_launch_arguments(["handover", "reactive.launch"])[0]
    return roslaunch.config.load_config_default([(path, list(args))], None)


def test_a_bag_against_the_robot_plays_on_wall_time_restamped(bag):
    """A shared master's /use_sim_time would stop the robot PC's tools: against a robot the bag is
    replayed on wall time with its stamps moved to now, and panda_motion speaks franka_ros."""
    cfg = launch_config("sim:=false", f"bag:={bag}")
    assert cfg.params["/use_sim_time"].value is False
    assert cfg.params["/handover/motion/robot/interface"].value == "franka"
    player = next(n for n in cfg.nodes if n.name == "player")
    assert (player.package, player.type) == ("handover", "replay_bag") and "--clock" not in player.args


def test_a_bag_against_the_simulation_keeps_sim_time(bag):
    cfg = launch_config("sim:=true", f"bag:={bag}")
    assert cfg.params["/use_sim_time"].value is True
    assert cfg.params["/handover/motion/robot/interface"].value == "sim"
    player = next(n for n in cfg.nodes if n.name == "player")
    assert (player.package, player.type) == ("rosbag", "play") and "--clock" in player.args


def test_the_image_nodes_yield_the_cpu_to_the_arms_command_path():
    """On a loaded machine a command must reach the controller before its start: the image
    nodes run niced, the motion node, the controller and the clock at normal priority."""
    cfg = launch_config("sim:=true", "occlusion:=true")
    prefix = {n.name: n.launch_prefix or "" for n in cfg.nodes}
    images = {"occlusion", "mediapipe", "object_extractor", "bounding_box_compute", "perception_overlay"}
    assert {prefix[n] for n in images} == {"nice -n 5"}
    assert not any(prefix[n] for n in ("panda_motion", "sim_controller", "fsm", "pose_planner", "timer"))
    same = {n.name: n.launch_prefix for n in launch_config("sim:=true", "perception_nice:=0").nodes}
    assert same["mediapipe"] == "nice -n 0"


def test_the_reactive_strategy_waits_in_view_of_the_hand_and_the_baseline_over_it():
    """After reaching in keep_reaching, the reactive arm waits where the camera sees the hand;
    the baseline keeps the thesis's wait over the target; the argument overrides either."""
    key = "/handover/motion/clear_view/after_reach"
    assert launch_config("strategy:=reactive").params[key].value is True
    assert launch_config("strategy:=baseline").params[key].value is False
    assert launch_config("strategy:=reactive", "clear_view:=false").params[key].value is False
