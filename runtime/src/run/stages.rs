//! One run, tick by tick: sense (obstacles, readings, force, signals), decide (the executor's
//! transitions and set-point, interruption, time limit), command (the arbitration, the
//! kinematic or torque command and the redundancy term), record (events on edges, the trace
//! sample), act (send the command, observe the robot, evaluate the kinematics). Every run ends
//! in [`Run::finish`], the same way whatever ended it.

use std::sync::atomic::Ordering;

use nalgebra::{Isometry3, Vector3};
use wmm_lang::ir;

use super::{
    config::{Progress, RunConfig, SLOW_DOWN_REPORT, World},
    error::{ConfigError, RunError},
    support,
};
use crate::{
    backend::{Backend, BackendError, guard::Guard},
    control::{
        edge::Edge,
        kinematic::{ForceLoop, hybrid_command, kinematic_command},
        reactive::{self, Core, Env, Now, Obstacles},
        safety::{Acted, Bound, Safety},
        setpoint::{Setpoint, op_error, op_rates},
        steering::{Singular, Steering, steer},
        torque::{CONTACT_RELEASE_S, TorqueContact, TorqueWorkspace, contact_gain, reference_rate},
    },
    dynamics::{DynWorkspace, Tree},
    mission::exec::{Executor, Readings, Step},
    model::{
        Wmm,
        coordinates::coordinates,
        kin::{WeightError, Weighting, Workspace},
    },
    trace::{Event, EventKind, RunOutcome, RunSummary, Sample, TraceSink},
};

/// `weight inertia`: W = Ā(q), evaluated every tick (the velocity terms are not needed).
#[derive(Debug)]
struct InertiaWeight {
    tree: Tree,
    dynamics: DynWorkspace,
    zero: Vec<f64>,
}

/// What ended a run.
#[derive(Debug)]
enum Ending {
    /// The mission reached a final state (the executor has reported it).
    Reached(RunOutcome),
    Interrupted,
    TimedOut,
    /// The robot or the control failed: stop it and report why.
    Fault(BackendError),
}

/// The loop's own state, apart from the trace record.
#[derive(Debug)]
struct LoopState {
    tick: u64,
    /// The tool frame at q.
    tool: Isometry3<f64>,
    /// The commanded inputs (kinematic) or the measured ones (torque).
    u: Vec<f64>,
    /// The actuator torques under `control torque`.
    torque: Vec<f64>,
    /// α_s and the trajectory's time scale of the last command (read by the guards).
    alpha: f64,
    time_scale: f64,
    last_target: Option<Isometry3<f64>>,
    /// The named signals the guards read, with their latest values.
    signals: Vec<(String, f64)>,
    /// The hybrid force loop, and the task it belongs to.
    force_loop: ForceLoop,
    force_state: String,
    /// Whether this tick's force reading is a contact (beyond the contact threshold), and the
    /// contact force the torque floor's prediction took last tick (world, N).
    contact: bool,
    last_contact: [f64; 3],
    /// Under torque control, the last push's contact: its contact term is released over
    /// [`CONTACT_RELEASE_S`] once it ends.
    release: Option<Release>,
    damping: Edge,
    saturated: Edge,
    /// The least scale of the current saturation episode.
    least_scale: f64,
    slowed: Edge,
    /// What the safety layer bounded this tick, whether it is bounding the command, and the
    /// most binding bound of the current episode.
    acted: Option<Acted>,
    guarded: Edge,
    guard_least: Acted,
}

/// A run in progress: the mission, the robot and its backend, the control core's buffers, the
/// loop's state, and where the trace goes.
/// A push's contact under torque control: the surface's normal, the force set-point (N), and
/// when the push ended (s; `None` while it goes on).
#[derive(Debug, Clone, Copy)]
struct Release {
    normal: [f64; 3],
    force_n: f64,
    ended_at: Option<f64>,
}

/// The grip and stability margins the guards read ([`crate::dynamics::stability`]), measured
/// each tick at the observed configuration: the inputs' rate by the difference from the last
/// tick's, the torques those of the computed torque that gives the motion (M̄⋆ of the reduced
/// dynamics' right-hand side: what the actuators must do, whichever loop does it).
struct Margins {
    tree: Tree,
    last_u: Option<Vec<f64>>,
}

impl Margins {
    /// The margins at q with inputs u, `period` after the last measurement, the force sensor
    /// reading `force` (world).
    fn measure(
        &mut self,
        model: &Wmm,
        q: &[f64],
        u: &[f64],
        period: f64,
        force: &[f64; 3],
    ) -> crate::dynamics::stability::Margins {
        use crate::dynamics::{mbar, reduced};
        let udot: Vec<f64> = match &self.last_u {
            Some(last) => u.iter().zip(last).map(|(a, b)| (a - b) / period).collect(),
            None => vec![0.0; u.len()],
        };
        self.last_u = Some(u.to_vec());
        // The sensor reads the environment's force on the tool; the tool's on it is opposite.
        let f = -nalgebra::Vector3::from(*force);
        let red = reduced(model, &self.tree, q, u);
        let rhs = &red.a_bar * nalgebra::DVector::from_column_slice(&udot)
            + &red.c_bar_u
            + &red.g_bar
            + crate::dynamics::contact_term(model, q, &f);
        let gamma = mbar(model, q)
            .svd(true, true)
            .solve(&rhs, 1e-12)
            .unwrap_or_else(|_| nalgebra::DVector::zeros(0));
        crate::dynamics::stability::margins(model, &self.tree, q, u, &udot, gamma.as_slice(), &f)
    }
}

