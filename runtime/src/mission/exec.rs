//! The state-machine executor: runs a lowered mission, one tick at a time, with time injected
//! by the caller. Each tick it evaluates the current task's transitions in order (the first that
//! holds fires, at most one per tick) and gives the operational set-point to track.
//!
//! Motions are planned on the whole tool frame and read in the mission's operational space
//! (`control::setpoint`): straight lines in position and the geodesic (slerp) in orientation,
//! under one trapezoidal time law so that both end together.

use nalgebra::{Isometry3, UnitQuaternion, Vector3};
use wmm_lang::ir::{self, Guard, Motion, Operational, Sensor, StateId, StateKind};

use std::collections::BTreeMap;

use super::{filter::Filter, profile::Trapezoid};
use crate::{
    control::setpoint::{
        ForceSetpoint, Setpoint, op_error, orientation_norm, position_norm, surface_frame,
    },
    files::{input::Input, scene::Scene},
    model::{coordinates::frame_of, orientation},
    trace::{Event, EventKind, Reason, RunOutcome},
};

/// `done` holds once the motion's time law has ended and the end-effector is this close to
/// its target.
pub const DONE_TOLERANCE_M: f64 = 0.5e-3;
/// ... and, where the orientation is controlled, turned this close to it, rad (0.06°: 0.1 mm
/// at the end of a 10 cm tool).
pub const DONE_TOLERANCE_RAD: f64 = 1e-3;

/// The tool's angular speed and acceleration bounds of a motion that turns it when the
/// profile gives none (`wmax`, `wamax`; `vmax` and `amax` bound its position), rad/s and
/// rad/s².
pub const ANGULAR_VMAX: f64 = 0.5;
pub const ANGULAR_AMAX: f64 = 1.0;

/// Sensor values the executor reads besides time and position (from the control core or the
/// backend).
#[derive(Debug, Clone, PartialEq)]
pub struct Readings {
    /// Manipulability √det(J̄J̄ᵀ) of the operational coordinates.
    pub manipulability: f64,
    /// Smallest distance of an arm joint to one of its limits, rad.
    pub margin: f64,
    /// From the nearest known obstacle to the platform's footprint, m (∞: none known).
    pub distance: f64,
    /// From the end-effector to the nearest scene surface, m (∞: none).
    pub surface_distance: f64,
    /// The redundancy scale α_s of the last command.
    pub alpha: f64,
    /// The rate of the trajectory's time (1 as planned, less when slowed down).
    pub time_scale: f64,
    /// The on-line set-point filter's static gain K_f from the active constraint
    /// (`filter_gain`, blended; 1 without one).
    pub filter_gain: f64,
    /// Magnitude of the end-effector force, N (0 without a sensor: the checks refuse force
    /// guards on a robot without one).
    pub force: f64,
    /// The force exceeds the contact threshold.
    pub contact: bool,
    /// The zero-moment point's signed distance to the support polygon's edges, m, and the
    /// platform's slip margin ([`crate::dynamics::stability`]; NaN where not measured: the
    /// run loop measures them for a mission whose guards read them).
    pub tip_margin: f64,
    pub slip_margin: f64,
    /// The named signals the mission's guards read, with their latest values (NaN: not
    /// published this tick); filled in place by the run loop.
    pub signals: Vec<(String, f64)>,
}

impl Default for Readings {
    fn default() -> Self {
        Readings {
            manipulability: 0.0,
            margin: f64::INFINITY,
            distance: f64::INFINITY,
            surface_distance: f64::INFINITY,
            alpha: 0.0,
            time_scale: 1.0,
            filter_gain: 1.0,
            force: 0.0,
            contact: false,
            tip_margin: f64::NAN,
            slip_margin: f64::NAN,
            signals: Vec::new(),
        }
    }
}

/// What the executor decided this tick.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Step {
    /// Track this set-point.
    Track(Setpoint),
    /// The mission is over: stop the robot.
    Ended(RunOutcome),
}

/// The bounds of a motion's time law.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Bounds {
    vmax: f64,
    amax: f64,
    wmax: f64,
    wamax: f64,
}

impl Bounds {
    fn of(t: &ir::Trapezoid) -> Self {
        Bounds {
            vmax: t.vmax_mps,
            amax: t.amax_mps2,
            wmax: t.angular.map_or(ANGULAR_VMAX, |a| a.0),
            wamax: t.angular.map_or(ANGULAR_AMAX, |a| a.1),
        }
    }
}

/// A motion in progress: straight segments through the via-points to the target, each a
/// rest-to-rest trapezoidal time law, one after the other.
#[derive(Debug, Clone, PartialEq)]
struct Active {
    segments: Vec<Segment>,
}

