//! Helpers for wmm's end-to-end and snapshot tests: load a mission from disk the way the CLI
//! does, run it, render what a user would see.

pub mod modgraph;
pub mod pressing;

use std::path::{Path, PathBuf};

use wmm_lang::Compiled;
use wmm_runtime::{
    RunConfig, RunSummary, Wmm,
    backend::Kinematic,
    files::project::Project,
    files::scene::Scene,
    trace::{Event, Sample, TraceError, TraceSink},
};

/// The repository root.
pub fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .parent()
        .expect("tests/ is inside the workspace")
        .to_path_buf()
}

/// A path relative to the repository root, with `/` separators, for stable snapshot names.
pub fn rel(path: &Path) -> String {
    path.strip_prefix(root())
        .unwrap_or(path)
        .to_string_lossy()
        .replace('\\', "/")
}

/// Compiles the mission at `path`.
pub fn compile(path: &Path) -> (String, Compiled) {
    let src = std::fs::read_to_string(path).expect("mission file readable");
    let compiled = wmm_lang::compile(&src);
    (src, compiled)
}

/// Everything `wmm check` would print for a mission file: the diagnostics of the mission and
/// of the files it refers to (robot, URDF, scene), checked against them, rendered.
pub fn diagnostics(path: &Path) -> String {
    let src = std::fs::read_to_string(path).expect("mission file readable");
    // Paths relative to the repository root, so that messages do not depend on where it is.
    let mut read = |p: &Path| std::fs::read_to_string(root().join(p)).map_err(|e| e.to_string());
    let loaded = wmm_runtime::files::project::check(Path::new(&rel(path)), src, &[], &mut read);
    loaded
        .reports
        .iter()
        .filter(|r| !r.diagnostics.is_empty())
        .map(|r| wmm_lang::render(&r.diagnostics, &r.name, &r.src))
        .collect()
}

/// Loads the robot a compiled mission names, relative to the mission file.
pub fn robot_for(mission_path: &Path, robot: &str) -> Wmm {
    load_robot(&mission_path.parent().expect("has a folder").join(robot))
}

/// Loads the scene a compiled mission names, if any, relative to the mission file.
pub fn scene_for(mission_path: &Path, mission: &wmm_lang::ir::Mission) -> Option<Scene> {
    let rel = mission.scene.as_ref()?;
    let path = mission_path.parent().expect("has a folder").join(rel);
    let src = std::fs::read_to_string(&path).expect("scene file readable");
    Some(
        wmm_runtime::files::scene::load(&src)
            .unwrap_or_else(|d| panic!("{}: {d:?}", path.display())),
    )
}

/// Loads the recorded inputs of a compiled mission's `teleop` tasks, relative to the mission.
pub fn inputs_for(
    mission_path: &Path,
    mission: &wmm_lang::ir::Mission,
) -> std::collections::BTreeMap<String, wmm_runtime::files::input::Input> {
    let dir = mission_path.parent().expect("has a folder");
    mission
        .states
        .iter()
        .filter_map(|s| match &s.kind {
            wmm_lang::ir::StateKind::Task(t) => match &t.motion {
                Some(wmm_lang::ir::Motion::Teleop { source, .. }) => Some(source.clone()),
                _ => None,
            },
            _ => None,
        })
        .map(|source| {
            let src = std::fs::read_to_string(dir.join(&source)).expect("input readable");
            let input = wmm_runtime::files::input::load(&src).expect("valid input");
            (source, input)
        })
        .collect()
}

/// Loads a robot file, with the files it refers to read relative to it.
pub fn load_robot(path: &Path) -> Wmm {
    let src = std::fs::read_to_string(path).expect("robot file readable");
    let dir = path.parent().expect("has a folder").to_path_buf();
    let mut read = |rel: &str| std::fs::read_to_string(dir.join(rel)).map_err(|e| e.to_string());
    wmm_runtime::files::robot::load_with(&src, &mut read)
        .unwrap_or_else(|e| panic!("{}: {:?}", path.display(), e.diagnostics()))
}