pub(super) struct Run<'a> {
    mission: &'a ir::Mission,
    model: &'a Wmm,
    /// The force above which the tool is in contact (`support::contact_threshold_n`), N.
    contact_threshold_n: f64,
    world: World<'a>,
    config: &'a RunConfig,
    backend: &'a mut dyn Backend,
    sink: &'a mut dyn TraceSink,
    /// The configuration last observed, and the kinematics evaluated there.
    q: Vec<f64>,
    /// The true configuration, where the backend knows it (a simulator).
    true_q: Vec<f64>,
    /// The tip-over and slip margins, when the mission watches the ground (`watches_ground`).
    margins: Option<Margins>,
    ws: Workspace,
    inertia: Option<InertiaWeight>,
    core: Core,
    /// The steering rates of steerable wheels and their singular episodes.
    steering: Steering,
    torque: Option<TorqueWorkspace>,
    /// The floor beneath the controller, and the commanded accelerations it bounds under
    /// `control torque`.
    safety: Safety,
    /// What every observation and command passes (`backend::guard`).
    guard: Guard,
    accel: Vec<f64>,
    obstacles: Obstacles,
    exec: Executor<'a>,
    state: LoopState,
    /// The trace record of this tick (written by [`Run::record`] and [`Run::finish`]).
    sample: Sample,
    /// Events of this tick not yet written, and every event so far (for the summary).
    new_events: Vec<Event>,
    events: Vec<Event>,
    /// The kinematic redundancy velocity the torque command follows, its direction before
    /// α_v at the last tick (`Core::c_direction`'s: its rate is fed forward), and the Gram
    /// matrix of the manipulability reading.
    redundancy: Vec<f64>,
    direction_last: Vec<f64>,
    gram: nalgebra::DMatrix<f64>,
    /// Under torque control, the velocities the floor predicted one period ahead (NaN before
    /// the first), and the velocities it predicts from this tick (the measured ones plus the
    /// last prediction's error where that made them grow).
    predicted: Vec<f64>,
    ahead_from: Vec<f64>,
    /// The task entered last (its `carry` applied on entry).
    entered: Option<&'a ir::Task>,
}

impl std::fmt::Debug for Run<'_> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Run")
            .field("mission", &self.mission.name)
            .field("tick", &self.state.tick)
            .finish_non_exhaustive()
    }
}