impl Active {
    /// From `start` through `points` (the last is the target).
    fn new(start: &Isometry3<f64>, points: &[Isometry3<f64>], bounds: Bounds) -> Self {
        let mut segments = Vec::with_capacity(points.len());
        let (mut from, mut t0) = (*start, 0.0);
        for to in points {
            let seg = Segment::new(&from, to, bounds, t0);
            t0 += seg.profile.duration();
            segments.push(seg);
            from = *to;
        }
        Active { segments }
    }

    fn target(&self) -> Option<&Isometry3<f64>> {
        self.segments.last().map(|s| &s.target)
    }

    fn duration(&self) -> f64 {
        self.segments
            .last()
            .map_or(0.0, |s| s.t0 + s.profile.duration())
    }

    /// The set-point `t` after the motion began (`None` for a motion without segments).
    fn setpoint(&self, t: f64) -> Option<Setpoint> {
        let seg = self
            .segments
            .iter()
            .rev()
            .find(|s| t >= s.t0)
            .or(self.segments.first())?;
        Some(seg.setpoint(t - seg.t0))
    }
}

/// One segment of a motion, starting `t0` after the motion began: the position along a
/// straight line and the orientation along the geodesic, both functions of one abscissa s
/// ∈ [0, Λ] under one trapezoid. Λ is the length when the orientation does not change, the
/// angle when only it changes, 1 when both do — then the trapezoid's bounds are the tightest
/// of the two (vmax / L and ω_max / θ, likewise the accelerations), so that neither exceeds its
/// bounds and both end together.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Segment {
    start: Isometry3<f64>,
    target: Isometry3<f64>,
    profile: Trapezoid,
    t0: f64,
    /// Position per unit of abscissa.
    dir: Vector3<f64>,
    /// Rotation vector (world) per unit of abscissa.
    turn: Vector3<f64>,
}

impl Segment {
    fn new(from: &Isometry3<f64>, to: &Isometry3<f64>, b: Bounds, t0: f64) -> Self {
        let d = to.translation.vector - from.translation.vector;
        let len = (d.x * d.x + d.y * d.y + d.z * d.z).sqrt();
        let e = orientation::rotation_error(&to.rotation, &from.rotation);
        let angle = e.norm();
        let profile = if angle <= 1e-12 {
            Trapezoid::new(len, b.vmax, b.amax)
        } else if len <= 1e-12 {
            Trapezoid::new(angle, b.wmax, b.wamax)
        } else {
            Trapezoid::new(
                1.0,
                (b.vmax / len).min(b.wmax / angle),
                (b.amax / len).min(b.wamax / angle),
            )
        };
        let span = profile.length;
        let per = |v: Vector3<f64>, size: f64| {
            if size > 1e-12 && span > 0.0 {
                v / span
            } else {
                Vector3::zeros()
            }
        };
        Segment {
            start: *from,
            target: *to,
            profile,
            t0,
            dir: per(d, len),
            turn: per(e, angle),
        }
    }

    fn setpoint(&self, t: f64) -> Setpoint {
        if t >= self.profile.duration() {
            // At the end of the time law, exactly the target.
            return Setpoint::at_rest(&self.target);
        }
        let (s, v) = self.profile.at(t);
        let a = self.profile.accel(t);
        let p0 = self.start.translation.vector;
        let (d, w) = (self.dir, self.turn);
        Setpoint {
            p: [p0.x + s * d.x, p0.y + s * d.y, p0.z + s * d.z],
            r: orientation::exp(&(w * s)) * self.start.rotation,
            v: [v * d.x, v * d.y, v * d.z, v * w.x, v * w.y, v * w.z],
            a: [a * d.x, a * d.y, a * d.z, a * w.x, a * w.y, a * w.z],
        }
    }
}

/// A tele-operated motion in progress: the recorded input through the set-point filter.
#[derive(Debug, Clone)]
struct Teleop<'m> {
    input: &'m Input,
    filter: Filter,
}

/// The motion of the current task.
#[derive(Debug, Clone)]
enum Running<'m> {
    Path(Active),
    /// Boxed: the filter's state is ten times a path's handle.
    Teleop(Box<Teleop<'m>>),
}

/// `done` of a tele-operation: the input has ended and the filtered set-point is at rest (below
/// this speed, m/s).
pub const TELEOP_REST_MPS: f64 = 1e-3;

/// No recorded inputs.
pub static NO_INPUTS: BTreeMap<String, Input> = BTreeMap::new();

/// The tool frame as the space `op` sees it: under `position_yaw` the orientation is the
/// rotation about z by the yaw (roll and pitch are free), otherwise the tool's.
pub fn controlled_frame(op: Operational, tool: &Isometry3<f64>) -> Isometry3<f64> {
    match op {
        Operational::PositionYaw => Isometry3::from_parts(
            tool.translation,
            UnitQuaternion::from_axis_angle(&Vector3::z_axis(), orientation::yaw(&tool.rotation)),
        ),
        _ => *tool,
    }
}