/// The `*.wmm` files of a folder of the repository, in name order.
pub fn missions_in(folder: &str) -> Vec<PathBuf> {
    let mut paths: Vec<_> = std::fs::read_dir(root().join(folder))
        .unwrap_or_else(|e| panic!("{folder}/: {e}"))
        .map(|e| e.expect("entry").path())
        .filter(|p| p.extension().is_some_and(|e| e == "wmm"))
        .collect();
    paths.sort();
    paths
}

/// The shipped missions (`missions/`), in name order.
pub fn shipped_missions() -> Vec<PathBuf> {
    missions_in("missions")
}

/// Loads a mission file as `wmm check` and `wmm run` do (the runtime's one loader): compiled
/// with `overrides`, its robot, scene and recorded inputs read and checked against.
pub fn load(path: &Path, overrides: &[(&str, &str)]) -> Project {
    let src = std::fs::read_to_string(path).expect("mission file readable");
    let overrides: Vec<(String, String)> = overrides
        .iter()
        .map(|(k, v)| (k.to_string(), v.to_string()))
        .collect();
    let mut read = |p: &Path| std::fs::read_to_string(p).map_err(|e| e.to_string());
    let loaded = wmm_runtime::files::project::load(path, src, &overrides, &mut read);
    match loaded.project {
        Some(project) => project,
        None => panic!("{}", diagnostics(path)),
    }
}

/// Runs a loaded mission on `backend`, sending the trace to `sink`.
pub fn run_on(
    l: &Project,
    backend: &mut dyn wmm_runtime::backend::Backend,
    sink: &mut dyn TraceSink,
) -> RunSummary {
    wmm_runtime::run_in(
        &l.mission,
        &l.model,
        &wmm_runtime::World {
            scene: l.scene.as_ref(),
            inputs: &l.inputs,
        },
        backend,
        sink,
        &RunConfig::default(),
    )
    .expect("run completes")
}

/// Runs a mission file as `wmm dry-run` does: on the ideal kinematic robot (in its scene), or
/// on the simulator under `control torque` (an ideal robot takes no torques), sending the
/// trace to `sink`.
pub fn run(path: &Path, sink: &mut dyn TraceSink) -> (wmm_lang::ir::Mission, RunSummary) {
    let l = load(path, &[]);
    let summary = match l.mission.control {
        wmm_lang::ir::Control::Torque => {
            let config = wmm_runtime::backend::sim::SimConfig::for_mission(&l.model, &l.mission);
            let mut sim = wmm_runtime::backend::sim::Sim::new(&l.model, l.scene.as_ref(), config);
            run_on(&l, &mut sim, sink)
        }
        wmm_lang::ir::Control::Kinematic => {
            let mut ideal = Kinematic::in_scene(&l.model, l.scene.as_ref());
            run_on(&l, &mut ideal, sink)
        }
    };
    (l.mission, summary)
}

/// Asserts |c_i| ≤ c_max,i (the actuator limits as the core computes them) for every
/// kinematic command of a run of the mission at `path` on the robot `robot`.
pub fn assert_within_input_limits(path: &Path, robot: &str, samples: &[Sample]) {
    assert_within_input_limits_by(path, robot, samples, 1e-9);
}

/// [`assert_within_input_limits`] within a relative `tolerance`: under torque control the
/// samples' inputs are the measured velocities, which the safety layer holds within 2 % of
/// the limits (the one-period prediction on the model).
pub fn assert_within_input_limits_by(path: &Path, robot: &str, samples: &[Sample], tolerance: f64) {
    use wmm_runtime::{
        model::Operational,
        model::kin::{Weighting, Workspace},
    };
    let model = robot_for(path, robot);
    let mut ws = Workspace::new(&model, Operational::Planar, Weighting::Identity).expect("ws");
    let mut c_max = vec![0.0; model.ndof()];
    for s in samples {
        ws.evaluate(&model, &s.q);
        wmm_runtime::control::limits::input_limits(&model, &ws, &mut c_max);
        for (i, (&u, &max)) in s.u.iter().zip(&c_max).enumerate() {
            assert!(
                u.abs() <= max * (1.0 + tolerance),
                "{}: t = {} s, input {i}: |{u}| > {max}",
                rel(path),
                s.t
            );
        }
    }
}