impl<'a> Run<'a> {
    /// Sets the run up: what it cannot execute (a signal the backend does not publish, torque
    /// control the robot's actuators cannot give) is refused, the robot is observed once and
    /// the executor enters the first task.
    pub(super) fn new(
        mission: &'a ir::Mission,
        model: &'a Wmm,
        world: &World<'a>,
        backend: &'a mut dyn Backend,
        sink: &'a mut dyn TraceSink,
        config: &'a RunConfig,
    ) -> Result<Self, RunError> {
        // The signals the guards read: each must be one the robot publishes.
        let mut signals = Vec::new();
        for name in support::signal_names(mission) {
            if backend.signal(&name).is_none() {
                return Err(RunError::Unsupported(format!(
                    "the guard on `signal {name}`: the {} backend publishes no signal `{name}` (script it in the scene, `signals: [(\"{name}\", VALUE, AT_S)]`, or run on a robot over `--backend tcp://…` that publishes it)",
                    backend.name()
                )));
            }
            signals.push((name, f64::NAN));
        }
        let mut ws = Workspace::new(model, mission.operational, Weighting::Identity)
            .map_err(ConfigError::Weighting)?;
        ws.damping = config.damping;
        let inertia = (mission.weight == ir::Weight::Inertia).then(|| {
            let tree = Tree::whole(model);
            InertiaWeight {
                dynamics: DynWorkspace::new(model, &tree),
                tree,
                zero: vec![0.0; model.ndof()],
            }
        });
        let core = Core::new(mission, model, &ws).map_err(|e| ConfigError::UnknownJoint(e.0))?;
        let torque = match mission.control {
            ir::Control::Kinematic => None,
            ir::Control::Torque => Some(
                TorqueWorkspace::new(model, ws.jbar.nrows())
                    .map_err(|e| RunError::Unsupported(e.to_string()))?,
            ),
        };
        let mut q = vec![0.0; model.n()];
        backend.observe(&mut q)?;
        let mut inertia = inertia;
        evaluate(model, &mut ws, inertia.as_mut(), &q).map_err(ConfigError::Weighting)?;
        let tool = ws.tool();
        let mut new_events = Vec::new();
        let exec = Executor::start_with(
            mission,
            world.inputs,
            world.scene,
            0.0,
            &tool,
            &mut new_events,
        );
        Ok(Run {
            contact_threshold_n: support::contact_threshold_n(mission, model),
            safety: Safety::new(model, &q, ws.jbar.nrows()),
            guard: Guard::new(model),
            accel: vec![0.0; model.ndof()],
            gram: nalgebra::DMatrix::zeros(ws.jbar.nrows(), ws.jbar.nrows()),
            redundancy: vec![0.0; ws.jbar.ncols()],
            direction_last: vec![0.0; ws.jbar.ncols()],
            predicted: vec![f64::NAN; model.ndof()],
            ahead_from: vec![0.0; model.ndof()],
            entered: None,
            ws,
            inertia,
            core,
            steering: Steering::new(model),
            torque,
            obstacles: Obstacles::new(world.scene),
            true_q: q.clone(),
            margins: mission.watches_ground().then(|| Margins {
                tree: Tree::whole(model),
                last_u: None,
            }),
            q,
            state: LoopState {
                tick: 0,
                tool,
                u: vec![0.0; model.ndof()],
                torque: Vec::new(),
                alpha: 0.0,
                time_scale: 1.0,
                last_target: exec.target(),
                signals,
                force_loop: ForceLoop::default(),
                force_state: String::new(),
                contact: false,
                last_contact: [0.0; 3],
                release: None,
                damping: Edge::default(),
                saturated: Edge::default(),
                least_scale: 1.0,
                slowed: Edge::default(),
                acted: None,
                guarded: Edge::default(),
                guard_least: Acted {
                    bound: Bound::Platform,
                    scale: 1.0,
                },
            },
            exec,
            sample: Sample {
                q: vec![0.0; model.n()],
                u: vec![0.0; model.ndof()],
                alpha: 0.0,
                scale: 1.0,
                time_scale: 1.0,
                blend: 1.0,
                latency_s: f64::NAN,
                cycle_s: f64::NAN,
                true_pose: Vec::with_capacity(3),
                force_peak: Vec::with_capacity(3),
                ..Sample::default()
            },
            new_events,
            events: Vec::new(),
            mission,
            model,
            world: *world,
            config,
            backend,
            sink,
        })
    }

    /// Mission time of the current tick, s.
    fn t(&self) -> f64 {
        self.state.tick as f64 * self.mission.period_s
    }

    /// Ticks until the mission ends, then finishes the run.
    pub(super) fn execute(mut self) -> Result<RunSummary, RunError> {
        // A robot that starts out of range, or with a joint beyond its limits, is a fault
        // before any command.
        let first = self.guard.configuration(&self.q, None).err();
        if let Some(why) = first.or_else(|| Safety::beyond(self.model, &self.q)) {
            let outcome = self.finish(Ending::Fault(BackendError(why)))?;
            return Ok(self.summary(outcome));
        }
        let outcome = loop {
            let t = self.t();
            let readings = self.sense(t);
            let setpoint = match self.decide(t, readings)? {
                Ok(sp) => sp,
                Err(ending) => break self.finish(ending)?,
            };
            let tick = match self.command(t, &setpoint) {
                Ok(tick) => tick,
                Err(fault) => break self.finish(Ending::Fault(fault))?,
            };
            if let Err(e) = self.record(t, &setpoint, &tick) {
                // The trace cannot take more (full, or its disk): the robot stops first.
                let _ = self.backend.stop();
                return Err(e);
            }
            if let Err(fault) = self.act() {
                break self.finish(Ending::Fault(fault))?;
            }
        };
        Ok(self.summary(outcome))
    }

