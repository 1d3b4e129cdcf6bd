//! The robot description file (RON): plain data as a user writes it, and its validation into a
//! [`Wmm`] model. Unknown fields, missing fields and inconsistent values get a located
//! diagnostic.

// Reads what a user or a robot wrote: no index or slice that could be out of range or off a
// character boundary.
#![cfg_attr(not(test), deny(clippy::indexing_slicing, clippy::string_slice))]

use nalgebra::{Isometry3, Matrix3, Translation3, UnitQuaternion, Vector3};
use serde::Deserialize;
use wmm_lang::{Diagnostic, Span};

use super::ron::{locate, ron_options};
use crate::model::{Arm, Body, Footprint, Joint, JointKind, Limits, Wheel, WheelKind, Wmm};

/// A robot file as written.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields, rename = "Robot")]
pub struct RobotDesc {
    pub name: String,
    pub platform: PlatformDesc,
    pub wheels: Vec<WheelDesc>,
    pub arm: ArmDesc,
    pub home: HomeDesc,
    /// Optional: what the robot measures besides joints and odometry.
    #[serde(default)]
    pub sensors: SensorsDesc,
    /// Optional: the actuators' low-level drive (the simulator's velocity loops).
    #[serde(default)]
    pub actuation: Option<ActuationDesc>,
    /// Optional: the arm's links as capsules, for collision checks.
    #[serde(default)]
    pub collision: Option<CollisionDesc>,
    /// Optional: what the tool carries at the start, in the tool frame (a mission's `carry`
    /// changes it).
    #[serde(default)]
    pub payload: Option<PayloadDesc>,
}

/// `payload: Some(Payload(mass: 2.0, com: (0.0, 0.0, 0.05)))`: kg, the centre of mass in the
/// tool frame (m, default the tool point), the inertia about it (kg·m², default none: a point
/// mass).
#[derive(Debug, Clone, Copy, Deserialize)]
#[serde(deny_unknown_fields, rename = "Payload")]
pub struct PayloadDesc {
    pub mass: f64,
    #[serde(default)]
    pub com: (f64, f64, f64),
    #[serde(default)]
    pub inertia: Option<InertiaDesc>,
}

/// `collision: Collision(link_radius: 0.04, clearance: 0.02)`: m, the radius of the capsule
/// around each link (the segment between consecutive joint origins; 0, the default, checks the
/// segments), and the clearance the safety layer keeps between the robot and the obstacles it
/// knows of (default [`DEFAULT_CLEARANCE_M`]).
#[derive(Debug, Clone, Copy, Deserialize)]
#[serde(deny_unknown_fields, rename = "Collision")]
pub struct CollisionDesc {
    #[serde(default)]
    pub link_radius: f64,
    #[serde(default = "default_clearance")]
    pub clearance: f64,
}

/// The clearance the safety layer keeps from known obstacles when the robot file sets none, m.
pub const DEFAULT_CLEARANCE_M: f64 = 0.02;

fn default_clearance() -> f64 {
    DEFAULT_CLEARANCE_M
}

/// `actuation: Actuation(bandwidth: 50.0, wheel_effort: 40.0, drives: Model)`: 1/s and N·m.
#[derive(Debug, Clone, Copy, Deserialize)]
#[serde(deny_unknown_fields, rename = "Actuation")]
pub struct ActuationDesc {
    pub bandwidth: f64,
    pub wheel_effort: f64,
    #[serde(default)]
    pub drives: DrivesDesc,
}

/// `drives: Independent` (a PI loop per axis, the default) or `drives: Model` (the loops
/// through the dynamic model).
#[derive(Debug, Clone, Copy, Default, Deserialize)]
pub enum DrivesDesc {
    #[default]
    Independent,
    Model,
}

/// `sensors: Sensors(force: true, signals: ["gripper_closed"])`
#[derive(Debug, Clone, Default, Deserialize)]
#[serde(deny_unknown_fields, rename = "Sensors")]
pub struct SensorsDesc {
    #[serde(default)]
    pub force: bool,
    /// N, standard deviation per axis.
    #[serde(default)]
    pub force_noise: f64,
    /// Hz.
    #[serde(default)]
    pub force_filter_hz: Option<f64>,
    /// The force sensor's sampling rate, Hz (default: the simulator's integration step).
    #[serde(default)]
    pub force_rate_hz: Option<f64>,
    /// Counts per revolution of the joint and wheel encoders.
    #[serde(default)]
    pub encoder_counts: Option<u32>,
    #[serde(default)]
    pub signals: Vec<String>,
    /// The force above which the tool is in contact, N (a mission's `contact at` overrides it).
    #[serde(default)]
    pub contact_threshold: Option<f64>,
}