/// A small deterministic pseudo-random generator (LCG): the same cases on every run, no
/// dependency.
#[derive(Debug, Clone)]
pub struct Lcg(pub u64);

impl Lcg {
    /// The next raw value (31 bits).
    pub fn next_u64(&mut self) -> u64 {
        self.0 = self
            .0
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        self.0 >> 33
    }

    /// Uniform in [0, n).
    pub fn below(&mut self, n: usize) -> usize {
        (self.next_u64() % n as u64) as usize
    }

    /// Uniform in [-1, 1).
    pub fn uniform(&mut self) -> f64 {
        self.unit() * 2.0 - 1.0
    }

    /// Uniform in [0, 1).
    pub fn unit(&mut self) -> f64 {
        self.0 = self
            .0
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (self.0 >> 11) as f64 / (1u64 << 53) as f64
    }
}

/// The robot files of `examples/robots/`, in name order.
pub fn example_robot_paths() -> Vec<PathBuf> {
    let mut robots: Vec<PathBuf> = std::fs::read_dir(root().join("examples/robots"))
        .expect("examples/robots")
        .map(|e| e.expect("entry").path())
        .filter(|p| p.extension().is_some_and(|x| x == "ron"))
        .collect();
    robots.sort();
    robots
}

/// A URDF's text without its `<mimic>` elements: every joint a degree of freedom of its own.
pub fn without_mimics(urdf: &str) -> String {
    urdf.lines()
        .filter(|l| !l.contains("<mimic"))
        .map(|l| format!("{l}\n"))
        .collect()
}

/// Runs a mission file on the dynamic simulator as `wmm run` does (the robot's sensors, the
/// mission's actuator period), its configuration passed through `tweak`.
pub fn run_sim(
    path: &Path,
    sink: &mut dyn TraceSink,
    tweak: impl Fn(wmm_runtime::backend::sim::SimConfig) -> wmm_runtime::backend::sim::SimConfig,
) -> (wmm_lang::ir::Mission, RunSummary) {
    run_sim_with(path, &[], sink, tweak)
}

/// [`run_sim`] with parameter overrides, as `wmm run --set NAME=VALUE` gives them.
pub fn run_sim_with(
    path: &Path,
    overrides: &[(&str, &str)],
    sink: &mut dyn TraceSink,
    tweak: impl Fn(wmm_runtime::backend::sim::SimConfig) -> wmm_runtime::backend::sim::SimConfig,
) -> (wmm_lang::ir::Mission, RunSummary) {
    let l = load(path, overrides);
    let config = tweak(wmm_runtime::backend::sim::SimConfig::for_mission(
        &l.model, &l.mission,
    ));
    let mut sim = wmm_runtime::backend::sim::Sim::new(&l.model, l.scene.as_ref(), config);
    let summary = run_on(&l, &mut sim, sink);
    (l.mission, summary)
}

/// Keeps every sample and event.
#[derive(Debug, Default)]
pub struct Recorder {
    pub samples: Vec<Sample>,
    pub events: Vec<Event>,
}

impl TraceSink for Recorder {
    fn event(&mut self, e: &Event) -> Result<(), TraceError> {
        self.events.push(e.clone());
        Ok(())
    }
    fn sample(&mut self, s: &Sample) -> Result<(), TraceError> {
        self.samples.push(s.clone());
        Ok(())
    }
}

