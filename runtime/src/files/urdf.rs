//! Arms from URDF, the ecosystem's robot description: the serial chain from a base link to a tip
//! link becomes the model's joints (placement + axis), with link inertials (fixed-attached links
//! merged into the moving link they hang from) and the fixed offset to the tip as a tool
//! transform. Problems get diagnostics located in the URDF text.
//!
//! Parsed with roxmltree, which keeps every node's byte range, so a diagnostic points at the
//! element at fault.

// Reads what a user or a robot wrote: no index or slice that could be out of range or off a
// character boundary.
#![cfg_attr(not(test), deny(clippy::indexing_slicing, clippy::string_slice))]

use std::collections::BTreeMap;

use nalgebra::{Isometry3, Matrix3, Translation3, Unit, UnitQuaternion, Vector3};
use roxmltree::{Document, Node};
use wmm_lang::{Diagnostic, Span};

use crate::model::{Body, Joint, JointKind, Limits};

/// The chain read from a URDF, with the mass of the rest of the tree.
#[derive(Debug, Clone)]
pub struct Chain {
    /// The moving joints from base to tip, each link carrying what hangs from it off the
    /// chain (fixed links, and branches locked at the URDF's zero configuration).
    pub joints: Vec<Joint>,
    /// The fixed transform from the last moving joint's frame to the tip link.
    pub tip: Isometry3<f64>,
    /// The base link and all that hangs from it rigidly before the first moving joint (and the
    /// branches off the chain rooted there), in the base link's frame: the platform carries it.
    pub base_body: Body,
    /// The moving joints off the chain, locked at zero, with the mass below each.
    pub locked: Vec<crate::model::LockedJoint>,
    /// The radius of the collision shapes about each segment of the chain (segment k + 1 from
    /// moving joint k's origin to the next one's, or to the tip, carried by the links joint k
    /// moves): [`collision_radius`] of those links, the largest; None where none has a
    /// primitive shape. Segment 0 (the base link to the first joint) is the platform's: None.
    pub radii: Vec<Option<f64>>,
}

#[derive(Debug, Clone)]
struct UJoint<'a> {
    name: &'a str,
    kind: &'a str,
    parent: &'a str,
    child: &'a str,
    origin: Isometry3<f64>,
    axis: Vector3<f64>,
    /// The `<limit>` element, read (and validated) only for the chain's moving joints.
    limit: Option<Node<'a, 'a>>,
    node: Node<'a, 'a>,
}

/// Where a diagnostic about `node` points: an element's start tag (never its whole content:
/// a link with its meshes can run over pages), an attribute's text as it is.
fn span(node: Node<'_, '_>) -> Span {
    let r = node.range();
    let text = node.document().input_text();
    let end = if node.is_element() {
        text.get(r.start..r.end)
            .unwrap_or_default()
            .find('>')
            .map_or(r.end, |k| r.start + k + 1)
    } else {
        r.end
    };
    Span::new(r.start, end)
}

fn err(node: Node<'_, '_>, message: String, help: &str) -> Diagnostic {
    crate::files::codes::urdf::value(message, span(node), help.to_string())
}

/// Parses "x y z" (three finite numbers).
fn triple(node: Node<'_, '_>, attr: &str, default: [f64; 3]) -> Result<[f64; 3], Diagnostic> {
    let Some(text) = node.attribute(attr) else {
        return Ok(default);
    };
    let v: Vec<f64> = text
        .split_whitespace()
        .map(str::parse::<f64>)
        .collect::<Result<_, _>>()
        .map_err(|_| {
            err(
                node,
                format!("`{attr}` is not three numbers: \"{text}\""),
                "write three numbers separated by spaces",
            )
        })?;
    match v[..] {
        [a, b, c] if v.iter().all(|&x| super::sane(x)) => Ok([a, b, c]),
        _ => Err(err(
            node,
            format!("`{attr}` is not three finite numbers within ±1e9: \"{text}\""),
            "write three numbers (SI units) separated by spaces",
        )),
    }
}

fn number(node: Node<'_, '_>, attr: &str) -> Result<Option<f64>, Diagnostic> {
    match node.attribute(attr) {
        None => Ok(None),
        Some(t) => t
            .trim()
            .parse::<f64>()
            .ok()
            .filter(|&x| super::sane(x))
            .map(Some)
            .ok_or_else(|| {
                err(
                    node,
                    format!("`{attr}` is not a finite number within ±1e9: \"{t}\""),
                    "write a number (SI units)",
                )
            }),
    }
}