/// `limits: PlatformLimits(speed: 1.0, yaw_rate: 2.0)`: m/s and rad/s.
#[derive(Debug, Clone, Copy, Deserialize)]
#[serde(deny_unknown_fields, rename = "PlatformLimits")]
pub struct PlatformLimitsDesc {
    pub speed: f64,
    pub yaw_rate: f64,
}

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields, rename = "Platform")]
pub struct PlatformDesc {
    /// kg
    pub mass: f64,
    /// Centre of mass in the platform frame, m.
    pub com: (f64, f64, f64),
    /// About the centre of mass, kg·m².
    pub inertia: InertiaDesc,
    pub footprint: FootprintDesc,
    /// Optional: the platform's velocity limits.
    #[serde(default)]
    pub limits: Option<PlatformLimitsDesc>,
    /// Optional: points of the platform resting on the ground besides the wheels (ball
    /// castors, stabiliser feet), (x, y) in R_p, m: with the wheels' contact points they make
    /// the support polygon of the tip-over margin.
    #[serde(default)]
    pub support: Vec<(f64, f64)>,
}

/// Inertia tensor entries, kg·m²; products default to zero.
#[derive(Debug, Clone, Copy, Deserialize)]
#[serde(deny_unknown_fields, rename = "Inertia")]
pub struct InertiaDesc {
    pub ixx: f64,
    pub iyy: f64,
    pub izz: f64,
    #[serde(default)]
    pub ixy: f64,
    #[serde(default)]
    pub ixz: f64,
    #[serde(default)]
    pub iyz: f64,
}

/// The platform's outline on the ground as written (see [`Footprint`]).
#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, rename = "Footprint")]
pub enum FootprintDesc {
    /// A circle of `radius` (m) centred at `centre` (m, in the platform frame; optional,
    /// default the origin: a differential drive's body is often centred ahead of its axle).
    Circle {
        radius: f64,
        #[serde(default)]
        centre: (f64, f64),
    },
}

impl FootprintDesc {
    pub fn to_model(self) -> Footprint {
        let FootprintDesc::Circle { radius, centre } = self;
        Footprint::Circle { radius, centre }
    }
}

/// One wheel in Campion's notation (docs/conventions.md §2): centre at polar (l, alpha) in the platform
/// frame, wheel plane at beta from OpA (the starting angle, for wheels that turn), radius r.
/// Lengths m, angles rad, inertias kg·m².
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields, rename = "Wheel")]
pub enum WheelDesc {
    Fixed {
        name: String,
        l: f64,
        alpha: f64,
        beta: f64,
        r: f64,
        spin_inertia: f64,
        actuated: bool,
        /// Optional: the friction coefficient with the ground (the slip margin's μ).
        #[serde(default)]
        mu: Option<f64>,
    },
    /// Centred steerable: turns about a vertical axis through its centre.
    Steerable {
        name: String,
        l: f64,
        alpha: f64,
        beta: f64,
        r: f64,
        spin_inertia: f64,
        steer_inertia: f64,
        actuated: bool,
        steer_actuated: bool,
        /// Optional: the friction coefficient with the ground (the slip margin's μ).
        #[serde(default)]
        mu: Option<f64>,
    },
    /// Off-centred orientable (castor): (l, alpha) locate its vertical steering axis, as in
    /// Campion; the wheel centre trails that axis by `d` (m).
    Castor {
        name: String,
        l: f64,
        alpha: f64,
        beta: f64,
        d: f64,
        r: f64,
        spin_inertia: f64,
        steer_inertia: f64,
        actuated: bool,
        /// Optional: the friction coefficient with the ground (the slip margin's μ).
        #[serde(default)]
        mu: Option<f64>,
    },
    /// Swedish (Mecanum) wheel with rollers at `gamma` to the wheel plane.
    Swedish {
        name: String,
        l: f64,
        alpha: f64,
        beta: f64,
        gamma: f64,
        r: f64,
        spin_inertia: f64,
        actuated: bool,
        /// Optional: the friction coefficient with the ground (the slip margin's μ).
        #[serde(default)]
        mu: Option<f64>,
    },
}

impl WheelDesc {
    /// The friction coefficient with the ground, if given.
    pub fn mu(&self) -> Option<f64> {
        match self {
            WheelDesc::Fixed { mu, .. }
            | WheelDesc::Steerable { mu, .. }
            | WheelDesc::Castor { mu, .. }
            | WheelDesc::Swedish { mu, .. } => *mu,
        }
    }

    /// The model's wheel, with its kind.
    pub fn to_wheel(&self) -> Wheel {
        let common = |name: &String, l: f64, alpha: f64, beta: f64, r: f64, spin: f64| Wheel {
            name: name.clone(),
            kind: WheelKind::Fixed,
            l,
            alpha,
            beta,
            r,
            spin_inertia: spin,
            steer_inertia: 0.0,
            actuated: false,
            steer_actuated: false,
        };
        match self {
            WheelDesc::Fixed {
                name,
                l,
                alpha,
                beta,
                r,
                spin_inertia,
                actuated,
                ..
            } => Wheel {
                actuated: *actuated,
                ..common(name, *l, *alpha, *beta, *r, *spin_inertia)
            },
            WheelDesc::Steerable {
                name,
                l,
                alpha,
                beta,
                r,
                spin_inertia,
                steer_inertia,
                actuated,
                steer_actuated,
                ..
            } => Wheel {
                kind: WheelKind::Steerable,
                steer_inertia: *steer_inertia,
                actuated: *actuated,
                steer_actuated: *steer_actuated,
                ..common(name, *l, *alpha, *beta, *r, *spin_inertia)
            },
            WheelDesc::Castor {
                name,
                l,
                alpha,
                beta,
                d,
                r,
                spin_inertia,
                steer_inertia,
                actuated,
                ..
            } => Wheel {
                kind: WheelKind::Castor { d: *d },
                steer_inertia: *steer_inertia,
                actuated: *actuated,
                ..common(name, *l, *alpha, *beta, *r, *spin_inertia)
            },
            WheelDesc::Swedish {
                name,
                l,
                alpha,
                beta,
                gamma,
                r,
                spin_inertia,
                actuated,
                ..
            } => Wheel {
                kind: WheelKind::Swedish { gamma: *gamma },
                actuated: *actuated,
                ..common(name, *l, *alpha, *beta, *r, *spin_inertia)
            },
        }
    }
}

