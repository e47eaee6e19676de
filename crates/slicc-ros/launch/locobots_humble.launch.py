"""Two LoCoBots (Kobuki bases) on ROS 2 Humble carrying an object with a trained SLiCC pair.

Each LoCoBot runs its Interbotix bringup with its robot name (locobot_p, locobot_i) on the
same ROS_DOMAIN_ID; the Kobuki takes geometry_msgs/Twist on <name>/mobile_base/cmd_vel and
publishes <name>/mobile_base/odom. Then, on any computer of that domain:

    ros2 launch crates/slicc-ros/launch/locobots_humble.launch.py run:=runs/slicc-rp-alpha \\
        slicc_ros:=target/release/slicc-ros

with a Humble build of slicc-ros:
`cargo build --release -p slicc-ros --no-default-features --features humble`. The policy's
commands are fitted to the LoCoBot's speed limits (`--scaling fit`, the default: slicc
transfer's `-fitted`, the scaling that transferred in docs/results/transfer).
Ctrl-C stops both nodes, each with three zero commands. docs/ros.md has the checklist.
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
                 "--namespace", namespace, "--robot", "locobot", "--twist"],
            name=f"slicc_{role}",
            output="screen",
        )

    return LaunchDescription([
        DeclareLaunchArgument("run", description="the trained SLiCC run directory"),
        DeclareLaunchArgument("slicc_ros", default_value="slicc-ros",
                              description="the slicc-ros binary (a Humble build)"),
        policy("introspective", "/locobot_i/mobile_base"),
        policy("prosocial", "/locobot_p/mobile_base"),
    ])