/// The smallest distance from the platform's footprint to a scene obstacle or a vertical board
/// (a wall along its width) over a run: at the pose the controller estimated and, on the
/// simulator, at the true one.
pub fn min_clearance(path: &Path, samples: &[Sample]) -> f64 {
    let (_, c) = compile(path);
    let mission = c.mission.expect("lowered");
    let model = robot_for(path, &mission.robot);
    let scene = scene_for(path, &mission).expect("a scene");
    let radius = model.footprint.radius();
    let fp = model.footprint;
    let wall = |s: &wmm_runtime::files::scene::Surface, c: [f64; 2]| {
        // The board's bottom edge on the ground: from point ± width/2 along n × z.
        let n = s.unit_normal();
        let t = [n.y, -n.x];
        let norm = t[0].hypot(t[1]);
        let t = [t[0] / norm, t[1] / norm];
        let rel = [c[0] - s.point.0, c[1] - s.point.1];
        let along = (rel[0] * t[0] + rel[1] * t[1]).clamp(-s.width / 2.0, s.width / 2.0);
        (rel[0] - along * t[0]).hypot(rel[1] - along * t[1]) - radius
    };
    samples
        .iter()
        .flat_map(|s| {
            let truth =
                (s.true_pose.len() == 3).then(|| [s.true_pose[0], s.true_pose[1], s.true_pose[2]]);
            [Some(model.planar_pose(&s.q)), truth].into_iter().flatten()
        })
        .flat_map(|[x, y, theta]| {
            let (c, _) = fp.centre_in_world(x, y, theta);
            let obstacles = scene
                .obstacles
                .iter()
                .map(move |o| (c[0] - o.position.0).hypot(c[1] - o.position.1) - radius - o.radius);
            let walls = scene
                .surfaces
                .iter()
                .filter(|s| s.unit_normal().z.abs() < 0.7)
                .map(move |s| wall(s, c));
            obstacles.chain(walls).collect::<Vec<_>>()
        })
        .fold(f64::INFINITY, f64::min)
}

/// ρ = nᵀR(q)n of the board's normal at the first sample of state `state`.
pub fn rho_entering(path: &Path, samples: &[Sample], state: &str) -> f64 {
    let (_, c) = compile(path);
    let mission = c.mission.expect("lowered");
    let model = robot_for(path, &mission.robot);
    let scene = scene_for(path, &mission).expect("a scene");
    let board = scene.surface("board").expect("a board");
    let n = nalgebra::Vector3::new(board.normal.0, board.normal.1, board.normal.2).normalize();
    let s = samples.iter().find(|s| s.state == state).expect("entered");
    let mut iw = wmm_runtime::dynamics::ImpactWorkspace::new(&model);
    let mut frames = vec![nalgebra::Isometry3::identity(); model.n_frames()];
    model.frames(&s.q, &mut frames);
    iw.evaluate(&model, &frames, &model.s(&s.q), &s.q, &n, None)
}

/// Every `.rs` file below `dir`, sorted.
pub fn rust_files(dir: &Path) -> Vec<PathBuf> {
    let mut out = Vec::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).expect("readable folder").flatten() {
            let p = e.path();
            if p.is_dir() {
                stack.push(p);
            } else if p.extension().is_some_and(|x| x == "rs") {
                out.push(p);
            }
        }
    }
    out.sort();
    out
}

/// The first fault event of a run: its reason, and whether the robot was stopped.
pub fn fault_of(events: &[Event]) -> Option<(String, bool)> {
    events.iter().find_map(|e| match &e.kind {
        wmm_runtime::trace::EventKind::Fault {
            reason, stopped, ..
        } => Some((reason.clone(), *stopped)),
        _ => None,
    })
}

/// A reader of the files a robot file refers to, relative to its folder (as `wmm check` reads
/// them).
pub fn read_beside(path: &Path) -> impl FnMut(&str) -> Result<String, String> + use<> {
    let dir = path.parent().expect("a folder").to_path_buf();
    move |rel: &str| std::fs::read_to_string(dir.join(rel)).map_err(|e| e.to_string())
}

/// The timeline lines of a run's safety events and faults.
pub fn safety_lines(s: &RunSummary) -> Vec<String> {
    s.events
        .iter()
        .filter(|e| {
            matches!(
                e.kind,
                wmm_runtime::trace::EventKind::Safety { .. }
                    | wmm_runtime::trace::EventKind::Fault { .. }
            )
        })
        .map(wmm_runtime::trace::timeline::event_line)
        .collect()
}