/// The arm: a chain given here by modified DH parameters, or read from a URDF file.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields, rename = "Arm")]
pub enum ArmDesc {
    Arm {
        /// Arm base frame in the platform frame.
        mount: Pose,
        joints: Vec<JointDesc>,
        /// Tool frame in the last joint's frame.
        tool: Pose,
    },
    /// The serial chain of a URDF file from `base_link` to `tip_link` (the path relative to
    /// the robot file). `mount` places `base_link` on the platform; `tool` follows `tip_link`.
    Urdf {
        file: String,
        base_link: String,
        tip_link: String,
        mount: Pose,
        tool: Pose,
        /// The drives' reflected inertias, one per joint that is a coordinate (not a mimic),
        /// in chain order: URDF has none. Empty: 0 each.
        #[serde(default)]
        armature: Vec<f64>,
    },
}

/// A rigid transform: translation (m), then roll-pitch-yaw (rad, fixed axes X, Y, Z as URDF).
#[derive(Debug, Clone, Copy, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Pose {
    pub xyz: (f64, f64, f64),
    pub rpy: (f64, f64, f64),
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize)]
#[serde(rename = "JointKind")]
pub enum JointKindDesc {
    Revolute,
    Prismatic,
}

/// A joint by modified Denavit–Hartenberg parameters (Khalil–Kleinfinger):
/// T = RotX(alpha) · TransX(a) · RotZ(theta) · TransZ(d), the joint variable adding to theta
/// (revolute) or d (prismatic). The link is the body the joint moves.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields, rename = "Joint")]
pub struct JointDesc {
    pub name: String,
    pub kind: JointKindDesc,
    pub alpha: f64,
    pub a: f64,
    pub theta: f64,
    pub d: f64,
    pub limits: LimitsDesc,
    pub link: LinkDesc,
    /// kg·m² (kg for a prismatic joint), the drive's reflected inertia; 0 by default.
    #[serde(default)]
    pub armature: f64,
}

/// Position (rad or m), velocity (rad/s or m/s) and effort (N·m or N) limits.
#[derive(Debug, Clone, Copy, Deserialize)]
#[serde(deny_unknown_fields, rename = "Limits")]
pub struct LimitsDesc {
    pub lower: f64,
    pub upper: f64,
    pub velocity: f64,
    pub effort: f64,
}

/// Link inertial parameters in the joint's frame: mass kg, centre of mass m, inertia about the
/// centre of mass kg·m².
#[derive(Debug, Clone, Copy, Deserialize)]
#[serde(deny_unknown_fields, rename = "Link")]
pub struct LinkDesc {
    pub mass: f64,
    pub com: (f64, f64, f64),
    pub inertia: InertiaDesc,
}

/// The configuration the robot starts in: platform (x m, y m, heading rad) and arm joints.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields, rename = "Home")]
pub struct HomeDesc {
    pub platform: (f64, f64, f64),
    pub arm: Vec<f64>,
}

/// Why a robot file could not be loaded: problems in the robot file itself, or in a file it
/// refers to (a URDF), each with the text its spans point into.
#[derive(Debug, Clone, PartialEq)]
pub enum LoadError {
    Robot(Vec<Diagnostic>),
    Urdf {
        /// The path as the robot file gives it.
        path: String,
        src: String,
        diagnostics: Vec<Diagnostic>,
    },
}

impl LoadError {
    pub fn diagnostics(&self) -> &[Diagnostic] {
        match self {
            LoadError::Robot(d) | LoadError::Urdf { diagnostics: d, .. } => d,
        }
    }
}

/// Reads and validates a robot file that refers to no other file; `src` is its text.
pub fn load(src: &str) -> Result<Wmm, Vec<Diagnostic>> {
    load_with(src, &mut |path: &str| {
        Err(format!(
            "`{path}`: this robot file may not refer to other files here"
        ))
    })
    .map_err(|e| e.diagnostics().to_vec())
}