fn child<'a>(node: Node<'a, 'a>, tag: &str) -> Option<Node<'a, 'a>> {
    node.children().find(|c| c.has_tag_name(tag))
}

/// `<origin xyz rpy>` (identity when absent); rpy as URDF: fixed axes X, Y, Z.
fn origin(node: Node<'_, '_>) -> Result<Isometry3<f64>, Diagnostic> {
    let Some(o) = child(node, "origin") else {
        return Ok(Isometry3::identity());
    };
    let [x, y, z] = triple(o, "xyz", [0.0; 3])?;
    let [r, p, w] = triple(o, "rpy", [0.0; 3])?;
    Ok(Isometry3::from_parts(
        Translation3::new(x, y, z),
        UnitQuaternion::from_euler_angles(r, p, w),
    ))
}

/// The link's inertial in its own frame; a link without `<inertial>` is massless.
fn inertial(link: Node<'_, '_>) -> Result<Body, Diagnostic> {
    let Some(i) = child(link, "inertial") else {
        return Ok(Body {
            mass: 0.0,
            com: Vector3::zeros(),
            inertia: Matrix3::zeros(),
        });
    };
    let frame = origin(i)?;
    let mass_node = child(i, "mass").ok_or_else(|| {
        err(
            i,
            "`<inertial>` has no `<mass>`".into(),
            "add <mass value=\"KG\"/>",
        )
    })?;
    let mass = number(mass_node, "value")?.unwrap_or(0.0);
    if mass < 0.0 {
        return Err(err(
            mass_node,
            format!("negative mass {mass}"),
            "a mass is >= 0, in kg",
        ));
    }
    let inertia = match child(i, "inertia") {
        None => Matrix3::zeros(),
        Some(n) => {
            let g = |a: &str| number(n, a).map(|v| v.unwrap_or(0.0));
            let (xx, yy, zz, xy, xz, yz) = (
                g("ixx")?,
                g("iyy")?,
                g("izz")?,
                g("ixy")?,
                g("ixz")?,
                g("iyz")?,
            );
            let m = Matrix3::new(xx, xy, xz, xy, yy, yz, xz, yz, zz);
            // Published URDFs carry near-zero and CAD-rounded tensors (a dummy link's 1e-9, a
            // triangle inequality broken in the last digit): only what no body can have is
            // refused.
            let least = m.symmetric_eigenvalues().min();
            if !m.iter().all(|v| v.is_finite()) || least < -1e-9 * m.amax().max(1e-12) {
                return Err(err(
                    n,
                    format!("an inertia with a negative principal moment ({least:.3e} kg·m²)"),
                    "give the inertia about the centre of mass: symmetric positive semi-definite, in kg·m²",
                ));
            }
            m
        }
    };
    let rot = frame.rotation.to_rotation_matrix();
    Ok(Body {
        mass,
        com: frame.translation.vector,
        inertia: rot * inertia * rot.transpose(),
    })
}

/// The radius of a link's `<collision>` shapes about the segment it carries, m: a cylinder's,
/// a sphere's or a capsule's radius, half the middle side of a box (the segment along its
/// longest); the largest of its shapes; None when it has none but meshes.
fn collision_radius(link: Node<'_, '_>) -> Result<Option<f64>, Diagnostic> {
    let mut best: Option<f64> = None;
    for c in link.children().filter(|n| n.has_tag_name("collision")) {
        let Some(g) = child(c, "geometry") else {
            continue;
        };
        for shape in g.children().filter(|n| n.is_element()) {
            let r = match shape.tag_name().name() {
                "cylinder" | "sphere" | "capsule" => number(shape, "radius")?,
                "box" => {
                    let [x, y, z] = triple(shape, "size", [0.0; 3])?;
                    let mut sides = [x.abs(), y.abs(), z.abs()];
                    sides.sort_by(f64::total_cmp);
                    Some(sides[1] / 2.0)
                }
                _ => None,
            };
            if let Some(r) = r {
                if !(r >= 0.0 && r.is_finite()) {
                    return Err(err(
                        shape,
                        format!("a collision shape of size {r}"),
                        "give the shape's radius or sides in metres, 0 or more",
                    ));
                }
                best = Some(best.map_or(r, |b: f64| b.max(r)));
            }
        }
    }
    Ok(best)
}

