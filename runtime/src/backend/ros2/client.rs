//! [`Ros2`]: the backend the run loop drives over ROS 2 — wmm as a node of the robot's ROS 2
//! graph through Zenoh, as rmw_zenoh speaks it. Each cycle publishes the commands (arm joint
//! velocities or the actuators' efforts, the platform's twist, the steering rates) and then
//! takes the robot's state (`JointState`, `Odometry`, `WrenchStamped`, the signals' topics),
//! checked as the TCP backend checks its observations: fresh, complete, finite, in range, in
//! time.

// Reads what a robot sent: no index or slice that could be out of range.
#![cfg_attr(not(test), deny(clippy::indexing_slicing, clippy::string_slice))]

use std::{
    collections::{BTreeMap, HashMap},
    sync::{Arc, Condvar, Mutex},
    time::{Duration, Instant},
};

use nalgebra::DMatrix;
use zenoh::Wait;

use super::{
    graph::{self, Clock, Endpoint, MsgType, Role},
    mapping::{Mapping, SignalTopic},
    msg,
};
use crate::{
    backend::{Backend, BackendError, LinkTiming, guard::Guard},
    model::Wmm,
};

/// The latest of what the robot published, written by the subscriptions' callbacks.
#[derive(Debug, Default)]
struct Latest {
    joints: Option<(msg::JointState, Instant)>,
    odometry: Option<(msg::Odometry, Instant)>,
    wrench: Option<msg::WrenchStamped>,
    signals: BTreeMap<String, f64>,
    /// A sample that was not its topic's message: the run ends on it.
    bad: Option<String>,
    /// The robot's `JointState` publishers alive on the graph (their liveliness tokens), and
    /// why the run ends once the last of them has gone.
    publishers: std::collections::BTreeSet<String>,
    lost: Option<String>,
}

type Shared = Arc<(Mutex<Latest>, Condvar)>;

/// One of wmm's publishers, with its sequence number and GID (its samples' attachment).
#[derive(Debug)]
pub(super) struct Out {
    publisher: zenoh::pubsub::Publisher<'static>,
    seq: i64,
    gid: [u8; 16],
}

impl Out {
    pub(super) fn put(&mut self, payload: Vec<u8>) -> Result<(), String> {
        self.seq += 1;
        let now = std::time::SystemTime::now()
            .duration_since(std::time::UNIX_EPOCH)
            .map_or(0, |d| i64::try_from(d.as_nanos()).unwrap_or(i64::MAX));
        self.publisher
            .put(payload)
            .attachment(graph::attachment(self.seq, now, self.gid))
            .wait()
            .map_err(|e| format!("publishing on `{}`: {e}", self.publisher.key_expr()))
    }
}

/// A ROS 2 node on a Zenoh session: its liveliness tokens, publishers and subscriptions.
#[derive(Debug)]
pub(super) struct Node {
    pub(super) session: zenoh::Session,
    tokens: Vec<zenoh::liveliness::LivelinessToken>,
    subscribers: Vec<zenoh::pubsub::Subscriber<()>>,
    endpoint: Endpoint,
    name: String,
    zid: String,
    next_id: u32,
}

impl Node {
    /// Joins the ROS 2 graph at `endpoint` as node `name` (connecting to it, or listening on
    /// it for peers when `listen`).
    pub(super) fn join(endpoint: &Endpoint, name: &str, listen: bool) -> Result<Self, String> {
        let mut config = zenoh::Config::default();
        let endpoints = format!("[\"{}\"]", endpoint.locator);
        let set = |c: &mut zenoh::Config, k: &str, v: &str| {
            c.insert_json5(k, v)
                .map_err(|e| format!("Zenoh configuration `{k}`: {e}"))
        };
        set(&mut config, "mode", "\"peer\"")?;
        if listen {
            set(&mut config, "listen/endpoints", &endpoints)?;
        } else {
            set(&mut config, "connect/endpoints", &endpoints)?;
            // Nothing there is an error now, not a session that waits for it.
            set(&mut config, "connect/timeout_ms", "2000")?;
            set(&mut config, "connect/exit_on_failure", "true")?;
        }
        set(&mut config, "scouting/multicast/enabled", "false")?;
        let session = zenoh::open(config)
            .wait()
            .map_err(|e| format!("cannot join {}: {e}", endpoint.locator))?;
        let zid = session.zid().to_string();
        let mut node = Node {
            session,
            tokens: Vec::new(),
            subscribers: Vec::new(),
            endpoint: endpoint.clone(),
            name: name.to_string(),
            zid,
            next_id: 1,
        };
        let token = graph::node_token(endpoint.domain, &node.zid, 0, &endpoint.namespace, name);
        node.token(&token)?;
        Ok(node)
    }