/// The executor's memory; the mission is configuration.
#[derive(Debug, Clone)]
pub struct Executor<'m> {
    mission: &'m ir::Mission,
    op: Operational,
    /// Recorded inputs of the `teleop` tasks, by the file name as the mission writes it.
    inputs: &'m BTreeMap<String, Input>,
    /// The scene's surfaces (tangent motions, force set-points).
    scene: Option<&'m Scene>,
    push: Option<ForceSetpoint>,
    current: StateId,
    entered_at: f64,
    /// Where the tool was when the current state was entered (as the space sees it).
    entry: Isometry3<f64>,
    motion: Option<Running<'m>>,
    ended: Option<RunOutcome>,
    /// For each transition of the current task: since when its guard has held without a break.
    since: Vec<Option<f64>>,
    /// The motion's own time: advances with mission time times the time scale (velocity
    /// adaptation slows it, the path stays the same).
    tau: f64,
    last_now: f64,
    /// The time scale r of the last step and its rate ṙ, 1/s.
    last_scale: f64,
    scale_rate: f64,
}

impl<'m> Executor<'m> {
    /// Enters the mission's initial state at `now`, the tool at `tool`.
    pub fn start(
        mission: &'m ir::Mission,
        now: f64,
        tool: &Isometry3<f64>,
        events: &mut Vec<Event>,
    ) -> Self {
        Self::start_with(mission, &NO_INPUTS, None, now, tool, events)
    }

    /// [`Executor::start`] with the recorded inputs of the mission's `teleop` tasks (every one
    /// the mission names must be there: the loader reads them).
    pub fn start_with(
        mission: &'m ir::Mission,
        inputs: &'m BTreeMap<String, Input>,
        scene: Option<&'m Scene>,
        now: f64,
        tool: &Isometry3<f64>,
        events: &mut Vec<Event>,
    ) -> Self {
        let op = mission.operational;
        let mut exec = Executor {
            mission,
            op,
            inputs,
            scene,
            push: None,
            current: mission.initial,
            entered_at: now,
            // Set by `enter`.
            entry: *tool,
            motion: None,
            ended: None,
            since: Vec::new(),
            tau: 0.0,
            last_now: now,
            last_scale: 1.0,
            scale_rate: 0.0,
        };
        exec.enter(mission.initial, None, now, tool, Reason::Start, events);
        exec
    }

