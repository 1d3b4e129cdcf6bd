//! [`serve`]: a [`Backend`] (the simulator, for `wmm sim serve --ros2`) as a ROS 2 robot on
//! the same mapping as [`super::Ros2`]'s: it publishes `JointState`, `Odometry` and, with a
//! force sensor, `WrenchStamped`, and steps on the controllers' commands — one period of the
//! mission for each complete command (the arm's velocities, the platform's twist and the
//! steering rates of one sequence number, or the efforts), its state then published stamped
//! one period later (the robot's clock: `clock=robot` on the client's side). Between commands
//! it publishes its state again every 100 ms, for late joiners and ROS 2 tools.
//!
//! Or, [`Pace::RealTime`], as a real robot runs: one period of wall time after another,
//! whatever the commands do, each period stepped on the newest complete command and its state
//! published (`clock=wall` on the client's side); a command older than the watchdog's timeout
//! is replaced by zeros, as ros2_control's controllers do with their `cmd_vel_timeout`.

use std::{
    collections::BTreeMap,
    sync::{Arc, Condvar, Mutex},
    time::{Duration, Instant},
};

use nalgebra::DMatrix;

use super::{
    client::{Node, Out},
    graph::{self, Endpoint},
    mapping::{Mapping, SignalTopic},
    msg,
};
use crate::{backend::Backend, model::Wmm};

/// What [`serve`] is asked to do besides the robot.
#[derive(Debug, Clone)]
pub struct ServeRos2 {
    /// The period each command is held for, s (the mission's).
    pub period_s: f64,
    /// The mission's signals, published from the robot's (`Backend::signal`) on their topics.
    pub signals: Vec<String>,
    /// The session ends this long after the last command (once one came), or after `wait`
    /// with none.
    pub idle_end: Duration,
    pub wait: Duration,
    pub pace: Pace,
}

/// How [`serve`] steps the robot.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Pace {
    /// One period per complete command, stamped on the robot's own clock.
    Commands,
    /// One period per period of wall time, on the newest command; zeros once the newest is
    /// older than `watchdog`.
    RealTime { watchdog: Duration },
}

/// The commands received, by sequence number.
#[derive(Debug, Default)]
struct Pending {
    arm: BTreeMap<i64, Vec<f64>>,
    platform: BTreeMap<i64, msg::Twist>,
    steering: BTreeMap<i64, Vec<f64>>,
    effort: BTreeMap<i64, Vec<f64>>,
    bad: Vec<String>,
}

/// How a session went: the cycles stepped, and the messages refused.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Ros2Report {
    pub cycles: u64,
    pub refused: Vec<String>,
    /// Periods stepped on zeros because the newest command was too old ([`Pace::RealTime`]).
    pub watchdog_periods: u64,
}