    fn token(&mut self, key: &str) -> Result<(), String> {
        let t = self
            .session
            .liveliness()
            .declare_token(key.to_string())
            .wait()
            .map_err(|e| format!("liveliness token `{key}`: {e}"))?;
        self.tokens.push(t);
        Ok(())
    }

    fn entity(
        &mut self,
        role: Role,
        topic: &str,
        ty: &MsgType,
    ) -> Result<(String, String), String> {
        let q = graph::qualified(&self.endpoint.namespace, topic);
        let id = self.next_id;
        self.next_id += 1;
        let token = graph::entity_token(
            self.endpoint.domain,
            &self.zid,
            (0, id),
            role,
            &self.endpoint.namespace,
            &self.name,
            &q,
            ty,
        );
        self.token(&token)?;
        Ok((graph::topic_key(self.endpoint.domain, &q, ty), token))
    }

    /// A publisher of `ty` on `topic`.
    pub(super) fn publisher(&mut self, topic: &str, ty: &MsgType) -> Result<Out, String> {
        let (key, token) = self.entity(Role::Publisher, topic, ty)?;
        let publisher = self
            .session
            .declare_publisher(key.clone())
            .wait()
            .map_err(|e| format!("publisher on `{key}`: {e}"))?;
        Ok(Out {
            publisher,
            seq: 0,
            gid: graph::gid(&token),
        })
    }

    /// A subscription to `ty` on `topic`, each sample's payload given to `f` with its
    /// publisher's sequence number (from rmw_zenoh's attachment, if it has one).
    pub(super) fn subscribe(
        &mut self,
        topic: &str,
        ty: &MsgType,
        f: impl Fn(&[u8], Option<i64>) + Send + Sync + 'static,
    ) -> Result<(), String> {
        let (key, _) = self.entity(Role::Subscription, topic, ty)?;
        let s = self
            .session
            .declare_subscriber(key.clone())
            .callback(move |sample| {
                let seq = sample
                    .attachment()
                    .and_then(graph::read_attachment)
                    .map(|(seq, _, _)| seq);
                f(&sample.payload().to_bytes(), seq)
            })
            .wait()
            .map_err(|e| format!("subscription to `{key}`: {e}"))?;
        self.subscribers.push(s);
        Ok(())
    }

    /// Follows the liveliness tokens of `ty`'s publishers on `topic` (those there already,
    /// then each that comes or goes): `f(token, alive)`.
    fn watch_publishers(
        &mut self,
        topic: &str,
        ty: &MsgType,
        f: impl Fn(String, bool) + Send + Sync + 'static,
    ) -> Result<(), String> {
        let q = graph::qualified(&self.endpoint.namespace, topic);
        let key = graph::publishers_of(self.endpoint.domain, &q, ty);
        let s = self
            .session
            .liveliness()
            .declare_subscriber(key.clone())
            .history(true)
            .callback(move |sample| {
                f(
                    sample.key_expr().to_string(),
                    sample.kind() == zenoh::sample::SampleKind::Put,
                )
            })
            .wait()
            .map_err(|e| format!("liveliness of `{key}`: {e}"))?;
        self.subscribers.push(s);
        Ok(())
    }
}

