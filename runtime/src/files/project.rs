//! A mission with everything it refers to: compiled, its robot and scene loaded, and checked
//! against them. Files are read through a caller's function (this crate opens none), so the CLI
//! and the tests load a mission the same way.

// Reads what a user or a robot wrote: no index or slice that could be out of range or off a
// character boundary.
#![cfg_attr(not(test), deny(clippy::indexing_slicing, clippy::string_slice))]

use std::{
    collections::BTreeMap,
    path::{Path, PathBuf},
};

use wmm_lang::{
    Diagnostic,
    facts::{Facts, RobotFacts, SceneFacts},
    ir,
};

use super::{
    codes,
    input::{self, Input},
    robot::{self, LoadError},
    scene::{self, Scene},
};
use crate::Wmm;

/// The diagnostics about one file, with its text to render them.
#[derive(Debug, Clone)]
pub struct FileReport {
    /// The file's path as the user gave it (or as joined from the mission's folder).
    pub name: String,
    pub src: String,
    pub diagnostics: Vec<Diagnostic>,
}

/// A mission ready to run.
#[derive(Debug, Clone)]
pub struct Project {
    pub mission: ir::Mission,
    pub model: Wmm,
    pub scene: Option<Scene>,
    pub robot_path: PathBuf,
    pub scene_path: Option<PathBuf>,
    /// The recorded inputs of the `teleop` tasks, by the file name the mission writes.
    pub inputs: BTreeMap<String, Input>,
}

/// What loading found: the project when nothing is in error, and every file's diagnostics
/// (warnings too), the mission's first.
#[derive(Debug, Clone)]
pub struct Loaded {
    pub project: Option<Project>,
    pub reports: Vec<FileReport>,
    /// What `wmm check` says of a mission without error: set by [`load`] and [`check`] alike.
    pub outline: Option<Outline>,
    /// What the checks knew of the robot and the scene (`None` where they did not load): what
    /// an editor's hover and completion offer.
    pub robot: Option<RobotFacts>,
    pub scene: Option<SceneFacts>,
}

/// A mission without error, in a line: its name, its states, its robot.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Outline {
    pub mission: String,
    pub tasks: usize,
    pub finals: usize,
    pub robot: String,
    /// The robot's generalised coordinates and its control inputs.
    pub n: usize,
    pub ndof: usize,
}

impl Loaded {
    pub fn errors(&self) -> usize {
        self.count(true)
    }

    pub fn warnings(&self) -> usize {
        self.count(false)
    }

    fn count(&self, errors: bool) -> usize {
        self.reports
            .iter()
            .flat_map(|r| &r.diagnostics)
            .filter(|d| d.is_error() == errors)
            .count()
    }
}

/// A file's text, or why it cannot be had (for the diagnostic).
pub type Reader<'a> = dyn FnMut(&Path) -> Result<String, String> + 'a;

/// Compiles the mission `src` (read from `path`) with `overrides`, loads its robot and scene
/// relative to it through `read`, and checks the mission against them. The mission's text ends
/// in its report (the first).
pub fn load(
    path: &Path,
    src: String,
    overrides: &[(String, String)],
    read: &mut Reader<'_>,
) -> Loaded {
    gather(path, src, overrides, read, true)
}

/// [`load`] without lowering the mission: every diagnostic and the [`Outline`], no
/// [`Project`] (what `wmm check` needs, in half the memory of a large mission).
pub fn check(
    path: &Path,
    src: String,
    overrides: &[(String, String)],
    read: &mut Reader<'_>,
) -> Loaded {
    gather(path, src, overrides, read, false)
}

/// Above this size `wmm check` checks a mission a task at a time
/// ([`wmm_lang::check_by_tasks`]: the same diagnostics in memory that does not grow with the
/// tasks, for one more parse of each task); below it, the whole syntax tree is kept (faster).
pub const BY_TASKS_ABOVE: usize = 8 << 20;

/// [`check`] a task at a time, whatever the mission's size (what [`check`] does above
/// [`BY_TASKS_ABOVE`]).
pub fn check_by_tasks(
    path: &Path,
    src: String,
    overrides: &[(String, String)],
    read: &mut Reader<'_>,
) -> Loaded {
    gather_in(path, src, overrides, read, false, true)
}

fn gather(
    path: &Path,
    src: String,
    overrides: &[(String, String)],
    read: &mut Reader<'_>,
    lower: bool,
) -> Loaded {
    let by_tasks = !lower && src.len() > BY_TASKS_ABOVE;
    gather_in(path, src, overrides, read, lower, by_tasks)
}

/// The mission compiled whole, or checked a task at a time.
enum Lang<'s> {
    Whole(Box<wmm_lang::Compiled>),
    ByTasks(Box<wmm_lang::ByTasks<'s>>),
}

