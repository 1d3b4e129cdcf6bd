//! The fuzz targets: what each one feeds its input to and what must hold of the answer. A
//! target returns a signature of what the input did (which diagnostics, which error) so that
//! the runner keeps inputs that do something new, or the property that failed.

use std::{
    collections::{BTreeMap, hash_map::DefaultHasher},
    hash::{Hash, Hasher},
    path::{Path, PathBuf},
};

use wmm_lang::Diagnostic;
use wmm_runtime::{
    Wmm,
    backend::{
        guard::Guard,
        remote::{self, Message, Mode, Num, Observation},
    },
    dynamics::Tree,
    files::{input, project, scene},
};

/// What a target makes of one input: a signature, or the property that does not hold.
pub type Outcome = Result<u64, String>;

/// One target: its name, its seeds and tokens, the largest input it is given, and its test.
#[derive(Debug)]
pub struct Target {
    pub name: &'static str,
    pub about: &'static str,
    pub seeds: Vec<Vec<u8>>,
    pub max_len: usize,
    pub run: fn(&Files, &[u8]) -> Outcome,
}

/// The repository's files the targets read (seeds, and what a mission or robot file refers to),
/// loaded once.
#[derive(Debug)]
pub struct Files {
    /// By file name: the example robots, scenes, URDFs and inputs.
    by_name: BTreeMap<String, String>,
    /// Robot files that read an arm from a URDF (the `urdf` target's hosts).
    hosts: Vec<String>,
    /// A robot for the protocol target: the paper's unicycle with a 2R arm.
    model: Wmm,
}

/// The repository's root (the fuzz crate is one of its members).
pub fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .parent()
        .map_or_else(|| PathBuf::from("."), Path::to_path_buf)
}

/// The files of `folder` (relative to the root) whose name ends with `ext`, sorted.
fn listed(folder: &str, ext: &str) -> Vec<PathBuf> {
    let mut out: Vec<PathBuf> = std::fs::read_dir(root().join(folder))
        .map(|d| {
            d.filter_map(|e| e.ok().map(|e| e.path()))
                .filter(|p| p.to_string_lossy().ends_with(ext))
                .collect()
        })
        .unwrap_or_default();
    out.sort();
    out
}

fn read_all(paths: &[PathBuf]) -> Vec<Vec<u8>> {
    paths.iter().filter_map(|p| std::fs::read(p).ok()).collect()
}

fn file_name(p: &Path) -> String {
    p.file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default()
}

impl Files {
    pub fn load() -> Result<Files, String> {
        let mut by_name = BTreeMap::new();
        for (folder, ext) in [
            ("examples/robots", ".ron"),
            ("examples/robots", ".urdf"),
            ("examples/scenes", ".ron"),
            ("examples/inputs", ".csv"),
        ] {
            for p in listed(folder, ext) {
                let text =
                    std::fs::read_to_string(&p).map_err(|e| format!("{}: {e}", p.display()))?;
                by_name.insert(file_name(&p), text);
            }
        }
        let mut hosts: Vec<String> = by_name
            .iter()
            .filter(|(name, text)| name.ends_with(".ron") && text.contains(".urdf\""))
            .map(|(_, text)| text.clone())
            .collect();
        if let Ok(t) = std::fs::read_to_string(root().join("tests/bad_urdf/robot.ron")) {
            hosts.push(t);
        }
        let robot = by_name
            .get("unicycle_2r.ron")
            .ok_or("examples/robots/unicycle_2r.ron is missing")?;
        let model = wmm_runtime::files::robot::load(robot)
            .map_err(|_| "examples/robots/unicycle_2r.ron does not load".to_string())?;
        if hosts.is_empty() {
            return Err("no example robot file reads a URDF".into());
        }
        Ok(Files {
            by_name,
            hosts,
            model,
        })
    }

    /// A mission's or robot file's reader: every reference resolves to the example file of
    /// that name, or to a default of its kind, so that the checks against robot and scene run.
    fn read(&self, path: &Path) -> Result<String, String> {
        let name = file_name(path);
        if let Some(text) = self.by_name.get(&name) {
            return Ok(text.clone());
        }
        let default = match path.extension().and_then(|e| e.to_str()) {
            Some("urdf") => "arm_6r.urdf",
            Some("csv") => "joystick.csv",
            Some("ron") if name.contains("scene") => "lab.ron",
            Some("ron") => "unicycle_2r.ron",
            _ => return Err("no such file".into()),
        };
        self.by_name
            .get(default)
            .cloned()
            .ok_or_else(|| "no such file".into())
    }
}