/// Reads and validates a robot file; `read` gives the text of a file it refers to (a URDF
/// arm), by the path written in it. Every problem found is returned.
pub fn load_with(
    src: &str,
    read: &mut dyn FnMut(&str) -> Result<String, String>,
) -> Result<Wmm, LoadError> {
    let desc: RobotDesc = ron_options()
        .from_str(&crate::files::ron::without_bom(src))
        .map_err(|e| LoadError::Robot(vec![crate::files::codes::robot::syntax(src, &e)]))?;
    let mut diags = Vec::new();
    validate(&desc, src, &mut diags);
    // Resolve the arm even after problems above, so that its own checks are reported too.
    let (arm, base_body, radii, urdf_text) = match resolve_arm(&desc.arm, src, read) {
        Ok(arm) => arm,
        Err(_) if !diags.is_empty() => return Err(LoadError::Robot(diags)),
        Err(e) => return Err(e),
    };
    check_arm(&desc, &arm, src, &mut diags);
    if !diags.is_empty() {
        return Err(LoadError::Robot(diags));
    }
    Wmm::new(build(&desc, arm, base_body.as_ref(), &radii, urdf_text)).map_err(|e| {
        LoadError::Robot(vec![crate::files::codes::robot::wheels(
            e.to_string(),
            locate(src, "wheels:"),
        )])
    })
}

/// The model's arm: from DH parameters, or from the URDF chain (then with the body its base
/// link carries, in the arm base's frame, for the platform, its segments' collision radii, and
/// the URDF's text).
type ResolvedArm = (Arm, Option<Body>, Vec<Option<f64>>, Option<String>);

fn resolve_arm(
    arm: &ArmDesc,
    src: &str,
    read: &mut dyn FnMut(&str) -> Result<String, String>,
) -> Result<ResolvedArm, LoadError> {
    match arm {
        ArmDesc::Arm {
            mount,
            joints,
            tool,
        } => Ok((
            Arm {
                mount: pose(mount),
                joints: joints.iter().map(dh_joint).collect(),
                tool: pose(tool),
                locked: Vec::new(),
            },
            None,
            Vec::new(),
            None,
        )),
        ArmDesc::Urdf {
            file,
            base_link,
            tip_link,
            mount,
            tool,
            armature,
        } => {
            let text = read(file).map_err(|e| {
                LoadError::Robot(vec![crate::files::codes::robot::urdf_not_found(
                    &e,
                    locate(src, &format!("\"{file}\"")),
                )])
            })?;
            let chain =
                crate::files::urdf::chain(&text, base_link, tip_link).map_err(|diagnostics| {
                    LoadError::Urdf {
                        path: file.clone(),
                        src: text.clone(),
                        diagnostics,
                    }
                })?;
            let mut joints = chain.joints;
            let coordinates = joints.iter().filter(|j| j.mimic.is_none()).count();
            if !armature.is_empty() {
                if armature.len() != coordinates {
                    return Err(LoadError::Robot(vec![crate::files::codes::robot::value(
                        format!(
                            "{} armatures for the {coordinates} joints of the chain from `{base_link}` to `{tip_link}`",
                            armature.len()
                        ),
                        locate(src, "armature:"),
                        "give one per joint that is not a mimic, in the chain's order",
                    )]));
                }
                for (j, a) in joints
                    .iter_mut()
                    .filter(|j| j.mimic.is_none())
                    .zip(armature)
                {
                    j.armature = *a;
                }
            }
            Ok(Arm {
                mount: pose(mount),
                joints,
                tool: chain.tip * pose(tool),
                locked: chain.locked,
            })
            .map(|arm| (arm, Some(chain.base_body), chain.radii, Some(text)))
        }
    }
}

