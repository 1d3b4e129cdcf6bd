//! The state-machine executor: runs a lowered mission, one tick at a time, with time injected
//! by the caller. Each tick it evaluates the current task's transitions in order (the first that
//! holds fires, at most one per tick) and gives the operational set-point to track.

use wmm_lang::ir::{self, Guard, Motion, StateId, StateKind};

use crate::{
    profile::Trapezoid,
    trace::{Event, EventKind, Reason, RunOutcome},
};

/// `done` holds once the motion's time law has ended and the end-effector is this close to
/// its target.
pub const DONE_TOLERANCE_M: f64 = 0.5e-3;

/// Where the end-effector should be and how fast it should be going (world frame).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Setpoint {
    pub xi: [f64; 2],
    pub xi_dot: [f64; 2],
}

/// What the executor decided this tick.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Step {
    /// Track this set-point.
    Track(Setpoint),
    /// The mission is over: stop the robot.
    Ended(RunOutcome),
}

/// A motion in progress: a straight line from `start` along a trapezoidal time law.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Active {
    start: [f64; 2],
    target: [f64; 2],
    profile: Trapezoid,
}

impl Active {
    fn setpoint(&self, t: f64) -> Setpoint {
        let d = [
            self.target[0] - self.start[0],
            self.target[1] - self.start[1],
        ];
        let len = self.profile.length;
        let dir = if len > 0.0 {
            [d[0] / len, d[1] / len]
        } else {
            [0.0, 0.0]
        };
        let (s, v) = self.profile.at(t);
        Setpoint {
            xi: [self.start[0] + s * dir[0], self.start[1] + s * dir[1]],
            xi_dot: [v * dir[0], v * dir[1]],
        }
    }
}

/// The executor's memory; the mission is configuration.
#[derive(Debug, Clone)]
pub struct Executor<'m> {
    mission: &'m ir::Mission,
    current: StateId,
    entered_at: f64,
    /// Where the end-effector was when the current state was entered.
    entry_xi: [f64; 2],
    motion: Option<Active>,
    ended: Option<RunOutcome>,
}

impl<'m> Executor<'m> {
    /// Enters the mission's initial state at `now`, the end-effector at `xi`.
    pub fn start(
        mission: &'m ir::Mission,
        now: f64,
        xi: [f64; 2],
        events: &mut Vec<Event>,
    ) -> Self {
        let mut exec = Executor {
            mission,
            current: mission.initial,
            entered_at: now,
            entry_xi: xi,
            motion: None,
            ended: None,
        };
        exec.enter(mission.initial, None, now, xi, Reason::Start, events);
        exec
    }

    pub fn current(&self) -> &'m str {
        &self.mission.states[self.current].name
    }

    /// The target of the current motion, if any.
    pub fn target(&self) -> Option<[f64; 2]> {
        self.motion.map(|m| m.target)
    }

    pub fn ended(&self) -> Option<RunOutcome> {
        self.ended
    }

    /// One tick at `now` with the end-effector at `xi`.
    pub fn step(&mut self, now: f64, xi: [f64; 2], events: &mut Vec<Event>) -> Step {
        if let Some(outcome) = self.ended {
            return Step::Ended(outcome);
        }
        let mission = self.mission;
        let StateKind::Task(task) = &mission.states[self.current].kind else {
            unreachable!("a final state ends the run when entered")
        };
        let t_task = now - self.entered_at;
        let goal = self.motion.map_or(self.entry_xi, |m| m.target);
        let error = ((xi[0] - goal[0]).powi(2) + (xi[1] - goal[1]).powi(2)).sqrt();
        let done = self
            .motion
            .is_some_and(|m| t_task >= m.profile.duration() && error <= DONE_TOLERANCE_M);
        for tr in &task.transitions {
            let (holds, values) = match tr.guard {
                Guard::Done => (done, vec![("error_m".to_string(), error)]),
                Guard::Elapsed { cmp, seconds } => (
                    cmp.holds(t_task, seconds),
                    vec![("elapsed_s".to_string(), t_task)],
                ),
            };
            if holds {
                let from = Some(self.current);
                let reason = Reason::Guard {
                    guard: tr.text.clone(),
                    values,
                };
                self.enter(tr.target, from, now, xi, reason, events);
                break;
            }
        }
        match self.ended {
            Some(outcome) => Step::Ended(outcome),
            None => Step::Track(self.setpoint(now)),
        }
    }

    fn setpoint(&self, now: f64) -> Setpoint {
        match &self.motion {
            Some(m) => m.setpoint(now - self.entered_at),
            None => Setpoint {
                xi: self.entry_xi,
                xi_dot: [0.0, 0.0],
            },
        }
    }

    fn enter(
        &mut self,
        id: StateId,
        from: Option<StateId>,
        now: f64,
        xi: [f64; 2],
        reason: Reason,
        events: &mut Vec<Event>,
    ) {
        let state = &self.mission.states[id];
        self.current = id;
        self.entered_at = now;
        self.entry_xi = xi;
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
                self.motion = task.motion.as_ref().map(|m| match m {
                    Motion::MoveTo { target, profile } => {
                        let len =
                            ((target[0] - xi[0]).powi(2) + (target[1] - xi[1]).powi(2)).sqrt();
                        Active {
                            start: xi,
                            target: *target,
                            profile: Trapezoid::new(len, profile.vmax_mps, profile.amax_mps2),
                        }
                    }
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

#[cfg(test)]
mod tests {
    use super::*;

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
        let mut exec = Executor::start(&m, 0.0, [0.0, 0.0], &mut events);
        assert_eq!(exec.current(), "a");
        exec.step(0.4, [0.0, 0.0], &mut events);
        assert_eq!(exec.current(), "a");
        exec.step(0.6, [0.0, 0.0], &mut events);
        assert_eq!(exec.current(), "c", "the second transition held first");
        exec.step(1.7, [0.0, 0.0], &mut events);
        assert_eq!(exec.ended(), Some(RunOutcome::Success));
        let names: Vec<_> = events
            .iter()
            .map(|e| match &e.kind {
                EventKind::Entered { state, .. } => format!("{:.1} {state}", e.t),
                EventKind::Ended { state, .. } => format!("{:.1} end {state}", e.t),
                EventKind::Damping { .. } => "damping".into(),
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
        let mut exec = Executor::start(&m, 0.0, [0.0, 0.0], &mut events);
        // The profile lasts 2 s (triangular: 1 s up, 1 s down).
        let Step::Track(sp) = exec.step(1.0, [0.5, 0.0], &mut events) else {
            panic!("still running")
        };
        assert!((sp.xi[0] - 0.5).abs() < 1e-12 && (sp.xi_dot[0] - 1.0).abs() < 1e-12);
        // Time is up but the end-effector lags by 1 mm: not done.
        exec.step(2.5, [0.999, 0.0], &mut events);
        assert_eq!(exec.ended(), None);
        assert_eq!(
            exec.step(2.6, [1.0, 0.0002], &mut events),
            Step::Ended(RunOutcome::Failure)
        );
    }
}
