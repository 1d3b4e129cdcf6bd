//! The robot's description as a URDF, and the tree of its frames (`wmm robot FILE --urdf`, a
//! trace's `/robot_description`, `/tf` and `/tf_static`).
//!
//! The platform is one link (`base_link`, the platform frame of the model: on the ground, x
//! ahead), with a link per wheel on its spin joint (named as the wheel, the joint states' name),
//! below a steering or swivel joint for steerable wheels and castors (`NAME_steering`,
//! `NAME_swivel`). The arm hangs from the platform by the fixed joint `arm_mount`: a URDF arm
//! as its file has it below the chain's base link (its links, joints, meshes and materials, the
//! joints off the chain included), a DH arm generated from the model (a link per joint, its
//! inertial, a cylinder to the next joint). A fixed joint puts the `tool` frame (the robot
//! file's tool pose) below the tip.
//!
//! Invariant: composing the joints' transforms ([`Joint::at`]) from the platform's link gives
//! [`Wmm::frames`] for every frame the model has ([`Description::frames`] names them): the
//! trace's TF tree is wmm's own forward kinematics.

use std::fmt::Write as _;

use nalgebra::{Isometry3, Matrix3, Translation3, Unit, UnitQuaternion, Vector3};

use crate::model::{Body, JointKind, WheelKind, Wmm};

/// The URDF and its joints.
#[derive(Debug, Clone, PartialEq)]
pub struct Description {
    pub urdf: String,
    /// The platform's link, the child of `odom`.
    pub root: String,
    /// The link of each of [`Wmm::frames`]: the platform, the arm's base, each chain joint's
    /// child link, the tool.
    pub frames: Vec<String>,
    /// Every joint, parents before children.
    pub joints: Vec<Joint>,
}

/// A joint of the description: child's frame = parent's · origin · motion(value).
#[derive(Debug, Clone, PartialEq)]
pub struct Joint {
    pub name: String,
    pub parent: String,
    pub child: String,
    pub origin: Isometry3<f64>,
    pub axis: Unit<Vector3<f64>>,
    pub motion: Motion,
}

/// How a joint moves, and what its value is in the model's q.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Motion {
    /// Fixed, or a joint the model locks at zero (off the arm's chain).
    Fixed,
    Revolute(Value),
    Prismatic(Value),
}

/// A joint's value: chain joint j's ([`Wmm::chain_value`], mimics included), q's entry k, or
/// a joint off the chain that mimics chain joint j (θ = multiplier · θ_j + offset: the model
/// locks it, its mass lumped, but the viewer shows it move as the mechanism does).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Value {
    Chain(usize),
    Q(usize),
    Follows {
        joint: usize,
        multiplier: f64,
        offset: f64,
    },
}

impl Joint {
    /// Whether its transform is the same at every q (the trace's `/tf_static`).
    pub fn is_static(&self) -> bool {
        self.motion == Motion::Fixed
    }

    /// The child's frame in the parent's at configuration `q`.
    pub fn at(&self, model: &Wmm, q: &[f64]) -> Isometry3<f64> {
        let value = |v: Value| match v {
            Value::Chain(j) => model.chain_value(j, q),
            Value::Q(k) => q.get(k).copied().unwrap_or(0.0),
            Value::Follows {
                joint,
                multiplier,
                offset,
            } => multiplier * model.chain_value(joint, q) + offset,
        };
        match self.motion {
            Motion::Fixed => self.origin,
            Motion::Revolute(v) => {
                self.origin
                    * Isometry3::from_parts(
                        Translation3::identity(),
                        UnitQuaternion::from_axis_angle(&self.axis, value(v)),
                    )
            }
            Motion::Prismatic(v) => {
                self.origin
                    * Isometry3::from_parts(
                        (self.axis.into_inner() * value(v)).into(),
                        UnitQuaternion::identity(),
                    )
            }
        }
    }
}

/// A name not yet taken: `want`, else `want_wmm`, `want_wmm2`, ...
fn unique(want: &str, taken: &[String]) -> String {
    let free = |n: &str| !taken.iter().any(|t| t == n);
    if free(want) {
        return want.to_string();
    }
    (1..)
        .map(|k| {
            if k == 1 {
                format!("{want}_wmm")
            } else {
                format!("{want}_wmm{k}")
            }
        })
        .find(|n| free(n))
        .unwrap_or_default()
}

/// A number as URDF text, exact (the shortest decimal that reads back as the same f64), with an
/// exponent when very small or large.
struct N(f64);

