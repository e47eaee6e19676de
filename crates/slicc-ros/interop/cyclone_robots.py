"""Eclipse Cyclone DDS plays the two robots for slicc-ros's policy nodes: an interoperability
check against an independent DDS implementation (docs/ros.md, "Interoperability").

It publishes each robot's nav_msgs/Odometry and reads its geometry_msgs/TwistStamped
cmd_vel, with the ROS 2 type names (``nav_msgs::msg::dds_::Odometry_``, plain CDR) on the ROS
topic names (``rt/robot_p/odom``), and moves the robots by the unicycle model at 10 Hz with the
commands it receives. Then it stops the introspective robot's odometry and checks that its
node commands zero velocity within the watchdog limit. Exit status 0 when every check holds.

    pip install cyclonedds
    python crates/slicc-ros/interop/cyclone_robots.py --run runs/slicc-rp-alpha --slicc-ros target/release/slicc-ros
"""


import argparse
import math
import os
import signal
import subprocess
import sys
import time
from dataclasses import dataclass, field

import cyclonedds.idl.annotations as annotate
from cyclonedds.core import Policy, Qos
from cyclonedds.domain import DomainParticipant
from cyclonedds.idl import IdlStruct
from cyclonedds.idl.types import array, float64, int32, uint32
from cyclonedds.pub import DataWriter
from cyclonedds.sub import DataReader
from cyclonedds.topic import Topic


@dataclass
@annotate.final
class Time(IdlStruct, typename="builtin_interfaces::msg::dds_::Time_"):
    sec: int32 = 0
    nanosec: uint32 = 0


@dataclass
@annotate.final
class Header(IdlStruct, typename="std_msgs::msg::dds_::Header_"):
    stamp: Time = field(default_factory=Time)
    frame_id: str = ""


@dataclass
@annotate.final
class Vector3(IdlStruct, typename="geometry_msgs::msg::dds_::Vector3_"):
    x: float64 = 0.0
    y: float64 = 0.0
    z: float64 = 0.0


@dataclass
@annotate.final
class Twist(IdlStruct, typename="geometry_msgs::msg::dds_::Twist_"):
    linear: Vector3 = field(default_factory=Vector3)
    angular: Vector3 = field(default_factory=Vector3)


@dataclass
@annotate.final
class TwistStamped(IdlStruct, typename="geometry_msgs::msg::dds_::TwistStamped_"):
    header: Header = field(default_factory=Header)
    twist: Twist = field(default_factory=Twist)


@dataclass
@annotate.final
class Point(IdlStruct, typename="geometry_msgs::msg::dds_::Point_"):
    x: float64 = 0.0
    y: float64 = 0.0
    z: float64 = 0.0


@dataclass
@annotate.final
class Quaternion(IdlStruct, typename="geometry_msgs::msg::dds_::Quaternion_"):
    x: float64 = 0.0
    y: float64 = 0.0
    z: float64 = 0.0
    w: float64 = 1.0


@dataclass
@annotate.final
class Pose(IdlStruct, typename="geometry_msgs::msg::dds_::Pose_"):
    position: Point = field(default_factory=Point)
    orientation: Quaternion = field(default_factory=Quaternion)


@dataclass
@annotate.final
class PoseWithCovariance(IdlStruct, typename="geometry_msgs::msg::dds_::PoseWithCovariance_"):
    pose: Pose = field(default_factory=Pose)
    covariance: array[float64, 36] = field(default_factory=lambda: [0.0] * 36)


@dataclass
@annotate.final
class TwistWithCovariance(IdlStruct, typename="geometry_msgs::msg::dds_::TwistWithCovariance_"):
    twist: Twist = field(default_factory=Twist)
    covariance: array[float64, 36] = field(default_factory=lambda: [0.0] * 36)


@dataclass
@annotate.final
class Odometry(IdlStruct, typename="nav_msgs::msg::dds_::Odometry_"):
    header: Header = field(default_factory=Header)
    child_frame_id: str = ""
    pose: PoseWithCovariance = field(default_factory=PoseWithCovariance)
    twist: TwistWithCovariance = field(default_factory=TwistWithCovariance)


