"""ROS 2 launch file for users with a full ROS 2 install.

    ros2 launch launchdiv_ros launchdiv.launch.py [config:=vehicle.yaml] [out_dir:=bag_dir]

Starts every node of launchdiv_ros/nodes/registry.py with config/params.yaml. Arguments:
  config:=<vehicle.yaml>  (default: the sample vehicle shipped with the package)
  out_dir:=<bag dir>      (default: rosbag2_<UTC time> in the working directory)
  params_file:=<params.yaml> (default: the installed config/params.yaml)
  autostart:=true|false   (default true: the sweep starts once its readers are matched, by name)
Set LAUNCHDIV_GRAPH_KEY (64 hex digits) in the environment for the nodes to sign and verify
their messages (docs/interfaces.md, Trust); `launchdiv run` does it for its own graphs. Without
a ROS install, `launchdiv run` does the same from the venv.
"""

import os

from ament_index_python.packages import get_package_share_directory
from launch.actions import DeclareLaunchArgument
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node
from launch_ros.parameter_descriptions import ParameterValue

from launch import LaunchDescription
from launchdiv_ros.nodes.registry import NODES, RECORDER, RESPONSE

PACKAGE = "launchdiv_ros"
# The nodes that read the vehicle file take `config`.
READS_CONFIG = {"panel_loads_node", "modal_basis_node", "structural_response_node", "viz_node",
                "flight_plan_node"}


def generate_launch_description() -> LaunchDescription:
    share = get_package_share_directory(PACKAGE)
    config = LaunchConfiguration("config")
    params_file = LaunchConfiguration("params_file")
    arguments = [
        DeclareLaunchArgument("config", default_value="", description="vehicle YAML"),
        DeclareLaunchArgument("out_dir", default_value="", description="bag directory"),
        DeclareLaunchArgument(
            "params_file",
            default_value=os.path.join(share, "config", "params.yaml"),
            description="node parameters",
        ),
        DeclareLaunchArgument("autostart", default_value="true"),
    ]
    stream_readers = [spec.name for spec in NODES if spec.stream_reader]
    nodes = []
    for spec in NODES:
        parameters: list = [params_file]
        if spec.name in READS_CONFIG:
            parameters.append({"config": config})
        if spec.recorder:
            parameters.append({"out_dir": LaunchConfiguration("out_dir")})
        else:
            # every node waits, when it stops, until the recorder has what it published
            parameters.append({"flush_readers": [RECORDER.name]})
        if spec is RESPONSE:
            parameters.append({
                "autostart": ParameterValue(LaunchConfiguration("autostart"), value_type=bool),
                "required_readers": stream_readers,
            })
        nodes.append(Node(package=PACKAGE, executable=spec.executable, name=spec.name,
                          parameters=parameters, output="screen"))
    return LaunchDescription(arguments + nodes)