    /// Sense: the obstacles the robot has detected, what the guards read (from the control
    /// core at q, and the backend's force and signals).
    fn sense(&mut self, t: f64) -> Readings {
        let (model, q) = (self.model, &self.q);
        let [x, y, theta] = model.planar_pose(q);
        let (centre, _) = model.footprint.centre_in_world(x, y, theta);
        let new_events = &mut self.new_events;
        self.obstacles
            .update(t, centre, model.footprint.radius(), |name, distance| {
                new_events.push(Event {
                    t,
                    kind: EventKind::Obstacle {
                        name: name.to_string(),
                        distance,
                    },
                })
            });
        let env = Env {
            obstacles: &self.obstacles,
            scene: self.world.scene,
        };
        let mut read = Readings {
            manipulability: self.ws.manipulability(&mut self.gram),
            margin: model.joint_margin(q),
            distance: reactive::obstacle_platform(model, &self.ws, &env, None),
            surface_distance: reactive::surface_distance(&self.ws, env.scene, None),
            ..Readings::default()
        };
        for (name, v) in &mut self.state.signals {
            *v = self.backend.signal(name).unwrap_or(f64::NAN);
        }
        // Lent to the readings for the tick and taken back in `decide`: no allocation.
        read.signals = std::mem::take(&mut self.state.signals);
        read.alpha = self.state.alpha;
        read.time_scale = self.state.time_scale;
        read.filter_gain = self.core.filter_gain(t);
        let f = self.backend.force().unwrap_or([0.0; 3]);
        read.force = (f[0] * f[0] + f[1] * f[1] + f[2] * f[2]).sqrt();
        read.contact = read.force > self.contact_threshold_n;
        if let Some(m) = &mut self.margins {
            let measured = m.measure(model, q, &self.state.u, self.mission.period_s, &f);
            // The slip potential holds the motion's tangential forces and loads.
            self.core.hold_grip(
                model,
                &self.ws,
                q,
                &measured.tangential,
                measured.normal.as_slice(),
            );
            let (tip, slip) = (measured.tip, measured.slip_margin().unwrap_or(f64::NAN));
            read.tip_margin = tip;
            read.slip_margin = slip;
            self.sample.tip_margin_m = Some(tip);
            self.sample.slip_margin = Some(slip);
        }
        self.state.contact = read.contact;
        self.sample.force = f;
        // The simulator's ground truth beside the estimate (no allocation after the first).
        self.sample.true_pose.clear();
        self.sample.force_peak.clear();
        if self.backend.true_configuration(&mut self.true_q) {
            let pose = self.model.planar_pose(&self.true_q);
            self.sample.true_pose.extend_from_slice(&pose);
        }
        if let Some(peak) = self.backend.force_peak() {
            self.sample.force_peak.extend_from_slice(&peak);
        }
        read
    }

    /// Decide: the executor's step (its events written), then whether the run goes on — the
    /// set-point to track, or what ended it.
    fn decide(&mut self, t: f64, mut read: Readings) -> Result<Result<Setpoint, Ending>, RunError> {
        let step = self
            .exec
            .step(t, &self.state.tool, &read, &mut self.new_events);
        self.state.signals = std::mem::take(&mut read.signals);
        self.flush_events()?;
        self.state.last_target = self.exec.target().or(self.state.last_target);
        self.sample.t = t;
        self.sample.state.clear();
        self.sample.state.push_str(self.exec.current());
        coordinates(
            self.mission.operational,
            &self.state.tool,
            &mut self.sample.xi,
        );
        let setpoint = match step {
            Step::Ended(outcome) => return Ok(Err(Ending::Reached(outcome))),
            Step::Track(sp) => sp,
        };
        if let Some(task) = self.exec.task()
            && !self.entered.is_some_and(|e| std::ptr::eq(e, task))
        {
            self.entered = Some(task);
            if let Some(p) = task.carry {
                self.carry(&p);
            }
        }
        if self
            .config
            .interrupt
            .is_some_and(|f| f.load(Ordering::Relaxed))
        {
            return Ok(Err(Ending::Interrupted));
        }
        if let Some(report) = self.config.progress
            && self.state.tick % ((0.1 / self.mission.period_s).round().max(1.0) as u64) == 0
        {
            report(&Progress {
                t,
                max_time_s: self.config.max_time_s,
                state: self.exec.current(),
            });
        }
        if t >= self.config.max_time_s {
            return Ok(Err(Ending::TimedOut));
        }
        Ok(Ok(setpoint))
    }

    /// The tool carries `p` from now on (mass 0: nothing): in the backend (a simulator's
    /// dynamics), the tip-over potential, the torque controller's model and the margins'.
    fn carry(&mut self, p: &ir::Payload) {
        let body = (p.mass_kg > 0.0).then(|| crate::model::Body {
            mass: p.mass_kg,
            com: nalgebra::Vector3::from(p.com_m),
            inertia: nalgebra::Matrix3::zeros(),
        });
        let body = body.as_ref();
        self.backend.set_payload(body);
        self.core.set_payload(body);
        if let Some(t) = &mut self.torque {
            t.set_payload(self.model, body);
        }
        if let Some(m) = &mut self.margins {
            m.tree.set_payload(self.model, body);
        }
        if let Some(w) = &mut self.inertia {
            w.tree.set_payload(self.model, body);
            w.dynamics.set_bodies(&w.tree);
        }
    }

    /// Command: [`Run::compute`], then a command that is not finite is a fault, named by its
    /// first non-finite value: it is neither recorded nor sent.
    fn command(&mut self, t: f64, setpoint: &Setpoint) -> Result<reactive::Tick, BackendError> {
        let tick = self.compute(t, setpoint)?;
        if let Err(why) = self.guard.command(&self.state.u, false) {
            self.state.u.fill(0.0);
            return Err(BackendError(why));
        }
        if let Err(why) = self.guard.command(&self.state.torque, true) {
            self.state.torque.fill(0.0);
            return Err(BackendError(why));
        }
        Ok(tick)
    }

