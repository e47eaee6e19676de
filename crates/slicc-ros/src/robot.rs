//! One robot's policy node, as logic without a network: odometry in, the partner message in
//! (P) or out (I), a decision per step, the command out, and the watchdog. `node.rs` wires
//! it to ROS topics; the tests drive it directly.

use std::path::Path;

use slicc::env::dynamics::{RobotState, wrap_angle};
use slicc::env::{Formation, RobotProfile, Scaling, TransportConfig};
use slicc::learn::one_way::{IntrospectiveAgent, IntrospectiveMessage, ProsocialAgent, split};
use slicc::train::run::load_trained;

use crate::msgs::{Float32MultiArray, Odometry, Twist};

/// Which robot of the pair a node drives.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Role {
    /// P: observes itself and hears I; plays eqs. 5-6.
    Prosocial,
    /// I: observes only itself; plays its best response (eq. 7) and sends P its state and b.
    Introspective,
}

impl Role {
    /// `prosocial` or `introspective`.
    pub fn name(self) -> &'static str {
        match self {
            Self::Prosocial => "prosocial",
            Self::Introspective => "introspective",
        }
    }

    /// Where the task's start places this robot (`env/task.rs`, before the start jitter,
    /// both heading along x): P at `(0, σ/2)`, I at `(0, -σ/2)` in the paper's pair, or at
    /// its place `env.formation[0]` from P when the run gives one.
    pub fn nominal_start(self, task: &TransportConfig) -> [f64; 3] {
        let y = task.sigma / 2.0;
        let [dx, dy] = Formation::of(task).places()[self.index()];
        [dx, y + dy, 0.0]
    }

    /// The robot's index in the task: P 0, I 1.
    fn index(self) -> usize {
        match self {
            Self::Prosocial => 0,
            Self::Introspective => 1,
        }
    }
}

/// Whether the policy nodes can drive the run of `task`: a pair (`env.followers = 1`), in
/// the default formation or at its own `env.formation` (the start and the drop test follow
/// it). A team and a doorway run are refused, naming the field.
pub fn check_pair(task: &TransportConfig) -> Result<(), String> {
    if task.followers != 1 {
        return Err(format!(
            "env.followers = {}: the ROS nodes drive the pair P and I (env.followers = 1); the one-way execution of the policy is written for one follower",
            task.followers
        ));
    }
    if task.grip_sense {
        return Err(
            "env.grip_sense = true: the ROS nodes have no grip sensor yet (I's \
                    network would need the object's pull at its grip)"
                .into(),
        );
    }
    if task.doorway.enabled {
        return Err(
            "env.doorway.enabled = true: the ROS nodes and `slicc-ros sim` have no wall \
                    yet (no safety stop at a wall either); run the doorway in `slicc` on the \
                    kinematic simulator"
                .into(),
        );
    }
    Ok(())
}

/// The scaling a policy node uses unless told: `fit`, which docs/results/transfer found to
/// transfer on every robot (success 0.99-1.00 on the physics Burger, Kobuki and LoCoBot); on
/// the Burger and the Kobuki it is no scaling at all, on the LoCoBot `k_v` 0.909.
pub const DEFAULT_SCALING: &str = "fit";

/// What docs/results/transfer measured for `--scaling between` (top-speed scaling) of the
/// Burger-trained policies: robot, success ratio, what went wrong, and `fit`'s success.
const BETWEEN_MEASURED: [(&str, &str, &str); 2] = [
    (
        "kobuki",
        "success 0.016, the object dropped in 329 of 500 episodes",
        "0.992",
    ),
    (
        "locobot",
        "success 0.874, mean episode reward -83.9 (turns 5.7 times slower)",
        "0.990 and -7.0",
    ),
];

/// A warning for `scaling` (`k`, the factors it gives; `fit`, what `fit` would give) on
/// `robot` of a run trained on `trained_on`, when docs/results/transfer found it to fail or
/// it speeds the policy up where nothing was measured; `None` when the scaling is `fit`'s.
pub fn scaling_warning(
    robot: &str,
    trained_on: &str,
    scaling: &str,
    k: Scaling,
    fit: Scaling,
) -> Option<String> {
    if scaling != "between" || k == fit {
        return None;
    }
    let factors = format!("k_v {:.3}, k_w {:.3}", k.linear, k.angular);
    let measured = BETWEEN_MEASURED
        .iter()
        .find(|(r, ..)| *r == robot && trained_on == "burger");
    Some(match measured {
        Some((_, what, fitted)) => format!(
            "--scaling between on a {robot} ({factors}) is known to fail: docs/results/transfer measured {what}, against {fitted} with --scaling fit (the default, k_v {:.3}, k_w {:.3})",
            fit.linear, fit.angular
        ),
        None => format!(
            "--scaling between on a {robot} of a run trained on a {trained_on} ({factors}) was never measured; top-speed scaling dropped the object on the Kobuki (docs/results/transfer), --scaling fit (the default, k_v {:.3}, k_w {:.3}) transferred on every robot",
            fit.linear, fit.angular
        ),
    })
}