/// `b` expressed in a frame where `b`'s frame is at `t`, added to `a` (same frame as `a`).
pub(crate) fn merge(a: &Body, b: &Body, t: &Isometry3<f64>) -> Body {
    a.joined(b, t)
}

/// Reads the chain from `base` to `tip` in the URDF text `src`.
pub fn chain(src: &str, base: &str, tip: &str) -> Result<Chain, Vec<Diagnostic>> {
    // xacro's macros (`xmlns:xacro`, `<xacro:...>`, `${...}`) must be expanded first.
    if let Some(k) = src.find("xmlns:xacro").or_else(|| src.find("<xacro:")) {
        let end = src
            .get(k..)
            .and_then(|rest| rest.find('>'))
            .map_or(src.len(), |e| k + e + 1);
        return Err(vec![crate::files::codes::urdf::xacro(Span::new(k, end))]);
    }
    let doc = Document::parse(src).map_err(|e| {
        let pos = e.pos();
        let offset = super::ron::offset_of(src, pos.row as usize, pos.col as usize);
        vec![crate::files::codes::urdf::syntax(
            &e,
            Span::new(offset, (offset + 1).min(src.len())),
        )]
    })?;
    let root = doc.root_element();
    if !root.has_tag_name("robot") {
        return Err(vec![err(
            root,
            format!(
                "the root element is `<{}>`, not `<robot>`",
                root.tag_name().name()
            ),
            "a URDF file's root element is <robot>",
        )]);
    }
    let mut links = BTreeMap::new();
    for l in root.children().filter(|c| c.has_tag_name("link")) {
        let name = l.attribute("name").ok_or_else(|| {
            vec![err(
                l,
                "a `<link>` without a name".into(),
                "add name=\"...\"",
            )]
        })?;
        if links.insert(name, l).is_some() {
            return Err(vec![err(
                l,
                format!("the link `{name}` is declared twice"),
                "give every <link> its own name",
            )]);
        }
    }
    let mut joints: Vec<UJoint<'_>> = Vec::new();
    let mut problems = Vec::new();
    for j in root.children().filter(|c| c.has_tag_name("joint")) {
        match joint(j, &mut problems) {
            Ok(uj) => joints.push(uj),
            Err(d) => problems.push(d),
        }
    }
    // Problems of a joint's own elements are reported with the chain's limits below, all at
    // once; a chain that cannot be followed is then explained by them.
    let fail = |mut problems: Vec<Diagnostic>, more: Diagnostic| {
        if problems.is_empty() {
            problems.push(more);
        }
        problems
    };
    for (name, what) in [(base, "base"), (tip, "tip")] {
        if !links.contains_key(name) {
            let names: Vec<&str> = links.keys().copied().collect();
            return Err(fail(
                problems,
                crate::files::codes::urdf::unknown_link(name, what, None, &names, span(root)),
            ));
        }
    }
    // A link by name: every name looked up below was checked to be a declared link (the root
    // element stands in otherwise, so that no look-up can panic).
    let node_of = |name: &str| links.get(name).copied().unwrap_or(root);
    // A chain from `world` (or `odom`, `map`), or through a floating or planar joint, models
    // the platform's motion as joints: the robot file's wheels do that.
    if let Some(v) = ["world", "odom", "map"].iter().find(|w| **w == base) {
        return Err(vec![crate::files::codes::urdf::virtual_base(
            format!("the chain starts at `{v}`"),
            "the world, not the robot",
            span(node_of(base)),
        )]);
    }
    // Every joint joins declared links.
    for j in &joints {
        for (link, role) in [(j.parent, "parent"), (j.child, "child")] {
            if !links.contains_key(link) {
                let names: Vec<&str> = links.keys().copied().collect();
                return Err(vec![crate::files::codes::urdf::unknown_link(
                    link,
                    role,
                    Some(j.name),
                    &names,
                    span(j.node),
                )]);
            }
        }
    }
    // Each link has at most one parent joint: the URDF is a tree.
    let mut parent_of: BTreeMap<&str, &UJoint<'_>> = BTreeMap::new();
    for j in &joints {
        if let Some(first) = parent_of.insert(j.child, j) {
            return Err(vec![err(
                j.node,
                format!(
                    "the link `{}` has two parent joints, `{}` and `{}`",
                    j.child, first.name, j.name
                ),
                "a URDF is a tree: each link has at most one parent joint",
            )]);
        }
    }
    // Walk up from the tip to the base through each link's parent joint.
    let mut path = Vec::new();
    let mut at = tip;
    while at != base {
        let Some(&j) = parent_of.get(at) else {
            return Err(fail(
                problems,
                err(
                    node_of(at),
                    format!(
                        "no chain of joints leads from `{base}` to `{tip}`: `{at}` has no parent joint"
                    ),
                    "check base_link and tip_link: the tip must hang below the base",
                ),
            ));
        };
        if path.len() > joints.len() {
            return Err(vec![err(
                j.node,
                "the joints form a cycle".into(),
                "a URDF is a tree: each link has at most one parent joint",
            )]);
        }
        path.push(j);
        at = j.parent;
    }
    path.reverse();
    if let Some(j) = path
        .iter()
        .find(|j| matches!(j.kind, "floating" | "planar"))
    {
        return Err(vec![crate::files::codes::urdf::virtual_base(
            format!("the chain passes through the {} joint `{}`", j.kind, j.name),
            "a virtual joint of the platform",
            span(j.node),
        )]);
    }
    // The limits of the chain's moving joints (only theirs are used), with the joints' own
    // problems, in the file's order.
    let moving: Vec<&UJoint<'_>> = path
        .iter()
        .copied()
        .filter(|j| matches!(j.kind, "revolute" | "continuous" | "prismatic"))
        .collect();
    let mut limits = Vec::new();
    for j in &moving {
        // A mimic joint without a <limit> is bounded by the joint it follows.
        if j.limit.is_none() && child(j.node, "mimic").is_some() {
            limits.push(Limits {
                lower: f64::NEG_INFINITY,
                upper: f64::INFINITY,
                velocity: f64::INFINITY,
                effort: f64::INFINITY,
            });
            continue;
        }
        match chain_limits(j) {
            Ok(l) => limits.push(l),
            Err(d) => problems.push(d),
        }
    }
    let mimics = chain_mimics(&moving, &mut problems);
    if !problems.is_empty() {
        problems.sort_by_key(|d| d.labels.first().map_or(0, |l| l.span.start));
        return Err(problems);
    }
    let mut limits = limits.into_iter();
    let mut mimics = mimics.into_iter();
    // The chain's links: which body carries each (None: the base's, Some(k): moving joint
    // k's) and the link's frame in that body's frame.
    let mut owner: BTreeMap<&str, (Option<usize>, Isometry3<f64>)> = BTreeMap::new();
    owner.insert(base, (None, Isometry3::identity()));
    let mut base_body = inertial(node_of(base)).map_err(|d| vec![d])?;
    let mut out: Vec<Joint> = Vec::new();
    let mut pending = Isometry3::identity();
    for j in &path {
        let t = pending * j.origin;
        let body = inertial(node_of(j.child)).map_err(|d| vec![d])?;
        match j.kind {
            "fixed" => {
                // The child hangs rigidly from the last moving link (or from the base).
                match out.last_mut() {
                    Some(last) => last.link = merge(&last.link, &body, &t),
                    None => base_body = merge(&base_body, &body, &t),
                }
                owner.insert(j.child, (out.len().checked_sub(1), t));
                pending = t;
            }
            "revolute" | "continuous" | "prismatic" => {
                let limits = limits.next().expect("one per moving joint of the chain");
                let mimic = mimics.next().expect("one per moving joint of the chain");
                out.push(Joint {
                    name: j.name.to_string(),
                    kind: if j.kind == "prismatic" {
                        JointKind::Prismatic
                    } else {
                        JointKind::Revolute
                    },
                    placement: t,
                    axis: Unit::new_normalize(j.axis),
                    limits,
                    link: body,
                    mimic: mimic.map(|(m, _)| m),
                    // URDF has no rotor inertia; a robot file's `armature` may add it.
                    armature: 0.0,
                });
                owner.insert(j.child, (Some(out.len() - 1), Isometry3::identity()));
                pending = Isometry3::identity();
            }
            other => {
                return Err(vec![err(
                    j.node,
                    format!("the joint `{}` is of type `{other}`", j.name),
                    "an arm chain takes revolute, continuous, prismatic and fixed joints",
                )]);
            }
        }
    }
    if out.is_empty() {
        return Err(vec![err(
            root,
            format!("no moving joint between `{base}` and `{tip}`"),
            "choose base_link and tip_link around the arm's joints",
        )]);
    }
    // Each segment's collision radius from the chain's links that carry it.
    let mut radii: Vec<Option<f64>> = vec![None; out.len() + 1];
    for (&name, &(o, _)) in &owner {
        if let Some(k) = o
            && let Some(r) = collision_radius(node_of(name)).map_err(|d| vec![d])?
            && let Some(slot) = radii.get_mut(k + 1)
        {
            *slot = Some(slot.map_or(r, |b| b.max(r)));
        }
    }
    // Every other link is carried, at the URDF's zero configuration, by the chain link it hangs
    // from: its inertial merged there, the moving joints on the way locked.
    let mut locked: Vec<crate::model::LockedJoint> = Vec::new();
    for (&name, &node) in &links {
        if owner.contains_key(name) {
            continue;
        }
        let mut t = Isometry3::identity();
        let mut via: Vec<&str> = Vec::new();
        let mut up = name;
        let carrier = loop {
            if let Some(&(o, frame)) = owner.get(up) {
                break Some((o, frame * t));
            }
            let Some(&j) = parent_of.get(up) else {
                // A link outside the base's subtree (above it, or in another tree): not part of
                // this arm.
                break None;
            };
            if via.len() > joints.len() {
                return Err(vec![err(
                    j.node,
                    "the joints form a cycle".into(),
                    "a URDF is a tree: each link has at most one parent joint",
                )]);
            }
            t = j.origin * t;
            if j.kind != "fixed" {
                via.push(j.name);
            }
            up = j.parent;
        };
        let Some((o, t)) = carrier else {
            continue;
        };
        let body = inertial(node).map_err(|d| vec![d])?;
        match o.and_then(|k| out.get_mut(k)) {
            Some(joint) => joint.link = merge(&joint.link, &body, &t),
            None => base_body = merge(&base_body, &body, &t),
        }
        for v in via {
            match locked.iter_mut().find(|l| l.name == v) {
                Some(l) => l.mass += body.mass,
                None => locked.push(crate::model::LockedJoint {
                    name: v.to_string(),
                    mass: body.mass,
                }),
            }
        }
    }
    // Each coordinate must keep a range under its followers' limits.
    if let Err((k, why)) = crate::model::chain_axes(&out) {
        let at = moving
            .get(k)
            .map_or(root, |m| child(m.node, "mimic").unwrap_or(m.node));
        return Err(vec![crate::files::codes::urdf::mimic(
            why,
            span(at),
            "check the coupling's multiplier and offset against both joints' <limit>",
        )]);
    }
    Ok(Chain {
        joints: out,
        tip: pending,
        base_body,
        locked,
        radii,
    })
}