    pub fn current(&self) -> &'m str {
        &self.mission.states[self.current].name
    }

    /// The target of the current motion, if any (a tele-operation's: its current set-point).
    pub fn target(&self) -> Option<Isometry3<f64>> {
        self.motion.as_ref().and_then(|m| match m {
            Running::Path(p) => p.target().copied(),
            Running::Teleop(t) => Some(t.filter.frame()),
        })
    }

    pub fn ended(&self) -> Option<RunOutcome> {
        self.ended
    }

    /// The force set-point of the current task (`push`), if any.
    pub fn force_setpoint(&self) -> Option<ForceSetpoint> {
        self.push
    }

    /// The current task (`None` once the mission has ended).
    pub fn task(&self) -> Option<&'m ir::Task> {
        match &self.mission.states[self.current].kind {
            StateKind::Task(t) => Some(t),
            StateKind::Final { .. } => None,
        }
    }

    /// One tick at `now` with the tool at `tool`.
    pub fn step(
        &mut self,
        now: f64,
        tool: &Isometry3<f64>,
        readings: &Readings,
        events: &mut Vec<Event>,
    ) -> Step {
        if let Some(outcome) = self.ended {
            return Step::Ended(outcome);
        }
        let mission = self.mission;
        let StateKind::Task(task) = &mission.states[self.current].kind else {
            unreachable!("a final state ends the run when entered")
        };
        let t_task = now - self.entered_at;
        let dt = (now - self.last_now).max(0.0);
        self.tau += dt * readings.time_scale;
        self.last_now = now;
        if dt > 0.0 {
            self.scale_rate = (readings.time_scale - self.last_scale) / dt;
        }
        self.last_scale = readings.time_scale;
        if let Some(Running::Teleop(tp)) = &mut self.motion
            && dt > 0.0
        {
            tp.filter.step(
                &tp.input.at(t_task),
                readings.time_scale * readings.filter_gain,
                dt,
            );
        }
        let goal = Setpoint::at_rest(&self.target().unwrap_or(self.entry));
        let diff = self.tangential(op_error(self.op, &goal, tool));
        let error = position_norm(self.op, &diff);
        let orientation_error = orientation_norm(self.op, &diff);
        // From the tool to the set-point of this tick.
        let tracked = self.setpoint(readings.time_scale);
        let tracking_error =
            position_norm(self.op, &self.tangential(op_error(self.op, &tracked, tool)));
        let done = match &self.motion {
            Some(Running::Path(m)) => {
                self.tau >= m.duration()
                    && error <= DONE_TOLERANCE_M
                    && orientation_error <= DONE_TOLERANCE_RAD
            }
            // The operator's set-point has no target to reach: `done` when the recording is
            // over and the filtered set-point has come to rest (guard on `error` for more).
            Some(Running::Teleop(tp)) => {
                t_task > tp.input.end() && tp.filter.speed() < TELEOP_REST_MPS
            }
            None => false,
        };
        let values = Values {
            signals: &readings.signals,
            done,
            elapsed: t_task,
            error,
            tracking_error,
            orientation_error,
            manipulability: readings.manipulability,
            margin: readings.margin,
            distance: readings.distance,
            surface_distance: readings.surface_distance,
            alpha: readings.alpha,
            force: readings.force,
            contact: readings.contact,
            tip_margin: readings.tip_margin,
            slip_margin: readings.slip_margin,
        };
        for (k, tr) in task.transitions.iter().enumerate() {
            let holds = values.holds(&tr.guard);
            let since = &mut self.since[k];
            if !holds {
                *since = None;
                continue;
            }
            let start = *since.get_or_insert(now);
            if tr.hold_s.is_some_and(|h| now - start < h - 1e-9) {
                continue;
            }
            let mut read = Vec::new();
            values.read(&tr.guard, &mut read);
            if let Some(h) = tr.hold_s {
                read.push(("held_s".to_string(), (now - start).max(h)));
            }
            let reason = Reason::Guard {
                guard: tr.text.clone(),
                values: read,
            };
            self.enter(tr.target, Some(self.current), now, tool, reason, events);
            break;
        }
        match self.ended {
            Some(outcome) => Step::Ended(outcome),
            None => Step::Track(self.setpoint(readings.time_scale)),
        }
    }

    /// An operational error without its part along the pushed surface's normal, under hybrid
    /// control (that direction is force-controlled: the error is the tangential one).
    fn tangential(&self, mut diff: [f64; 6]) -> [f64; 6] {
        if let Some(p) = &self.push {
            let n = p.normal;
            let a = diff[0] * n[0] + diff[1] * n[1] + diff[2] * n[2];
            for (d, n) in diff.iter_mut().zip(n) {
                *d -= a * n;
            }
        }
        diff
    }

    /// The set-point at the motion's own time τ (τ̇ = r, the time scale): its velocity the
    /// path's rate times r, its acceleration ξ'' r² + ξ' ṙ (exactly d²ξ(τ(t))/dt²).
    fn setpoint(&self, time_scale: f64) -> Setpoint {
        match &self.motion {
            Some(Running::Path(m)) => {
                let Some(mut sp) = m.setpoint(self.tau) else {
                    return Setpoint::at_rest(&self.entry);
                };
                let (r2, dr) = (time_scale * time_scale, self.scale_rate);
                for (v, a) in sp.v.iter_mut().zip(&mut sp.a) {
                    *a = *a * r2 + *v * dr;
                    *v *= time_scale;
                }
                sp
            }
            // The filter already applied the time scale (through K_f).
            Some(Running::Teleop(tp)) => tp.filter.setpoint(),
            None => Setpoint::at_rest(&self.entry),
        }
    }

    fn enter(
        &mut self,
        id: StateId,
        from: Option<StateId>,
        now: f64,
        tool: &Isometry3<f64>,
        reason: Reason,
        events: &mut Vec<Event>,
    ) {
        let state = &self.mission.states[id];
        let op = self.op;
        let here = controlled_frame(op, tool);
        self.current = id;
        self.entered_at = now;
        self.entry = here;
        self.tau = 0.0;
        self.last_now = now;
        self.since.clear();
        if let StateKind::Task(task) = &state.kind {
            self.since.resize(task.transitions.len(), None);
        }
        events.push(Event {
            t: now,
            kind: EventKind::Entered {
                state: state.name.clone(),
                from: from.map(|f| self.mission.states[f].name.clone()),
                reason,
            },
        });
        match &state.kind {
            StateKind::Task(task) => {
                // What the executor cannot run was refused before the run (`crate::support`).
                self.motion = match &task.motion {
                    Some(Motion::MoveTo {
                        via,
                        target,
                        profile,
                    }) => {
                        let points: Vec<Isometry3<f64>> = via
                            .iter()
                            .chain([target])
                            .map(|p| frame_of(op, p, &here))
                            .collect();
                        Some(Running::Path(Active::new(
                            &here,
                            &points,
                            Bounds::of(profile),
                        )))
                    }
                    Some(Motion::Tangent {
                        surface,
                        distance_m,
                        profile,
                    }) => self.scene.and_then(|s| s.surface(surface)).map(|s| {
                        let (_, t) = surface_frame(s, op);
                        let mut end = here;
                        end.translation.vector += Vector3::from(t) * *distance_m;
                        Running::Path(Active::new(&here, &[end], Bounds::of(profile)))
                    }),
                    Some(Motion::Teleop { source, limits }) => {
                        self.inputs.get(source).map(|input| {
                            let b = Bounds::of(limits);
                            Running::Teleop(Box::new(Teleop {
                                input,
                                filter: Filter::new(op, [b.vmax, b.amax, b.wmax, b.wamax], &here),
                            }))
                        })
                    }
                    _ => None,
                };
                self.push = task.push.as_ref().and_then(|p| {
                    let s = self.scene.and_then(|sc| sc.surface(&p.surface))?;
                    Some(ForceSetpoint {
                        normal: surface_frame(s, op).0,
                        force_n: p.force_n,
                        kp: p.kp,
                        ki: p.ki,
                    })
                });
            }
            StateKind::Final { outcome } => {
                let outcome = RunOutcome::from(*outcome);
                self.ended = Some(outcome);
                events.push(Event {
                    t: now,
                    kind: EventKind::Ended {
                        outcome,
                        state: state.name.clone(),
                    },
                });
            }
        }
    }
}