/// Where the task frame is, for the odometry a robot reports.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Origin {
    /// The odometry's frame is the task frame (the simulator bridge publishes it so).
    Odom,
    /// The robot's first odometry pose is this task pose `[x, y, θ]`: its start (each real
    /// robot's odometry starts at its own zero).
    Start([f64; 3]),
}

/// The settings of a policy node.
#[derive(Debug, Clone)]
pub struct RobotSettings {
    /// The robot it drives.
    pub role: Role,
    /// The task frame.
    pub origin: Origin,
    /// The robot's profile: its speed limits are never exceeded.
    pub profile: RobotProfile,
    /// `k_v`, `k_w` of `slicc transfer`: the policy's commands times these.
    pub scaling: Scaling,
    /// Zero velocity when odometry (or, for P, the partner's message) is older than this (s).
    pub watchdog: f64,
    /// A jump of the odometry position larger than this between two messages (m) is a fault.
    pub max_jump: f64,
}

/// The policy's half of the pair.
enum Agent {
    Prosocial(Box<ProsocialAgent>),
    Introspective(Box<IntrospectiveAgent>),
}

/// A value with the time it arrived (the caller's clock, s) and its step number.
#[derive(Debug, Clone, Copy)]
struct Stamped<T> {
    at: f64,
    seq: u64,
    value: T,
}

/// What one decision produced.
#[derive(Debug, Clone, PartialEq)]
pub struct Output {
    /// The velocity command (zero when stopped).
    pub command: Twist,
    /// The step it answers (the odometry's step number).
    pub seq: u64,
    /// The action played, or `None` when stopped.
    pub action: Option<usize>,
    /// I's message to P (state and b), for the introspective robot.
    pub partner: Option<Float32MultiArray>,
    /// Why the robot was stopped, when it was.
    pub stopped: Option<String>,
}

/// The label of the partner message's values.
pub const PARTNER_LABEL: &str = "seq,x,y,theta,v,b";
/// The label of a decision message's values.
pub const DECISION_LABEL: &str = "seq,action,linear,angular";

/// A step number as a float32 value, exact (modulo 2^24).
fn seq_value(seq: u64) -> f32 {
    (seq % (1 << 24)) as f32
}

/// The policy node's state.
pub struct RobotLogic {
    settings: RobotSettings,
    task: TransportConfig,
    /// The distance P and I keep (`σ_PI` of `env/formation.rs`): the drop test's.
    sigma: f64,
    agent: Agent,
    /// Task pose = `offset ∘ odometry pose`, fixed at the first odometry message.
    offset: Option<[f64; 3]>,
    own: Option<Stamped<RobotState>>,
    partner: Option<Stamped<IntrospectiveMessage>>,
    commanded: f64,
    /// The last output, for [`RobotLogic::hold`].
    last: Option<Output>,
    /// When the last decision that moved the robot was made (the caller's clock).
    decided_at: f64,
    /// A fault that holds the robot until the node is restarted (an odometry jump).
    latched: Option<String>,
}

impl RobotLogic {
    /// The node for `settings.role` of the SLiCC run in `run_dir`. Refuses other learners and
    /// teams: the one-way split of the policy is SLiCC's, for the pair.
    pub fn new(run_dir: &Path, settings: RobotSettings) -> Result<Self, String> {
        // The task first: a team's weights are no pair's.
        let config_file = run_dir.join(slicc::train::run::files::CONFIG);
        let config = slicc::train::RunConfig::load_run(&config_file).map_err(|e| e.to_string())?;
        check_pair(&config.env).map_err(|e| format!("{}: {e}", config_file.display()))?;
        let (config, learner) = load_trained(run_dir).map_err(|e| e.to_string())?;
        let (p, i) = split(learner.as_ref()).map_err(|e| {
            format!(
                "{}: {e}; the ROS nodes drive a SLiCC pair",
                run_dir.display()
            )
        })?;
        if !(settings.watchdog > 0.0 && settings.watchdog.is_finite()) {
            return Err(format!(
                "watchdog = {}: it must be a positive number of seconds (default 0.5)",
                settings.watchdog
            ));
        }
        let agent = match settings.role {
            Role::Prosocial => Agent::Prosocial(Box::new(p)),
            Role::Introspective => Agent::Introspective(Box::new(i)),
        };
        let sigma = Formation::of(&config.env).pairs()[0].2;
        Ok(Self {
            settings,
            sigma,
            task: config.env,
            agent,
            offset: None,
            own: None,
            partner: None,
            commanded: 0.0,
            last: None,
            decided_at: f64::NEG_INFINITY,
            latched: None,
        })
    }

