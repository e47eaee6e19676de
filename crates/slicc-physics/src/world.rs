//! The rapier2d scene: a top-down plane without gravity, one rigid body per robot (no
//! colliders: the robots never touch; their mass and inertia are given directly) and, when
//! carried, the object as a third body held at each end by a soft revolute joint to a robot's
//! centre, so a formation error stretches the grip and pulls the robots. A team of more than
//! two robots carries a plate instead, gripped the same way at every robot's start position.
//!
//! Each physics step: the drives slew their commands, the wheels' grip and motors change each
//! robot's velocity by their impulses (applied to the body's velocity directly, with the mass
//! and inertia the body was given), then rapier integrates and solves the joints.

use rapier2d::prelude::{
    MassProperties, PhysicsWorld, RevoluteJointBuilder, RigidBodyBuilder, RigidBodyHandle,
    SpringCoefficients, Vector,
};
use slicc::env::{PhysicsConfig, RobotState};

use crate::drive::{DiffDrive, Twist};

/// A robot's pose and velocities read off its body.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct BodyState {
    /// Position x (m).
    pub x: f64,
    /// Position y (m).
    pub y: f64,
    /// Heading θ (rad), in `(-π, π]`.
    pub theta: f64,
    /// Velocity along the heading (m/s).
    pub forward: f64,
    /// Velocity across the heading, to the left (m/s): zero while the wheels grip.
    pub lateral: f64,
    /// Angular velocity (rad/s).
    pub angular: f64,
}

impl BodyState {
    /// As the task's `(x, y, θ, v)`.
    pub fn robot_state(&self) -> RobotState {
        RobotState {
            x: self.x,
            y: self.y,
            theta: self.theta,
            v: self.forward,
        }
    }
}

/// Robots (and the object they carry) in a rapier world.
pub struct RobotWorld {
    world: PhysicsWorld,
    robots: Vec<(RigidBodyHandle, DiffDrive)>,
    object: Option<RigidBodyHandle>,
    step: f64,
}

fn vector(x: f64, y: f64) -> Vector {
    Vector::new(x as f32, y as f32)
}

impl RobotWorld {
    /// Robots of `config.robot` at the given poses (their velocities are ignored: they start
    /// at rest). With `object_length`, the robots carry an object: for two robots a bar of
    /// that length between them, placed at their midpoint along the line joining them; for
    /// more, a plate with its centre at their centroid, gripped at each robot's position
    /// (its mass split evenly among the grips, as its inertia).
    ///
    /// # Panics
    /// With `object_length` and fewer than two poses.
    pub fn new(config: &PhysicsConfig, poses: &[RobotState], object_length: Option<f64>) -> Self {
        let mut world = PhysicsWorld {
            gravity: Vector::ZERO,
            ..PhysicsWorld::default()
        };
        world.integration_parameters.dt = config.step as f32;
        let payload = if object_length.is_some() {
            config.object_mass / poses.len() as f64
        } else {
            0.0
        };
        let robots = poses
            .iter()
            .map(|s| {
                let drive = DiffDrive::new(&config.robot, payload, config.step);
                let body = RigidBodyBuilder::dynamic()
                    .translation(vector(s.x, s.y))
                    .rotation(s.theta as f32)
                    .additional_mass_properties(MassProperties::new(
                        Vector::ZERO,
                        drive.mass() as f32,
                        drive.inertia() as f32,
                    ))
                    .can_sleep(false);
                (world.insert_body(body), drive)
            })
            .collect::<Vec<_>>();
        let grip =
            SpringCoefficients::new(config.grip_frequency as f32, config.grip_damping as f32);
        let object = object_length.map(|length| {
            if poses.len() > 2 {
                return Self::plate(&mut world, config, poses, &robots, grip);
            }
            let (a, b) = (&poses[0], &poses[1]);
            let heading = (a.y - b.y).atan2(a.x - b.x);
            let m = config.object_mass;
            let body = RigidBodyBuilder::dynamic()
                .translation(vector((a.x + b.x) / 2.0, (a.y + b.y) / 2.0))
                .rotation(heading as f32)
                .additional_mass_properties(MassProperties::new(
                    Vector::ZERO,
                    m as f32,
                    (m * length * length / 12.0) as f32,
                ))
                .can_sleep(false);
            let object = world.insert_body(body);
            // The object's +x end sits on robot 0 (P), its -x end on robot 1 (I).
            for (k, end) in [(0, 0.5), (1, -0.5)] {
                let joint = RevoluteJointBuilder::new()
                    .local_anchor1(Vector::ZERO)
                    .local_anchor2(vector(end * length, 0.0))
                    .contacts_enabled(false)
                    .softness(grip);
                world.insert_impulse_joint(robots[k].0, object, joint);
            }
            object
        });
        Self {
            world,
            robots,
            object,
            step: config.step,
        }
    }