/// A joint of a URDF's tree below a link ([`subtree`]).
#[derive(Debug, Clone, PartialEq)]
pub struct TreeJoint {
    pub name: String,
    /// `revolute`, `continuous`, `prismatic`, `fixed`, ... as the file has it.
    pub kind: String,
    pub parent: String,
    pub child: String,
    pub origin: Isometry3<f64>,
    pub axis: Unit<Vector3<f64>>,
    /// `<mimic joint multiplier offset>`: θ = multiplier · θ_joint + offset.
    pub mimic: Option<(String, f64, f64)>,
}

/// The part of a URDF below a link: its links and joints, parents before children, and their
/// elements' text as the file has it (with the file's top-level `<material>`s, which visuals
/// name), for a description of the whole robot that keeps the file's own meshes.
#[derive(Debug, Clone, PartialEq)]
pub struct Subtree {
    pub links: Vec<String>,
    pub joints: Vec<TreeJoint>,
    pub xml: String,
}

/// The links and joints of the URDF `src` that hang from `base` (the base included), for a
/// URDF that [`chain`] read.
pub fn subtree(src: &str, base: &str) -> Result<Subtree, Vec<Diagnostic>> {
    let doc = Document::parse(src).map_err(|e| {
        vec![crate::files::codes::urdf::syntax(
            &e,
            Span::new(0, 1.min(src.len())),
        )]
    })?;
    let root = doc.root_element();
    let text = |n: Node<'_, '_>| src.get(n.range()).unwrap_or_default();
    let links: BTreeMap<&str, Node<'_, '_>> = root
        .children()
        .filter(|c| c.has_tag_name("link"))
        .filter_map(|l| Some((l.attribute("name")?, l)))
        .collect();
    let mut problems = Vec::new();
    let joints: Vec<UJoint<'_>> = root
        .children()
        .filter(|c| c.has_tag_name("joint"))
        .filter_map(|j| joint(j, &mut problems).ok())
        .collect();
    let mut out = Subtree {
        links: vec![base.to_string()],
        joints: Vec::new(),
        xml: String::new(),
    };
    for m in root.children().filter(|c| c.has_tag_name("material")) {
        out.xml.push_str("  ");
        out.xml.push_str(text(m));
        out.xml.push('\n');
    }
    let mut k = 0;
    while let Some(parent) = out.links.get(k).cloned() {
        k += 1;
        if let Some(l) = links.get(parent.as_str()) {
            out.xml.push_str("  ");
            out.xml.push_str(text(*l));
            out.xml.push('\n');
        }
        for j in joints.iter().filter(|j| j.parent == parent) {
            // A tree (checked by `chain`): a link seen twice would be a cycle.
            if out.links.iter().any(|l| l == j.child) {
                continue;
            }
            out.links.push(j.child.to_string());
            out.xml.push_str("  ");
            out.xml.push_str(text(j.node));
            out.xml.push('\n');
            out.joints.push(TreeJoint {
                name: j.name.to_string(),
                kind: j.kind.to_string(),
                parent: j.parent.to_string(),
                child: j.child.to_string(),
                origin: j.origin,
                axis: Unit::new_normalize(j.axis),
                mimic: child(j.node, "mimic").and_then(|m| {
                    let number = |attr: &str, default: f64| {
                        m.attribute(attr)
                            .map_or(Some(default), |v| v.trim().parse::<f64>().ok())
                    };
                    Some((
                        m.attribute("joint")?.to_string(),
                        number("multiplier", 1.0)?,
                        number("offset", 0.0)?,
                    ))
                }),
            });
        }
    }
    Ok(out)
}

