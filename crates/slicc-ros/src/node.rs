//! The ROS wiring: a DDS participant per node, the topics, and the loops that feed
//! [`RobotLogic`] and [`SimLogic`] and publish what they decide.

use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use ros2_client::{
    Context, ContextOptions, Name, NodeName, NodeOptions, Publisher, QosProfile, Subscription,
};
use serde::Serialize;
use serde::de::DeserializeOwned;

use crate::msgs::{Clock, Float32MultiArray, Header, Odometry, Time, Twist, TwistStamped, types};
use crate::robot::{DECISION_LABEL, Output, RobotLogic, RobotSettings, Role, decision_message};
use crate::sim::SimLogic;

/// The DDS domain: `ROS_DOMAIN_ID` as ROS reads it (0 when unset). ros2-client does not read
/// it; this does, and refuses a value outside 0..=232.
pub fn domain_from_env() -> Result<u16, String> {
    match std::env::var("ROS_DOMAIN_ID") {
        Err(_) => Ok(0),
        Ok(text) if text.trim().is_empty() => Ok(0),
        Ok(text) => text
            .trim()
            .parse::<u16>()
            .ok()
            .filter(|d| *d <= 232)
            .ok_or_else(|| {
                format!("ROS_DOMAIN_ID = `{text}`: it must be a whole number in 0..=232")
            }),
    }
}

/// A DDS participant on `domain`.
pub fn context(domain: u16) -> Result<Context, String> {
    Context::with_options(ContextOptions::new().domain_id(domain))
        .map_err(|e| format!("DDS domain {domain}: {e}"))
}

/// Commands: reliable, depth 1 (ROS conventions for `cmd_vel`).
pub fn command_qos() -> QosProfile {
    QosProfile::publisher_default()
}

/// Odometry is subscribed best effort, which matches reliable and best-effort publishers.
pub fn sensor_qos() -> QosProfile {
    QosProfile::subscription_default()
}

/// A topic name under `namespace` (`/robot_p` + `odom` = `/robot_p/odom`).
pub fn topic_in(namespace: &str, name: &str) -> String {
    format!("{}/{name}", namespace.trim_end_matches('/'))
}

/// A ROS node with the topic helpers the nodes share (tests use it to play a robot).
pub struct Ros {
    node: ros2_client::Node,
}

impl Ros {
    /// The node `name` under `namespace` (`/` for none).
    pub fn new(ctx: &Context, namespace: &str, name: &str) -> Result<Self, String> {
        let ns = if namespace.is_empty() { "/" } else { namespace };
        crate::names::check_namespace(ns)?;
        crate::names::check_node_name(name)?;
        let node = ctx
            .new_node(
                NodeName::new(ns, name).map_err(|e| format!("node {ns}/{name}: {e:?}"))?,
                NodeOptions::new()
                    .enable_rosout(false)
                    .start_parameter_services(false),
            )
            .map_err(|e| format!("node {ns}/{name}: {e}"))?;
        Ok(Self { node })
    }

    fn topic(
        &self,
        topic: &str,
        kind: ros2_client::MessageTypeName,
        qos: &QosProfile,
    ) -> Result<ros2_client::dds::rustdds::Topic, String> {
        crate::names::check_topic(topic)?;
        let name = Name::parse(topic).map_err(|e| format!("topic {topic}: {e:?}"))?;
        self.node
            .create_topic(&name, kind, qos)
            .map_err(|e| format!("topic {topic}: {e}"))
    }

    /// A publisher of `topic`.
    pub fn publisher<M: Serialize>(
        &mut self,
        topic: &str,
        kind: ros2_client::MessageTypeName,
        qos: QosProfile,
    ) -> Result<Publisher<M>, String> {
        let t = self.topic(topic, kind, &qos)?;
        self.node
            .create_publisher(&t, None)
            .map_err(|e| format!("publisher {topic}: {e}"))
    }