/// A robot driven over ROS 2.
#[derive(Debug)]
pub struct Ros2 {
    node: Node,
    url: String,
    clock: Clock,
    arm: Out,
    platform: Out,
    steering: Option<Out>,
    effort: Out,
    shared: Shared,
    model: Wmm,
    /// q's coordinates carried by `JointState`, with their names there.
    coords: Vec<(usize, String)>,
    /// The steering angles' names (their rates are inputs), in u's order.
    steering_joints: Vec<String>,
    guard: Guard,
    timeout: Duration,
    /// Where `coords` and `steering_joints` are in the robot's `JointState`.
    places: Places,
    q: Vec<f64>,
    u: Vec<f64>,
    /// The next q and u, kept apart until they pass the guard.
    q_next: Vec<f64>,
    u_next: Vec<f64>,
    force: Option<[f64; 3]>,
    /// The stamps of the last state used (joints, odometry), s.
    last: (f64, f64),
    timing: Option<LinkTiming>,
    cycle_start: Option<Instant>,
    signals: Vec<String>,
    sigma: DMatrix<f64>,
    /// Whether the run commands efforts (`control torque`): what a stop zeroes.
    torque: bool,
    /// Whether the platform's command is a `TwistStamped` ([`Mapping::platform_stamped`]).
    stamped: bool,
    /// Whether the robot reports its tool's force (a sensor, a topic mapped).
    wrench_expected: bool,
}