    /// The arbitration of the constraints, then the operational command (hybrid when the task
    /// pushes) with the redundancy term, as velocities or as torques.
    fn compute(&mut self, t: f64, setpoint: &Setpoint) -> Result<reactive::Tick, BackendError> {
        let (model, config) = (self.model, self.config);
        let env = Env {
            obstacles: &self.obstacles,
            scene: self.world.scene,
        };
        let now = Now {
            t,
            model,
            ws: &self.ws,
            q: &self.q,
            env: &env,
        };
        if let Some(task) = self.exec.task()
            && let Some(sw) = self.core.arbitrate(&now, task)
        {
            let measure = sw.to.map_or(String::new(), |k| {
                self.mission.constraints[k]
                    .potential
                    .indicator()
                    .key()
                    .to_string()
            });
            let kind = EventKind::Constraint {
                from: sw.from.map(|k| self.core.name(k).to_string()),
                to: sw.to.map(|k| self.core.name(k).to_string()),
                indicator: sw.indicator,
                blend_s: sw.blend_s,
                task: self.exec.current().to_string(),
                measure,
                always: false,
            };
            self.new_events.push(Event { t, kind });
        }
        for &(k, on) in &self.core.always_changes {
            let name = Some(self.core.name(k).to_string());
            let kind = EventKind::Constraint {
                from: if on { None } else { name.clone() },
                to: if on { name } else { None },
                indicator: self.core.indicators[k],
                blend_s: self.mission.constraints[k]
                    .blend_s
                    .unwrap_or(self.mission.blend_s),
                task: self.exec.current().to_string(),
                measure: self.mission.constraints[k]
                    .potential
                    .indicator()
                    .key()
                    .to_string(),
                always: true,
            };
            self.new_events.push(Event { t, kind });
        }
        let tool = self.state.tool;
        let mut contact = None;
        match self.exec.force_setpoint() {
            Some(fs) => {
                let st = &mut self.state;
                if st.force_state != self.exec.current() {
                    st.force_loop = ForceLoop::default();
                    st.force_state.clear();
                    st.force_state.push_str(self.exec.current());
                }
                // The surface pushes along its outward normal: that component is the contact
                // force the loop regulates.
                let f = self.sample.force;
                let n = fs.normal;
                let f_n = f[0] * n[0] + f[1] * n[1] + f[2] * n[2];
                if self.torque.is_some() {
                    // Under torque control the force loop's velocity is the normal row's
                    // reference (control::torque, eq. 28's contact term).
                    let into = st.force_loop.step(&fs, f_n, self.mission.period_s);
                    st.release = Some(Release {
                        normal: n,
                        force_n: fs.force_n,
                        ended_at: None,
                    });
                    contact = Some(TorqueContact {
                        normal: n,
                        into: Some(into),
                        gain: contact_gain(self.mission.period_s),
                        force_n: fs.force_n,
                        friction: std::array::from_fn(|i| f[i] - f_n * n[i]),
                        period_s: self.mission.period_s,
                    });
                } else {
                    hybrid_command(
                        now.ws,
                        &config.gains,
                        setpoint,
                        &tool,
                        &fs,
                        &mut st.force_loop,
                        f_n,
                        self.mission.period_s,
                        &mut st.u,
                    );
                }
            }
            None => {
                self.state.force_state.clear();
                // A push just ended under torque control: its contact term ramps down, never
                // pushing harder than the surface pushes back.
                if let Some(Release {
                    normal: n,
                    force_n,
                    ended_at,
                }) = &mut self.state.release
                {
                    let since = t - *ended_at.get_or_insert(t);
                    if since < CONTACT_RELEASE_S {
                        let f = self.sample.force;
                        let f_n = f[0] * n[0] + f[1] * n[1] + f[2] * n[2];
                        contact = Some(TorqueContact {
                            normal: *n,
                            into: None,
                            gain: contact_gain(self.mission.period_s),
                            force_n: f_n
                                .min(*force_n * (1.0 - since / CONTACT_RELEASE_S))
                                .max(0.0),
                            friction: [0.0; 3],
                            period_s: self.mission.period_s,
                        });
                    } else {
                        self.state.release = None;
                    }
                }
                if self.torque.is_none() {
                    kinematic_command(now.ws, &config.gains, setpoint, &tool, &mut self.state.u);
                }
            }
        }
        match &mut self.torque {
            None => {
                let tick = self.core.command(&now, &mut self.state.u);
                // Steerable wheels: the rows ζ of the extended task.
                let nmob = model.n_arm() + model.delta_mob();
                let (mobility, zeta) = self.state.u.split_at_mut(nmob);
                steer(
                    &mut self.steering,
                    &self.core,
                    &now,
                    setpoint,
                    mobility,
                    zeta,
                );
                self.state.acted = self.safety.limit_velocity(
                    &now,
                    self.mission.period_s,
                    Some(&self.core.c_max),
                    &mut self.state.u,
                );
                Ok(tick)
            }
            Some(tw) => {
                // Torque control reads the measured input velocities.
                self.backend.observe_velocity(&mut self.state.u)?;
                self.guard.velocity(&self.state.u).map_err(BackendError)?;
                self.core.input_gradient(&now);
                let nmob = model.n_arm() + model.delta_mob();
                let (alpha_v, reference) =
                    self.core.redundancy_velocity(&now, &self.state.u[..nmob]);
                self.redundancy.copy_from_slice(reference);
                // The rate of c_red fed forward: α_v times that of its direction (α_v
                // follows the measured velocity: differentiated, the measurement's own
                // changes would be fed back).
                reference_rate(
                    &self.core.c_direction,
                    &self.direction_last,
                    self.mission.period_s,
                    &self.core.c_max,
                    config.torque_gains.null_rate,
                    &mut tw.reference_rate,
                );
                self.direction_last.copy_from_slice(&self.core.c_direction);
                for r in &mut tw.reference_rate {
                    *r *= alpha_v;
                }
                self.state.torque.resize(tw.n_actuators(), 0.0);
                // Steerable wheels: the rows ζ of the extended task, followed through the
                // task's null directions.
                steer(
                    &mut self.steering,
                    &self.core,
                    &now,
                    setpoint,
                    &self.state.u[..nmob],
                    &mut tw.zeta_ref,
                );
                let mut tick = tw
                    .command(
                        model,
                        now.ws,
                        now.q,
                        &self.state.u,
                        setpoint,
                        &tool,
                        &config.torque_gains,
                        &self.redundancy,
                        self.core.alpha_max(),
                        contact.as_ref(),
                        &mut self.state.torque,
                    )
                    .map_err(|e| BackendError(e.to_string()))?;
                // `alpha_max armijo`: the line search on the period's motion under the
                // redundancy torque's acceleration.
                if self.core.uses_armijo() {
                    tw.redundancy_acceleration(now.ws, &mut self.accel);
                    let nu = self.accel.len().min(self.redundancy.len());
                    let max =
                        self.core
                            .armijo_under_torque(&now, &self.state.u[..nu], &self.accel[..nu]);
                    if max < self.core.alpha_max() {
                        tick.alpha = tw.rescale(max, &mut self.state.torque);
                    }
                }
                // The floor holds the velocities one period ahead through the accelerations.
                // With the contact force the sensor measures, in contact (beyond the contact
                // threshold: not its noise in free motion), extrapolated over the period
                // (2 f_k − f_k−1): an impact's push on the tool, which grows within the period,
                // is in the prediction, so that the floor's accelerations hold the velocities
                // through it (without the extrapolation the 6R's wrist overshot its velocity
                // limit by 1-10 % at the impact of torque_contact.wmm, at 5-20 ms).
                let measured = if self.state.contact {
                    self.sample.force
                } else {
                    [0.0; 3]
                };
                let last = std::mem::replace(&mut self.state.last_contact, measured);
                let force: [f64; 3] = std::array::from_fn(|i| 2.0 * measured[i] - last[i]);
                tw.accelerations(now.ws, &self.state.torque, &force, &mut self.accel);
                // From the velocities measured plus the last prediction's error (what the
                // model missed over the last period, mostly the change of the dynamics within
                // it, is likely to be missed again), where it made the velocity grow more than
                // predicted: the floor is only ever made stricter by it. At 20 ms the 6R's
                // wrist overshot its limit by 2.8 % in torque_contact.wmm's press without it,
                // 0.06 % with it (seeds 1-4; at 5 and 10 ms ≤ 0.2 % either way).
                for ((v, &u), &p) in self
                    .ahead_from
                    .iter_mut()
                    .zip(&self.state.u)
                    .zip(&self.predicted)
                {
                    let missed = if p.is_finite() { u - p } else { 0.0 };
                    *v = if missed * u > 0.0 { u + missed } else { u };
                }
                self.state.acted = self.safety.limit_acceleration(
                    &now,
                    &self.ahead_from,
                    self.mission.period_s,
                    &mut self.accel,
                );
                if self.state.acted.is_some() {
                    tw.torques_for(now.ws, &self.accel, &force, &mut self.state.torque);
                }
                for ((p, &u), &a) in self
                    .predicted
                    .iter_mut()
                    .zip(&self.state.u)
                    .zip(&self.accel)
                {
                    *p = u + a * self.mission.period_s;
                }
                Ok(reactive::Tick {
                    active: self.core.active(),
                    beta: self.core.beta(t),
                    alpha: alpha_v * tick.alpha,
                    scale: tick.scale,
                    p_dot: 0.0,
                    redundancy: self.core.redundancy_ratio(now.ws),
                })
            }
        }
    }