    /// A plate carried by every robot: its centre at their centroid, heading 0, a point mass
    /// `m / n` at each robot's position, held there by a soft revolute joint.
    fn plate(
        world: &mut PhysicsWorld,
        config: &PhysicsConfig,
        poses: &[RobotState],
        robots: &[(RigidBodyHandle, DiffDrive)],
        grip: SpringCoefficients<f32>,
    ) -> RigidBodyHandle {
        let n = poses.len() as f64;
        let cx = poses.iter().map(|p| p.x).sum::<f64>() / n;
        let cy = poses.iter().map(|p| p.y).sum::<f64>() / n;
        let m = config.object_mass;
        let inertia: f64 = poses
            .iter()
            .map(|p| m / n * ((p.x - cx).powi(2) + (p.y - cy).powi(2)))
            .sum();
        let body = RigidBodyBuilder::dynamic()
            .translation(vector(cx, cy))
            .additional_mass_properties(MassProperties::new(Vector::ZERO, m as f32, inertia as f32))
            .can_sleep(false);
        let object = world.insert_body(body);
        for (pose, (handle, _)) in poses.iter().zip(robots) {
            let joint = RevoluteJointBuilder::new()
                .local_anchor1(Vector::ZERO)
                .local_anchor2(vector(pose.x - cx, pose.y - cy))
                .contacts_enabled(false)
                .softness(grip);
            world.insert_impulse_joint(*handle, object, joint);
        }
        object
    }

    /// Gives robot `k`'s driver a command (clamped to its top speeds).
    pub fn command(&mut self, k: usize, twist: Twist) {
        self.robots[k].1.command(twist);
    }

    /// Advances the world by one physics step: each robot's driver slews, its wheels' grip
    /// and motors change its velocity by their impulses (read from the velocity before either
    /// acts), then rapier integrates and solves the joints.
    pub fn step(&mut self) {
        for (handle, drive) in &mut self.robots {
            drive.slew(self.step);
            let targets = drive.wheel_targets();
            let body = &mut self.world.bodies[*handle];
            let rotation = *body.rotation();
            let (sin, cos) = (rotation.sin() as f64, rotation.cos() as f64);
            let v = body.linvel();
            let (vx, vy) = (v.x as f64, v.y as f64);
            let omega = body.angvel() as f64;
            let forward = cos * vx + sin * vy;
            let lateral = -sin * vx + cos * vy;
            // Rim speeds: the left wheel sits at +b/2 across the heading.
            let half = drive.profile().wheel_separation / 2.0;
            let rims = [forward - omega * half, forward + omega * half];
            let [jl, jr] = drive.wheel_impulses(targets, rims);
            let jlat = drive.lateral_impulse(lateral);
            // Impulses along the heading at the wheels, sideways at the axle (no torque).
            let (push, m) = (jl + jr, drive.mass());
            let new_v = vector(
                vx + (cos * push - sin * jlat) / m,
                vy + (sin * push + cos * jlat) / m,
            );
            let new_omega = omega + (jr - jl) * half / drive.inertia();
            body.set_linvel(new_v, false);
            body.set_angvel(new_omega as f32, false);
        }
        self.world.step();
    }

    /// Robot `k`'s pose and velocities.
    pub fn body(&self, k: usize) -> BodyState {
        let body = &self.world.bodies[self.robots[k].0];
        let t = body.translation();
        let rotation = *body.rotation();
        let (sin, cos) = (rotation.sin() as f64, rotation.cos() as f64);
        let v = body.linvel();
        let (vx, vy) = (v.x as f64, v.y as f64);
        BodyState {
            x: t.x as f64,
            y: t.y as f64,
            theta: sin.atan2(cos),
            forward: cos * vx + sin * vy,
            lateral: -sin * vx + cos * vy,
            angular: body.angvel() as f64,
        }
    }

    /// The object's pose `(x, y, θ)`, if carried.
    pub fn object_pose(&self) -> Option<[f64; 3]> {
        self.object.map(|h| {
            let body = &self.world.bodies[h];
            let t = body.translation();
            let r = *body.rotation();
            [
                t.x as f64,
                t.y as f64,
                (r.sin() as f64).atan2(r.cos() as f64),
            ]
        })
    }
}