fn validate(d: &RobotDesc, src: &str, out: &mut Vec<Diagnostic>) {
    let mut bad = |what: String, at: Span, help: &str| {
        out.push(crate::files::codes::robot::value(
            what,
            at,
            help.to_string(),
        ));
    };
    // Every number finite and within ±1e9 (`files::sane`): "finite" below means both.
    let all_finite = |xs: &[f64]| xs.iter().all(|&x| super::sane(x));
    let finite = |x: f64| super::sane(x);
    let p = &d.platform;
    if !(p.mass > 0.0 && finite(p.mass)) {
        bad(
            format!(
                "the platform mass must be positive (at most 1e9 kg), not {}",
                p.mass
            ),
            locate(src, "platform:"),
            "give the mass in kg",
        );
    }
    if !all_finite(&[p.com.0, p.com.1, p.com.2]) {
        bad(
            "the platform's centre of mass is not a finite point within ±1e9 m".into(),
            locate(src, "com:"),
            "give the centre of mass in m, in the platform frame",
        );
    }
    if let Some(why) = inertia_problem(&p.inertia, p.mass) {
        bad(
            format!("the platform's inertia {why}"),
            locate(src, "inertia:"),
            INERTIA_HELP,
        );
    }
    let poses: Vec<(&str, &Pose)> = match &d.arm {
        ArmDesc::Arm { mount, tool, .. } | ArmDesc::Urdf { mount, tool, .. } => {
            vec![("mount", mount), ("tool", tool)]
        }
    };
    for (what, pose) in poses {
        let (t, r) = (pose.xyz, pose.rpy);
        if !all_finite(&[t.0, t.1, t.2, r.0, r.1, r.2]) {
            bad(
                format!("the arm's `{what}` pose is not finite (within ±1e9)"),
                locate(src, &format!("{what}:")),
                "give xyz in m and rpy in rad, each a finite number within ±1e9",
            );
        }
    }
    let h = &d.home;
    if !all_finite(&[h.platform.0, h.platform.1, h.platform.2]) || !all_finite(&h.arm) {
        bad(
            "the home configuration is not finite (within ±1e9)".into(),
            locate(src, "home:"),
            "give the platform's x, y (m), heading (rad) and each joint's value as finite numbers",
        );
    }
    if let Some(pl) = &d.payload {
        let (x, y, z) = pl.com;
        if !(pl.mass >= 0.0 && finite(pl.mass) && all_finite(&[x, y, z])) {
            bad(
                format!(
                    "the payload must have a mass >= 0 (at most 1e9 kg) and a finite centre of \
                     mass, not {} kg at ({x}, {y}, {z})",
                    pl.mass
                ),
                locate(src, "payload:"),
                "give the payload's mass in kg and its centre of mass in m, in the tool frame",
            );
        } else if let Some(why) = pl
            .inertia
            .as_ref()
            .and_then(|i| inertia_problem(i, pl.mass))
        {
            bad(
                format!("the payload's inertia: {why}"),
                locate(src, "payload:"),
                INERTIA_HELP,
            );
        }
    }
    if p.support.iter().any(|&(x, y)| !all_finite(&[x, y])) {
        bad(
            "a support point of the platform is not finite (within ±1e9)".into(),
            locate(src, "support:"),
            "give each point as (x, y) in m in the platform frame",
        );
    }
    if let Some(l) = &p.limits
        && !(l.speed > 0.0 && finite(l.speed) && l.yaw_rate > 0.0 && finite(l.yaw_rate))
    {
        bad(
            format!(
                "the platform's limits must be positive, not speed {} and yaw_rate {}",
                l.speed, l.yaw_rate
            ),
            locate(src, "limits:"),
            "give the speed in m/s and the yaw rate in rad/s, both > 0",
        );
    }
    if d.sensors.encoder_counts == Some(0) {
        bad(
            "encoders need at least one count per revolution".into(),
            locate(src, "sensors:"),
            "give `encoder_counts: 4096` (counts per revolution), or leave it out for exact readings",
        );
    }
    if !(d.sensors.force_noise >= 0.0 && finite(d.sensors.force_noise))
        || d.sensors
            .force_filter_hz
            .is_some_and(|f| !(f > 0.0 && finite(f)))
        || d.sensors
            .force_rate_hz
            .is_some_and(|f| !(f > 0.0 && finite(f)))
    {
        bad(
            "the force sensor's noise must be ≥ 0, its filter's cut-off and its rate > 0".into(),
            locate(src, "sensors:"),
            "give the noise's standard deviation in N, the cut-off and the rate in Hz",
        );
    }
    if d.sensors
        .contact_threshold
        .is_some_and(|f| !(f > 0.0 && finite(f)))
    {
        bad(
            "the contact threshold must be a force > 0".into(),
            locate(src, "contact_threshold:"),
            "give it in N, e.g. `contact_threshold: 1.0`, or leave it out (1 N)",
        );
    }
    if let Some(c) = &d.collision
        && !(c.link_radius >= 0.0 && finite(c.link_radius))
    {
        bad(
            format!(
                "the links' collision radius {} is not a length",
                c.link_radius
            ),
            locate(src, "collision:"),
            "give link_radius in metres, 0 or more",
        );
    }
    if let Some(c) = &d.collision
        && !(c.clearance >= 0.0 && finite(c.clearance))
    {
        bad(
            format!(
                "the clearance {} from obstacles is not a length",
                c.clearance
            ),
            locate(src, "collision:"),
            "give clearance in metres, 0 or more (the safety layer keeps the robot this far from the obstacles it knows of)",
        );
    }
    if let Some(a) = &d.actuation
        && !(a.bandwidth > 0.0
            && finite(a.bandwidth)
            && a.wheel_effort > 0.0
            && finite(a.wheel_effort))
    {
        bad(
            "the actuation's bandwidth and wheel effort must be positive".into(),
            locate(src, "actuation:"),
            "give the velocity loops' bandwidth in 1/s and the wheel motors' torque limit in N·m",
        );
    }
    let mut signals = std::collections::HashSet::new();
    for s in &d.sensors.signals {
        let valid = s
            .chars()
            .next()
            .is_some_and(|c| c.is_ascii_alphabetic() || c == '_')
            && s.chars().all(|c| c.is_ascii_alphanumeric() || c == '_');
        if !valid || !signals.insert(s) {
            bad(
                format!("the signal name `{s}` is not a valid, unique name"),
                locate(src, "signals:"),
                "a signal is named like a mission identifier (letters, digits, `_`), once",
            );
        }
    }
    let FootprintDesc::Circle { radius, centre } = p.footprint;
    if !(finite(centre.0) && finite(centre.1)) {
        bad(
            "the footprint's centre must be finite, within ±1e9 m".into(),
            locate(src, "footprint:"),
            "give the centre in m in the platform frame",
        );
    }
    if !(radius > 0.0 && finite(radius)) {
        bad(
            format!("the footprint radius must be positive, not {radius}"),
            locate(src, "footprint:"),
            "give the radius in m",
        );
    }
    if d.wheels.is_empty() {
        bad(
            "the platform has no wheels".into(),
            locate(src, "wheels:"),
            "add at least one wheel: see docs/robot-format.md",
        );
    }
    for (w, mu) in d.wheels.iter().map(|w| (w.to_wheel(), w.mu())) {
        let name = &w.name;
        let at = locate(src, &format!("\"{name}\""));
        if let Some(mu) = mu
            && !(mu > 0.0 && finite(mu))
        {
            bad(
                format!("the wheel `{name}` has friction coefficient mu = {mu}"),
                at,
                "`mu` is the wheel's friction coefficient with the ground, > 0 (rubber on \
                 concrete about 0.8); leave it out if unknown",
            );
        }
        let (d_offset, gamma) = match w.kind {
            WheelKind::Castor { d } => (d, 0.0),
            WheelKind::Swedish { gamma } => (1.0, gamma),
            _ => (1.0, 0.0),
        };
        if !all_finite(&[
            w.l,
            w.alpha,
            w.beta,
            w.r,
            w.spin_inertia,
            w.steer_inertia,
            d_offset,
            gamma,
        ]) {
            bad(
                format!("the wheel `{name}` has a value that is not a finite number within ±1e9"),
                at,
                "write every parameter as a finite number (SI units), within ±1e9",
            );
        } else if w.r < MIN_LENGTH_M {
            bad(
                format!("the wheel `{name}` has radius {:?} m", w.r),
                at,
                "a wheel's radius `r` is in m, at least 1 mm",
            );
        } else if w.l < 0.0 {
            bad(
                format!("the wheel `{name}` has a negative distance l = {} m", w.l),
                at,
                "`l` is the distance from the platform centre, >= 0; put the direction in `alpha`",
            );
        } else if w.spin_inertia < 0.0 || w.steer_inertia < 0.0 {
            bad(
                format!("the wheel `{name}` has a negative inertia"),
                at,
                "inertias are >= 0, in kg·m²",
            );
        } else if d_offset <= 0.0 {
            bad(
                format!("the castor `{name}` has offset d = {d_offset} m"),
                at,
                "a castor's offset `d` must be positive; a wheel with d = 0 is `Steerable`",
            );
        } else if gamma.cos().abs() < 1e-6 {
            bad(
                format!("the Swedish wheel `{name}` has rollers at 90°"),
                at,
                "with gamma = ±π/2 the wheel does not constrain its rolling: use |gamma| < π/2",
            );
        }
    }
    let dh_joints: &[JointDesc] = match &d.arm {
        ArmDesc::Arm { joints, .. } => joints,
        ArmDesc::Urdf { .. } => &[],
    };
    if dh_joints.is_empty() && matches!(d.arm, ArmDesc::Arm { .. }) {
        bad(
            "the arm has no joint".into(),
            locate(src, "joints:"),
            "add at least one `Joint(...)`",
        );
    }
    for j in dh_joints {
        let at = locate(src, &format!("\"{}\"", j.name));
        let lim = &j.limits;
        if !all_finite(&[
            j.alpha,
            j.a,
            j.theta,
            j.d,
            lim.lower,
            lim.upper,
            lim.velocity,
            lim.effort,
            j.link.mass,
            j.armature,
        ]) {
            bad(
                format!(
                    "the joint `{}` has a value that is not a finite number within ±1e9",
                    j.name
                ),
                at,
                "write every parameter as a finite number (SI units), within ±1e9",
            );
        } else if lim.lower >= lim.upper {
            bad(
                format!(
                    "the joint `{}` has lower limit {} not below its upper limit {}",
                    j.name, lim.lower, lim.upper
                ),
                at,
                "swap `lower` and `upper`, or widen the range",
            );
        } else if lim.velocity <= 0.0 || lim.effort <= 0.0 {
            bad(
                format!(
                    "the joint `{}` has a velocity or effort limit that is not positive",
                    j.name
                ),
                at,
                "limits are magnitudes: give positive `velocity` and `effort`",
            );
        } else if j.link.mass < 0.0 {
            bad(
                format!("the link of joint `{}` has a negative mass", j.name),
                at,
                "give the link mass in kg, >= 0",
            );
        } else if !all_finite(&[j.link.com.0, j.link.com.1, j.link.com.2]) {
            bad(
                format!(
                    "the link of joint `{}` has a centre of mass that is not finite (within ±1e9 m)",
                    j.name
                ),
                at,
                "give the centre of mass in m, in the joint's frame",
            );
        } else if let Some(why) = inertia_problem(&j.link.inertia, j.link.mass) {
            bad(
                format!("the link of joint `{}` has an inertia that {why}", j.name),
                at,
                INERTIA_HELP,
            );
        } else if j.armature < 0.0 {
            bad(
                format!("the joint `{}` has a negative armature", j.name),
                at,
                "give the drive's reflected inertia (rotor inertia times gear ratio squared) in kg·m², >= 0",
            );
        }
    }
    if let ArmDesc::Urdf { armature, .. } = &d.arm
        && armature.iter().any(|a| !(finite(*a) && *a >= 0.0))
    {
        bad(
            "an armature of the URDF arm is negative or not a number".into(),
            locate(src, "armature:"),
            "give each joint's reflected inertia in kg·m² (kg if prismatic), >= 0",
        );
    }
}