    /// Record: the on/off events (saturation, slow-down, damping), the velocity adaptation,
    /// and this tick's sample.
    fn record(
        &mut self,
        t: f64,
        setpoint: &Setpoint,
        out: &reactive::Tick,
    ) -> Result<(), RunError> {
        let task = self.exec.current();
        let st = &mut self.state;
        st.alpha = out.alpha;
        if st.saturated.is_on() {
            st.least_scale = st.least_scale.min(out.scale);
        }
        if let Some(active) = st.saturated.update(out.scale < 1.0) {
            // At the start its scale; at the stop the least of the episode.
            let scale = if active { out.scale } else { st.least_scale };
            st.least_scale = out.scale;
            let kind = EventKind::Saturation {
                active,
                scale,
                task: task.to_string(),
            };
            self.new_events.push(Event { t, kind });
        }
        // The safety layer's episodes: at the start what bounded the command, at the stop the
        // most binding bound of the episode.
        let acted = st.acted.take();
        if let Some(a) = acted
            && st.guarded.is_on()
            && a.scale < st.guard_least.scale
        {
            st.guard_least = a;
        }
        if let Some(active) = st.guarded.update(acted.is_some()) {
            let shown = match acted {
                Some(a) if active => {
                    st.guard_least = a;
                    a
                }
                _ => st.guard_least,
            };
            let e = self.safety_event(t, active, shown);
            self.new_events.push(e);
        }
        let st = &mut self.state;
        // The velocity adaptation on α_s, or on the redundancy ratio.
        let rule = match (
            self.mission.slow_down_alpha,
            self.mission.slow_down_redundancy,
        ) {
            (Some(a), _) => Some((st.alpha, a)),
            (None, Some(r)) => Some((out.redundancy, r)),
            (None, None) => None,
        };
        if let Some((indicator, threshold)) = rule {
            st.time_scale = reactive::time_scale(
                st.time_scale,
                indicator,
                threshold,
                out.active.is_some(),
                self.mission.period_s,
            );
            // Reported with hysteresis: from below 90 % of the planned rate back to 100 %.
            if let Some(active) = st
                .slowed
                .update_between(st.time_scale < SLOW_DOWN_REPORT, st.time_scale >= 1.0)
            {
                let kind = EventKind::SlowDown {
                    active,
                    alpha: st.alpha,
                    task: task.to_string(),
                    redundancy: self
                        .mission
                        .slow_down_redundancy
                        .and(self.mission.slow_down_alpha.is_none().then_some(indicator)),
                };
                self.new_events.push(Event { t, kind });
            }
        }
        self.steering_events(t);
        let st = &mut self.state;
        let lambda = self.ws.lambda;
        if let Some(active) = st.damping.update(lambda > 0.0) {
            let kind = EventKind::Damping {
                active,
                lambda,
                task: task.to_string(),
            };
            self.new_events.push(Event { t, kind });
        }
        self.flush_events()?;
        let s = &mut self.sample;
        s.q.copy_from_slice(&self.q);
        s.u.copy_from_slice(&self.state.u);
        if self.torque.is_some() {
            s.torque.clone_from(&self.state.torque);
        }
        let op = self.mission.operational;
        let m = op.dim();
        let frame = Isometry3::from_parts(Vector3::from(setpoint.p).into(), setpoint.r);
        coordinates(op, &frame, &mut s.xi_ref);
        s.xi_dot_ref.clear();
        s.xi_dot_ref
            .extend_from_slice(&op_rates(op, &setpoint.v)[..m]);
        s.error.clear();
        s.error
            .extend_from_slice(&op_error(op, setpoint, &self.state.tool)[..m]);
        s.lambda = lambda;
        s.constraint.clear();
        if let Some(k) = out.active {
            s.constraint.push_str(self.core.name(k));
        }
        s.blend = out.beta;
        s.indicators.clear();
        s.indicators.extend_from_slice(&self.core.indicators);
        s.alpha = out.alpha;
        s.scale = out.scale;
        s.time_scale = self.state.time_scale;
        self.sink.sample(s)?;
        Ok(())
    }

