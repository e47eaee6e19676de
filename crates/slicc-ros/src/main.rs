//! `slicc-ros`: a trained SLiCC pair on ROS 2 robots (docs/ros.md).

use std::path::PathBuf;
use std::process::ExitCode;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};

use clap::{Parser, Subcommand, ValueEnum};
use slicc::env::{RobotProfile, Scaling};
use slicc_ros::node::{RobotNodeConfig, SimNodeConfig, domain_from_env, run_robot, run_sim};
use slicc_ros::params::RobotParams;
use slicc_ros::robot::{Origin, RobotSettings, Role};
use slicc_ros::ros_args::RosArgs;

/// ROS 2 nodes for a trained SLiCC run: one policy node per robot, and the simulators as ROS
/// robots. Honours ROS_DOMAIN_ID. Needs no ROS installation.
#[derive(Debug, Parser)]
#[command(name = "slicc-ros", version, about, long_about)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Debug, Clone, Copy, ValueEnum)]
enum RoleArg {
    Prosocial,
    Introspective,
}

impl RoleArg {
    fn name(self) -> &'static str {
        match self {
            Self::Prosocial => "prosocial",
            Self::Introspective => "introspective",
        }
    }
}

#[derive(Debug, Clone, Copy, ValueEnum)]
enum ScalingArg {
    /// The policy's commands unchanged.
    None,
    /// `slicc transfer`'s `-scaled`: the training robot's velocity ranges mapped onto this one's.
    Between,
    /// `slicc transfer`'s `-fitted`: shrunk only where this robot cannot follow the policy.
    Fit,
}

impl ScalingArg {
    fn name(self) -> &'static str {
        match self {
            Self::None => "none",
            Self::Between => "between",
            Self::Fit => "fit",
        }
    }
}

#[derive(Debug, Subcommand)]
enum Command {
    /// The policy node of one robot: odom in, cmd_vel out at the task's rate (10 Hz); the
    /// introspective robot publishes its state and best response on the partner topic, the
    /// prosocial robot listens to it. Zero velocity when odometry or the partner's message is
    /// older than --watchdog, when the object would be dropped, on bad input and on shutdown.
    /// Every option can also come from a ROS 2 params file (--params); the command line wins.
    /// ROS's own arguments work too, after --ros-args: -r FROM:=TO remaps a topic (odom,
    /// cmd_vel, slicc/decision, /slicc/introspective, /clock) or sets __ns and __node,
    /// -p NAME:=VALUE sets a parameter (below the options, over the file), --params-file FILE
    /// is --params.
    Robot {
        /// A ROS 2 params file (YAML): the section of this node (`slicc_prosocial`,
        /// `/robot_p/slicc_prosocial`) over `/**`, with the options' names as parameters.
        #[arg(long, value_name = "FILE")]
        params: Option<PathBuf>,
        /// The trained SLiCC run directory.
        #[arg(long, value_name = "DIR")]
        run: Option<PathBuf>,
        /// Which robot this node drives.
        #[arg(long, value_enum)]
        role: Option<RoleArg>,
        /// The robot's namespace: its topics are NAMESPACE/odom and NAMESPACE/cmd_vel
        /// [default: /robot_p or /robot_i].
        #[arg(long)]
        namespace: Option<String>,
        /// The introspective robot's message (std_msgs/Float32MultiArray: seq, x, y, theta, v,
        /// b) [default: /slicc/introspective].
        #[arg(long)]
        partner_topic: Option<String>,
        /// The robot's profile: speed limits, and the target of --scaling [default: burger].
        #[arg(long, value_parser = ["burger", "kobuki", "locobot"])]
        robot: Option<String>,
        /// How the policy's commands are scaled to the robot (slicc transfer) [default: fit,
        /// the scaling that transferred on every robot in docs/results/transfer; between is
        /// known to drop the object on a Kobuki].
        #[arg(long, value_enum)]
        scaling: Option<ScalingArg>,
        /// Publish cmd_vel as geometry_msgs/Twist (Humble, Kobuki) instead of TwistStamped.
        #[arg(long)]
        twist: bool,
        /// The odometry's frame is the task frame (the simulator bridge), instead of the robot's
        /// first pose being its start in the task (P at (0, σ/2), I at (0, -σ/2)).
        #[arg(long)]
        odom_is_task_frame: bool,
        /// Zero velocity when an input is older than this (s); the Kobuki's own command
        /// timeout is 0.6 s [default: 0.5].
        #[arg(long, allow_negative_numbers = true)]
        watchdog: Option<f64>,
        /// An odometry jump larger than this (m) between two messages stops the robot
        /// [default: 0.5].
        #[arg(long, allow_negative_numbers = true)]
        max_jump: Option<f64>,
        /// Decide once per simulator step (with `sim --lockstep`) instead of at 10 Hz.
        #[arg(long)]
        lockstep: bool,
        /// Take time from /clock (rosgraph_msgs/Clock, which `slicc-ros sim` and Gazebo
        /// publish) for the watchdog, the task's rate and the command stamps, as ROS's
        /// `use_sim_time` does; the node waits for the first /clock message.
        #[arg(long)]
        use_sim_time: bool,
    },
    /// The run's simulator (kinematic or physics, as its config says) as two ROS robots,
    /// /robot_p and /robot_i: per robot NAMESPACE/odom out and NAMESPACE/cmd_vel in, and the
    /// simulated time on /clock (for nodes with --use-sim-time), stepped at the task's rate
    /// (10 Hz) once both robots sent a command. The task's robots take one action a step, so each cmd_vel
    /// is followed as the task's nearest action: a policy node's command is its own action, a
    /// teleop's is reached one increment a step. One episode, then the trajectory in `slicc
    /// eval --trajectory` format.
    Sim {
        /// The run whose task, simulator and seed are simulated.
        #[arg(long, value_name = "DIR")]
        run: PathBuf,
        /// Step when both robots decided the current step, on the action each robot node
        /// publishes on NAMESPACE/slicc/decision (start the robots with --lockstep too): the
        /// episode is then `slicc eval --run DIR --trajectory`'s, bit for bit.
        #[arg(long)]
        lockstep: bool,
        /// Read cmd_vel as geometry_msgs/Twist instead of TwistStamped.
        #[arg(long)]
        twist: bool,
        /// A robot whose last cmd_vel is older than this (s) is commanded to stop, as a real
        /// base's own timeout does (the Kobuki's is 0.6 s).
        #[arg(long, default_value_t = 0.6, allow_negative_numbers = true)]
        command_timeout: f64,
        /// Write the episode's trajectory here (CSV).
        #[arg(long, value_name = "FILE")]
        trajectory: Option<PathBuf>,
        /// Give up when the robots sent nothing (cmd_vel, or with --lockstep a decision) for
        /// this long (s).
        #[arg(long, default_value_t = 30.0, allow_negative_numbers = true)]
        timeout: f64,
        /// Start at the start pose of this evaluation episode (0: `slicc eval`'s first, the
        /// only one lockstep reproduces bit for bit).
        #[arg(long, default_value_t = 0)]
        episode: usize,
    },
}