impl Ros2 {
    /// Joins the ROS 2 system at `url` as the node `wmm`, for a robot like `model` mapped by
    /// `mapping`, subscribing to the mission's `signals`; reads the first state within
    /// `timeout` (at least 2 s).
    pub fn connect(
        url: &str,
        model: &Wmm,
        mapping: &Mapping,
        signals: &[String],
        timeout: Duration,
    ) -> Result<Self, BackendError> {
        let endpoint = graph::parse_url(url).map_err(BackendError)?;
        let err = |what: String| BackendError(format!("{url}: {what}"));
        let mut node = Node::join(&endpoint, "wmm", false).map_err(err)?;
        let shared: Shared = Arc::default();
        let arm = node
            .publisher(&mapping.arm_command, &graph::FLOAT64_MULTI_ARRAY)
            .map_err(err)?;
        let platform_type = if mapping.platform_stamped {
            graph::TWIST_STAMPED
        } else {
            graph::TWIST
        };
        let platform = node
            .publisher(&mapping.platform_command, &platform_type)
            .map_err(err)?;
        let steering = if model.steerable().is_empty() {
            None
        } else {
            Some(
                node.publisher(&mapping.steering_command, &graph::FLOAT64_MULTI_ARRAY)
                    .map_err(err)?,
            )
        };
        let effort = node
            .publisher(&mapping.effort_command, &graph::FLOAT64_MULTI_ARRAY)
            .map_err(err)?;
        let on = |shared: &Shared, f: fn(&mut Latest, &[u8]) -> Result<(), String>| {
            let s = shared.clone();
            move |bytes: &[u8], _: Option<i64>| {
                let (lock, cv) = &*s;
                if let Ok(mut l) = lock.lock() {
                    if let Err(e) = f(&mut l, bytes) {
                        l.bad.get_or_insert(e);
                    }
                    cv.notify_all();
                }
            }
        };
        node.subscribe(
            &mapping.joint_states,
            &graph::JOINT_STATE,
            on(&shared, |l, b| {
                l.joints = Some((
                    msg::decode(b)
                        .map_err(|e| format!("a JointState that does not decode: {e}"))?,
                    Instant::now(),
                ));
                Ok(())
            }),
        )
        .map_err(err)?;
        node.subscribe(
            &mapping.odometry,
            &graph::ODOMETRY,
            on(&shared, |l, b| {
                l.odometry = Some((
                    msg::decode(b).map_err(|e| format!("an Odometry that does not decode: {e}"))?,
                    Instant::now(),
                ));
                Ok(())
            }),
        )
        .map_err(err)?;
        if let Some(w) = &mapping.wrench
            && model.sensors.force
        {
            node.subscribe(
                w,
                &graph::WRENCH_STAMPED,
                on(&shared, |l, b| {
                    l.wrench = Some(
                        msg::decode(b)
                            .map_err(|e| format!("a WrenchStamped that does not decode: {e}"))?,
                    );
                    Ok(())
                }),
            )
            .map_err(err)?;
        }
        // The robot's session lost (it ended, crashed, or the link to it broke): its
        // publishers' tokens go, and with the last of them the run.
        let s = shared.clone();
        let topic = mapping.joint_states.clone();
        node.watch_publishers(&mapping.joint_states, &graph::JOINT_STATE, move |token, alive| {
            let (lock, cv) = &*s;
            if let Ok(mut l) = lock.lock() {
                if alive {
                    l.publishers.insert(token);
                } else if l.publishers.remove(&token) && l.publishers.is_empty() {
                    l.lost.get_or_insert(format!(
                        "the robot's `{topic}` publisher left the ROS 2 graph (its Zenoh session ended or the link to it broke)"
                    ));
                }
                cv.notify_all();
            }
        })
        .map_err(err)?;
        for name in signals {
            let s = shared.clone();
            let key = name.clone();
            let (topic, ty, as_bool) = match mapping.signal(name) {
                SignalTopic::Float64(t) => (t, graph::FLOAT64, false),
                SignalTopic::Bool(t) => (t, graph::BOOL, true),
            };
            node.subscribe(&topic, &ty, move |b: &[u8], _: Option<i64>| {
                let value = if as_bool {
                    msg::decode::<msg::Bool>(b).map(|m| if m.data { 1.0 } else { 0.0 })
                } else {
                    msg::decode::<msg::Float64>(b).map(|m| m.data)
                };
                let (lock, cv) = &*s;
                if let Ok(mut l) = lock.lock() {
                    match value {
                        Ok(v) => {
                            l.signals.insert(key.clone(), v);
                        }
                        Err(e) => {
                            l.bad.get_or_insert(format!("signal `{key}`: {e}"));
                        }
                    }
                    cv.notify_all();
                }
            })
            .map_err(err)?;
        }
        let coords = mapping.coordinates(model);
        let st = model.steer_index();
        let steering_joints = coords
            .iter()
            .filter(|(k, _)| *k >= st)
            .map(|(_, n)| n.clone())
            .collect();
        let mut ros = Ros2 {
            node,
            url: url.to_string(),
            clock: endpoint.clock,
            arm,
            platform,
            steering,
            effort,
            shared,
            model: model.clone(),
            coords,
            steering_joints,
            guard: Guard::new(model),
            timeout,
            places: Places::default(),
            q: vec![0.0; model.n()],
            u: vec![0.0; model.ndof()],
            q_next: vec![0.0; model.n()],
            u_next: vec![0.0; model.ndof()],
            force: None,
            last: (f64::NEG_INFINITY, f64::NEG_INFINITY),
            timing: None,
            cycle_start: None,
            signals: signals.to_vec(),
            sigma: DMatrix::zeros(3, model.delta_mob()),
            torque: false,
            stamped: mapping.platform_stamped,
            wrench_expected: mapping.wrench.is_some() && model.sensors.force,
        };
        let first = Instant::now() + timeout.max(Duration::from_secs(2));
        ros.take(f64::NEG_INFINITY, first).map_err(err)?;
        Ok(ros)
    }