    /// Act: the command to the robot for one period, its new configuration, the kinematics
    /// there.
    fn act(&mut self) -> Result<(), BackendError> {
        let period = self.mission.period_s;
        let model = self.model;
        let moved = if self.torque.is_some() {
            self.backend.apply_torque(&self.state.torque, period)
        } else {
            self.backend.apply(&self.state.u, period)
        }
        .and_then(|()| self.backend.observe(&mut self.q));
        self.state.tick += 1;
        moved?;
        // An observation out of range (not finite, or beyond what the robot could report) is
        // never used nor recorded: the robot is stopped, the trace keeps the last good
        // configuration.
        let checked = self
            .guard
            .configuration(&self.q, Some((&self.sample.q, period)))
            .and_then(|()| {
                self.backend
                    .force()
                    .map_or(Ok(()), |f| self.guard.wrench(&f))
            });
        if let Err(why) = checked {
            self.q.copy_from_slice(&self.sample.q);
            return Err(BackendError(why));
        }
        // A joint beyond its limits is a fault, whatever put it there.
        if let Some(why) = Safety::beyond(model, &self.q) {
            return Err(BackendError(why));
        }
        if let Some(link) = self.backend.link_timing() {
            self.sample.latency_s = link.latency_s;
            self.sample.cycle_s = link.cycle_s;
        }
        evaluate(self.model, &mut self.ws, self.inertia.as_mut(), &self.q)
            .map_err(|e| BackendError(format!("inertia weighting: {e}")))?;
        self.state.tool = self.ws.tool();
        Ok(())
    }