    /// The task's configuration (dt, v_max, ...).
    pub fn task(&self) -> &TransportConfig {
        &self.task
    }

    /// The step number of an odometry stamp: its time over the task's `dt`.
    pub fn seq_of(&self, odom: &Odometry) -> u64 {
        let t = odom.header.stamp.to_nanos() as f64 * 1e-9;
        (t / self.task.dt).round().max(0.0) as u64
    }

    /// Takes an odometry message that arrived at `now`. A message with a non-finite value, or
    /// whose position jumped more than `max_jump`, is refused with the reason (a jump also
    /// holds the robot stopped until the node restarts).
    pub fn on_odom(&mut self, now: f64, odom: &Odometry) -> Result<(), String> {
        let p = &odom.pose.pose;
        let values = [
            p.position.x,
            p.position.y,
            p.orientation.x,
            p.orientation.y,
            p.orientation.z,
            p.orientation.w,
            odom.twist.twist.linear.x,
        ];
        if values.iter().any(|v| !v.is_finite()) {
            return Err(format!(
                "odometry with a non-finite value refused: {values:?}"
            ));
        }
        let pose = [p.position.x, p.position.y, p.orientation.yaw()];
        let offset = *self
            .offset
            .get_or_insert_with(|| match self.settings.origin {
                Origin::Odom => [0.0, 0.0, 0.0],
                Origin::Start(start) => relative(start, pose),
            });
        let [x, y, theta] = compose(offset, pose);
        let state = RobotState {
            x,
            y,
            theta: wrap_angle(theta),
            v: odom.twist.twist.linear.x,
        };
        if let Some(before) = &self.own {
            let jump = (state.x - before.value.x).hypot(state.y - before.value.y);
            if jump > self.settings.max_jump {
                let why = format!(
                    "odometry jumped {jump:.2} m in one message (limit {} m): stopped; restart the node once the robot is placed again",
                    self.settings.max_jump
                );
                self.latched = Some(why.clone());
                return Err(why);
            }
        }
        self.own = Some(Stamped {
            at: now,
            seq: self.seq_of(odom),
            value: state,
        });
        Ok(())
    }

    /// Takes the introspective robot's message (P only). A message of another length or
    /// with a non-finite value is refused with the reason.
    pub fn on_partner(&mut self, now: f64, msg: &Float32MultiArray) -> Result<(), String> {
        let d = &msg.data;
        if d.len() != 6 {
            return Err(format!(
                "partner message of {} values refused: expected 6 ({PARTNER_LABEL})",
                d.len()
            ));
        }
        if d.iter().any(|v| !v.is_finite()) || d[5] < 0.0 || d[5] > 255.0 || d[5].fract() != 0.0 {
            return Err(format!("partner message refused: {d:?} ({PARTNER_LABEL})"));
        }
        self.partner = Some(Stamped {
            at: now,
            seq: d[0] as u64,
            value: IntrospectiveMessage {
                state: [d[1], d[2], d[3], d[4]],
                best_response: d[5] as u8,
            },
        });
        Ok(())
    }

    /// Whether the inputs of step `seq` are all here (lockstep): the odometry of that step,
    /// and for P the partner's message of that step.
    pub fn has_inputs_of(&self, seq: u64) -> bool {
        let own = self.own.is_some_and(|o| o.seq == seq);
        match self.agent {
            Agent::Introspective(_) => own,
            Agent::Prosocial(_) => {
                own && self.partner.is_some_and(|p| p.seq as f32 == seq_value(seq))
            }
        }
    }

    /// Whether this node waits for the partner's message (P).
    pub fn listens(&self) -> bool {
        matches!(self.agent, Agent::Prosocial(_))
    }

