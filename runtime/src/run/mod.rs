//! The run loop: executor, controller and backend, ticked at the mission's period with
//! mission time computed from the tick count (no clock, no drift).

pub mod support;

use std::{
    collections::BTreeMap,
    sync::atomic::{AtomicBool, Ordering},
};

use wmm_lang::ir;

use crate::{
    backend::{Backend, BackendError},
    control::{
        kinematic::{ForceLoop, Gains, hybrid_command, kinematic_command},
        reactive::{self, Core, Env, Obstacles},
        torque::{TorqueGains, TorqueWorkspace},
    },
    dynamics::{DynWorkspace, Tree},
    files::{input::Input, scene::Scene},
    mission::exec::{Executor, Readings, Step},
    model::{
        Operational, Wmm,
        kin::{Damping, Weighting, Workspace},
    },
    trace::{Event, EventKind, RunOutcome, RunSummary, Sample, TraceError, TraceSink},
};

/// A slow-down is reported when the trajectory's rate falls below this fraction of the planned
/// one (and its end when the rate is back to 1): the per-tick `time_scale` shows every change.
pub const SLOW_DOWN_REPORT: f64 = 0.9;

/// Where a run is, for a progress display.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Progress<'a> {
    pub t: f64,
    pub max_time_s: f64,
    pub state: &'a str,
}

/// How a run is bounded and tuned.
#[derive(Debug, Clone, Copy)]
pub struct RunConfig {
    /// Raised (by a signal handler) to stop the run: the robot is stopped and the run ends
    /// as interrupted, its trace complete up to there.
    pub interrupt: Option<&'static AtomicBool>,
    /// Called about ten times a second of mission time.
    pub progress: Option<fn(&Progress<'_>)>,
    /// The run stops, timed out, when mission time reaches this, s.
    pub max_time_s: f64,
    pub gains: Gains,
    pub damping: Damping,
    /// `contact` holds when the end-effector force exceeds this, N.
    pub contact_threshold_n: f64,
    /// Gains of `control torque`.
    pub torque_gains: TorqueGains,
}

impl Default for RunConfig {
    fn default() -> Self {
        RunConfig {
            max_time_s: 3600.0,
            gains: Gains::default(),
            damping: Damping::default(),
            contact_threshold_n: 1.0,
            torque_gains: TorqueGains::default(),
            interrupt: None,
            progress: None,
        }
    }
}

#[derive(Debug)]
pub enum RunError {
    Backend(BackendError),
    Trace(TraceError),
    /// The mission uses a construct this run loop does not execute (see [`crate::support`]).
    Unsupported(String),
}

impl std::fmt::Display for RunError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            RunError::Backend(e) => e.fmt(f),
            RunError::Trace(e) => e.fmt(f),
            RunError::Unsupported(what) => write!(
                f,
                "this version of wmm checks but does not yet execute {what}"
            ),
        }
    }
}

impl std::error::Error for RunError {}

impl From<BackendError> for RunError {
    fn from(e: BackendError) -> Self {
        RunError::Backend(e)
    }
}

impl From<TraceError> for RunError {
    fn from(e: TraceError) -> Self {
        RunError::Trace(e)
    }
}

/// What the guards read from the control core: the manipulability of J̄ (2 × n for the planar
/// coordinates: √det(J̄J̄ᵀ) in closed form), the joints' margin to their limits, the distances
/// to the known obstacles and to the scene's surfaces.
fn readings(ws: &Workspace, model: &Wmm, q: &[f64], env: &Env<'_>) -> Readings {
    let j = &ws.jbar;
    let (mut a, mut b, mut c) = (0.0, 0.0, 0.0);
    for k in 0..j.ncols() {
        a += j[(0, k)] * j[(0, k)];
        b += j[(0, k)] * j[(1, k)];
        c += j[(1, k)] * j[(1, k)];
    }
    Readings {
        manipulability: (a * c - b * b).max(0.0).sqrt(),
        margin: model.joint_margin(q),
        distance: reactive::obstacle_platform(model, ws, env, None),
        surface_distance: reactive::surface_distance(ws, env.scene, None),
        ..Readings::default()
    }
}

/// What a mission runs among besides the robot: the scene and the recorded inputs of its
/// `teleop` tasks (by the file name the mission writes).
#[derive(Debug, Clone, Copy)]
pub struct World<'a> {
    pub scene: Option<&'a Scene>,
    pub inputs: &'a BTreeMap<String, Input>,
}