fn gather_in(
    path: &Path,
    src: String,
    overrides: &[(String, String)],
    read: &mut Reader<'_>,
    lower: bool,
    by_tasks: bool,
) -> Loaded {
    let dir = path.parent().unwrap_or(Path::new(".")).to_path_buf();
    let lang = if by_tasks {
        Lang::ByTasks(Box::new(wmm_lang::check_by_tasks(&src, overrides)))
    } else {
        Lang::Whole(Box::new(wmm_lang::check(&src, overrides)))
    };
    let refs = match &lang {
        Lang::Whole(c) => c.references.clone(),
        Lang::ByTasks(b) => b.references().clone(),
    };
    let mut load_diags = Vec::new();
    let mut reports = Vec::new();
    let mut model = None;
    let mut robot_path = PathBuf::new();
    if let Some(r) = &refs.robot {
        robot_path = dir.join(&r.path);
        match read(&robot_path) {
            Err(e) => load_diags.push(codes::check::robot_not_found(&robot_path, &e, r.span)),
            Ok(text) => match load_robot(&robot_path, &text, read) {
                Ok(m) => model = Some(m),
                Err(report) => reports.push(report),
            },
        }
    }
    let mut scene = None;
    let mut scene_path = None;
    if let Some(s) = &refs.scene {
        let p = dir.join(&s.path);
        match read(&p) {
            Err(e) => load_diags.push(codes::check::scene_not_found(&p, &e, s.span)),
            Ok(text) => match scene::load(&text) {
                Ok(sc) => scene = Some(sc),
                Err(diagnostics) => reports.push(FileReport {
                    name: p.display().to_string(),
                    src: text,
                    diagnostics,
                }),
            },
        }
        scene_path = Some(p);
    }
    let robot_facts = model.as_ref().map(robot_facts);
    let scene_facts = scene.as_ref().map(|s: &Scene| SceneFacts {
        surfaces: s.surfaces.iter().map(|x| x.name.clone()).collect(),
    });
    let (mission_diags, fact_diags, input_refs, outline, compiled) = {
        let mut exists = |rel: &str| read(&dir.join(rel)).is_ok();
        let mut facts = Facts {
            robot: robot_facts.clone(),
            scene: scene_facts.clone(),
            exists: &mut exists,
        };
        match lang {
            Lang::Whole(mut c) => {
                let f = wmm_lang::facts::check(&c, &mut facts);
                let outline = c
                    .outline()
                    .map(|(name, tasks, finals)| (name.to_string(), tasks, finals));
                let inputs = std::mem::take(&mut c.references.inputs);
                (
                    std::mem::take(&mut c.diagnostics),
                    f,
                    inputs,
                    outline,
                    Some(c),
                )
            }
            Lang::ByTasks(b) => {
                let r = b.finish(&mut facts);
                (r.diagnostics, r.facts, r.inputs, r.outline, None)
            }
        }
    };
    let mut inputs = BTreeMap::new();
    for r in &input_refs {
        let rel = r.path.as_str();
        if inputs.contains_key(rel) {
            continue;
        }
        let p = dir.join(rel);
        // A file that cannot be read is reported by the checks (`input_not_found`).
        if let Ok(text) = read(&p) {
            match input::load(&text) {
                Ok(i) => {
                    inputs.insert(rel.to_string(), i);
                }
                Err(diagnostics) => reports.push(FileReport {
                    name: p.display().to_string(),
                    src: text,
                    diagnostics,
                }),
            }
        }
    }
    // In this order before sorting (the order of diagnostics at one place): the compilation's,
    // the files', the checks against the robot and the scene.
    let mut mission_diags = mission_diags;
    mission_diags.extend(load_diags);
    mission_diags.extend(fact_diags);
    mission_diags.sort_by_key(|d| d.labels.first().map_or(0, |l| l.span.start));
    let ok = !wmm_lang::diag::has_errors(&mission_diags) && reports.is_empty();
    // The checks against the robot may have found errors the compilation did not.
    let outline = match (ok, outline, &model) {
        (true, Some((mission, tasks, finals)), Some(model)) => Some(Outline {
            mission,
            tasks,
            finals,
            robot: model.name.clone(),
            n: model.n(),
            ndof: model.ndof(),
        }),
        _ => None,
    };
    let project = match (outline.is_some() && lower, model, compiled) {
        (true, Some(model), Some(compiled)) => Some(Project {
            mission: compiled.lower(),
            model,
            scene,
            robot_path,
            scene_path,
            inputs,
        }),
        _ => None,
    };
    reports.insert(
        0,
        FileReport {
            name: path.display().to_string(),
            src,
            diagnostics: mission_diags,
        },
    );
    Loaded {
        project,
        reports,
        outline,
        robot: robot_facts,
        scene: scene_facts,
    }
}