/// How long a run stayed in `state` from first entering it until it first left, s (0 if it
/// never entered it).
pub fn state_span(samples: &[Sample], state: &str) -> f64 {
    let Some(i) = samples.iter().position(|s| s.state == state) else {
        return 0.0;
    };
    let last = samples[i..]
        .iter()
        .take_while(|s| s.state == state)
        .last()
        .map_or(samples[i].t, |s| s.t);
    last - samples[i].t
}

/// The largest contact force within `window` seconds of entering `state` (the impact), N:
/// what the controller read (`force`) and the true one at the simulation rate (`force_peak`);
/// NaN if the run never entered the state.
pub fn impact_peaks(samples: &[Sample], state: &str, window: f64) -> (f64, f64) {
    let Some(t0) = samples.iter().find(|s| s.state == state).map(|s| s.t) else {
        return (f64::NAN, f64::NAN);
    };
    let norm = |f: &[f64]| f.iter().map(|x| x * x).sum::<f64>().sqrt();
    let within = || {
        samples
            .iter()
            .filter(move |s| s.t >= t0 - 1e-9 && s.t <= t0 + window)
    };
    (
        within().map(|s| norm(&s.force)).fold(0.0, f64::max),
        within().map(|s| norm(&s.force_peak)).fold(0.0, f64::max),
    )
}

/// The impact's own peak after entering `state`: the largest true contact force (`force_peak`)
/// until the force first falls below half of it (the tool's first rebound), within `window`
/// seconds; N, NaN if the run never entered the state. Where the impact is light (below the
/// set-point) the largest force of [`impact_peaks`] may be the force loop's later overshoot.
pub fn first_peak(samples: &[Sample], state: &str, window: f64) -> f64 {
    let Some(t0) = samples.iter().find(|s| s.state == state).map(|s| s.t) else {
        return f64::NAN;
    };
    let mut peak = 0.0f64;
    for s in samples
        .iter()
        .filter(|s| s.t >= t0 - 1e-9 && s.t <= t0 + window)
    {
        let f = s.force_peak.iter().map(|x| x * x).sum::<f64>().sqrt();
        if f < 0.5 * peak {
            break;
        }
        peak = peak.max(f);
    }
    peak
}

/// How many of a mission's operational coordinates are positions (2 in the plane, 3 else).
fn linear_rows(mission: &wmm_lang::ir::Mission) -> usize {
    use wmm_lang::ir::Operational;
    match mission.operational {
        Operational::Planar => 2,
        Operational::Position | Operational::PositionYaw | Operational::Pose => 3,
    }
}

/// Whether `state` is a task of `mission` that pushes.
fn pushes(mission: &wmm_lang::ir::Mission, state: &str) -> bool {
    use wmm_lang::ir::StateKind;
    mission
        .states
        .iter()
        .any(|s| s.name == state && matches!(&s.kind, StateKind::Task(t) if t.push.is_some()))
}

/// A vector's Euclidean norm.
fn norm(v: &[f64]) -> f64 {
    v.iter().map(|x| x * x).sum::<f64>().sqrt()
}