/// Serves `robot` (like `model`) at `endpoint` (listening there) until the client has gone
/// quiet; the robot is stopped at the end.
pub fn serve(
    robot: &mut dyn Backend,
    model: &Wmm,
    endpoint: &Endpoint,
    mapping: &Mapping,
    config: &ServeRos2,
) -> Result<Ros2Report, String> {
    let mut node = Node::join(endpoint, "wmm_sim", true)?;
    let pending: Arc<(Mutex<Pending>, Condvar)> = Arc::default();
    fn keep<T: serde::de::DeserializeOwned + Send + 'static>(
        pending: &Arc<(Mutex<Pending>, Condvar)>,
        what: &'static str,
        put: fn(&mut Pending, i64, T),
    ) -> impl Fn(&[u8], Option<i64>) + Send + Sync + 'static {
        let p = pending.clone();
        move |bytes, seq| {
            let (lock, cv) = &*p;
            if let Ok(mut l) = lock.lock() {
                match (msg::decode::<T>(bytes), seq) {
                    (Ok(m), Some(seq)) => put(&mut l, seq, m),
                    (Ok(_), None) => l.bad.push(format!("{what}: no rmw_zenoh attachment")),
                    (Err(e), _) => l.bad.push(format!("{what}: {e}")),
                }
                cv.notify_all();
            }
        }
    }
    node.subscribe(
        &mapping.arm_command,
        &graph::FLOAT64_MULTI_ARRAY,
        keep(
            &pending,
            "arm command",
            |p, s, m: msg::Float64MultiArray| {
                p.arm.insert(s, m.data);
            },
        ),
    )?;
    if mapping.platform_stamped {
        node.subscribe(
            &mapping.platform_command,
            &graph::TWIST_STAMPED,
            keep(
                &pending,
                "platform command",
                |p, s, m: msg::TwistStamped| {
                    p.platform.insert(s, m.twist);
                },
            ),
        )?;
    } else {
        node.subscribe(
            &mapping.platform_command,
            &graph::TWIST,
            keep(&pending, "platform command", |p, s, m: msg::Twist| {
                p.platform.insert(s, m);
            }),
        )?;
    }
    let steered = !model.steerable().is_empty();
    if steered {
        node.subscribe(
            &mapping.steering_command,
            &graph::FLOAT64_MULTI_ARRAY,
            keep(
                &pending,
                "steering command",
                |p, s, m: msg::Float64MultiArray| {
                    p.steering.insert(s, m.data);
                },
            ),
        )?;
    }
    node.subscribe(
        &mapping.effort_command,
        &graph::FLOAT64_MULTI_ARRAY,
        keep(
            &pending,
            "effort command",
            |p, s, m: msg::Float64MultiArray| {
                p.effort.insert(s, m.data);
            },
        ),
    )?;
    let mut out = Outputs {
        joints: node.publisher(&mapping.joint_states, &graph::JOINT_STATE)?,
        odometry: node.publisher(&mapping.odometry, &graph::ODOMETRY)?,
        wrench: match &mapping.wrench {
            Some(w) if model.sensors.force => Some(node.publisher(w, &graph::WRENCH_STAMPED)?),
            _ => None,
        },
        signals: Vec::new(),
        coords: mapping.coordinates(model),
        sigma: DMatrix::zeros(3, model.delta_mob()),
    };
    for name in &config.signals {
        let (topic, ty, is_bool) = match mapping.signal(name) {
            SignalTopic::Float64(t) => (t, graph::FLOAT64, false),
            SignalTopic::Bool(t) => (t, graph::BOOL, true),
        };
        out.signals
            .push((name.clone(), node.publisher(&topic, &ty)?, is_bool));
    }
    let mut robot_state = Stepper {
        q: vec![0.0; model.n()],
        sigma: DMatrix::zeros(3, model.delta_mob()),
        n_act: crate::dynamics::actuators(model).len(),
    };
    let report = match config.pace {
        Pace::Commands => lock_step(robot, model, config, &pending, &mut out, &mut robot_state),
        Pace::RealTime { watchdog } => real_time(
            robot,
            model,
            config,
            watchdog,
            &pending,
            &mut out,
            &mut robot_state,
        ),
    };
    let _ = robot.stop();
    let _ = node.session.close().wait();
    report
}

type PendingLock = Arc<(Mutex<Pending>, Condvar)>;

impl Pending {
    /// The oldest complete command (or the newest, `newest`), taken with every older part.
    fn take(&mut self, steered: bool, newest: bool) -> Option<Command> {
        let effort = if newest {
            self.effort.last_key_value()
        } else {
            self.effort.first_key_value()
        };
        if let Some((&s, _)) = effort {
            let g = self.effort.remove(&s).unwrap_or_default();
            self.effort.retain(|k, _| *k > s);
            return Some(Command::Torque(g));
        }
        let complete = |s: &&i64| {
            self.platform.contains_key(*s) && (!steered || self.steering.contains_key(*s))
        };
        let ready = if newest {
            self.arm.keys().rev().find(complete)
        } else {
            self.arm.keys().find(complete)
        };
        let &s = ready?;
        let arm = self.arm.remove(&s).unwrap_or_default();
        let twist = self.platform.remove(&s).unwrap_or_default();
        let steering = self.steering.remove(&s).unwrap_or_default();
        // Older halves of commands that never completed are dropped.
        self.arm.retain(|k, _| *k > s);
        self.platform.retain(|k, _| *k > s);
        self.steering.retain(|k, _| *k > s);
        Some(Command::Velocity(arm, twist, steering))
    }
}