/// The shortest length a wheel's radius may be, m.
const MIN_LENGTH_M: f64 = 1e-3;

const INERTIA_HELP: &str = "give the inertia about the centre of mass in kg·m²: symmetric positive definite (ixx, iyy, izz > 0, each at most the sum of the other two), or all zero for a massless body";

/// What is wrong with an inertia tensor for a body of `mass`: not finite (within ±1e9); for a massive body
/// not positive definite or breaking the triangle inequality of its principal moments (no
/// rigid body has them); for a massless one anything but zero or such a tensor.
pub(crate) fn inertia_problem(i: &InertiaDesc, mass: f64) -> Option<String> {
    let m = nalgebra::Matrix3::new(
        i.ixx, i.ixy, i.ixz, //
        i.ixy, i.iyy, i.iyz, //
        i.ixz, i.iyz, i.izz,
    );
    if m.iter().any(|&x| !super::sane(x)) {
        return Some("is not finite (within ±1e9)".into());
    }
    let scale = m.amax();
    if mass == 0.0 && scale == 0.0 {
        return None;
    }
    let e = m.symmetric_eigenvalues();
    let (lo, sum) = (e.min(), e.sum());
    if lo <= 1e-12 * scale.max(1e-300) || scale == 0.0 {
        return Some(format!(
            "is not positive definite (principal moments {:.3e}, {:.3e}, {:.3e} kg·m²)",
            e.x, e.y, e.z
        ));
    }
    if e.iter().any(|&x| x > sum - x + 1e-9 * scale) {
        return Some(format!(
            "breaks the triangle inequality (principal moments {:.3e}, {:.3e}, {:.3e} kg·m²: each is at most the sum of the other two)",
            e.x, e.y, e.z
        ));
    }
    None
}