    /// The step number of the latest odometry, if any arrived.
    pub fn latest_seq(&self) -> Option<u64> {
        self.own.map(|o| o.seq)
    }

    /// Zero velocity, with the reason.
    pub fn stop(&mut self, why: String) -> Output {
        self.commanded = 0.0;
        let out = Output {
            command: Twist::default(),
            seq: self.own.map_or(0, |o| o.seq),
            action: None,
            partner: None,
            stopped: Some(why),
        };
        self.last = Some(out.clone());
        out
    }

    /// Why the robot must not move at time `now`, if it must not: a latched fault, missing or
    /// stale inputs (the watchdog), or for P a coming drop.
    pub fn fault(&self, now: f64) -> Option<String> {
        if let Some(why) = &self.latched {
            return Some(why.clone());
        }
        let limit = self.settings.watchdog;
        let Some(own) = self.own else {
            return Some("no odometry yet".into());
        };
        if now - own.at > limit {
            return Some(format!(
                "odometry is {:.2} s old (watchdog {limit} s)",
                now - own.at
            ));
        }
        if !self.listens() {
            return None;
        }
        let Some(heard) = self.partner else {
            return Some("no message from the introspective robot yet".into());
        };
        if now - heard.at > limit {
            return Some(format!(
                "the introspective robot's message is {:.2} s old (watchdog {limit} s)",
                now - heard.at
            ));
        }
        let s = own.value;
        let [xi, yi, ..] = heard.value.state;
        // The pair's distance: σ, or the distance of I's place in `env.formation` from P's.
        let error = ((s.x - xi as f64).hypot(s.y - yi as f64) - self.sigma).abs();
        if error > self.task.episode.break_distance {
            return Some(format!(
                "the object would be dropped: distance error {error:.3} m > {} m",
                self.task.episode.break_distance
            ));
        }
        None
    }

    /// The last command again at time `now`, without a new decision (no new odometry came
    /// for a while: the command holds, and I's message goes on as a heartbeat); zero velocity
    /// instead when the watchdog or a safety check says so, or when the last decision is
    /// older than the watchdog (odometry that keeps arriving with a stamp that never moves
    /// on must not hold a command for ever).
    pub fn hold(&mut self, now: f64) -> Output {
        if let Some(why) = self.fault(now) {
            return self.stop(why);
        }
        let limit = self.settings.watchdog;
        match &self.last {
            Some(out) if out.action.is_some() && now - self.decided_at > limit => {
                let why = format!(
                    "no new decision for {:.2} s (watchdog {limit} s): is the odometry's stamp moving on?",
                    now - self.decided_at
                );
                self.stop(why)
            }
            Some(out) => out.clone(),
            None => self.stop("no decision yet".into()),
        }
    }

    /// One decision at time `now` on the latest inputs, or zero velocity with the reason when
    /// the watchdog or a safety check says so.
    pub fn decide(&mut self, now: f64) -> Output {
        if let Some(why) = self.fault(now) {
            return self.stop(why);
        }
        let own = self.own.expect("checked by fault");
        let s = own.value;
        let obs = [s.x as f32, s.y as f32, s.theta as f32, s.v as f32];
        let (action, partner) = match &mut self.agent {
            Agent::Introspective(i) => match i.act(&obs) {
                Ok((b, message)) => {
                    let [x, y, theta, v] = message.state;
                    let data = vec![seq_value(own.seq), x, y, theta, v, b as f32];
                    (b, Some(Float32MultiArray::labelled(PARTNER_LABEL, data)))
                }
                Err(e) => return self.stop(format!("the policy failed: {e}")),
            },
            Agent::Prosocial(p) => {
                let heard = self.partner.expect("checked by fault");
                match p.act(&obs, &heard.value) {
                    Ok(a) => (a, None),
                    Err(e) => return self.stop(format!("the policy failed: {e}")),
                }
            }
        };
        let command = self.command_of(action);
        let out = Output {
            command,
            seq: own.seq,
            action: Some(action),
            partner,
            stopped: None,
        };
        self.last = Some(out.clone());
        self.decided_at = now;
        out
    }