/// One period per complete command ([`Pace::Commands`]).
fn lock_step(
    robot: &mut dyn Backend,
    model: &Wmm,
    config: &ServeRos2,
    pending: &PendingLock,
    out: &mut Outputs,
    stepper: &mut Stepper,
) -> Result<Ros2Report, String> {
    let mut report = Ros2Report::default();
    let mut clock = 0.0;
    out.publish(robot, model, clock)?;
    let steered = !model.steerable().is_empty();
    let mut last_command = Instant::now();
    loop {
        // The next complete command, or the idle republishing, or the end.
        let (lock, cv) = &**pending;
        let mut l = lock.lock().map_err(|_| "poisoned".to_string())?;
        let command = loop {
            report.refused.append(&mut l.bad);
            if let Some(c) = l.take(steered, false) {
                break Some(c);
            }
            let quiet = last_command.elapsed();
            let limit = if report.cycles == 0 {
                config.wait
            } else {
                config.idle_end
            };
            if quiet >= limit {
                break None;
            }
            let (g, timeout) = cv
                .wait_timeout(l, Duration::from_millis(100).min(limit - quiet))
                .map_err(|_| "poisoned".to_string())?;
            l = g;
            if timeout.timed_out() {
                drop(l);
                out.publish(robot, model, clock)?;
                l = lock.lock().map_err(|_| "poisoned".to_string())?;
            }
        };
        drop(l);
        let Some(command) = command else {
            break;
        };
        last_command = Instant::now();
        if let Err(refused) = stepper.step(robot, model, &command, config.period_s)? {
            report.refused.push(refused);
            continue;
        }
        clock += config.period_s;
        report.cycles += 1;
        out.publish(robot, model, clock)?;
    }
    Ok(report)
}

/// One period per period of wall time ([`Pace::RealTime`]).
fn real_time(
    robot: &mut dyn Backend,
    model: &Wmm,
    config: &ServeRos2,
    watchdog: Duration,
    pending: &PendingLock,
    out: &mut Outputs,
    stepper: &mut Stepper,
) -> Result<Ros2Report, String> {
    let mut report = Ros2Report::default();
    let steered = !model.steerable().is_empty();
    let period = Duration::from_secs_f64(config.period_s.max(1e-4));
    let n_act = stepper.n_act;
    let zero = |torque: bool| {
        if torque {
            Command::Torque(vec![0.0; n_act])
        } else {
            let (nm, dm) = (model.n_arm(), model.delta_mob());
            Command::Velocity(
                vec![0.0; nm],
                msg::Twist::default(),
                vec![0.0; model.ndof() - nm - dm],
            )
        }
    };
    let start = Instant::now();
    let mut held: Option<(Command, Instant)> = None;
    let mut last_command: Option<Instant> = None;
    let mut periods: u32 = 0;
    out.publish(robot, model, 0.0)?;
    loop {
        periods = periods.saturating_add(1);
        std::thread::sleep((start + period * periods).saturating_duration_since(Instant::now()));
        {
            let (lock, _) = &**pending;
            let mut l = lock.lock().map_err(|_| "poisoned".to_string())?;
            report.refused.append(&mut l.bad);
            if let Some(c) = l.take(steered, true) {
                let now = Instant::now();
                held = Some((c, now));
                last_command = Some(now);
            }
        }
        let limit = if last_command.is_some() {
            config.idle_end
        } else {
            config.wait
        };
        if last_command.unwrap_or(start).elapsed() >= limit {
            break;
        }
        let command = match &held {
            Some((c, at)) if at.elapsed() <= watchdog => c.clone(),
            Some((c, _)) => {
                report.watchdog_periods += 1;
                zero(matches!(c, Command::Torque(_)))
            }
            None => zero(false),
        };
        if let Err(refused) = stepper.step(robot, model, &command, config.period_s)? {
            report.refused.push(refused);
            held = None;
            continue;
        }
        report.cycles += 1;
        out.publish(robot, model, f64::from(periods) * config.period_s)?;
    }
    Ok(report)
}

/// Steps the robot on a command: `Ok(Err(why))` for a command of the wrong size (refused).
struct Stepper {
    q: Vec<f64>,
    sigma: DMatrix<f64>,
    n_act: usize,
}

impl Stepper {
    fn step(
        &mut self,
        robot: &mut dyn Backend,
        model: &Wmm,
        command: &Command,
        dt: f64,
    ) -> Result<Result<(), String>, String> {
        let (nm, dm) = (model.n_arm(), model.delta_mob());
        let stepped = match command {
            Command::Torque(g) if g.len() == self.n_act => robot.apply_torque(g, dt),
            Command::Torque(g) => {
                return Ok(Err(format!(
                    "effort command of {} values, the robot has {} actuators",
                    g.len(),
                    self.n_act
                )));
            }
            Command::Velocity(arm, twist, steering) => {
                if arm.len() != nm || steering.len() != model.ndof() - nm - dm {
                    return Ok(Err(format!(
                        "arm command of {} values and {} steering rates, the robot has {nm} joints and {} steered wheels",
                        arm.len(),
                        steering.len(),
                        model.ndof() - nm - dm
                    )));
                }
                robot.observe(&mut self.q).map_err(|e| e.0)?;
                model.sigma_into(&self.q, &mut self.sigma);
                let eta = crate::model::eta_from_twist(
                    &self.sigma,
                    [twist.linear.x, twist.linear.y, twist.angular.z],
                )
                .ok_or_else(|| "the platform's twist cannot be solved for η".to_string())?;
                let mut u = arm.clone();
                u.extend(eta.iter().take(dm));
                u.extend(steering);
                robot.apply(&u, dt)
            }
        };
        stepped.map_err(|e| e.0)?;
        Ok(Ok(()))
    }
}