    /// A subscription to `topic`.
    pub fn subscription<M: 'static>(
        &mut self,
        topic: &str,
        kind: ros2_client::MessageTypeName,
        qos: QosProfile,
    ) -> Result<Subscription<M>, String> {
        let t = self.topic(topic, kind, &qos)?;
        self.node
            .create_subscription(&t, None)
            .map_err(|e| format!("subscription {topic}: {e}"))
    }
}

/// Everything that arrived on a subscription since the last call, oldest first; a message
/// that does not decode is reported through `bad`.
pub fn drain<M: 'static + DeserializeOwned>(
    sub: &Subscription<M>,
    bad: &mut dyn FnMut(String),
) -> Vec<M> {
    let mut out = Vec::new();
    loop {
        match sub.take() {
            Ok(Some((m, _))) => out.push(m),
            Ok(None) => return out,
            Err(e) => bad(format!("a message that does not decode: {e}")),
        }
    }
}

/// `cmd_vel` as `TwistStamped` (Jazzy TurtleBot3, diff_drive_controller) or `Twist`
/// (Humble, Kobuki).
enum CommandPublisher {
    Stamped(Publisher<TwistStamped>),
    Plain(Publisher<Twist>),
}

impl CommandPublisher {
    fn publish(&self, twist: Twist, frame: &str, stamp: Time) {
        let result = match self {
            Self::Stamped(p) => p
                .publish(TwistStamped {
                    header: Header {
                        stamp,
                        frame_id: frame.to_owned(),
                    },
                    twist,
                })
                .map_err(|e| e.to_string()),
            Self::Plain(p) => p.publish(twist).map_err(|e| e.to_string()),
        };
        if let Err(e) = result {
            eprintln!("cmd_vel not sent: {e}");
        }
    }
}

/// A policy node's ROS settings.
#[derive(Debug, Clone)]
pub struct RobotNodeConfig {
    /// The trained run.
    pub run: PathBuf,
    /// The robot's settings (role, frame, profile, scaling, watchdog).
    pub settings: RobotSettings,
    /// The robot's namespace (`/robot_p`): `odom` and `cmd_vel` live under it.
    pub namespace: String,
    /// The introspective robot's message topic.
    pub partner_topic: String,
    /// `cmd_vel` as `TwistStamped` (true) or `Twist`.
    pub stamped: bool,
    /// Decide once per odometry step (with the simulator bridge's lockstep) instead of at the
    /// task's rate.
    pub lockstep: bool,
    /// Time from `/clock` (the simulator's) instead of the wall clock, as ROS's
    /// `use_sim_time`.
    pub use_sim_time: bool,
    /// The DDS domain.
    pub domain: u16,
    /// The node's name (`--ros-args -r __node:=`), instead of `slicc_<role>`.
    pub node_name: Option<String>,
    /// Topic remappings (`--ros-args -r from:=to`).
    pub remaps: Vec<(String, String)>,
}

impl RobotNodeConfig {
    /// The full name of the node's topic `name` (`odom`, `cmd_vel`, `slicc/decision`, the
    /// partner topic, `/clock`), after the remappings.
    pub fn topic(&self, name: &str) -> String {
        crate::ros_args::resolve(&self.remaps, &self.namespace, name)
    }
}