/// What the guards of one tick read.
#[derive(Debug, Clone, Copy)]
struct Values<'s> {
    /// The named signals' latest values (NaN: not published).
    signals: &'s [(String, f64)],
    done: bool,
    elapsed: f64,
    error: f64,
    tracking_error: f64,
    orientation_error: f64,
    manipulability: f64,
    margin: f64,
    distance: f64,
    surface_distance: f64,
    alpha: f64,
    force: f64,
    contact: bool,
    tip_margin: f64,
    slip_margin: f64,
}

impl Values<'_> {
    /// A sensor's value; NaN (no comparison holds) for what this executor does not measure,
    /// which `crate::support` refuses before a run.
    fn sensor(&self, s: Sensor) -> f64 {
        match s {
            Sensor::Elapsed => self.elapsed,
            Sensor::Error => self.error,
            Sensor::TrackingError => self.tracking_error,
            Sensor::OrientationError => self.orientation_error,
            Sensor::Manipulability => self.manipulability,
            Sensor::Margin => self.margin,
            Sensor::Distance => self.distance,
            Sensor::SurfaceDistance => self.surface_distance,
            Sensor::Alpha => self.alpha,
            Sensor::Force => self.force,
            Sensor::TipMargin => self.tip_margin,
            Sensor::SlipMargin => self.slip_margin,
        }
    }

    fn signal(&self, name: &str) -> f64 {
        self.signals
            .iter()
            .find(|(n, _)| n == name)
            .map_or(f64::NAN, |(_, v)| *v)
    }

    /// Evaluates a guard (its depth is bounded by the language).
    fn holds(&self, g: &Guard) -> bool {
        match g {
            Guard::Done => self.done,
            Guard::Contact => self.contact,
            Guard::Signal { name, cmp, value } => cmp.holds(self.signal(name), *value),
            Guard::Compare { sensor, cmp, value } => cmp.holds(self.sensor(*sensor), *value),
            Guard::Not(inner) => !self.holds(inner),
            Guard::And(gs) => gs.iter().all(|g| self.holds(g)),
            Guard::Or(gs) => gs.iter().any(|g| self.holds(g)),
        }
    }

    /// The values a guard read, each once, in order, named with their SI unit.
    fn read(&self, g: &Guard, out: &mut Vec<(String, f64)>) {
        let mut push = |name: String, v: f64| {
            if !out.iter().any(|(n, _)| *n == name) {
                out.push((name, v));
            }
        };
        match g {
            Guard::Done => push("error_m".into(), self.error),
            Guard::Compare { sensor, .. } => push(sensor.key().to_string(), self.sensor(*sensor)),
            Guard::Contact => push("force_n".into(), self.force),
            Guard::Signal { name, .. } => push(format!("signal.{name}"), self.signal(name)),
            Guard::Not(inner) => self.read(inner, out),
            Guard::And(gs) | Guard::Or(gs) => gs.iter().for_each(|g| self.read(g, out)),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The tool at (x, y), 0.3 m up, unrotated.
    fn at(x: f64, y: f64) -> Isometry3<f64> {
        Isometry3::translation(x, y, 0.3)
    }

    fn mission(src: &str) -> ir::Mission {
        let c = wmm_lang::compile(src);
        assert!(!c.has_errors(), "{:?}", c.diagnostics);
        c.mission.expect("lowered")
    }

    #[test]
    fn transitions_are_tried_in_order_and_fire_once_per_tick() {
        let m = mission(
            "mission \"m\" { robot \"r\" period 10 ms
               task a { on elapsed > 1 s -> b  on elapsed > 0.5 s -> c }
               task b { on elapsed >= 0 s -> c }
               task c { on elapsed > 1 s -> end }
               final end }",
        );
        let mut events = Vec::new();
        let mut exec = Executor::start(&m, 0.0, &at(0.0, 0.0), &mut events);
        assert_eq!(exec.current(), "a");
        exec.step(0.4, &at(0.0, 0.0), &Readings::default(), &mut events);
        assert_eq!(exec.current(), "a");
        exec.step(0.6, &at(0.0, 0.0), &Readings::default(), &mut events);
        assert_eq!(exec.current(), "c", "the second transition held first");
        exec.step(1.7, &at(0.0, 0.0), &Readings::default(), &mut events);
        assert_eq!(exec.ended(), Some(RunOutcome::Success));
        let names: Vec<_> = events
            .iter()
            .map(|e| match &e.kind {
                EventKind::Entered { state, .. } => format!("{:.1} {state}", e.t),
                EventKind::Ended { state, .. } => format!("{:.1} end {state}", e.t),
                _ => "other".into(),
            })
            .collect();
        assert_eq!(names, ["0.0 a", "0.6 c", "1.7 end", "1.7 end end"]);
    }

    #[test]
    fn done_needs_the_profile_finished_and_the_target_reached() {
        let m = mission(
            "mission \"m\" { robot \"r\" period 10 ms
               task a { move to (1 m, 0 m) trapezoid(vmax 1 m/s, amax 1 m/s2) on done -> end }
               final end failure }",
        );
        let mut events = Vec::new();
        let mut exec = Executor::start(&m, 0.0, &at(0.0, 0.0), &mut events);
        // The profile lasts 2 s (triangular: 1 s up, 1 s down).
        let Step::Track(sp) = exec.step(1.0, &at(0.5, 0.0), &Readings::default(), &mut events)
        else {
            panic!("still running")
        };
        assert!((sp.p[0] - 0.5).abs() < 1e-12 && (sp.v[0] - 1.0).abs() < 1e-12);
        // Time is up but the end-effector lags by 1 mm: not done.
        exec.step(2.5, &at(0.999, 0.0), &Readings::default(), &mut events);
        assert_eq!(exec.ended(), None);
        assert_eq!(
            exec.step(2.6, &at(1.0, 0.0002), &Readings::default(), &mut events),
            Step::Ended(RunOutcome::Failure)
        );
    }

    #[test]
    fn tracking_error_reads_the_distance_to_this_ticks_set_point() {
        // A watchdog on `error` (the distance to the target) would fire at the start; on
        // `tracking_error` it fires only when the tool falls behind its set-point.
        let m = mission(
            "mission \"m\" { robot \"r\" period 10 ms
               task a { move to (1 m, 0 m) trapezoid(vmax 1 m/s, amax 1 m/s2)
                        on tracking_error > 5 cm -> lost on done -> end }
               final end final lost failure }",
        );
        let mut events = Vec::new();
        let mut exec = Executor::start(&m, 0.0, &at(0.0, 0.0), &mut events);
        // At 1 s the set-point is at 0.5 m: the tool 4 cm behind it (1 m from the target).
        exec.step(1.0, &at(0.46, 0.0), &Readings::default(), &mut events);
        assert_eq!(exec.ended(), None);
        // At 1.5 s it is at 0.875 m: 6 cm behind.
        exec.step(1.5, &at(0.815, 0.0), &Readings::default(), &mut events);
        assert_eq!(exec.ended(), Some(RunOutcome::Failure));
        let read = events
            .iter()
            .find_map(|e| match &e.kind {
                EventKind::Entered {
                    reason: Reason::Guard { values, .. },
                    ..
                } => Some(values.clone()),
                _ => None,
            })
            .expect("a guard fired");
        assert_eq!(read.len(), 1);
        assert_eq!(read[0].0, "tracking_error_m");
        assert!((read[0].1 - 0.06).abs() < 1e-9, "{read:?}");
    }

    #[test]
    fn line_and_slerp_end_together_exactly_at_the_target() {
        let b = Bounds {
            vmax: 0.2,
            amax: 0.3,
            wmax: ANGULAR_VMAX,
            wamax: ANGULAR_AMAX,
        };
        let start = Isometry3::from_parts(
            Vector3::new(0.2, -0.1, 0.5).into(),
            orientation::from_rpy(0.3, -0.2, 1.0),
        );
        // A long line with a small turn, a short line with a near half turn, a pure turn.
        for (dp, turn) in [
            ([0.8, 0.3, 0.2], [0.0, 0.0, 0.2]),
            ([0.05, 0.0, 0.0], [0.0, 3.1, 0.0]),
            ([0.0, 0.0, 0.0], [1.0, -1.0, 0.5]),
        ] {
            let target = Isometry3::from_parts(
                (start.translation.vector + Vector3::from(dp)).into(),
                orientation::exp(&Vector3::from(turn)) * start.rotation,
            );
            let seg = Segment::new(&start, &target, b, 0.0);
            let t_end = seg.profile.duration();
            let end = seg.setpoint(t_end);
            let p = target.translation.vector;
            assert_eq!(end.p, [p.x, p.y, p.z], "exactly at the target");
            assert_eq!(end.r, target.rotation);
            assert_eq!(end.v, [0.0; 6]);
            let (len, angle) = (Vector3::from(dp).norm(), Vector3::from(turn).norm());
            for k in 1..200 {
                let t = t_end * k as f64 / 200.0;
                let sp = seg.setpoint(t);
                // Both on their paths at the same fraction of the way.
                let moved = (Vector3::from(sp.p) - start.translation.vector).norm();
                let turned = orientation::angle_between(&sp.r, &start.rotation);
                if len > 0.0 && angle > 0.0 {
                    assert!((moved / len - turned / angle).abs() < 1e-9, "t = {t}");
                }
                let speed = sp.v[0].hypot(sp.v[1]).hypot(sp.v[2]);
                let w = sp.v[3].hypot(sp.v[4]).hypot(sp.v[5]);
                assert!(speed <= b.vmax * (1.0 + 1e-12) && w <= b.wmax * (1.0 + 1e-12));
                // The orientation's rate is the rate of its geodesic.
                let ahead = seg.setpoint(t + 1e-6);
                let fd = orientation::rotation_error(&ahead.r, &sp.r) / 1e-6;
                assert!((fd - Vector3::new(sp.v[3], sp.v[4], sp.v[5])).norm() < 1e-4);
            }
        }
    }

    #[test]
    fn a_time_scaled_set_point_accelerates_as_its_velocity_changes() {
        // ξ(τ(t)) with τ̇ = r(t): the acceleration is ξ'' r² + ξ' ṙ, the rate of the velocity the
        // executor gives (centred differences; away from the trapezoid's corners).
        let m = mission(
            "mission \"m\" { robot \"r\" period 10 ms
               task a { move to (3 m, 1 m) trapezoid(vmax 0.4 m/s, amax 0.5 m/s2)
                        on done -> end }
               final end }",
        );
        let mut events = Vec::new();
        let mut exec = Executor::start(&m, 0.0, &at(0.0, 0.0), &mut events);
        let dt = 0.01;
        let mut sps = Vec::new();
        for k in 1..3000 {
            let r = Readings {
                time_scale: 0.55 + 0.45 * (k as f64 * 0.02).sin(),
                ..Readings::default()
            };
            let tool = sps
                .last()
                .map_or(at(0.0, 0.0), |p: &Setpoint| at(p.p[0], p.p[1]));
            match exec.step(k as f64 * dt, &tool, &r, &mut events) {
                Step::Track(sp) => sps.push(sp),
                Step::Ended(_) => break,
            }
        }
        let mut errors: Vec<f64> = Vec::new();
        for w in sps.windows(3) {
            let fd = (w[2].v[0] - w[0].v[0]) / (2.0 * dt);
            let corner = (w[2].a[0] - w[0].a[0]).abs() > 0.05;
            if !corner {
                errors.push((w[1].a[0] - fd).abs());
            }
        }
        errors.sort_by(f64::total_cmp);
        assert!(errors.len() > 1000);
        // Without the ξ' ṙ term the median error is 0.204 m/s²; with it 0.0020 (ṙ from the last
        // step's scales: half a step behind).
        let median = errors[errors.len() / 2];
        assert!(median < 5e-3, "median {median} m/s²");
    }

    #[test]
    fn time_scaling_keeps_the_path() {
        let m = mission(
            "mission \"m\" { robot \"r\" period 10 ms
               task a { move to (1 m, 0 m) via (0.5 m, 0.5 m) trapezoid(vmax 0.4 m/s, amax 0.5 m/s2)
                        on done -> end }
               final end }",
        );
        let run = |scale: &dyn Fn(usize) -> f64| {
            let mut events = Vec::new();
            let mut exec = Executor::start(&m, 0.0, &at(0.0, 0.0), &mut events);
            let mut points = Vec::new();
            for k in 1..20_000 {
                let r = Readings {
                    time_scale: scale(k),
                    ..Readings::default()
                };
                let t = k as f64 * 0.01;
                // The end-effector follows its set-point exactly.
                let xi = points
                    .last()
                    .map_or(at(0.0, 0.0), |p: &Setpoint| at(p.p[0], p.p[1]));
                match exec.step(t, &xi, &r, &mut events) {
                    Step::Track(sp) => points.push(sp),
                    Step::Ended(_) => return (points, t),
                }
            }
            panic!("never done")
        };
        let (planned, t_planned) = run(&|_| 1.0);
        // Slowed to between 10 % and 100 % of the planned rate, varying.
        let (slowed, t_slowed) = run(&|k| 0.1 + 0.9 * (0.5 + 0.5 * (k as f64 * 0.013).sin()));
        assert!(t_slowed > 1.5 * t_planned, "{t_slowed} vs {t_planned}");
        // Every slowed set-point lies on the planned path (the two segments), in order, and
        // its velocity is the path's direction scaled down.
        let on_path = |p: [f64; 2]| {
            let seg = |a: [f64; 2], b: [f64; 2]| {
                let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
                let s = (((p[0] - a[0]) * dx + (p[1] - a[1]) * dy) / (dx * dx + dy * dy))
                    .clamp(0.0, 1.0);
                (a[0] + s * dx - p[0]).hypot(a[1] + s * dy - p[1])
            };
            seg([0.0, 0.0], [0.5, 0.5]).min(seg([0.5, 0.5], [1.0, 0.0]))
        };
        let arc = |p: [f64; 2]| {
            if p[0] <= 0.5 && (p[1] - p[0]).abs() < 1e-9 {
                p[0].hypot(p[1])
            } else {
                0.5f64.hypot(0.5) + (p[0] - 0.5).hypot(p[1] - 0.5)
            }
        };
        let mut last = 0.0;
        for sp in &slowed {
            let xy = [sp.p[0], sp.p[1]];
            assert!(on_path(xy) < 1e-12, "{xy:?} off the path");
            let s = arc(xy);
            assert!(s >= last - 1e-12, "backwards along the path");
            last = s;
        }
        let peak = |v: &[Setpoint]| v.iter().map(|p| p.v[0].hypot(p.v[1])).fold(0.0, f64::max);
        assert!(peak(&slowed) <= peak(&planned) + 1e-12);
        for run in [&planned, &slowed] {
            let end = run.last().expect("set-points").p;
            assert!((end[0] - 1.0).hypot(end[1]) <= DONE_TOLERANCE_M, "{end:?}");
        }
    }

    #[test]
    fn compound_guards_and_debouncing() {
        let m = mission(
            "mission \"m\" { robot \"r\" period 10 ms
               task a {
                 on not (elapsed < 1 s or manipulability < 0.5) and error < 1 m for 0.3 s -> b
                 on elapsed > 5 s -> end
               }
               task b { on elapsed >= 0 s -> end }
               final end }",
        );
        let mut events = Vec::new();
        let mut exec = Executor::start(&m, 0.0, &at(0.0, 0.0), &mut events);
        let good = Readings {
            manipulability: 0.8,
            ..Readings::default()
        };
        let poor = Readings {
            manipulability: 0.2,
            ..Readings::default()
        };
        // Before 1 s the guard is false; from 1 s it holds, but must hold 0.3 s.
        exec.step(0.5, &at(0.0, 0.0), &good, &mut events);
        exec.step(1.1, &at(0.0, 0.0), &good, &mut events);
        exec.step(1.3, &at(0.0, 0.0), &good, &mut events);
        assert_eq!(exec.current(), "a");
        // A break (manipulability drops) restarts the wait.
        exec.step(1.35, &at(0.0, 0.0), &poor, &mut events);
        exec.step(1.5, &at(0.0, 0.0), &good, &mut events);
        exec.step(1.7, &at(0.0, 0.0), &good, &mut events);
        assert_eq!(exec.current(), "a");
        exec.step(1.8, &at(0.0, 0.0), &good, &mut events);
        assert_eq!(exec.current(), "b");
        let EventKind::Entered {
            reason: Reason::Guard { guard, values },
            ..
        } = &events[1].kind
        else {
            panic!("entered b: {:?}", events[1])
        };
        assert_eq!(
            guard,
            "not (elapsed < 1 s or manipulability < 0.5) and error < 1 m for 0.3 s"
        );
        let names: Vec<&str> = values.iter().map(|(n, _)| n.as_str()).collect();
        assert_eq!(names, ["elapsed_s", "manipulability", "error_m", "held_s"]);
    }
}