    /// Waits (until `deadline`) for a state newer than the last one used, stamped at least
    /// `min_stamp`, and reads it into q, u and the force.
    fn take(&mut self, min_stamp: f64, deadline: Instant) -> Result<(), String> {
        let (lock, cv) = &*self.shared;
        let mut l = lock
            .lock()
            .map_err(|_| "the subscriptions' state is poisoned".to_string())?;
        loop {
            if let Some(bad) = l.bad.take() {
                return Err(format!("bad message from the robot: {bad}"));
            }
            if let Some(lost) = &l.lost {
                return Err(format!("lost the robot: {lost}"));
            }
            let fresh = |stamp: f64, last: f64| stamp > last && stamp >= min_stamp - 1e-9;
            // The force of the same instant, where the robot has a sensor (under the wall's
            // clock, the latest one).
            let wrench_ready = !self.wrench_expected
                || l.wrench
                    .as_ref()
                    .is_some_and(|w| w.header.stamp.secs() >= min_stamp - 1e-9);
            if let (Some((js, _)), Some((od, _))) = (&l.joints, &l.odometry)
                && fresh(js.header.stamp.secs(), self.last.0)
                && fresh(od.header.stamp.secs(), self.last.1)
                && wrench_ready
            {
                break;
            }
            let now = Instant::now();
            if now >= deadline {
                let first = self.last.0 == f64::NEG_INFINITY;
                let what = match (&l.joints, &l.odometry, &l.wrench) {
                    (None, _, _) if first => "no JointState",
                    (_, None, _) if first => "no Odometry",
                    (_, _, None) if self.wrench_expected => "no WrenchStamped",
                    _ => "no new state",
                };
                return Err(format!(
                    "late cycle: {what} within {:.0} ms",
                    self.timeout.as_secs_f64() * 1e3
                ));
            }
            l = cv
                .wait_timeout(l, deadline - now)
                .map_err(|_| "the subscriptions' state is poisoned".to_string())?
                .0;
        }
        // Taken, not copied: the next state used must be newer anyway.
        let (Some((js, _)), Some((od, _))) = (l.joints.take(), l.odometry.take()) else {
            return Err("no state".into());
        };
        let force = l.wrench.as_ref().map(|w| {
            let (f, m) = (w.wrench.force, w.wrench.torque);
            [f.x, f.y, f.z, m.x, m.y, m.z]
        });
        drop(l);
        self.read(&js, &od, force)?;
        self.last = (js.header.stamp.secs(), od.header.stamp.secs());
        Ok(())
    }

    /// q, u and the force from the robot's messages, checked (into scratch space: nothing is
    /// allocated once the joints' places in the `JointState` are known).
    fn read(
        &mut self,
        js: &msg::JointState,
        od: &msg::Odometry,
        force: Option<[f64; 6]>,
    ) -> Result<(), String> {
        let bad =
            |what: String| format!("bad observation at {:.3} s: {what}", js.header.stamp.secs());
        if js.name != self.places.names {
            self.places =
                Places::of(&js.name, &self.coords, &self.steering_joints).map_err(&bad)?;
        }
        self.q_next.copy_from_slice(&self.q);
        self.u_next.copy_from_slice(&self.u);
        let (q, u) = (&mut self.q_next, &mut self.u_next);
        let nm = self.model.n_arm();
        for ((k, name), &i) in self.coords.iter().zip(&self.places.coords) {
            let (Some(&p), v) = (js.position.get(i), js.velocity.get(i)) else {
                return Err(bad(format!("no position for `{name}`")));
            };
            if let Some(o) = q.get_mut(*k) {
                *o = p;
            }
            if *k < nm {
                let Some(&v) = v else {
                    return Err(bad(format!("no velocity for `{name}`")));
                };
                if let Some(o) = u.get_mut(*k) {
                    *o = v;
                }
            }
        }
        let p = self.model.platform_index();
        let pose = [
            od.pose.pose.position.x,
            od.pose.pose.position.y,
            od.pose.pose.orientation.to_yaw(),
        ];
        for (o, v) in q.iter_mut().skip(p).zip(pose) {
            *o = v;
        }
        // η from the platform's twist: Σ(β) η = (vx, vy, ω) in its frame, least squares.
        self.model.sigma_into(q, &mut self.sigma);
        let t = &od.twist.twist;
        let dm = self.model.delta_mob();
        if dm > 0 {
            let eta =
                crate::model::eta_from_twist(&self.sigma, [t.linear.x, t.linear.y, t.angular.z])
                    .ok_or_else(|| bad("the platform's twist: Σ(β) has lost its rank".into()))?;
            for (o, v) in u.iter_mut().skip(nm).zip(eta.iter().take(dm)) {
                *o = *v;
            }
        }
        for ((k, name), &i) in self
            .steering_joints
            .iter()
            .enumerate()
            .zip(&self.places.steering)
        {
            let Some(&v) = js.velocity.get(i) else {
                return Err(bad(format!("no velocity for `{name}`")));
            };
            if let Some(o) = u.get_mut(nm + dm + k) {
                *o = v;
            }
        }
        self.guard
            .configuration(q, None)
            .and_then(|()| self.guard.velocity(u))
            .and_then(|()| self.guard.odometry(&pose))
            .and_then(|()| force.map_or(Ok(()), |w| self.guard.wrench(&w)))
            .map_err(bad)?;
        if !js.header.stamp.secs().is_finite() {
            return Err(bad("its time is not a finite number".into()));
        }
        std::mem::swap(&mut self.q, &mut self.q_next);
        std::mem::swap(&mut self.u, &mut self.u_next);
        self.force = force.map(|w| [w[0], w[1], w[2]]);
        Ok(())
    }