/// The `<mimic>` of each of the chain's moving joints, resolved to the joint that is a
/// coordinate: Some((θ_j = m θ_i + o with i that joint's index among `moving`, the element)).
/// A joint that mimics one off the chain is a coordinate of its own (the one it mimics is
/// locked with the other off-chain joints). Problems go to `problems`.
fn chain_mimics<'a>(
    moving: &[&UJoint<'a>],
    problems: &mut Vec<Diagnostic>,
) -> Vec<Option<(crate::model::Mimic, Node<'a, 'a>)>> {
    let index = |name: &str| moving.iter().position(|j| j.name == name);
    // The direct couplings first: (index followed, multiplier, offset).
    let direct: Vec<Option<(usize, f64, f64, Node<'a, 'a>)>> = moving
        .iter()
        .map(|j| {
            let m = child(j.node, "mimic")?;
            let Some(of) = m.attribute("joint") else {
                problems.push(crate::files::codes::urdf::mimic(
                    format!("the `<mimic>` of `{}` names no joint", j.name),
                    span(m),
                    "add joint=\"...\": the joint this one follows",
                ));
                return None;
            };
            let mut factor = |attr: &str, default: f64| match number(m, attr) {
                Ok(v) => v.unwrap_or(default),
                Err(d) => {
                    problems.push(d);
                    default
                }
            };
            let (mult, off) = (factor("multiplier", 1.0), factor("offset", 0.0));
            if mult == 0.0 {
                problems.push(crate::files::codes::urdf::mimic(
                    format!(
                        "`{}` mimics `{of}` with multiplier 0: it would never move",
                        j.name
                    ),
                    span(m),
                    "give a non-zero multiplier, or make the joint fixed",
                ));
                return None;
            }
            if of == j.name {
                problems.push(crate::files::codes::urdf::mimic(
                    format!("`{}` mimics itself", j.name),
                    span(m),
                    "name the joint it follows",
                ));
                return None;
            }
            Some((index(of)?, mult, off, m))
        })
        .collect();
    // Then each resolved to the end of its mimic chain: θ = m₁(m₂ θ + o₂) + o₁.
    (0..moving.len())
        .map(|j| {
            let (mut at, mut mult, mut off, node) = direct.get(j).copied().flatten()?;
            let mut steps = 0;
            while let Some((next, m2, o2, _)) = direct.get(at).copied().flatten() {
                steps += 1;
                if steps > moving.len() {
                    problems.push(crate::files::codes::urdf::mimic(
                        format!(
                            "the mimic joints from `{}` form a cycle",
                            moving.get(j).map_or("?", |m| m.name)
                        ),
                        span(node),
                        "one joint of the coupled set must be free (no <mimic>)",
                    ));
                    return None;
                }
                off += mult * o2;
                mult *= m2;
                at = next;
            }
            Some((
                crate::model::Mimic {
                    joint: at,
                    multiplier: mult,
                    offset: off,
                },
                node,
            ))
        })
        .collect()
}