/// Every target, with its seeds read from the repository.
pub fn all(files: &Files) -> Vec<Target> {
    let missions = [
        listed("missions", ".wmm"),
        listed("examples/language", ".wmm"),
        listed("tests/bad", ".wmm"),
        listed("tests/cases", ".wmm"),
    ]
    .concat();
    let robots = [
        listed("examples/robots", ".ron"),
        listed("tests/bad_robots", ".ron"),
    ]
    .concat();
    let scenes = [
        listed("examples/scenes", ".ron"),
        listed("tests/bad_scenes", ".ron"),
    ]
    .concat();
    let urdfs = [
        listed("examples/robots", ".urdf"),
        listed("tests/fixtures", ".urdf"),
        listed("tests/bad_urdf", ".urdf"),
    ]
    .concat();
    let inputs = [
        listed("examples/inputs", ".csv"),
        listed("tests/bad_inputs", ".csv"),
    ]
    .concat();
    // A URDF input is the index of its host robot file (one byte) then the URDF.
    let urdf_seeds = read_all(&urdfs)
        .into_iter()
        .flat_map(|u| {
            (0..files.hosts.len()).map(move |h| {
                let mut s = vec![h as u8];
                s.extend_from_slice(&u);
                s
            })
        })
        .collect();
    vec![
        Target {
            name: "mission",
            about: "parse, check, lower (with the robot, scene and inputs it names), render; \
                    fmt idempotent and meaning-preserving",
            seeds: read_all(&missions),
            max_len: 1 << 15,
            run: mission,
        },
        Target {
            name: "robot",
            about: "robot file (RON, and the URDF it names) to a model; a model's kinematics and \
                    inertia finite at home",
            seeds: read_all(&robots),
            max_len: 1 << 15,
            run: robot,
        },
        Target {
            name: "scene",
            about: "scene file (RON); a scene's surfaces give finite distances",
            seeds: read_all(&scenes),
            max_len: 1 << 15,
            run: scene,
        },
        Target {
            name: "urdf",
            about: "URDF arm through a robot file that reads it; the model finite at home",
            seeds: urdf_seeds,
            max_len: 1 << 16,
            run: urdf,
        },
        Target {
            name: "csv",
            about: "recorded operator input (CSV); an input gives finite velocities",
            seeds: read_all(&inputs),
            max_len: 1 << 15,
            run: csv,
        },
        Target {
            name: "protocol",
            about: "a frame of the robot protocol decoded; a message re-encodes to itself; an \
                    observation that passes the client's checks is finite",
            seeds: protocol_seeds(&files.model),
            max_len: 1 << 12,
            run: protocol,
        },
    ]
}

fn signature(parts: impl Hash) -> u64 {
    let mut h = DefaultHasher::new();
    parts.hash(&mut h);
    h.finish()
}

/// What distinguishes one failure from another: the diagnostics' codes and the words of the
/// first message (without its numbers), so that the runner keeps an input that fails anew.
fn failure(diagnostics: &[Diagnostic]) -> u64 {
    let words: String = diagnostics
        .first()
        .map(|d| {
            d.message
                .chars()
                .filter(|c| !c.is_ascii_digit())
                .take(40)
                .collect()
        })
        .unwrap_or_default();
    signature((codes(diagnostics), words))
}

fn codes(diagnostics: &[Diagnostic]) -> Vec<&'static str> {
    let mut c: Vec<&'static str> = diagnostics.iter().map(|d| d.code).collect();
    c.sort_unstable();
    c.dedup();
    c
}

/// Every label inside its source, and the diagnostics render.
fn rendered(diagnostics: &[Diagnostic], src: &str) -> Result<(), String> {
    for d in diagnostics {
        for l in &d.labels {
            if l.span.start > l.span.end || l.span.end > src.len() {
                return Err(format!(
                    "{}: label {:?} outside {} bytes",
                    d.code,
                    l.span,
                    src.len()
                ));
            }
        }
    }
    let _ = wmm_lang::render(diagnostics, "fuzz", src);
    Ok(())
}