    fn publish_velocity(&mut self, u: &[f64]) -> Result<(), String> {
        let (nm, dm) = (self.model.n_arm(), self.model.delta_mob());
        let arm = u.get(..nm).unwrap_or_default().to_vec();
        self.arm.put(msg::encode(&multi_array(arm)))?;
        self.model.sigma_into(&self.q, &mut self.sigma);
        let eta = nalgebra::DVector::from_column_slice(u.get(nm..nm + dm).unwrap_or_default());
        let xi = if eta.len() == self.sigma.ncols() {
            &self.sigma * eta
        } else {
            nalgebra::DVector::zeros(3)
        };
        let twist = msg::Twist {
            linear: msg::Vector3 {
                x: xi.get(0).copied().unwrap_or(0.0),
                y: xi.get(1).copied().unwrap_or(0.0),
                z: 0.0,
            },
            angular: msg::Vector3 {
                x: 0.0,
                y: 0.0,
                z: xi.get(2).copied().unwrap_or(0.0),
            },
        };
        let payload = if self.stamped {
            msg::encode(&msg::TwistStamped {
                header: msg::Header {
                    stamp: msg::Time::from_secs(self.last.0.max(0.0)),
                    frame_id: "base_link".into(),
                },
                twist,
            })
        } else {
            msg::encode(&twist)
        };
        self.platform.put(payload)?;
        if let Some(s) = &mut self.steering {
            s.put(msg::encode(&multi_array(
                u.get(nm + dm..).unwrap_or_default().to_vec(),
            )))?;
        }
        Ok(())
    }

    /// One cycle: the command published, then the state `dt` later.
    fn cycle(
        &mut self,
        publish: impl FnOnce(&mut Self) -> Result<(), String>,
        dt: f64,
    ) -> Result<(), BackendError> {
        let sent = Instant::now();
        publish(self).map_err(BackendError)?;
        let period = Duration::from_secs_f64(dt.max(0.0));
        let deadline = sent + period + self.timeout;
        let min_stamp = match self.clock {
            // The robot steps by the period on the command: its next state is one period on.
            Clock::Robot => self.last.0 + dt,
            Clock::Wall => {
                std::thread::sleep(period.saturating_sub(sent.elapsed()));
                f64::NEG_INFINITY
            }
        };
        self.take(min_stamp, deadline).map_err(BackendError)?;
        let now = Instant::now();
        self.timing = Some(LinkTiming {
            latency_s: now.duration_since(sent).as_secs_f64(),
            cycle_s: self
                .cycle_start
                .map_or(f64::NAN, |t| now.duration_since(t).as_secs_f64()),
        });
        self.cycle_start = Some(now);
        Ok(())
    }
}