fn stop_flag() -> Arc<AtomicBool> {
    let stop = Arc::new(AtomicBool::new(false));
    let s = stop.clone();
    if let Err(e) = ctrlc::set_handler(move || s.store(true, Ordering::SeqCst)) {
        eprintln!(
            "warning: no Ctrl-C handler ({e}): stop the node with SIGKILL only as a last resort"
        );
    }
    stop
}

fn run(cli: Cli, ros: RosArgs) -> Result<(), String> {
    let domain = domain_from_env()?;
    let stop = stop_flag();
    match cli.command {
        Command::Robot {
            params,
            run,
            role,
            namespace,
            partner_topic,
            robot,
            scaling,
            twist,
            odom_is_task_frame,
            watchdog,
            max_jump,
            lockstep,
            use_sim_time,
        } => {
            let mut given = RobotParams {
                run,
                role: role.map(|r| r.name().to_owned()),
                namespace,
                partner_topic,
                robot,
                scaling: scaling.map(|s| s.name().to_owned()),
                twist: twist.then_some(true),
                odom_is_task_frame: odom_is_task_frame.then_some(true),
                watchdog,
                max_jump,
                lockstep: lockstep.then_some(true),
                use_sim_time: use_sim_time.then_some(true),
            };
            // The command line, then `--ros-args`: `-r __ns:=` and `-p`, then a params file.
            given.namespace = given.namespace.or(ros.namespace.clone());
            let given = given.over(ros.params.clone());
            let params = match (params, ros.params_file.clone()) {
                (Some(a), Some(b)) => {
                    return Err(format!(
                        "two params files, --params {} and --ros-args --params-file {}: give one",
                        a.display(),
                        b.display()
                    ));
                }
                (a, b) => a.or(b),
            };
            // The node's full name first (its namespace from wherever it is given), then its
            // section of the params file.
            let file = params
                .as_deref()
                .map(slicc_ros::params::ParamsFile::load)
                .transpose()?;
            let resolved = slicc_ros::params::resolve(&given, ros.node.as_deref(), file.as_ref())?;
            // Before DDS starts: a name ROS 2 refuses is said with the rule it breaks.
            slicc_ros::names::check_namespace(&resolved.namespace)?;
            slicc_ros::names::check_node_name(&resolved.node)?;
            for w in &resolved.warnings {
                eprintln!("warning: {w}");
            }
            let p = resolved.params;
            let shown = params.as_ref().map_or("the command line".to_owned(), |f| {
                format!("the command line or {}", f.display())
            });
            let run = p
                .run
                .ok_or_else(|| format!("no run: give --run DIR (in {shown})"))?;
            let role = match p.role.as_deref() {
                Some("prosocial") => Role::Prosocial,
                Some("introspective") => Role::Introspective,
                Some(other) => {
                    return Err(format!(
                        "role = `{other}` (in {shown}): allowed are prosocial, introspective"
                    ));
                }
                None => {
                    return Err(format!(
                        "no role: give --role prosocial|introspective (in {shown})"
                    ));
                }
            };
            let robot = p.robot.unwrap_or_else(|| "burger".into());
            let Some(profile) = RobotProfile::named(&robot) else {
                return Err(format!(
                    "robot = `{robot}` (in {shown}): allowed are {}",
                    RobotProfile::NAMES.join(", ")
                ));
            };
            let scaling = p
                .scaling
                .unwrap_or_else(|| slicc_ros::robot::DEFAULT_SCALING.into());
            let watchdog = p.watchdog.unwrap_or(0.5);
            let max_jump = p.max_jump.unwrap_or(0.5);
            for (name, v) in [("watchdog", watchdog), ("max_jump", max_jump)] {
                if !(v > 0.0 && v.is_finite()) {
                    return Err(format!(
                        "{name} = {v} (in {shown}): it must be a positive number"
                    ));
                }
            }
            let (twist, odom_is_task_frame, lockstep, use_sim_time) = (
                p.twist.unwrap_or(false),
                p.odom_is_task_frame.unwrap_or(false),
                p.lockstep.unwrap_or(false),
                p.use_sim_time.unwrap_or(false),
            );
            let namespace = p.namespace;
            let partner_topic = p
                .partner_topic
                .unwrap_or_else(|| "/slicc/introspective".into());
            let config_file = run.join("config.toml");
            let config =
                slicc::train::RunConfig::load_run(&config_file).map_err(|e| e.to_string())?;
            // The node's assumptions: a pair; P's start at (0, σ/2), I's at its place.
            slicc_ros::robot::check_pair(&config.env)
                .map_err(|e| format!("{}: {e}", config_file.display()))?;
            let trained_on = match config.env.simulator {
                slicc::env::Simulator::Physics => config.env.physics.robot.clone(),
                _ => RobotProfile::burger(),
            };
            let fit = Scaling::fit(&config.env, &profile);
            let factors = match scaling.as_str() {
                "none" => Scaling::NONE,
                "between" => Scaling::between(&trained_on, &profile),
                "fit" => fit,
                other => {
                    return Err(format!(
                        "scaling = `{other}` (in {shown}): allowed are none, between, fit"
                    ));
                }
            };
            if let Some(w) =
                slicc_ros::robot::scaling_warning(&robot, &trained_on.name, &scaling, factors, fit)
            {
                eprintln!("warning: {w}");
            }
            let scaling = factors;
            let origin = if odom_is_task_frame {
                Origin::Odom
            } else {
                Origin::Start(role.nominal_start(&config.env))
            };
            let cfg = RobotNodeConfig {
                run,
                settings: RobotSettings {
                    role,
                    origin,
                    profile,
                    scaling,
                    watchdog,
                    max_jump,
                },
                namespace: namespace
                    .or_else(|| {
                        slicc_ros::params::default_namespace(Some(role.name())).map(Into::into)
                    })
                    .unwrap_or_else(|| "/".into()),
                partner_topic,
                stamped: !twist,
                lockstep,
                use_sim_time,
                domain,
                node_name: ros.node.clone(),
                remaps: ros.remaps.clone(),
            };
            eprintln!(
                "{} robot: {} -> {} ({}), domain {domain}, k_v {:.3}, k_w {:.3}",
                role.name(),
                cfg.topic("odom"),
                cfg.topic("cmd_vel"),
                if cfg.stamped { "TwistStamped" } else { "Twist" },
                scaling.linear,
                scaling.angular
            );
            run_robot(&cfg, &stop)
        }
        Command::Sim { .. } if ros != RosArgs::default() => {
            Err("--ros-args: only `slicc-ros robot` takes them".into())
        }
        Command::Sim {
            run,
            lockstep,
            twist,
            command_timeout,
            trajectory,
            timeout,
            episode,
        } => {
            for (name, v) in [("command-timeout", command_timeout), ("timeout", timeout)] {
                if !(v > 0.0 && v.is_finite()) {
                    return Err(format!(
                        "--{name} {v}: it must be a positive number of seconds"
                    ));
                }
            }
            let cfg = SimNodeConfig {
                run,
                namespaces: ["/robot_p".into(), "/robot_i".into()],
                lockstep,
                stamped: !twist,
                command_timeout,
                domain,
                timeout,
                episode,
            };
            let result = run_sim(&cfg, &stop)?;
            if let Some(path) = trajectory {
                slicc::fsio::write_atomic(&path, result.trajectory_csv.as_bytes())
                    .map_err(|e| format!("{}: {e}", path.display()))?;
            }
            println!(
                "episode: {} steps, success {}",
                result.steps, result.success
            );
            Ok(())
        }
    }
}

fn main() -> ExitCode {
    let (own, ros) = slicc_ros::ros_args::split(std::env::args());
    let cli = Cli::parse_from(own);
    let ros = match slicc_ros::ros_args::parse(&ros) {
        Ok(r) => r,
        Err(e) => {
            eprintln!("error: {e}");
            return ExitCode::from(2);
        }
    };
    match run(cli, ros) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::FAILURE
        }
    }
}