/// The limits of a moving joint of the chain: `<limit>` required on revolute and prismatic
/// joints, lower below upper (continuous joints have none), positive velocity and effort.
fn chain_limits(j: &UJoint<'_>) -> Result<Limits, Diagnostic> {
    let Some(l) = j.limit else {
        if j.kind == "continuous" {
            return Ok(Limits {
                lower: f64::NEG_INFINITY,
                upper: f64::INFINITY,
                velocity: f64::INFINITY,
                effort: f64::INFINITY,
            });
        }
        return Err(err(
            j.node,
            format!("the {} joint `{}` has no `<limit>`", j.kind, j.name),
            "URDF requires <limit lower upper effort velocity> for revolute and prismatic joints",
        ));
    };
    let name = j.name;
    let get = |a: &str, default: f64| number(l, a).map(|v| v.unwrap_or(default));
    let continuous = j.kind == "continuous";
    let lower = if continuous {
        f64::NEG_INFINITY
    } else {
        get("lower", 0.0)?
    };
    let upper = if continuous {
        f64::INFINITY
    } else {
        get("upper", 0.0)?
    };
    let (velocity, effort) = (
        get("velocity", f64::INFINITY)?,
        get("effort", f64::INFINITY)?,
    );
    if lower >= upper {
        return Err(err(
            l,
            format!("the joint `{name}` has lower limit {lower} not below upper {upper}"),
            "swap `lower` and `upper`, or widen the range",
        ));
    }
    if velocity <= 0.0 || effort <= 0.0 {
        return Err(err(
            l,
            format!("the joint `{name}` has a velocity or effort limit that is not positive"),
            "limits are magnitudes: give positive `velocity` and `effort`",
        ));
    }
    Ok(Limits {
        lower,
        upper,
        velocity,
        effort,
    })
}