/// Where the joints wmm reads are in a robot's `JointState`: found once for the robot's list
/// of names, again only if it changes.
#[derive(Debug, Default)]
struct Places {
    names: Vec<String>,
    coords: Vec<usize>,
    steering: Vec<usize>,
}

impl Places {
    fn of(
        names: &[String],
        coords: &[(usize, String)],
        steering: &[String],
    ) -> Result<Self, String> {
        let at: HashMap<&str, usize> = names
            .iter()
            .enumerate()
            .map(|(k, n)| (n.as_str(), k))
            .collect();
        let find = |name: &str| {
            at.get(name).copied().ok_or_else(|| {
                format!(
                    "no joint `{name}` in the JointState (it names {})\n  help: map the robot's joint names in the mapping's `joints` (docs/ros2.md)",
                    if names.is_empty() {
                        "none".to_string()
                    } else {
                        names
                            .iter()
                            .map(|n| format!("`{n}`"))
                            .collect::<Vec<_>>()
                            .join(", ")
                    }
                )
            })
        };
        Ok(Places {
            names: names.to_vec(),
            coords: coords
                .iter()
                .map(|(_, n)| find(n))
                .collect::<Result<_, _>>()?,
            steering: steering.iter().map(|n| find(n)).collect::<Result<_, _>>()?,
        })
    }
}

/// A `Float64MultiArray` of `data`, one dimension.
pub(super) fn multi_array(data: Vec<f64>) -> msg::Float64MultiArray {
    msg::Float64MultiArray {
        layout: msg::MultiArrayLayout {
            dim: vec![msg::MultiArrayDimension {
                label: String::new(),
                size: u32::try_from(data.len()).unwrap_or(u32::MAX),
                stride: u32::try_from(data.len()).unwrap_or(u32::MAX),
            }],
            data_offset: 0,
        },
        data,
    }
}

impl Backend for Ros2 {
    fn name(&self) -> String {
        self.url.clone()
    }

    fn observe(&mut self, q: &mut [f64]) -> Result<(), BackendError> {
        q.copy_from_slice(&self.q);
        Ok(())
    }

    fn observe_velocity(&mut self, u: &mut [f64]) -> Result<(), BackendError> {
        u.copy_from_slice(&self.u);
        Ok(())
    }

    fn apply(&mut self, u: &[f64], dt: f64) -> Result<(), BackendError> {
        self.cycle(|s| s.publish_velocity(u), dt)
    }

    fn apply_torque(&mut self, gamma: &[f64], dt: f64) -> Result<(), BackendError> {
        self.torque = true;
        let g = gamma.to_vec();
        self.cycle(move |s| s.effort.put(msg::encode(&multi_array(g))), dt)
    }

    /// Zero commands in the mode the run drove: zero velocities to the arm, the platform and
    /// the steering, or (under torque) zero efforts.
    fn stop(&mut self) -> Result<(), BackendError> {
        if self.torque {
            let n = crate::dynamics::actuators(&self.model).len();
            self.effort
                .put(msg::encode(&multi_array(vec![0.0; n])))
                .map_err(BackendError)
        } else {
            let zero = vec![0.0; self.model.ndof()];
            self.publish_velocity(&zero).map_err(BackendError)
        }
    }

    fn force(&self) -> Option<[f64; 3]> {
        self.force
    }

    fn link_timing(&self) -> Option<LinkTiming> {
        self.timing
    }

    fn signal(&self, name: &str) -> Option<f64> {
        if !self.signals.iter().any(|s| s == name) {
            return None;
        }
        let (lock, _) = &*self.shared;
        Some(
            lock.lock()
                .ok()
                .and_then(|l| l.signals.get(name).copied())
                .unwrap_or(f64::NAN),
        )
    }
}

impl Drop for Ros2 {
    fn drop(&mut self) {
        // Leave the graph: the tokens go with the session.
        let _ = self.node.session.close().wait();
    }
}