def odometry(state, now):
    x, y, theta, v = state
    msg = Odometry()
    msg.header = Header(Time(int(now), int((now % 1) * 1e9)), "odom")
    msg.child_frame_id = "base_footprint"
    msg.pose.pose.position = Point(x, y, 0.0)
    msg.pose.pose.orientation = Quaternion(0.0, 0.0, math.sin(theta / 2), math.cos(theta / 2))
    msg.twist.twist.linear = Vector3(v, 0.0, 0.0)
    return msg


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--run", required=True, help="a trained SLiCC run directory")
    parser.add_argument("--slicc-ros", default="target/release/slicc-ros")
    parser.add_argument("--domain", type=int, default=int(os.environ.get("ROS_DOMAIN_ID", "57")))
    parser.add_argument("--steps", type=int, default=60, help="steps of 0.1 s to drive")
    args = parser.parse_args()
    env = dict(os.environ, ROS_DOMAIN_ID=str(args.domain))
    nodes = {
        role: subprocess.Popen(
            [args.slicc_ros, "robot", "--run", args.run, "--role", role, "--odom-is-task-frame"],
            env=env,
            stderr=subprocess.PIPE,
            text=True,
        )
        for role in ("introspective", "prosocial")
    }
    dp = DomainParticipant(args.domain)
    reliable = Qos(Policy.Reliability.Reliable(0), Policy.History.KeepLast(1))
    robots = {"p": [0.0, 0.25, 0.0, 0.0], "i": [0.0, -0.25, 0.0, 0.0]}
    writers, readers = {}, {}
    for r in robots:
        writers[r] = DataWriter(dp, Topic(dp, f"rt/robot_{r}/odom", Odometry), qos=reliable)
        readers[r] = DataReader(dp, Topic(dp, f"rt/robot_{r}/cmd_vel", TwistStamped), qos=reliable)
    failures = []
    received = {r: 0 for r in robots}
    top_speed = {r: 0.0 for r in robots}
    last_cmd = {r: (0.0, 0.0) for r in robots}
    start = time.monotonic()
    try:
        for step in range(args.steps + 15):
            now = time.monotonic() - start
            quiet_i = step >= args.steps  # the introspective robot's odometry stops here
            for r, w in writers.items():
                if not (r == "i" and quiet_i):
                    w.write(odometry(robots[r], now))
            time.sleep(0.1)
            for r, reader in readers.items():
                for cmd in reader.take(N=100):
                    if not isinstance(cmd, TwistStamped):
                        continue  # a lifecycle notification, not data
                    received[r] += 1
                    last_cmd[r] = (cmd.twist.linear.x, cmd.twist.angular.z)
                    top_speed[r] = max(top_speed[r], abs(cmd.twist.linear.x))
            for r, (v, w) in last_cmd.items():
                x, y, theta, _ = robots[r]
                robots[r] = [x + v * math.cos(theta) * 0.1, y + v * math.sin(theta) * 0.1,
                             theta + w * 0.1, v]
        for r in robots:
            if received[r] < args.steps // 2:
                failures.append(f"robot_{r}: only {received[r]} cmd_vel messages in {args.steps} steps")
            if top_speed[r] > 0.22 + 1e-9:
                failures.append(f"robot_{r}: {top_speed[r]} m/s is past the Burger's 0.22")
        if last_cmd["i"] != (0.0, 0.0):
            failures.append(f"robot_i: commanded {last_cmd['i']} 1.5 s after its odometry stopped")
        if top_speed["p"] == 0.0:
            failures.append("robot_p never moved: did it hear the introspective robot?")
    finally:
        for p in nodes.values():
            p.send_signal(signal.SIGINT)
        for role, p in nodes.items():
            _, err = p.communicate(timeout=10)
            print(f"--- {role} node ---\n{err}", file=sys.stderr)
    print(f"cmd_vel received: {received}, top speeds: {top_speed}, last: {last_cmd}")
    for f in failures:
        print(f"FAIL: {f}")
    print("interoperability with Cyclone DDS:", "ok" if not failures else "FAILED")
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