/// The end-effector's speed against the speed the controller asks for, averaged over windows
/// of `window_s` (at least a tick) that end at each tick: the tool's displacement over the
/// window, and the mean of the asked velocity ξ̇* + k_p e (k_p = 4), over the tracking tasks of
/// a run (no `push`), away from contact (no force on the tool within the window). Averaging
/// takes out the odometry's jitter (a tenth of a millimetre a tick is 1 cm/s at 10 ms), which
/// dominates a tick's finite difference at a few cm/s. With each, the drives' lag allowance:
/// [`DRIVE_LAG_S`] times the asked velocity's largest rate of change over the window and the
/// one before (a velocity loop lags a decelerating set-point by its rate times the loop's
/// time constant, so the tool is faster than asked by that much).
pub fn windowed_speeds(
    mission: &wmm_lang::ir::Mission,
    samples: &[Sample],
    window_s: f64,
) -> Vec<WindowSpeed> {
    let (linear, pushes) = (linear_rows(mission), |state: &str| pushes(mission, state));
    let asked = |s: &Sample, k: usize| s.xi_dot_ref[k] + 4.0 * s.error[k];
    let mut out = Vec::new();
    if samples.len() < 2 {
        return out;
    }
    let dt = samples[1].t - samples[0].t;
    let n = ((window_s / dt).round() as usize).max(1);
    for i in n..samples.len() {
        let (w, b) = (&samples[i - n..=i], &samples[i]);
        if pushes(&b.state) || w.iter().any(|s| s.state != b.state || norm(&s.force) > 0.5) {
            continue;
        }
        let span = b.t - w[0].t;
        let real: Vec<f64> = (0..linear).map(|k| (b.xi[k] - w[0].xi[k]) / span).collect();
        let mean: Vec<f64> = (0..linear)
            .map(|k| w[1..].iter().map(|s| asked(s, k)).sum::<f64>() / n as f64)
            .collect();
        let rate = samples[i.saturating_sub(2 * n).max(1)..=i]
            .windows(2)
            .map(|p| {
                let d: Vec<f64> = (0..linear)
                    .map(|k| asked(&p[1], k) - asked(&p[0], k))
                    .collect();
                norm(&d) / (p[1].t - p[0].t)
            })
            .fold(0.0, f64::max);
        out.push(WindowSpeed {
            t: b.t,
            state: b.state.clone(),
            real: norm(&real),
            asked: norm(&mean),
            lag: DRIVE_LAG_S * rate,
        });
    }
    out
}

/// The time constant of the simulator's velocity loops (bandwidth 50 s⁻¹), s.
pub const DRIVE_LAG_S: f64 = 0.02;

/// One window of [`windowed_speeds`]: its end, its task, the tool's speed, the asked speed and
/// the drives' lag allowance, m/s.
#[derive(Debug, Clone, PartialEq)]
pub struct WindowSpeed {
    pub t: f64,
    pub state: String,
    pub real: f64,
    pub asked: f64,
    pub lag: f64,
}

/// The end-effector's speed against the speed the controller asks for: over the tracking tasks
/// of a run (no `push`), away from contact (no force on the tool for 0.1 s), at the ticks where
/// the set-point moves at `min_speed` m/s or more, the tool's speed (its position's finite
/// difference over the tick), less the drives' lag of the set-point's rate of change over the
/// tick ([`DRIVE_LAG_S`] times it: braking at 4 m/s², the loops are 8 cm/s behind), over
/// |ξ̇* + k_p e| (k_p = 4, the operational gain), the adapted set-point with its feedback.
/// Every such tick's ratio, with its time and state.
pub fn speed_over_asked(
    mission: &wmm_lang::ir::Mission,
    samples: &[Sample],
    min_speed: f64,
) -> Vec<(f64, f64, String)> {
    let (linear, pushes) = (linear_rows(mission), |state: &str| pushes(mission, state));
    let mut contact_at = f64::NEG_INFINITY;
    let mut out = Vec::new();
    for w in samples.windows(2) {
        let (a, b) = (&w[0], &w[1]);
        if norm(&b.force) > 0.5 || norm(&a.force) > 0.5 {
            contact_at = b.t;
        }
        if a.state != b.state
            || pushes(&b.state)
            || b.t - contact_at < 0.1
            || norm(&b.xi_dot_ref[..linear]) < min_speed
        {
            continue;
        }
        let dt = b.t - a.t;
        let real: Vec<f64> = (0..linear).map(|k| (b.xi[k] - a.xi[k]) / dt).collect();
        let asked: Vec<f64> = (0..linear)
            .map(|k| b.xi_dot_ref[k] + 4.0 * b.error[k])
            .collect();
        // The drives lag a decelerating set-point by its rate times their time constant.
        let rate: Vec<f64> = (0..linear)
            .map(|k| (b.xi_dot_ref[k] - a.xi_dot_ref[k]) / dt)
            .collect();
        let lag = DRIVE_LAG_S * norm(&rate);
        out.push(((norm(&real) - lag) / norm(&asked), b.t, b.state.clone()));
    }
    out
}