/// A joint's structure; what is wrong with its axis or origin goes to `problems`.
fn joint<'a>(j: Node<'a, 'a>, problems: &mut Vec<Diagnostic>) -> Result<UJoint<'a>, Diagnostic> {
    let name = j
        .attribute("name")
        .ok_or_else(|| err(j, "a `<joint>` without a name".into(), "add name=\"...\""))?;
    let kind = j.attribute("type").ok_or_else(|| {
        err(
            j,
            format!("the joint `{name}` has no type"),
            "add type=\"revolute\" (or continuous, prismatic, fixed)",
        )
    })?;
    let link_of = |tag: &str| {
        child(j, tag)
            .and_then(|n| n.attribute("link"))
            .ok_or_else(|| {
                err(
                    j,
                    format!("the joint `{name}` has no `<{tag} link=...>`"),
                    "every joint names its parent and child links",
                )
            })
    };
    let (parent, child_link) = (link_of("parent")?, link_of("child")?);
    // A bad axis or origin is reported and replaced by a default, so that the tree can still be
    // followed and its other problems found.
    let axis = match child(j, "axis").map(|a| triple(a, "xyz", [1.0, 0.0, 0.0])) {
        Some(Ok(a)) => Vector3::from(a),
        Some(Err(d)) => {
            problems.push(d);
            Vector3::z()
        }
        None => Vector3::x(),
    };
    if kind != "fixed" && axis.norm() < 1e-9 {
        problems.push(err(
            j,
            format!("the joint `{name}` has a zero axis"),
            "give <axis xyz=\"0 0 1\"/> a non-zero direction",
        ));
    }
    if let Some(second) = j.children().filter(|c| c.has_tag_name("limit")).nth(1) {
        problems.push(err(
            second,
            format!("the joint `{name}` has a second `<limit>`"),
            "keep one <limit> per joint: which one holds would be a guess",
        ));
    }
    let origin = origin(j).unwrap_or_else(|d| {
        problems.push(d);
        Isometry3::identity()
    });
    Ok(UJoint {
        name,
        kind,
        parent,
        child: child_link,
        origin,
        axis: if axis.norm() < 1e-9 {
            Vector3::z()
        } else {
            axis
        },
        limit: child(j, "limit"),
        node: j,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fixed_links_merge_by_the_parallel_axis_theorem() {
        let a = Body {
            mass: 2.0,
            com: Vector3::zeros(),
            inertia: Matrix3::identity() * 0.1,
        };
        let b = Body {
            mass: 2.0,
            com: Vector3::zeros(),
            inertia: Matrix3::identity() * 0.1,
        };
        let m = merge(&a, &b, &Isometry3::translation(1.0, 0.0, 0.0));
        assert_eq!(m.mass, 4.0);
        assert!((m.com - Vector3::new(0.5, 0.0, 0.0)).norm() < 1e-15);
        // Two point-like masses 1 m apart: + 2 · 2 · 0.5² about y and z.
        assert!((m.inertia[(0, 0)] - 0.2).abs() < 1e-15);
        assert!((m.inertia[(1, 1)] - 1.2).abs() < 1e-15);
    }

    #[test]
    fn bad_urdf_is_located() {
        let src = "<robot name=\"r\">\n  <link name=\"a\"/>\n  <link name=\"b\"/>\n  <joint name=\"j\" type=\"revolute\">\n    <parent link=\"a\"/><child link=\"b\"/>\n  </joint>\n</robot>\n";
        let d = chain(src, "a", "b").expect_err("no limit");
        assert!(d[0].message.contains("has no `<limit>`"), "{d:?}");
        assert_eq!(
            &src[d[0].labels[0].span.start..d[0].labels[0].span.start + 6],
            "<joint"
        );
        let d = chain("<robot><oops></robot>", "a", "b").expect_err("not XML");
        assert_eq!(d[0].code, "wmm::urdf::syntax");
        let d = chain(
            src.replace("type=\"revolute\"", "type=\"fixed\"").as_str(),
            "a",
            "c",
        )
        .expect_err("no link c");
        assert!(d[0].message.contains("no link named `c`"));
    }

    #[test]
    fn virtual_platform_joints_and_second_limits_are_explained() {
        let lim = "<limit lower=\"-1\" upper=\"1\" velocity=\"1\" effort=\"1\"/>";
        let src = format!(
            "<robot name=\"r\"><link name=\"odom\"/><link name=\"base\"/><link name=\"l1\"/>
             <joint name=\"float\" type=\"floating\"><parent link=\"odom\"/><child link=\"base\"/></joint>
             <joint name=\"j1\" type=\"revolute\"><parent link=\"base\"/><child link=\"l1\"/>{lim}{lim}</joint>
             </robot>"
        );
        let d = chain(&src, "odom", "l1").expect_err("from odom");
        assert_eq!(d[0].code, "wmm::urdf::virtual_base", "{d:?}");
        let renamed = src.replace("\"odom\"", "\"root\"");
        let d = chain(&renamed, "root", "l1").expect_err("through a floating joint");
        assert!(
            d.iter()
                .any(|d| d.message.contains("floating joint `float`")),
            "{d:?}"
        );
        // From the base, the floating joint is off the chain; the second <limit> is reported,
        // at the second element, without echoing the joint.
        let d = chain(&renamed, "base", "l1").expect_err("two limits");
        assert!(d[0].message.contains("second `<limit>`"), "{d:?}");
        let at = d[0].labels[0].span;
        assert_eq!(&renamed[at.start..at.end], lim);
    }
}