/// Checks that need the resolved arm: unique names, home values.
fn check_arm(d: &RobotDesc, arm: &Arm, src: &str, out: &mut Vec<Diagnostic>) {
    let mut bad = |what: String, at: Span, help: &str| {
        out.push(crate::files::codes::robot::value(
            what,
            at,
            help.to_string(),
        ));
    };
    let mut names: Vec<&str> = arm.joints.iter().map(|j| j.name.as_str()).collect();
    let wheel_names: Vec<String> = d.wheels.iter().map(|w| w.to_wheel().name).collect();
    names.extend(wheel_names.iter().map(String::as_str));
    let mut seen = std::collections::HashSet::new();
    for n in &names {
        if !seen.insert(n) {
            bad(
                format!("the name `{n}` is used twice"),
                locate(src, &format!("\"{n}\"")),
                "give every joint and wheel its own name",
            );
        }
    }
    // One home value per coordinate: a mimic joint follows the joint it mimics. (Coupling
    // problems are the URDF's, reported there.)
    let Ok((_, axes)) = arm.axes() else {
        return;
    };
    if d.home.arm.len() != axes.len() {
        let mimics = arm.joints.len() - axes.len();
        bad(
            format!(
                "`home.arm` has {} values for {} joints{}",
                d.home.arm.len(),
                axes.len(),
                if mimics > 0 {
                    format!(" ({mimics} more follow them as mimic joints)")
                } else {
                    String::new()
                }
            ),
            locate(src, "home:"),
            "give one home value per arm joint, in order (none for mimic joints)",
        );
    } else {
        for (a, &v) in axes.iter().zip(&d.home.arm) {
            let l = &a.limits;
            if !(v >= l.lower && v <= l.upper) {
                bad(
                    format!(
                        "the home value {v} of `{}` is outside its limits [{}, {}]",
                        arm.joints.get(a.joint).map_or("?", |j| j.name.as_str()),
                        l.lower,
                        l.upper
                    ),
                    locate(src, "home:"),
                    "start the robot within its joint limits",
                );
            }
        }
    }
}

fn pose(p: &Pose) -> Isometry3<f64> {
    Isometry3::from_parts(
        Translation3::new(p.xyz.0, p.xyz.1, p.xyz.2),
        UnitQuaternion::from_euler_angles(p.rpy.0, p.rpy.1, p.rpy.2),
    )
}

fn inertia(i: &InertiaDesc) -> Matrix3<f64> {
    Matrix3::new(
        i.ixx, i.ixy, i.ixz, i.ixy, i.iyy, i.iyz, i.ixz, i.iyz, i.izz,
    )
}