use zenoh::Wait;

#[derive(Debug, Clone)]
enum Command {
    Velocity(Vec<f64>, msg::Twist, Vec<f64>),
    Torque(Vec<f64>),
}

/// The robot's publishers.
struct Outputs {
    joints: Out,
    odometry: Out,
    wrench: Option<Out>,
    signals: Vec<(String, Out, bool)>,
    coords: Vec<(usize, String)>,
    sigma: DMatrix<f64>,
}

impl Outputs {
    /// The robot's state stamped `clock`: the wrench and the signals, then the odometry and
    /// the joint states.
    fn publish(&mut self, robot: &mut dyn Backend, model: &Wmm, clock: f64) -> Result<(), String> {
        let mut q = vec![0.0; model.n()];
        let mut u = vec![0.0; model.ndof()];
        robot.observe(&mut q).map_err(|e| e.0)?;
        robot.observe_velocity(&mut u).map_err(|e| e.0)?;
        let qdot = model.s(&q) * nalgebra::DVector::from_column_slice(&u);
        let header = msg::Header {
            stamp: msg::Time::from_secs(clock),
            frame_id: String::new(),
        };
        let js = msg::JointState {
            header: header.clone(),
            name: self.coords.iter().map(|(_, n)| n.clone()).collect(),
            position: self
                .coords
                .iter()
                .map(|&(k, _)| q.get(k).copied().unwrap_or(0.0))
                .collect(),
            velocity: self
                .coords
                .iter()
                .map(|&(k, _)| {
                    if k >= model.steer_index() {
                        // A steering angle's rate is its input.
                        let i = model.ndof() - (model.n() - k);
                        u.get(i).copied().unwrap_or(0.0)
                    } else {
                        qdot.get(k).copied().unwrap_or(0.0)
                    }
                })
                .collect(),
            effort: Vec::new(),
        };
        let js_bytes = msg::encode(&js);
        let p = model.platform_index();
        let (nm, dm) = (model.n_arm(), model.delta_mob());
        model.sigma_into(&q, &mut self.sigma);
        let eta = nalgebra::DVector::from_column_slice(u.get(nm..nm + dm).unwrap_or_default());
        let xi = &self.sigma * eta;
        let mut odom = msg::Odometry {
            header: msg::Header {
                frame_id: "odom".into(),
                ..header.clone()
            },
            child_frame_id: "base_link".into(),
            ..Default::default()
        };
        odom.pose.pose.position.x = q.get(p).copied().unwrap_or(0.0);
        odom.pose.pose.position.y = q.get(p + 1).copied().unwrap_or(0.0);
        odom.pose.pose.orientation = msg::Quaternion::yaw(q.get(p + 2).copied().unwrap_or(0.0));
        odom.twist.twist.linear.x = xi.get(0).copied().unwrap_or(0.0);
        odom.twist.twist.linear.y = xi.get(1).copied().unwrap_or(0.0);
        odom.twist.twist.angular.z = xi.get(2).copied().unwrap_or(0.0);
        let od_bytes = msg::encode(&odom);
        if let Some(w) = &mut self.wrench {
            let f = robot.force().unwrap_or([0.0; 3]);
            let m = msg::WrenchStamped {
                header: msg::Header {
                    frame_id: "world".into(),
                    ..header
                },
                wrench: msg::Wrench {
                    force: msg::Vector3 {
                        x: f[0],
                        y: f[1],
                        z: f[2],
                    },
                    torque: msg::Vector3::default(),
                },
            };
            w.put(msg::encode(&m))?;
        }
        for (name, out, is_bool) in &mut self.signals {
            let v = robot.signal(name).unwrap_or(f64::NAN);
            let bytes = if *is_bool {
                msg::encode(&msg::Bool { data: v > 0.5 })
            } else {
                msg::encode(&msg::Float64 { data: v })
            };
            out.put(bytes)?;
        }
        // The state's own messages last: a client that has them has the force and the
        // signals of the same instant (one session, one link: in order).
        self.odometry.put(od_bytes)?;
        self.joints.put(js_bytes)?;
        Ok(())
    }
}