fn codes_of(reports: &[project::FileReport]) -> Vec<Vec<&'static str>> {
    reports.iter().map(|r| codes(&r.diagnostics)).collect()
}

fn mission(files: &Files, input: &[u8]) -> Outcome {
    let src = String::from_utf8_lossy(input);
    let loaded = project::load(
        Path::new("missions/fuzz.wmm"),
        src.to_string(),
        &[],
        &mut |p: &Path| files.read(p),
    );
    for r in &loaded.reports {
        rendered(&r.diagnostics, &r.src)?;
    }
    // `wmm check`'s loader says the same, without lowering.
    let checked = project::check(
        Path::new("missions/fuzz.wmm"),
        src.to_string(),
        &[],
        &mut |p: &Path| files.read(p),
    );
    if checked.outline != loaded.outline || codes_of(&checked.reports) != codes_of(&loaded.reports)
    {
        return Err("`check` and `load` disagree".into());
    }
    let compiled = wmm_lang::compile(&src);
    rendered(&compiled.diagnostics, &src)?;
    if let Ok(once) = wmm_lang::fmt::format(&src) {
        let twice = wmm_lang::fmt::format(&once)
            .map_err(|d| format!("fmt's output does not format again: {:?}", d.first()))?;
        if twice != once {
            return Err("fmt is not idempotent".into());
        }
        let again = wmm_lang::compile(&once);
        if format!("{:?}", again.mission) != format!("{:?}", compiled.mission) {
            return Err("fmt changed the lowered mission".into());
        }
        if codes(&again.diagnostics) != codes(&compiled.diagnostics) {
            return Err(format!(
                "fmt changed the diagnostics: {:?} then {:?}",
                codes(&compiled.diagnostics),
                codes(&again.diagnostics)
            ));
        }
    }
    let all: Vec<&Diagnostic> = loaded.reports.iter().flat_map(|r| &r.diagnostics).collect();
    Ok(signature((
        loaded.project.is_some(),
        all.iter()
            .map(|d| d.code)
            .collect::<std::collections::BTreeSet<_>>(),
    )))
}

/// A model that loaded: its tool pose, Jacobian and joint-space inertia at home are finite.
fn finite_at_home(model: &Wmm) -> Result<(), String> {
    let home = &model.home;
    let pose = model.ee_pose(home);
    if !pose.translation.vector.iter().all(|x| x.is_finite()) {
        return Err(format!(
            "tool position {:?} at home",
            pose.translation.vector
        ));
    }
    if !model.jacobian(home).iter().all(|x| x.is_finite()) {
        return Err("a Jacobian entry at home is not finite".into());
    }
    let inertia = Tree::whole(model).inertia_q(home);
    if !inertia.iter().all(|x| x.is_finite()) {
        return Err("an inertia entry at home is not finite".into());
    }
    Ok(())
}

fn load_robot(files: &Files, path: &str, src: &str, urdf: Option<&str>) -> Outcome {
    let read = &mut |p: &Path| match urdf {
        Some(u) if p.extension().is_some_and(|e| e == "urdf") => Ok(u.to_string()),
        _ => files.read(p),
    };
    match project::load_robot(Path::new(path), src, read) {
        Ok(model) => {
            finite_at_home(&model)?;
            Ok(signature(("ok", model.n(), model.ndof())))
        }
        Err(report) => {
            rendered(&report.diagnostics, &report.src)?;
            Ok(failure(&report.diagnostics))
        }
    }
}

fn robot(files: &Files, input: &[u8]) -> Outcome {
    load_robot(
        files,
        "examples/robots/fuzz.ron",
        &String::from_utf8_lossy(input),
        None,
    )
}

fn urdf(files: &Files, input: &[u8]) -> Outcome {
    let Some((&host, urdf)) = input.split_first() else {
        return Ok(0);
    };
    let host = &files.hosts[host as usize % files.hosts.len()];
    let urdf = String::from_utf8_lossy(urdf);
    load_robot(files, "examples/robots/host.ron", host, Some(&urdf))
}

