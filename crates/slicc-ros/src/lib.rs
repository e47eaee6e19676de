//! ROS 2 nodes for slicc (docs/ros.md): a trained SLiCC pair driving two robots, one node per
//! robot with only the one-way message between them (I sends its state and best response,
//! nothing comes back), and the simulators as ROS robots for testing without hardware.
//!
//! - [`msgs`]: the ROS messages (geometry_msgs, nav_msgs, std_msgs) as serde structs;
//! - [`robot`]: one robot's node as logic: odometry to the task frame, the decision, the
//!   command as the simulators integrate it, the watchdog and the safety stops;
//! - [`sim`]: the simulator bridge as logic, stepping in lockstep with the robots;
//! - [`node`]: the DDS participants, topics and loops; [`pace`]: the task's rate in the
//!   odometry's own time;
//! - [`params`], [`ros_args`]: parameters from a ROS 2 params file and `--ros-args`.

pub mod msgs;
pub mod names;
pub mod node;
pub mod pace;
pub mod params;
pub mod robot;
pub mod ros_args;
pub mod sim;