    /// A safety episode's start or stop at t in the current task, with what bounded it.
    fn safety_event(&self, t: f64, active: bool, acted: Acted) -> Event {
        let env = Env {
            obstacles: &self.obstacles,
            scene: self.world.scene,
        };
        let kind = EventKind::Safety {
            active,
            bound: Safety::describe(acted.bound, self.model, &self.ws, &env),
            scale: acted.scale,
            task: self.exec.current().to_string(),
        };
        Event { t, kind }
    }

    /// Writes this tick's events.
    fn flush_events(&mut self) -> Result<(), RunError> {
        for e in self.new_events.drain(..) {
            self.sink.event(&e)?;
            self.events.push(e);
        }
        Ok(())
    }

    /// The steering's singular episodes that changed this tick, as events.
    fn steering_events(&mut self, t: f64) {
        let task = self.exec.current();
        for &(what, active) in &self.steering.changes {
            let (wheel, value) = match what {
                Singular::Icr { wheel, distance_m } => {
                    (self.model.wheels[wheel].name.clone(), distance_m)
                }
                Singular::Sigma { sine } => (String::new(), sine),
            };
            let kind = EventKind::Steering {
                active,
                wheel,
                value,
                task: task.to_string(),
            };
            self.new_events.push(Event { t, kind });
        }
    }

    /// Ends the run, the same way whatever ended it: the robot stopped, a last sample with no
    /// command, and the events that say why (the executor has reported a final state itself).
    fn finish(&mut self, ending: Ending) -> Result<RunOutcome, RunError> {
        // What this tick found before it ended comes first; a safety episode or a steering
        // singularity still on ends with the run (with its most binding bound, its last
        // measure).
        if self.state.guarded.update(false).is_some() {
            let e = self.safety_event(self.t(), false, self.state.guard_least);
            self.new_events.push(e);
        }
        self.steering.end(self.model);
        self.steering_events(self.t());
        self.flush_events()?;
        let stopped = self.backend.stop();
        let t = self.t();
        let s = &mut self.sample;
        // A fault once the command was sent is recorded at the time the robot was left in.
        s.t = t;
        s.q.copy_from_slice(&self.q);
        s.u.fill(0.0);
        if let Ending::Reached(_) = ending {
            let op = self.mission.operational;
            coordinates(op, &self.state.tool, &mut s.xi);
            s.xi_ref.clone_from(&s.xi);
            s.xi_dot_ref.fill(0.0);
            s.error.fill(0.0);
            s.lambda = 0.0;
        }
        self.sink.sample(s)?;
        let state = self.exec.current().to_string();
        let outcome = match ending {
            Ending::Reached(outcome) => {
                stopped?;
                return Ok(outcome);
            }
            Ending::Interrupted => {
                stopped?;
                RunOutcome::Interrupted
            }
            Ending::TimedOut => {
                stopped?;
                RunOutcome::TimedOut
            }
            Ending::Fault(e) => {
                let t = self.t();
                if let Some(c) = self.backend.collision() {
                    self.new_events.push(Event {
                        t,
                        kind: EventKind::Collision {
                            a: c.a.clone(),
                            b: c.b.clone(),
                            at: c.at,
                            depth: c.depth,
                            task: state.clone(),
                        },
                    });
                }
                self.new_events.push(Event {
                    t,
                    kind: EventKind::Fault {
                        reason: e.0,
                        task: state.clone(),
                        stopped: stopped.is_ok(),
                    },
                });
                RunOutcome::Fault
            }
        };
        let t = self.t();
        self.new_events.push(Event {
            t,
            kind: EventKind::Ended { outcome, state },
        });
        self.flush_events()?;
        Ok(outcome)
    }

    fn summary(mut self, outcome: RunOutcome) -> RunSummary {
        let period = self.mission.period_s;
        let op = self.mission.operational;
        let xi_of = |frame: &Isometry3<f64>| {
            let mut v = Vec::new();
            coordinates(op, frame, &mut v);
            v
        };
        RunSummary {
            mission: self.mission.name.clone(),
            weight: self.mission.weight,
            robot: self.model.name.clone(),
            backend: self.backend.name(),
            period_s: period,
            events: self.events,
            outcome,
            final_state: self.exec.current().to_string(),
            t_end: self.state.tick as f64 * period,
            ticks: self.state.tick,
            operational: op,
            final_xi: xi_of(&self.state.tool),
            last_target: self.state.last_target.as_ref().map(xi_of),
            true_xi: self
                .backend
                .true_configuration(&mut self.true_q)
                .then(|| xi_of(&self.model.ee_pose(&self.true_q))),
            final_q: self.q,
        }
    }
}

/// The kinematics at q (with W = Ā(q) under `weight inertia`).
fn evaluate(
    model: &Wmm,
    ws: &mut Workspace,
    inertia: Option<&mut InertiaWeight>,
    q: &[f64],
) -> Result<(), WeightError> {
    if let Some(w) = inertia {
        w.dynamics.reduced(model, &w.tree, q, &w.zero);
        ws.set_weight_matrix(&w.dynamics.a_bar)?;
    }
    ws.evaluate(model, q);
    Ok(())
}