/// Runs a policy node until `stop` is raised (Ctrl-C, SIGTERM), then publishes zero velocity.
pub fn run_robot(cfg: &RobotNodeConfig, stop: &AtomicBool) -> Result<(), String> {
    let mut logic = RobotLogic::new(&cfg.run, cfg.settings.clone())?;
    let role = cfg.settings.role;
    let ctx = context(cfg.domain)?;
    let name = cfg
        .node_name
        .clone()
        .unwrap_or_else(|| format!("slicc_{}", role.name()));
    let mut ros = Ros::new(&ctx, &cfg.namespace, &name)?;
    let odom_sub: Subscription<Odometry> =
        ros.subscription(&cfg.topic("odom"), types::odometry(), sensor_qos())?;
    let cmd_topic = cfg.topic("cmd_vel");
    let cmd = if cfg.stamped {
        CommandPublisher::Stamped(ros.publisher(
            &cmd_topic,
            types::twist_stamped(),
            command_qos(),
        )?)
    } else {
        CommandPublisher::Plain(ros.publisher(&cmd_topic, types::twist(), command_qos())?)
    };
    let decision_pub: Publisher<Float32MultiArray> = ros.publisher(
        &cfg.topic("slicc/decision"),
        types::float32_multi_array(),
        command_qos(),
    )?;
    let (partner_pub, partner_sub) = match role {
        Role::Introspective => (
            Some(ros.publisher::<Float32MultiArray>(
                &cfg.topic(&cfg.partner_topic),
                types::float32_multi_array(),
                command_qos(),
            )?),
            None,
        ),
        Role::Prosocial => (
            None,
            Some(ros.subscription::<Float32MultiArray>(
                &cfg.topic(&cfg.partner_topic),
                types::float32_multi_array(),
                command_qos(),
            )?),
        ),
    };
    let clock_sub: Option<Subscription<Clock>> = if cfg.use_sim_time {
        Some(ros.subscription(&cfg.topic("/clock"), types::clock(), sensor_qos())?)
    } else {
        None
    };
    let start = Instant::now();
    // The wall clock paces the loop and measures latency; ROS time (the wall clock's, or
    // /clock's with use_sim_time) is what the watchdog, the task's rate and the stamps use.
    let wall = || start.elapsed().as_secs_f64();
    let mut sim_time: Option<f64> = None;
    let stamp_of = |t: f64| {
        if cfg.use_sim_time {
            Time::from_nanos((t * 1e9).round() as i64)
        } else {
            Time::now()
        }
    };
    let dt = logic.task().dt;
    let frame = "base_footprint";
    let mut last_publish = f64::NEG_INFINITY;
    let (mut odom_wall, mut partner_wall): (Option<f64>, Option<f64>) = (None, None);
    // The stamp of the latest odometry, the task's rate in its time, and how many messages
    // in a row came with the same stamp (a driver that does not stamp is told so).
    let mut odom_stamp: Option<i64> = None;
    let mut pacer = crate::pace::StepPacer::new(dt);
    let mut same_stamp = 0usize;
    // With use_sim_time: when the wall-clock backstop last stopped the robot.
    let mut wall_stop = f64::NEG_INFINITY;
    let mut last: Option<Output> = None;
    let mut last_sent = f64::NEG_INFINITY;
    let mut last_log = String::new();
    // Each reason once while it lasts (its numbers, such as an age, change every step).
    let mut log = |line: String| {
        let kind: String = line.chars().filter(|c| !c.is_ascii_digit()).collect();
        if kind != last_log {
            eprintln!("[{}] {line}", role.name());
            last_log = kind;
        }
    };
    // Decision latency: from the arrival of the odometry a command answers to its publication.
    let mut latencies: Vec<f64> = Vec::new();
    let publish = |out: &Output, t: f64| {
        cmd.publish(out.command, frame, stamp_of(t));
        let _ = decision_pub.publish(decision_message(out));
        if let (Some(p), Some(m)) = (&partner_pub, &out.partner) {
            let _ = p.publish(m.clone());
        }
    };
    while !stop.load(Ordering::SeqCst) {
        let mut faults = Vec::new();
        if let Some(sub) = &clock_sub
            && let Some(c) = drain(sub, &mut |e| faults.push(e)).pop()
        {
            sim_time = Some(c.clock.to_nanos() as f64 * 1e-9);
        }
        let now = if cfg.use_sim_time {
            sim_time
        } else {
            Some(wall())
        };
        let Some(t) = now else {
            for f in faults {
                log(f);
            }
            log("waiting for /clock (use_sim_time)".into());
            std::thread::sleep(Duration::from_millis(1));
            continue;
        };
        if t < last_publish {
            // The clock went back (a simulator restarted): start the rate over.
            log(format!(
                "time went back from {last_publish:.3} s to {t:.3} s"
            ));
            last_publish = f64::NEG_INFINITY;
        }
        for odom in drain(&odom_sub, &mut |e| faults.push(e)) {
            match logic.on_odom(t, &odom) {
                Ok(()) => {
                    odom_wall = Some(wall());
                    let stamp = odom.header.stamp.to_nanos();
                    same_stamp = if odom_stamp == Some(stamp) {
                        same_stamp + 1
                    } else {
                        0
                    };
                    odom_stamp = Some(stamp);
                    if same_stamp == 50 && !cfg.lockstep {
                        faults.push(format!(
                            "50 odometry messages in a row with the same stamp {stamp} ns: the node decides once per new stamp, so a driver must stamp its odometry"
                        ));
                    }
                }
                Err(e) => faults.push(e),
            }
        }
        if let Some(sub) = &partner_sub {
            for m in drain(sub, &mut |e| faults.push(e)) {
                match logic.on_partner(t, &m) {
                    Ok(()) => partner_wall = Some(wall()),
                    Err(e) => faults.push(e),
                }
            }
        }
        for f in faults {
            log(f);
        }
        if cfg.use_sim_time && odom_wall.is_none_or(|o| wall() - o > cfg.settings.watchdog) {
            // Simulated time stands still when the simulator stops: the wall clock backs the
            // watchdog up, so a simulator gone for good does not leave a command in force.
            if let Some(at) = odom_wall
                && wall() - wall_stop >= 1.5 * dt
            {
                let why = format!(
                    "no odometry for {:.2} s of wall-clock time (use_sim_time; watchdog {} s)",
                    wall() - at,
                    cfg.settings.watchdog
                );
                let halt = logic.stop(why.clone());
                log(why);
                publish(&halt, t);
                wall_stop = wall();
            }
            std::thread::sleep(Duration::from_micros(500));
            continue;
        }
        if cfg.lockstep {
            // One decision per step of the simulator, once its inputs are here; the bridge
            // re-publishes odometry while it waits, and gets the same answer again.
            if let Some(seq) = logic.latest_seq() {
                let answered = last.as_ref().is_some_and(|o| o.seq == seq);
                if !answered && logic.has_inputs_of(seq) {
                    let out = logic.decide(t);
                    if let Some(why) = &out.stopped {
                        log(why.clone());
                    }
                    publish(&out, t);
                    last_sent = wall();
                    if let Some(at) = odom_wall {
                        latencies.push(last_sent - at);
                    }
                    last = Some(out);
                } else if answered && wall() - last_sent > 0.1 {
                    // Again, in case it was lost before discovery completed; zero velocity
                    // instead once an input is stale (the bridge is gone).
                    let again = match logic.fault(t) {
                        Some(why) => logic.stop(why),
                        None => last.clone().expect("answered"),
                    };
                    if let Some(why) = &again.stopped {
                        log(why.clone());
                    }
                    publish(&again, t);
                    last_sent = wall();
                }
            }
        } else {
            // A decision once the odometry's stamp reaches the next step of the task's rate
            // in its own time (`pace`), as soon as it is here (P: with I's message of the
            // same moment, or 20 ms after the odometry without it). Without new odometry for
            // 1.5 steps the last command holds (and the watchdog speaks).
            let due = odom_stamp.is_some_and(|s| pacer.due(s));
            let heard = !logic.listens()
                || partner_wall.zip(odom_wall).is_some_and(|(p, o)| p >= o)
                || odom_wall.is_some_and(|o| wall() - o > 0.02);
            let out = if due && heard {
                pacer.decided(odom_stamp.expect("due"));
                let out = logic.decide(t);
                if let (Some(at), true) = (odom_wall, out.action.is_some()) {
                    latencies.push(wall() - at);
                }
                Some(out)
            } else if t - last_publish >= 1.5 * dt {
                Some(logic.hold(t))
            } else {
                None
            };
            if let Some(out) = out {
                if let Some(why) = &out.stopped {
                    log(why.clone());
                }
                publish(&out, t);
                last_publish = t;
            }
        }
        std::thread::sleep(Duration::from_micros(500));
    }
    if !latencies.is_empty() {
        latencies.sort_by(f64::total_cmp);
        let at = |q: f64| latencies[((latencies.len() - 1) as f64 * q).round() as usize] * 1e3;
        eprintln!(
            "[{}] {} decisions; odometry to cmd_vel: median {:.2} ms, p99 {:.2} ms",
            role.name(),
            latencies.len(),
            at(0.5),
            at(0.99)
        );
    }
    // Shutdown: zero velocity, a few times in case the first is lost.
    let halt = logic.stop("shutdown".into());
    let t = if cfg.use_sim_time {
        sim_time.unwrap_or(0.0)
    } else {
        wall()
    };
    for _ in 0..3 {
        publish(&halt, t);
        std::thread::sleep(Duration::from_millis(20));
    }
    Ok(())
}

