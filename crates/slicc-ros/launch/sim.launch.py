"""A trained SLiCC pair on the simulator bridge: the whole stack on one machine, no robots.

    ros2 launch crates/slicc-ros/launch/sim.launch.py run:=runs/slicc-rp-alpha

The bridge plays /robot_p and /robot_i (odom out, cmd_vel in, /clock) for one episode of the
run's task at 10 Hz, from `slicc eval`'s start (`episode:=K` for its episode K); the policy
nodes take the odometry frame as the task frame and the task's own units (`--scaling none`:
the bridge decodes commands in them). `ros2 topic echo /robot_p/cmd_vel` shows the
commands. slicc-ros is not a ROS package, so this starts its binary (`slicc_ros:=PATH`).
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
                 "--namespace", namespace, "--odom-is-task-frame", "--scaling", "none"],
            name=f"slicc_{role}",
            output="screen",
        )

    return LaunchDescription([
        DeclareLaunchArgument("run", description="the trained SLiCC run directory"),
        DeclareLaunchArgument("slicc_ros", default_value="slicc-ros",
                              description="the slicc-ros binary"),
        DeclareLaunchArgument("episode", default_value="0",
                              description="start from slicc eval's episode K"),
        policy("introspective", "/robot_i"),
        policy("prosocial", "/robot_p"),
        ExecuteProcess(
            cmd=[slicc_ros, "sim", "--run", run, "--episode", LaunchConfiguration("episode")],
            name="slicc_sim",
            output="screen",
        ),
    ])
