"""Two TurtleBot3 Burgers on ROS 2 Jazzy carrying an object with a trained SLiCC pair.

Each Burger runs its own bringup in a namespace, on the same ROS_DOMAIN_ID:

    ros2 launch turtlebot3_bringup robot.launch.py namespace:=robot_p   # on P
    ros2 launch turtlebot3_bringup robot.launch.py namespace:=robot_i   # on I

then, on any computer of that domain:

    ros2 launch crates/slicc-ros/launch/burgers_jazzy.launch.py run:=runs/slicc-rp-alpha

slicc-ros is not a ROS package, so this starts its binary (`slicc_ros:=PATH`, by default the
one on PATH, built with `cargo build --release -p slicc-ros`). Ctrl-C stops both nodes, each
with three zero commands. docs/ros.md has the checklist for the first run.
"""

from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument, ExecuteProcess
from launch.substitutions import LaunchConfiguration


def generate_launch_description():
    run = LaunchConfiguration("run")
    slicc_ros = LaunchConfiguration("slicc_ros")

    def policy(role, namespace):
        return ExecuteProcess(
            cmd=[slicc_ros, "robot", "--run", run, "--role", role,
                 "--namespace", namespace, "--robot", "burger"],
            name=f"slicc_{role}",
            output="screen",
        )

    return LaunchDescription([
        DeclareLaunchArgument("run", description="the trained SLiCC run directory"),
        DeclareLaunchArgument("slicc_ros", default_value="slicc-ros",
                              description="the slicc-ros binary (a Jazzy build)"),
        policy("introspective", "/robot_i"),
        policy("prosocial", "/robot_p"),
    ])