/// The simulator bridge's settings.
#[derive(Debug, Clone)]
pub struct SimNodeConfig {
    /// The run whose config (task, simulator, seed) is simulated.
    pub run: PathBuf,
    /// The namespaces of P and I.
    pub namespaces: [String; 2],
    /// Step when both robots decided the current step (reproduces `slicc eval`), on their
    /// `slicc/decision` messages, instead of at the task's rate on their `cmd_vel`.
    pub lockstep: bool,
    /// `cmd_vel` as `TwistStamped` (true) or `Twist`.
    pub stamped: bool,
    /// A robot whose last `cmd_vel` is older than this (s) is commanded to stop, as a real
    /// base's own timeout does (the Kobuki's is 0.6 s).
    pub command_timeout: f64,
    /// The DDS domain.
    pub domain: u16,
    /// Give up when no step happened for this long (s).
    pub timeout: f64,
    /// Start at the start pose of this evaluation episode (0: `slicc eval`'s first).
    pub episode: usize,
}

/// What a simulated episode gave.
#[derive(Debug, Clone)]
pub struct SimResult {
    /// Steps taken.
    pub steps: u64,
    /// Whether it succeeded (the paper's three conditions).
    pub success: bool,
    /// The episode as `slicc eval --trajectory` writes it.
    pub trajectory_csv: String,
}