impl Default for World<'_> {
    fn default() -> Self {
        World {
            scene: None,
            inputs: &crate::mission::exec::NO_INPUTS,
        }
    }
}

/// Runs `mission` on `backend` until a final state or the time limit, sending every event and
/// every tick's sample to `sink`; a mission without a scene or inputs.
pub fn run(
    mission: &ir::Mission,
    model: &Wmm,
    backend: &mut dyn Backend,
    sink: &mut dyn TraceSink,
    config: &RunConfig,
) -> Result<RunSummary, RunError> {
    run_in(mission, model, &World::default(), backend, sink, config)
}

/// [`run`] in a world (the scene's obstacles and surfaces, the recorded inputs).
pub fn run_in(
    mission: &ir::Mission,
    model: &Wmm,
    world: &World<'_>,
    backend: &mut dyn Backend,
    sink: &mut dyn TraceSink,
    config: &RunConfig,
) -> Result<RunSummary, RunError> {
    if let Some(what) = crate::run::support::unsupported(mission) {
        return Err(RunError::Unsupported(what));
    }
    // The signals the guards read: each must be one the robot publishes.
    let mut signals: Vec<(String, f64)> = Vec::new();
    for name in crate::run::support::signal_names(mission) {
        if backend.signal(&name).is_none() {
            return Err(RunError::Unsupported(format!(
                "the guard on `signal {name}`: the {} backend publishes no signal `{name}` (a robot over `--backend tcp://…` does)",
                backend.name()
            )));
        }
        signals.push((name, f64::NAN));
    }
    let period = mission.period_s;
    let mut ws = Workspace::new(model, Operational::Planar, Weighting::Identity)
        .map_err(|e| RunError::Backend(BackendError(e.to_string())))?;
    // `weight inertia`: W = Ā(q), evaluated every tick (the velocity terms are not needed).
    let mut inertia = (mission.weight == ir::Weight::Inertia).then(|| {
        let tree = Tree::whole(model);
        let dyn_ws = DynWorkspace::new(model, &tree);
        (tree, dyn_ws, vec![0.0; model.ndof()])
    });
    let mut evaluate = |ws: &mut Workspace, q: &[f64]| -> Result<(), RunError> {
        if let Some((tree, dyn_ws, zero)) = &mut inertia {
            dyn_ws.reduced(model, tree, q, zero);
            ws.set_weight_matrix(&dyn_ws.a_bar)
                .map_err(|e| RunError::Backend(BackendError(format!("inertia weighting: {e}"))))?;
        }
        ws.evaluate(model, q);
        Ok(())
    };
    ws.damping = config.damping;
    let mut core = Core::new(mission, model, &ws)
        .map_err(|e| RunError::Backend(BackendError(format!("unknown joint `{}`", e.0))))?;
    let mut torque = match mission.control {
        ir::Control::Kinematic => None,
        ir::Control::Torque => Some(
            TorqueWorkspace::new(model, ws.jbar.nrows())
                .map_err(|e| RunError::Unsupported(e.to_string()))?,
        ),
    };
    let alpha_max = match mission.alpha_max {
        ir::AlphaMax::Value(a) => a,
        ir::AlphaMax::Armijo => 1.0,
    };
    let mut u_meas = vec![0.0; model.ndof()];
    let mut grad = vec![0.0; ws.jbar.ncols()];
    let scene = world.scene;
    let mut obstacles = Obstacles::new(scene);
    let mut all_events = Vec::new();
    let mut new_events = Vec::new();
    let mut sample = Sample {
        q: vec![0.0; model.n()],
        u: vec![0.0; model.ndof()],
        alpha: 0.0,
        scale: 1.0,
        time_scale: 1.0,
        blend: 1.0,
        latency_s: f64::NAN,
        cycle_s: f64::NAN,
        ..Sample::default()
    };
    // A backend failure mid-run: stop the robot (if the link still allows it), record the
    // fault and end the run, the trace complete.
    let fault = |e: BackendError,
                 t: f64,
                 state: &str,
                 sample: &mut Sample,
                 backend: &mut dyn Backend,
                 sink: &mut dyn TraceSink,
                 all_events: &mut Vec<Event>|
     -> Result<RunOutcome, RunError> {
        let stopped = backend.stop().is_ok();
        sample.u.fill(0.0);
        sink.sample(sample)?;
        for kind in [
            EventKind::Fault {
                reason: e.0,
                task: state.to_string(),
                stopped,
            },
            EventKind::Ended {
                outcome: RunOutcome::Fault,
                state: state.to_string(),
            },
        ] {
            let ev = Event { t, kind };
            sink.event(&ev)?;
            all_events.push(ev);
        }
        Ok(RunOutcome::Fault)
    };
    backend.observe(&mut sample.q)?;
    evaluate(&mut ws, &sample.q)?;
    let mut xi = ws.tool_planar();
    let mut exec = Executor::start_with(mission, world.inputs, scene, 0.0, xi, &mut new_events);
    let mut force_loop = ForceLoop::default();
    let mut force_state = String::new();
    let mut last_target = exec.target();
    let mut damping = false;
    let mut saturated = false;
    let mut slowed = false;
    let mut tick: u64 = 0;
    let mut time_scale = 1.0;
    let mut alpha = 0.0;
    let outcome = loop {
        let t = tick as f64 * period;
        let pk = model.platform_index();
        let (centre, _) =
            model
                .footprint
                .centre_in_world(sample.q[pk], sample.q[pk + 1], sample.q[pk + 2]);
        obstacles.update(t, centre, model.footprint.radius(), |name, distance| {
            new_events.push(Event {
                t,
                kind: EventKind::Obstacle {
                    name: name.to_string(),
                    distance,
                },
            })
        });
        let env = Env {
            obstacles: &obstacles,
            scene,
        };
        let mut read = readings(&ws, model, &sample.q, &env);
        for (name, v) in &mut signals {
            *v = backend.signal(name).unwrap_or(f64::NAN);
        }
        // Lent to the readings for the tick and taken back: no allocation.
        read.signals = std::mem::take(&mut signals);
        read.alpha = alpha;
        read.time_scale = time_scale;
        let force = backend.force();
        let f = force.unwrap_or([0.0; 3]);
        read.force = (f[0] * f[0] + f[1] * f[1] + f[2] * f[2]).sqrt();
        read.contact = read.force > config.contact_threshold_n;
        sample.force = f;
        let step = exec.step(t, xi, &read, &mut new_events);
        signals = std::mem::take(&mut read.signals);
        for e in new_events.drain(..) {
            sink.event(&e)?;
            all_events.push(e);
        }
        last_target = exec.target().or(last_target);
        sample.t = t;
        sample.state.clear();
        sample.state.push_str(exec.current());
        sample.xi = xi;
        let setpoint = match step {
            Step::Ended(outcome) => {
                sample.u.fill(0.0);
                sample.xi_ref = xi;
                sample.xi_dot_ref = [0.0, 0.0];
                sample.lambda = 0.0;
                sink.sample(&sample)?;
                backend.stop()?;
                break outcome;
            }
            Step::Track(sp) => sp,
        };
        if config.interrupt.is_some_and(|f| f.load(Ordering::Relaxed)) {
            sample.u.fill(0.0);
            sink.sample(&sample)?;
            backend.stop()?;
            let e = Event {
                t,
                kind: EventKind::Ended {
                    outcome: RunOutcome::Interrupted,
                    state: exec.current().to_string(),
                },
            };
            sink.event(&e)?;
            all_events.push(e);
            break RunOutcome::Interrupted;
        }
        if let Some(report) = config.progress
            && tick % ((0.1 / period).round().max(1.0) as u64) == 0
        {
            report(&Progress {
                t,
                max_time_s: config.max_time_s,
                state: exec.current(),
            });
        }
        if t >= config.max_time_s {
            sample.u.fill(0.0);
            sink.sample(&sample)?;
            backend.stop()?;
            let e = Event {
                t,
                kind: EventKind::Ended {
                    outcome: RunOutcome::TimedOut,
                    state: exec.current().to_string(),
                },
            };
            sink.event(&e)?;
            all_events.push(e);
            break RunOutcome::TimedOut;
        }
        let mut emit = |kind: EventKind| -> Result<(), RunError> {
            let e = Event { t, kind };
            sink.event(&e)?;
            all_events.push(e);
            Ok(())
        };
        if let Some(task) = exec.task()
            && let Some(sw) = core.arbitrate(t, task, model, &ws, &sample.q, &env)
        {
            emit(EventKind::Constraint {
                from: sw.from.map(|k| core.name(k).to_string()),
                to: sw.to.map(|k| core.name(k).to_string()),
                indicator: sw.indicator,
                blend_s: sw.blend_s,
                task: exec.current().to_string(),
            })?;
        }
        match exec.force_setpoint().filter(|_| torque.is_none()) {
            Some(fs) => {
                if force_state != exec.current() {
                    force_loop = ForceLoop::default();
                    force_state.clear();
                    force_state.push_str(exec.current());
                }
                // The surface pushes along its outward normal: that component is the contact
                // force the loop regulates.
                let f_n = f[0] * fs.normal[0] + f[1] * fs.normal[1];
                hybrid_command(
                    &ws,
                    &config.gains,
                    &setpoint,
                    xi,
                    &fs,
                    &mut force_loop,
                    f_n,
                    period,
                    &mut sample.u,
                );
            }
            None => {
                force_state.clear();
                kinematic_command(&ws, &config.gains, &setpoint, xi, &mut sample.u);
            }
        }
        let out = match &mut torque {
            None => {
                let tick = core.command(t, model, &ws, &sample.q, &env, &mut sample.u);
                // Steerable wheels turn towards the set-point's direction of motion.
                if model.delta_st() > 0 {
                    let nmob = model.n_arm() + model.delta_mob();
                    crate::control::kinematic::steering_rates(
                        model,
                        &sample.q,
                        setpoint.xi_dot,
                        &mut sample.u[nmob..],
                    );
                }
                tick
            }
            Some(tw) => {
                if let Err(e) = backend.observe_velocity(&mut u_meas) {
                    let state = exec.current().to_string();
                    break fault(e, t, &state, &mut sample, backend, sink, &mut all_events)?;
                }
                grad.copy_from_slice(core.input_gradient(t, model, &ws, &sample.q, &env));
                sample.torque.resize(model.ndof(), 0.0);
                let tick = tw.command(
                    model,
                    &ws,
                    &sample.q,
                    &u_meas,
                    &setpoint,
                    xi,
                    &config.torque_gains,
                    &grad,
                    alpha_max,
                    &mut sample.torque,
                );
                sample.u.copy_from_slice(&u_meas);
                reactive::Tick {
                    active: core.active(),
                    beta: core.beta(t),
                    alpha: tick.alpha,
                    scale: tick.scale,
                    p_dot: 0.0,
                }
            }
        };
        alpha = out.alpha;
        if (out.scale < 1.0) != saturated {
            saturated = out.scale < 1.0;
            emit(EventKind::Saturation {
                active: saturated,
                scale: out.scale,
                task: exec.current().to_string(),
            })?;
        }
        if let Some(threshold) = mission.slow_down_alpha {
            time_scale =
                reactive::time_scale(time_scale, alpha, threshold, out.active.is_some(), period);
            // Reported with hysteresis: from below 90 % of the planned rate back to 100 %.
            if (slowed && time_scale >= 1.0) || (!slowed && time_scale < SLOW_DOWN_REPORT) {
                slowed = !slowed;
                emit(EventKind::SlowDown {
                    active: slowed,
                    alpha,
                    task: exec.current().to_string(),
                })?;
            }
        }
        let lambda = ws.lambda;
        if (lambda > 0.0) != damping {
            damping = lambda > 0.0;
            emit(EventKind::Damping {
                active: damping,
                lambda,
                task: exec.current().to_string(),
            })?;
        }
        sample.xi_ref = setpoint.xi;
        sample.xi_dot_ref = setpoint.xi_dot;
        sample.lambda = lambda;
        sample.constraint.clear();
        if let Some(k) = out.active {
            sample.constraint.push_str(core.name(k));
        }
        sample.blend = out.beta;
        sample.indicators.clear();
        sample.indicators.extend_from_slice(&core.indicators);
        sample.alpha = out.alpha;
        sample.scale = out.scale;
        sample.time_scale = time_scale;
        sink.sample(&sample)?;
        let moved = if torque.is_some() {
            backend.apply_torque(&sample.torque, period)
        } else {
            backend.apply(&sample.u, period)
        }
        .and_then(|()| backend.observe(&mut sample.q));
        tick += 1;
        if let Err(e) = moved {
            let state = exec.current().to_string();
            let t = tick as f64 * period;
            sample.t = t;
            break fault(e, t, &state, &mut sample, backend, sink, &mut all_events)?;
        }
        if let Some(link) = backend.link_timing() {
            sample.latency_s = link.latency_s;
            sample.cycle_s = link.cycle_s;
        }
        evaluate(&mut ws, &sample.q)?;
        xi = ws.tool_planar();
    };
    Ok(RunSummary {
        mission: mission.name.clone(),
        weight: mission.weight,
        robot: model.name.clone(),
        backend: backend.name(),
        period_s: period,
        events: all_events,
        outcome,
        final_state: exec.current().to_string(),
        t_end: tick as f64 * period,
        ticks: tick,
        final_xi: xi,
        last_target,
        final_q: sample.q,
    })
}