/// Loads a robot file, reading the files it refers to relative to its folder; a bad one gives
/// the report of the file at fault (the robot file, or its URDF).
pub fn load_robot(path: &Path, src: &str, read: &mut Reader<'_>) -> Result<Wmm, FileReport> {
    let dir = path.parent().unwrap_or(Path::new(".")).to_path_buf();
    let mut read_rel = |rel: &str| read(&dir.join(rel));
    robot::load_with(src, &mut read_rel).map_err(|e| match e {
        LoadError::Robot(diagnostics) => FileReport {
            name: path.display().to_string(),
            src: src.to_string(),
            diagnostics,
        },
        LoadError::Urdf {
            path: rel,
            src,
            diagnostics,
        } => FileReport {
            name: dir.join(rel).display().to_string(),
            src,
            diagnostics,
        },
    })
}

/// The facts of `model` the mission checks use.
pub fn robot_facts(model: &Wmm) -> RobotFacts {
    RobotFacts {
        name: model.name.clone(),
        joints: (0..model.n_arm())
            .map(|k| model.arm_joint(k).name.clone())
            .collect(),
        ranges: (0..model.n_arm())
            .map(|k| {
                let l = model.arm_limits(k);
                wmm_lang::facts::JointRange {
                    lower: l.lower,
                    upper: l.upper,
                    velocity: l.velocity,
                    effort: l.effort,
                    prismatic: model.arm_joint(k).kind == crate::model::JointKind::Prismatic,
                }
            })
            .collect(),
        unlimited: (0..model.n_arm())
            .filter(|&k| {
                let l = model.arm_limits(k);
                !(l.upper - l.lower).is_finite()
            })
            .map(|k| model.arm_joint(k).name.clone())
            .collect(),
        inputs: model.ndof(),
        delta_mob: model.delta_mob(),
        ranks: wmm_lang::ir::Operational::ALL.map(|op| model.operational_rank(op)),
        tool_x_elevation_deg: {
            let x = model.ee_pose(&model.home).rotation * nalgebra::Vector3::x();
            x.z.clamp(-1.0, 1.0).asin().abs().to_degrees()
        },
        max_tool_speed: model.max_tool_speed(),
        force_sensor: model.sensors.force,
        friction: model.ground.mu.iter().any(Option::is_some),
        home_tip_margin: crate::dynamics::stability::margin_at_rest(
            model,
            &crate::dynamics::Tree::whole(model),
            &model.home,
        ),
        signals: model.sensors.signals.clone(),
        holding: holding(model),
    }
}

/// The arm's torques against gravity at home without a payload, and the tool's Jacobian and
/// rotation there ([`wmm_lang::facts::Holding`]).
fn holding(model: &Wmm) -> wmm_lang::facts::Holding {
    let mut tree = crate::dynamics::Tree::whole(model);
    tree.set_payload(model, None);
    let zero = vec![0.0; model.n()];
    let tau = tree.rnea_q(&model.home, &zero, &zero);
    let j = model.jacobian(&model.home);
    let r = model
        .ee_pose(&model.home)
        .rotation
        .to_rotation_matrix()
        .into_inner();
    wmm_lang::facts::Holding {
        gravity: tau.iter().take(model.n_arm()).copied().collect(),
        jacobian: j
            .column_iter()
            .take(model.n_arm())
            .map(|c| {
                let mut col = [0.0; 6];
                for (x, v) in col.iter_mut().zip(c.iter()) {
                    *x = *v;
                }
                col
            })
            .collect(),
        tool_rotation: [
            [r.m11, r.m12, r.m13],
            [r.m21, r.m22, r.m23],
            [r.m31, r.m32, r.m33],
        ],
    }
}

#[cfg(test)]
mod tests {
    /// What the checker's facts say a payload asks of each arm coordinate at home is the
    /// gravity torque of the whole body's dynamics with the payload on its last link, on every
    /// example robot, for three payloads (at the tool point and off it).
    #[test]
    fn the_holding_torques_are_the_dynamics_with_the_payload() {
        for (path, m) in crate::files::robot::example_robots() {
            let h = super::holding(&m);
            let zero = vec![0.0; m.n()];
            for (mass, com) in [
                (2.0, [0.0, 0.0, 0.0]),
                (5.0, [0.03, -0.02, 0.05]),
                (0.5, [0.0, 0.1, 0.0]),
            ] {
                let mut tree = crate::dynamics::Tree::whole(&m);
                let body = crate::model::Body {
                    mass,
                    com: nalgebra::Vector3::from(com),
                    inertia: nalgebra::Matrix3::zeros(),
                };
                tree.set_payload(&m, Some(&body));
                let want = tree.rnea_q(&m.home, &zero, &zero);
                for (k, got) in h.torques(mass, com).enumerate() {
                    assert!(
                        (got - want[k]).abs() < 1e-9 * (1.0 + want[k].abs()),
                        "{}: coordinate {k}: {got} vs {}",
                        path.display(),
                        want[k]
                    );
                }
            }
        }
    }
}