/// `cmd_vel` in, as `TwistStamped` or `Twist`.
enum CommandSubscription {
    Stamped(Subscription<TwistStamped>),
    Plain(Subscription<Twist>),
}

impl CommandSubscription {
    fn drain(&self, bad: &mut dyn FnMut(String)) -> Vec<Twist> {
        match self {
            Self::Stamped(s) => drain(s, bad).into_iter().map(|m| m.twist).collect(),
            Self::Plain(s) => drain(s, bad),
        }
    }
}

/// Runs one episode of the run's task with the robots as ROS nodes; returns it when it ends
/// (or an error when `stop` is raised or nothing happened for `timeout`).
pub fn run_sim(cfg: &SimNodeConfig, stop: &AtomicBool) -> Result<SimResult, String> {
    let config = slicc::train::RunConfig::load_run(&cfg.run.join("config.toml"))
        .map_err(|e| e.to_string())?;
    let mut sim = SimLogic::starting_at(config, cfg.episode, stop)?;
    let ctx = context(cfg.domain)?;
    let mut ros = Ros::new(&ctx, "/", "slicc_sim")?;
    // The simulated time, for nodes with use_sim_time.
    let clock_pub: Publisher<Clock> = ros.publisher("/clock", types::clock(), command_qos())?;
    let mut odom_pubs = Vec::new();
    let mut decision_subs = Vec::new();
    let mut command_subs = Vec::new();
    for ns in &cfg.namespaces {
        odom_pubs.push(ros.publisher::<Odometry>(
            &topic_in(ns, "odom"),
            types::odometry(),
            command_qos(),
        )?);
        if cfg.lockstep {
            decision_subs.push(ros.subscription::<Float32MultiArray>(
                &topic_in(ns, "slicc/decision"),
                types::float32_multi_array(),
                command_qos(),
            )?);
        } else {
            let topic = topic_in(ns, "cmd_vel");
            command_subs.push(if cfg.stamped {
                CommandSubscription::Stamped(ros.subscription(
                    &topic,
                    types::twist_stamped(),
                    sensor_qos(),
                )?)
            } else {
                CommandSubscription::Plain(ros.subscription(
                    &topic,
                    types::twist(),
                    sensor_qos(),
                )?)
            });
        }
    }
    let dt = sim.config().env.dt;
    let start = Instant::now();
    let now = || start.elapsed().as_secs_f64();
    let publish_odom = |sim: &SimLogic| {
        let _ = clock_pub.publish(Clock { clock: sim.time() });
        for (k, p) in odom_pubs.iter().enumerate() {
            let _ = p.publish(sim.odometry(k));
        }
    };
    publish_odom(&sim);
    let (mut last_publish, mut last_step) = (now(), now());
    // Free-running: each robot's latest command and when it arrived.
    let mut commands: Vec<Option<(f64, Twist)>> = vec![None; cfg.namespaces.len()];
    // Free-running starts once every robot has sent a command (its node is up).
    let mut started = false;
    // A decision message names a step and an action of the task: whole numbers, in range.
    let count = sim.config().env.actions.count() as f32;
    let whole = |v: f32| v.is_finite() && v.fract() == 0.0 && v >= 0.0;
    while !sim.done() {
        if stop.load(Ordering::SeqCst) {
            return Err(format!("stopped at step {}", sim.seq()));
        }
        let quiet = if cfg.lockstep || !started {
            now() - last_step
        } else {
            commands
                .iter()
                .flatten()
                .map(|(at, _)| now() - at)
                .fold(f64::INFINITY, f64::min)
        };
        if quiet > cfg.timeout {
            let from = if cfg.lockstep { "decision" } else { "cmd_vel" };
            return Err(format!(
                "no {from} from the robots for {} s at step {} (are both robot nodes running{}, on domain {}?)",
                cfg.timeout,
                sim.seq(),
                if cfg.lockstep { " with --lockstep" } else { "" },
                cfg.domain
            ));
        }
        let mut stepped = false;
        for (k, sub) in decision_subs.iter().enumerate() {
            for m in drain(sub, &mut |e| eprintln!("[sim] {e}")) {
                if m.data.len() != 4 || m.data[1] == -1.0 {
                    continue; // not a decision, or a stopped robot
                }
                if !(whole(m.data[0]) && whole(m.data[1]) && m.data[1] < count) {
                    eprintln!("[sim] a decision refused: {:?} ({DECISION_LABEL})", m.data);
                    continue;
                }
                let (seq, action) = (m.data[0] as u64, m.data[1] as usize);
                stepped |= sim.on_decision(k, seq, action)?;
            }
        }
        for (k, sub) in command_subs.iter().enumerate() {
            if let Some(twist) = sub.drain(&mut |e| eprintln!("[sim] {e}")).pop() {
                commands[k] = Some((now(), twist));
            }
        }
        if !started && !cfg.lockstep && commands.iter().all(Option::is_some) {
            started = true;
            last_step = now() - dt;
        }
        if started && now() - last_step >= dt {
            // Free-running: each robot's latest cmd_vel as the task's nearest action; a robot
            // whose command is older than the timeout (or that sent none) stops, as a base does.
            let t = now();
            let actions: Vec<usize> = commands
                .iter()
                .enumerate()
                .map(|(k, c)| match c {
                    Some((at, twist)) if t - at <= cfg.command_timeout => sim.action_of(k, twist),
                    _ => sim.action_of(k, &Twist::default()),
                })
                .collect();
            sim.step(&actions)?;
            stepped = true;
        }
        if stepped {
            last_step = now();
            publish_odom(&sim);
            last_publish = now();
        } else if now() - last_publish > 0.05 && !started {
            // Until the robots answer: a message lost before discovery completed.
            publish_odom(&sim);
            last_publish = now();
        }
        std::thread::sleep(Duration::from_micros(200));
    }
    Ok(SimResult {
        steps: sim.seq(),
        success: sim.success().unwrap_or(false),
        trajectory_csv: sim.trajectory_csv(),
    })
}