    /// The command of `action`, as the simulators integrate it (`slicc-physics/src/env.rs`):
    /// the linear increment accumulates into the commanded speed (eq. 4, clamped to
    /// `v_max`), the angular action is the turn rate (eq. 3); both scaled by `k_v`, `k_w` and
    /// clamped to the robot's limits.
    fn command_of(&mut self, action: usize) -> Twist {
        let inc = self
            .task
            .actions
            .decode(action)
            .expect("the policy's actions are the task's");
        let v_max = self.task.v_max;
        self.commanded = (self.commanded + inc.linear).clamp(-v_max, v_max);
        let p = &self.settings.profile;
        let k = self.settings.scaling;
        Twist::planar(
            (k.linear * self.commanded).clamp(-p.max_linear, p.max_linear),
            (k.angular * inc.angular).clamp(-p.max_angular, p.max_angular),
        )
    }
}

/// A decision as a message: `[seq, action, linear, angular]` (action -1 when stopped).
pub fn decision_message(out: &Output) -> Float32MultiArray {
    Float32MultiArray::labelled(
        DECISION_LABEL,
        vec![
            seq_value(out.seq),
            out.action.map_or(-1.0, |a| a as f32),
            out.command.linear.x as f32,
            out.command.angular.z as f32,
        ],
    )
}

/// `a ∘ b` of planar poses `[x, y, θ]`.
fn compose(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    let (s, c) = a[2].sin_cos();
    [
        a[0] + c * b[0] - s * b[1],
        a[1] + s * b[0] + c * b[1],
        a[2] + b[2],
    ]
}

/// The pose `t` with `t ∘ b = a`: the offset that takes the odometry pose `b` to `a`.
fn relative(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    let theta = a[2] - b[2];
    let (s, c) = theta.sin_cos();
    [
        a[0] - (c * b[0] - s * b[1]),
        a[1] - (s * b[0] + c * b[1]),
        theta,
    ]
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::msgs::Quaternion;

    #[test]
    fn an_offset_takes_the_first_odometry_pose_to_the_start() {
        let start = [0.0, 0.25, 0.0];
        let first = [1.0, -2.0, 0.7];
        let t = relative(start, first);
        let got = compose(t, first);
        for k in 0..3 {
            assert!((got[k] - start[k]).abs() < 1e-12, "{got:?}");
        }
        // Moving 1 m forward in odometry moves 1 m along the start heading (x).
        let ahead = [first[0] + 0.7f64.cos(), first[1] + 0.7f64.sin(), 0.7];
        let moved = compose(t, ahead);
        assert!((moved[0] - 1.0).abs() < 1e-12 && (moved[1] - 0.25).abs() < 1e-12);
    }

    #[test]
    fn the_default_scaling_is_the_one_that_transferred_and_between_is_warned_about() {
        let task = TransportConfig::default();
        let burger = RobotProfile::burger();
        let fit = |r: &RobotProfile| Scaling::fit(&task, r);
        assert_eq!(DEFAULT_SCALING, "fit");
        // The table's rows: unscaled on the Burger and the Kobuki, 0.909 on the LoCoBot.
        assert_eq!(fit(&burger), Scaling::NONE);
        assert_eq!(fit(&RobotProfile::kobuki()), Scaling::NONE);
        assert!((fit(&RobotProfile::locobot()).linear - 0.2 / 0.22).abs() < 1e-12);
        let kobuki = RobotProfile::kobuki();
        let between = Scaling::between(&burger, &kobuki);
        let w = scaling_warning("kobuki", "burger", "between", between, fit(&kobuki)).unwrap();
        assert!(w.contains("k_v 3.182") && w.contains("329 of 500"), "{w}");
        let locobot = RobotProfile::locobot();
        let between = Scaling::between(&burger, &locobot);
        let w = scaling_warning("locobot", "burger", "between", between, fit(&locobot)).unwrap();
        assert!(w.contains("0.874"), "{w}");
        // Trained on a Kobuki, driven on a Burger: not measured, said so.
        let between = Scaling::between(&kobuki, &burger);
        let w = scaling_warning("burger", "kobuki", "between", between, fit(&burger)).unwrap();
        assert!(w.contains("never measured"), "{w}");
        for scaling in ["fit", "none"] {
            assert_eq!(
                scaling_warning("kobuki", "burger", scaling, Scaling::NONE, Scaling::NONE),
                None
            );
        }
        let same = Scaling::between(&burger, &burger);
        assert_eq!(
            scaling_warning("burger", "burger", "between", same, fit(&burger)),
            None
        );
    }

    #[test]
    fn yaw_survives_a_quaternion() {
        for yaw in [-3.0, -1.0, 0.0, 0.5, 3.1] {
            assert!((Quaternion::from_yaw(yaw).yaw() - yaw).abs() < 1e-12);
        }
    }
}