impl std::fmt::Display for N {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let x = self.0;
        if x == 0.0 || (1e-4..1e15).contains(&x.abs()) {
            write!(f, "{x}")
        } else {
            write!(f, "{x:e}")
        }
    }
}

/// The XML text of a name or value.
fn esc(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

/// Roll, pitch, yaw (URDF's fixed axes X, Y, Z: R = Rz(y) Ry(p) Rx(r)) of a rotation, to the
/// last bits near pitch ±π/2 too: the pitch by atan2, not asin, and the roll from the yaw
/// already found (Day, "Extracting Euler angles from a rotation matrix"), so that whatever
/// yaw a near-lock gives, the roll makes up for it.
pub fn rpy(r: &UnitQuaternion<f64>) -> [f64; 3] {
    let m = r.to_rotation_matrix().into_inner();
    let yaw = m[(1, 0)].atan2(m[(0, 0)]);
    let pitch = (-m[(2, 0)]).atan2(m[(0, 0)].hypot(m[(1, 0)]));
    let (sy, cy) = yaw.sin_cos();
    let roll = (sy * m[(0, 2)] - cy * m[(1, 2)]).atan2(cy * m[(1, 1)] - sy * m[(0, 1)]);
    [roll, pitch, yaw]
}

/// `<origin xyz rpy/>`, exact: Rust writes the shortest decimal that reads back as the same f64.
fn origin(iso: &Isometry3<f64>) -> String {
    let t = iso.translation.vector;
    let [r, p, y] = rpy(&iso.rotation);
    format!(
        "<origin xyz=\"{} {} {}\" rpy=\"{} {} {}\"/>",
        N(t.x),
        N(t.y),
        N(t.z),
        N(r),
        N(p),
        N(y)
    )
}

fn inertial(b: &Body) -> String {
    let i: &Matrix3<f64> = &b.inertia;
    format!(
        "<inertial><origin xyz=\"{} {} {}\" rpy=\"0 0 0\"/><mass value=\"{}\"/>\
         <inertia ixx=\"{}\" ixy=\"{}\" ixz=\"{}\" iyy=\"{}\" iyz=\"{}\" izz=\"{}\"/></inertial>",
        N(b.com.x),
        N(b.com.y),
        N(b.com.z),
        N(b.mass),
        N(i[(0, 0)]),
        N(i[(0, 1)]),
        N(i[(0, 2)]),
        N(i[(1, 1)]),
        N(i[(1, 2)]),
        N(i[(2, 2)])
    )
}

/// A visual (and the same collision) cylinder of `radius` from `a` to `b` (the link's frame);
/// a sphere where they meet.
fn segment(a: &Vector3<f64>, b: &Vector3<f64>, radius: f64, material: &str) -> String {
    let d = b - a;
    let length = d.norm();
    let (pose, geometry) = if length < 1e-9 {
        (
            Isometry3::translation(a.x, a.y, a.z),
            format!("<sphere radius=\"{}\"/>", N(radius)),
        )
    } else {
        let rot = UnitQuaternion::rotation_between(&Vector3::z(), &d).unwrap_or_else(|| {
            UnitQuaternion::from_axis_angle(&Vector3::x_axis(), std::f64::consts::PI)
        });
        (
            Isometry3::from_parts(((a + b) / 2.0).into(), rot),
            format!(
                "<cylinder radius=\"{}\" length=\"{}\"/>",
                N(radius),
                N(length)
            ),
        )
    };
    format!(
        "<visual>{o}<geometry>{geometry}</geometry><material name=\"{material}\"/></visual>\
         <collision>{o}<geometry>{geometry}</geometry></collision>",
        o = origin(&pose)
    )
}

fn limits(l: &crate::model::Limits) -> String {
    // URDF has no infinity: an unbounded effort or velocity is written as wmm's largest number.
    let big = |x: f64| {
        if x.is_finite() {
            x
        } else {
            crate::files::MAX_MAGNITUDE
        }
    };
    format!(
        "<limit lower=\"{}\" upper=\"{}\" effort=\"{}\" velocity=\"{}\"/>",
        N(l.lower.max(-crate::files::MAX_MAGNITUDE)),
        N(l.upper.min(crate::files::MAX_MAGNITUDE)),
        N(big(l.effort)),
        N(big(l.velocity))
    )
}

/// Builds the URDF text and the joints together, so that the two cannot disagree.
struct Builder {
    xml: String,
    joints: Vec<Joint>,
    /// The links' and joints' names so far.
    taken: Vec<String>,
}

impl Builder {
    fn link(&mut self, name: &str, body: &str) {
        self.taken.push(name.to_string());
        let _ = writeln!(self.xml, "  <link name=\"{}\">{body}</link>", esc(name));
    }

    fn joint(&mut self, joint: Joint, kind: &str, extra: &str) {
        self.taken.push(joint.name.clone());
        let a = joint.axis;
        let axis = if kind == "fixed" {
            String::new()
        } else {
            format!("<axis xyz=\"{} {} {}\"/>", N(a.x), N(a.y), N(a.z))
        };
        let _ = writeln!(
            self.xml,
            "  <joint name=\"{}\" type=\"{kind}\"><parent link=\"{}\"/><child link=\"{}\"/>{}{axis}{extra}</joint>",
            esc(&joint.name),
            esc(&joint.parent),
            esc(&joint.child),
            origin(&joint.origin),
        );
        self.joints.push(joint);
    }

    fn fixed(&mut self, name: &str, parent: &str, child: &str, origin: Isometry3<f64>) {
        self.joint(
            Joint {
                name: name.to_string(),
                parent: parent.to_string(),
                child: child.to_string(),
                origin,
                axis: Vector3::z_axis(),
                motion: Motion::Fixed,
            },
            "fixed",
            "",
        );
    }
}

/// The description of `model`: Err only when a URDF arm's file no longer reads as it did.
pub fn describe(model: &Wmm) -> Result<Description, String> {
    // A URDF arm's own links and joints first, so that the generated ones keep clear of them.
    let tree = match &model.urdf {
        Some(u) => Some(
            crate::files::urdf::subtree(&u.text, &u.base_link)
                .map_err(|d| format!("`{}`: {}", u.file, d.first().map_or("", |d| &d.message)))?,
        ),
        None => None,
    };
    let mut b = Builder {
        xml: String::new(),
        joints: Vec::new(),
        taken: tree.as_ref().map_or_else(Vec::new, |t| {
            t.links
                .iter()
                .cloned()
                .chain(t.joints.iter().map(|j| j.name.clone()))
                .collect()
        }),
    };
    let root = ["base_link", "base_footprint"]
        .into_iter()
        .find(|n| !b.taken.iter().any(|t| t == n))
        .map_or_else(|| unique("wmm_base", &b.taken), str::to_string);
    let _ = writeln!(
        b.xml,
        "  <material name=\"wmm_platform\"><color rgba=\"0.2 0.4 0.8 0.8\"/></material>\n  \
         <material name=\"wmm_wheel\"><color rgba=\"0.1 0.1 0.1 1\"/></material>\n  \
         <material name=\"wmm_link\"><color rgba=\"0.9 0.6 0.1 1\"/></material>"
    );
    platform(&mut b, model, &root);
    wheels(&mut b, model, &root);
    let mount = unique("arm_mount", &b.taken);
    let tool = unique("tool", &b.taken);
    let mut frames = vec![root.clone()];
    match (&tree, &model.urdf) {
        (Some(tree), Some(u)) => {
            frames.push(u.base_link.clone());
            b.fixed(&mount, &root, &u.base_link, model.arm.mount);
            b.xml.push_str(&tree.xml);
            for j in &tree.joints {
                let chain_joint = |name: &str| model.arm.joints.iter().position(|c| c.name == name);
                let value = chain_joint(&j.name).map(Value::Chain).or_else(|| {
                    let (name, multiplier, offset) = j.mimic.as_ref()?;
                    Some(Value::Follows {
                        joint: chain_joint(name)?,
                        multiplier: *multiplier,
                        offset: *offset,
                    })
                });
                let motion = match (value, j.kind.as_str()) {
                    (_, "fixed") | (None, _) => Motion::Fixed,
                    (Some(v), "prismatic") => Motion::Prismatic(v),
                    (Some(v), _) => Motion::Revolute(v),
                };
                // A locked joint that mimics another locked one stands at its offset.
                let locked_at = match (value, j.kind.as_str(), &j.mimic) {
                    (None, "revolute" | "continuous", Some((_, _, o))) => Isometry3::from_parts(
                        Translation3::identity(),
                        UnitQuaternion::from_axis_angle(&j.axis, *o),
                    ),
                    (None, "prismatic", Some((_, _, o))) => Isometry3::from_parts(
                        (j.axis.into_inner() * *o).into(),
                        UnitQuaternion::identity(),
                    ),
                    _ => Isometry3::identity(),
                };
                b.joints.push(Joint {
                    name: j.name.clone(),
                    parent: j.parent.clone(),
                    child: j.child.clone(),
                    origin: j.origin * locked_at,
                    axis: j.axis,
                    motion,
                });
            }
            for c in &model.arm.joints {
                let link = tree.joints.iter().find(|j| j.name == c.name);
                frames.push(link.map_or_else(String::new, |j| j.child.clone()));
            }
            let tool_joint = unique("tool_joint", &b.taken);
            b.link(&tool, "");
            b.fixed(&tool_joint, &u.tip_link, &tool, u.tool);
        }
        _ => {
            let base = unique("arm_base", &b.taken);
            frames.push(base.clone());
            dh_arm(&mut b, model, &root, &base, &mount, &tool, &mut frames);
        }
    }
    frames.push(tool);
    let name = if model.name.is_empty() {
        "wmm"
    } else {
        &model.name
    };
    let urdf = format!(
        "<?xml version=\"1.0\"?>\n<!-- {what}, written by wmm {version} -->\n<robot name=\"{}\">\n{}</robot>\n",
        esc(name),
        b.xml,
        what = match &model.urdf {
            Some(u) => format!(
                "the platform generated from the robot file; the arm as `{}` has it below `{}`",
                esc(&u.file).replace("--", "- -"),
                esc(&u.base_link).replace("--", "- -")
            ),
            None => "generated from the robot file".to_string(),
        },
        version = env!("CARGO_PKG_VERSION"),
    );
    Ok(Description {
        urdf,
        root,
        frames,
        joints: b.joints,
    })
}

/// The platform's link: its body (its own, before a URDF base link's merge), the footprint.
fn platform(b: &mut Builder, model: &Wmm, root: &str) {
    let body = model.urdf.as_ref().map_or(&model.platform, |u| &u.platform);
    let radius = model.footprint.radius();
    let [cx, cy] = model.footprint.centre();
    let o = origin(&Isometry3::translation(cx, cy, 0.1));
    let g = format!(
        "<geometry><cylinder radius=\"{}\" length=\"0.2\"/></geometry>",
        N(radius)
    );
    b.link(
        root,
        &format!(
            "{}<visual>{o}{g}<material name=\"wmm_platform\"/></visual><collision>{o}{g}</collision>",
            inertial(body)
        ),
    );
}

/// A link per wheel on its spin joint (x along the axle (cos(α+β), sin(α+β), 0), the spin
/// positive about it as φ is), below its steering or swivel joint (about the vertical).
fn wheels(b: &mut Builder, model: &Wmm, root: &str) {
    let spin0 = model.spin_index();
    for (i, w) in model.wheels.iter().enumerate() {
        let (s, c) = w.alpha.sin_cos();
        let centre = Vector3::new(w.l * c, w.l * s, w.r);
        let wheel_link = unique(&format!("{}_wheel", w.name), &b.taken);
        let turn = |a: f64| UnitQuaternion::from_axis_angle(&Vector3::z_axis(), a);
        // The joint above the spin: a steering or swivel joint (its value β in q), or none.
        let steer = match w.kind {
            WheelKind::Steerable => model
                .steerable()
                .iter()
                .position(|&k| k == i)
                .map(|k| ("steering", model.steer_index() + k, 0.0)),
            WheelKind::Castor { d } => model
                .castors()
                .iter()
                .position(|&k| k == i)
                .map(|k| ("swivel", model.castor_index() + k, d)),
            WheelKind::Fixed | WheelKind::Swedish { .. } => None,
        };
        let (spin_parent, spin_origin) = match steer {
            Some((what, k, d)) => {
                // About the vertical through A = (l, α) at the wheel's height, the link's x
                // along the axle at β: the wheel's centre d behind A (Campion's castor).
                let link = unique(&format!("{}_{what}_link", w.name), &b.taken);
                b.link(&link, "");
                let name = format!("{}_{what}", w.name);
                b.joint(
                    Joint {
                        name,
                        parent: root.to_string(),
                        child: link.clone(),
                        origin: Isometry3::from_parts(centre.into(), turn(w.alpha)),
                        axis: Vector3::z_axis(),
                        motion: Motion::Revolute(Value::Q(k)),
                    },
                    "continuous",
                    "",
                );
                (link, Isometry3::translation(0.0, -d, 0.0))
            }
            None => (
                root.to_string(),
                Isometry3::from_parts(centre.into(), turn(w.alpha + w.beta)),
            ),
        };
        let axle = Isometry3::from_parts(
            Translation3::identity(),
            UnitQuaternion::from_axis_angle(&Vector3::y_axis(), std::f64::consts::FRAC_PI_2),
        );
        let g = format!(
            "<geometry><cylinder radius=\"{}\" length=\"0.04\"/></geometry>",
            N(w.r)
        );
        b.link(
            &wheel_link,
            &format!(
                "{}<visual>{o}{g}<material name=\"wmm_wheel\"/></visual><collision>{o}{g}</collision>",
                inertial(&Body {
                    mass: 0.0,
                    com: Vector3::zeros(),
                    inertia: Matrix3::from_diagonal(&Vector3::new(
                        w.spin_inertia,
                        0.0,
                        w.steer_inertia
                    )),
                }),
                o = origin(&axle)
            ),
        );
        b.joint(
            Joint {
                name: w.name.clone(),
                parent: spin_parent,
                child: wheel_link,
                origin: spin_origin,
                axis: Vector3::x_axis(),
                motion: Motion::Revolute(Value::Q(spin0 + i)),
            },
            "continuous",
            "",
        );
    }
}

/// A DH arm: the arm's base, a link per chain joint (its inertial, a cylinder to the next
/// joint's origin at zero), the tool.
fn dh_arm(
    b: &mut Builder,
    model: &Wmm,
    root: &str,
    base: &str,
    mount: &str,
    tool: &str,
    frames: &mut Vec<String>,
) {
    let joints = &model.arm.joints;
    let radius = |k: usize| {
        let r = model.collision.radius(k);
        if r > 0.0 { r } else { 0.03 }
    };
    let next = |k: usize| {
        joints
            .get(k)
            .map_or(model.arm.tool.translation.vector, |j| {
                j.placement.translation.vector
            })
    };
    b.link(
        base,
        &segment(&Vector3::zeros(), &next(0), radius(0), "wmm_link"),
    );
    b.fixed(mount, root, base, model.arm.mount);
    let mut parent = base.to_string();
    for (j, joint) in joints.iter().enumerate() {
        let link = unique(&format!("{}_link", joint.name), &b.taken);
        b.link(
            &link,
            &format!(
                "{}{}",
                inertial(&joint.link),
                segment(&Vector3::zeros(), &next(j + 1), radius(j + 1), "wmm_link")
            ),
        );
        let (kind, motion) = match (joint.kind, joint.limits.lower.is_finite()) {
            (JointKind::Prismatic, _) => ("prismatic", Motion::Prismatic(Value::Chain(j))),
            (JointKind::Revolute, true) => ("revolute", Motion::Revolute(Value::Chain(j))),
            (JointKind::Revolute, false) => ("continuous", Motion::Revolute(Value::Chain(j))),
        };
        let mimic = joint.mimic.map_or_else(String::new, |m| {
            format!(
                "<mimic joint=\"{}\" multiplier=\"{}\" offset=\"{}\"/>",
                esc(&joints[m.joint].name),
                N(m.multiplier),
                N(m.offset)
            )
        });
        b.joint(
            Joint {
                name: joint.name.clone(),
                parent: parent.clone(),
                child: link.clone(),
                origin: joint.placement,
                axis: joint.axis,
                motion,
            },
            kind,
            &format!("{}{mimic}", limits(&joint.limits)),
        );
        frames.push(link.clone());
        parent = link;
    }
    let tool_joint = unique("tool_joint", &b.taken);
    b.link(tool, "");
    b.fixed(&tool_joint, &parent, tool, model.arm.tool);
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rpy_reads_back_to_the_last_bits_even_at_gimbal_lock() {
        use std::f64::consts::{FRAC_PI_2, PI};
        for (r, p, y) in [
            (0.3, -1.2, 2.9),
            (0.0, FRAC_PI_2, 0.0),
            (1.0, -FRAC_PI_2, 0.4),
            (3.1, FRAC_PI_2 - 3e-7, -0.2),
            (-2.0, -FRAC_PI_2 + 1e-11, 1.0),
            (0.5, 1e-9, -PI + 1e-3),
        ] {
            let q = UnitQuaternion::from_euler_angles(r, p, y);
            let [a, b, c] = rpy(&q);
            let back = UnitQuaternion::from_euler_angles(a, b, c);
            assert!(
                q.angle_to(&back) < 1e-15,
                "{r} {p} {y}: {}",
                q.angle_to(&back)
            );
        }
    }

    #[test]
    fn names_are_kept_clear_of_the_taken_ones() {
        let taken = vec!["tool".to_string(), "tool_wmm".to_string()];
        assert_eq!(unique("tool", &taken), "tool_wmm2");
        assert_eq!(unique("arm", &taken), "arm");
        assert_eq!(esc("a<\"b\">&"), "a&lt;&quot;b&quot;&gt;&amp;");
    }
}