fn scene(_: &Files, input: &[u8]) -> Outcome {
    let src = String::from_utf8_lossy(input);
    match scene::load(&src) {
        Ok(s) => {
            let p = nalgebra::Vector3::new(0.3, -0.2, 0.5);
            for surface in &s.surfaces {
                if !surface.signed_distance(&p).is_finite() {
                    return Err(format!("surface `{}`: distance not finite", surface.name));
                }
            }
            Ok(signature(("ok", s.surfaces.len(), s.obstacles.len())))
        }
        Err(d) => {
            rendered(&d, &src)?;
            Ok(failure(&d))
        }
    }
}

fn csv(_: &Files, input: &[u8]) -> Outcome {
    let src = String::from_utf8_lossy(input);
    match input::load(&src) {
        Ok(i) => {
            let end = i.end();
            for t in [-1.0, 0.0, 0.5 * end, end, end + 1.0] {
                if !i.at(t).iter().all(|v| v.is_finite()) {
                    return Err(format!("the velocity at {t} s is not finite"));
                }
            }
            Ok(signature("ok"))
        }
        Err(d) => {
            rendered(&d, &src)?;
            Ok(failure(&d))
        }
    }
}

/// One frame of each message, for the unicycle with its 2R arm.
fn protocol_seeds(model: &Wmm) -> Vec<Vec<u8>> {
    let nums = |v: &[f64]| v.iter().map(|&x| Num(x)).collect::<Vec<_>>();
    let obs = Observation {
        seq: 3,
        stamp_s: Num(0.03),
        q: nums(&model.home),
        u: nums(&vec![0.1; model.ndof()]),
        odometry: [Num(0.0), Num(0.0), Num(0.0)],
        wrench: Some([Num(1.0), Num(0.0), Num(-2.0), Num(0.0), Num(0.0), Num(0.0)]),
        signals: [("deadman".to_string(), Num(1.0))].into(),
    };
    let messages = [
        Message::Hello {
            protocol: remote::PROTOCOL_VERSION,
            client: "wmm".into(),
        },
        Message::Welcome {
            protocol: remote::PROTOCOL_VERSION,
            robot: model.name.clone(),
            n: model.n(),
            ndof: model.ndof(),
            force_sensor: true,
            signals: vec!["deadman".into()],
            watchdog_s: 0.5,
        },
        Message::Observe { seq: 1 },
        Message::Command {
            seq: 2,
            mode: Mode::Velocity,
            values: nums(&vec![0.2; model.ndof()]),
            dt_s: 0.01,
        },
        Message::Command {
            seq: 2,
            mode: Mode::Torque,
            values: nums(&[1.0, f64::NAN]),
            dt_s: 0.01,
        },
        Message::Observation(obs),
        Message::Stop { seq: 4 },
        Message::Stopped { seq: 4 },
        Message::Error {
            reason: "busy".into(),
        },
    ];
    messages
        .iter()
        .filter_map(|m| remote::encode(m).ok())
        .collect()
}

fn protocol(files: &Files, input: &[u8]) -> Outcome {
    // Most mutations leave the length prefix stale: mend it three times in four, so that the
    // body reaches the JSON decoder.
    let mut frame = input.to_vec();
    if frame.len() >= 4 && frame[0] % 4 != 0 {
        let n = (frame.len() - 4) as u32;
        frame[..4].copy_from_slice(&n.to_be_bytes());
    }
    let msg = match remote::decode(&frame) {
        Ok(m) => m,
        Err(e) => {
            return Ok(signature(
                format!("{e}").chars().take(24).collect::<String>(),
            ));
        }
    };
    if let Ok(again) = remote::encode(&msg) {
        let back = remote::decode(&again).map_err(|e| format!("a re-encoded {msg:?}: {e}"))?;
        if format!("{back:?}") != format!("{msg:?}") {
            return Err(format!("re-encoding changed {msg:?} into {back:?}"));
        }
    }
    if let Message::Observation(obs) = &msg {
        let guard = Guard::new(&files.model);
        let (mut q, mut u) = (vec![0.0; files.model.n()], vec![0.0; files.model.ndof()]);
        let last = obs.stamp_s.0 - 0.01;
        if remote::check_observation(&guard, obs, (obs.seq, last), &mut q, &mut u).is_ok()
            && !(q.iter().chain(&u).all(|x| x.is_finite())
                && obs.odometry.iter().all(|x| x.0.is_finite()))
        {
            return Err("an observation with a non-finite value passed the checks".into());
        }
    }
    Ok(signature(remote::kind(&msg)))
}