fn v3(v: (f64, f64, f64)) -> Vector3<f64> {
    Vector3::new(v.0, v.1, v.2)
}

/// A joint given by modified DH parameters.
fn dh_joint(j: &JointDesc) -> Joint {
    Joint {
        name: j.name.clone(),
        kind: match j.kind {
            JointKindDesc::Revolute => JointKind::Revolute,
            JointKindDesc::Prismatic => JointKind::Prismatic,
        },
        placement: crate::model::mdh(j.alpha, j.a, j.theta, j.d),
        axis: Vector3::z_axis(),
        limits: Limits {
            lower: j.limits.lower,
            upper: j.limits.upper,
            velocity: j.limits.velocity,
            effort: j.limits.effort,
        },
        mimic: None,
        armature: j.armature,
        link: Body {
            mass: j.link.mass,
            com: v3(j.link.com),
            inertia: inertia(&j.link.inertia),
        },
    }
}

/// The model's parts from a validated description and its resolved arm; what the arm's base
/// link carries (a URDF's base link, what is fixed to it) joins the platform's body.
fn build(
    d: &RobotDesc,
    arm: Arm,
    base_body: Option<&Body>,
    radii: &[Option<f64>],
    urdf_text: Option<String>,
) -> crate::model::Parts {
    let link_radius = d.collision.map_or(0.0, |c| c.link_radius);
    let wheels = d.wheels.iter().map(WheelDesc::to_wheel).collect();
    let platform = Body {
        mass: d.platform.mass,
        com: v3(d.platform.com),
        inertia: inertia(&d.platform.inertia),
    };
    let urdf = match (&d.arm, urdf_text) {
        (
            ArmDesc::Urdf {
                file,
                base_link,
                tip_link,
                tool,
                ..
            },
            Some(text),
        ) => Some(std::sync::Arc::new(crate::model::UrdfArm {
            file: file.clone(),
            text,
            base_link: base_link.clone(),
            tip_link: tip_link.clone(),
            platform: platform.clone(),
            tool: pose(tool),
        })),
        _ => None,
    };
    let platform = match base_body {
        Some(b) if b.mass > 0.0 => crate::files::urdf::merge(&platform, b, &arm.mount),
        _ => platform,
    };
    crate::model::Parts {
        name: d.name.clone(),
        platform,
        footprint: d.platform.footprint.to_model(),
        platform_limits: d.platform.limits.map(|l| crate::model::PlatformLimits {
            speed: l.speed,
            yaw_rate: l.yaw_rate,
        }),
        sensors: crate::model::Sensors {
            force: d.sensors.force,
            force_noise: d.sensors.force_noise,
            force_filter_hz: d.sensors.force_filter_hz,
            force_rate_hz: d.sensors.force_rate_hz,
            encoder_counts: d.sensors.encoder_counts,
            signals: d.sensors.signals.clone(),
            contact_threshold_n: d.sensors.contact_threshold,
        },
        actuation: d
            .actuation
            .map_or_else(crate::model::Actuation::default, |a| {
                crate::model::Actuation {
                    bandwidth: a.bandwidth,
                    wheel_effort: a.wheel_effort,
                    drives: match a.drives {
                        DrivesDesc::Independent => crate::model::Drives::Independent,
                        DrivesDesc::Model => crate::model::Drives::Model,
                    },
                }
            }),
        collision: crate::model::CollisionGeometry {
            link_radius,
            clearance: d.collision.map_or(DEFAULT_CLEARANCE_M, |c| c.clearance),
            // The URDF's shapes where its links have them, `link_radius` elsewhere.
            link_radii: radii.iter().map(|r| r.unwrap_or(link_radius)).collect(),
        },
        wheels,
        ground: crate::model::Ground {
            mu: d.wheels.iter().map(WheelDesc::mu).collect(),
            support: d.platform.support.iter().map(|&(x, y)| [x, y]).collect(),
        },
        arm,
        payload: d.payload.map(|p| Body {
            mass: p.mass,
            com: v3(p.com),
            inertia: p.inertia.as_ref().map_or_else(Matrix3::zeros, inertia),
        }),
        home_platform: [d.home.platform.0, d.home.platform.1, d.home.platform.2],
        home_arm: d.home.arm.clone(),
        urdf,
    }
}

/// Every example robot (examples/robots/*.ron, their URDFs read beside them), sorted by file
/// name, for the crate's tests.
#[cfg(test)]
pub(crate) fn example_robots() -> Vec<(std::path::PathBuf, crate::model::Wmm)> {
    let dir = format!("{}/../examples/robots", env!("CARGO_MANIFEST_DIR"));
    let mut files: Vec<_> = std::fs::read_dir(&dir)
        .expect("examples")
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|x| x == "ron"))
        .collect();
    files.sort();
    files
        .into_iter()
        .map(|path| {
            let src = std::fs::read_to_string(&path).expect("file");
            let mut read =
                |f: &str| std::fs::read_to_string(format!("{dir}/{f}")).map_err(|e| e.to_string());
            let model = load_with(&src, &mut read).expect("valid");
            (path, model)
        })
        .collect()
}
