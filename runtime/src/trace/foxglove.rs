//! Foxglove's well-known schemas, JSON-encoded, so that a trace opens and animates in Foxglove:
//! the robot's URDF on `/robot_description` ([`crate::files::description`]), its TF tree named
//! after the URDF's links as `foxglove.FrameTransforms` (`odom → base_link`, the moving joints
//! and the set-point each tick on `/tf`, the fixed joints once on `/tf_static`),
//! `foxglove.SceneUpdate` on `/scene` (published once: the scene's boards and obstacles in
//! `odom`, and the robot's footprint, wheels, links and set-point for a viewer without the
//! URDF, each locked to its frame, so that `/tf` alone animates them); and the joint states by
//! name on `/joint_states` (`sensor_msgs/msg/JointState`'s fields), from which a URDF layer
//! animates too, and plots pick a joint by name.

use nalgebra::{Isometry3, UnitQuaternion, Vector3};
use serde_json::{Value, json};

use crate::{files::scene::Scene, model::Wmm};

pub const TF_TOPIC: &str = "/tf";
/// The transforms that never change (fixed joints, joints locked off the arm's chain), once.
pub const TF_STATIC_TOPIC: &str = "/tf_static";
/// The URDF ([`crate::files::description`]), once, as a `std_msgs/msg/String`.
pub const ROBOT_DESCRIPTION_TOPIC: &str = "/robot_description";
/// The TF tree's root: the world's frame, where the scene is and the platform's pose is from.
pub const WORLD_FRAME: &str = "odom";
/// The operational set-point's frame, a child of [`WORLD_FRAME`].
pub const SET_POINT_FRAME: &str = "set_point";

/// `std_msgs/msg/String`'s one field, JSON-encoded: the URDF of `/robot_description`.
pub const STRING_SCHEMA: &str = r#"{
  "title": "std_msgs/msg/String",
  "type": "object",
  "properties": {"data": {"type": "string"}}
}"#;
pub const SCENE_TOPIC: &str = "/scene";
pub const JOINT_STATES_TOPIC: &str = "/joint_states";

/// A `sensor_msgs/msg/JointState`'s fields, JSON-encoded: each joint coordinate of q by name
/// with its position (rad, or m for a prismatic joint), velocity and, under torque control,
/// effort (N·m or N; 0 for an axis without a motor).
pub const JOINT_STATE_SCHEMA: &str = r#"{
  "title": "sensor_msgs/msg/JointState",
  "type": "object",
  "properties": {
    "header": {"type": "object", "properties": {
      "stamp": {"type": "object", "properties": {"sec": {"type": "integer"}, "nsec": {"type": "integer"}}},
      "frame_id": {"type": "string"}}},
    "name": {"type": "array", "items": {"type": "string"}},
    "position": {"type": "array", "items": {"type": ["number", "null"]}},
    "velocity": {"type": "array", "items": {"type": ["number", "null"]}},
    "effort": {"type": "array", "items": {"type": ["number", "null"]}}
  }
}"#;

/// The joint states of each tick: q's joint coordinates' names, positions, velocities
/// (q̇ = S(q) u) and efforts (the actuators' torques), into a reused buffer.
#[derive(Debug)]
pub struct JointStates {
    names: Vec<String>,
    coords: Vec<usize>,
    /// For each joint coordinate, its actuator's index in Γ (a motor on that axis).
    actuator: Vec<Option<usize>>,
    sigma: nalgebra::DMatrix<f64>,
    s: nalgebra::DMatrix<f64>,
    position: Vec<f64>,
    velocity: Vec<f64>,
    effort: Vec<f64>,
}

impl JointStates {
    pub fn new(model: &Wmm) -> Self {
        let (coords, names): (Vec<usize>, Vec<String>) =
            model.joint_coordinates().into_iter().unzip();
        let actuators = crate::dynamics::actuators(model);
        let actuator = coords
            .iter()
            .map(|&k| actuators.iter().position(|a| a.coord == k))
            .collect();
        JointStates {
            position: Vec::with_capacity(names.len()),
            velocity: Vec::with_capacity(names.len()),
            effort: Vec::with_capacity(names.len()),
            names,
            coords,
            actuator,
            sigma: nalgebra::DMatrix::zeros(3, model.delta_mob()),
            s: nalgebra::DMatrix::zeros(model.n(), model.ndof()),
        }
    }

    /// The names, in the messages' order.
    pub fn names(&self) -> &[String] {
        &self.names
    }

    /// Positions, velocities and efforts at configuration `q`, inputs `u` and torques
    /// `torque` (empty: no efforts).
    pub(crate) fn fill(&mut self, model: &Wmm, q: &[f64], u: &[f64], torque: &[f64]) {
        self.position.clear();
        self.velocity.clear();
        self.effort.clear();
        let whole = q.len() == model.n() && u.len() == model.ndof();
        if whole {
            model.sigma_into(q, &mut self.sigma);
            model.s_into(q, &self.sigma, &mut self.s);
        }
        for (&k, actuator) in self.coords.iter().zip(&self.actuator) {
            self.position.push(q.get(k).copied().unwrap_or(f64::NAN));
            let v = if whole {
                (0..u.len()).map(|c| self.s[(k, c)] * u[c]).sum()
            } else {
                f64::NAN
            };
            self.velocity.push(v);
            if !torque.is_empty() {
                self.effort
                    .push(actuator.and_then(|a| torque.get(a).copied()).unwrap_or(0.0));
            }
        }
    }

    /// The message of configuration `q`, inputs `u` and torques `torque` (empty: no
    /// efforts) at log time `ns`, JSON-encoded into `out` (cleared first).
    pub fn write(
        &mut self,
        out: &mut Vec<u8>,
        model: &Wmm,
        q: &[f64],
        u: &[f64],
        torque: &[f64],
        ns: u64,
    ) -> Result<(), serde_json::Error> {
        self.fill(model, q, u, torque);
        out.clear();
        serde_json::to_writer(
            out,
            &JointState {
                header: Header {
                    stamp: Stamp::at(ns),
                    frame_id: "",
                },
                name: &self.names,
                position: &self.position,
                velocity: &self.velocity,
                effort: &self.effort,
            },
        )
    }

    /// The last filled positions, velocities and efforts ([`JointStates::fill`]).
    pub(crate) fn values(&self) -> [&[f64]; 3] {
        [&self.position, &self.velocity, &self.effort]
    }
}

#[derive(serde::Serialize)]
struct Header<'a> {
    stamp: Stamp,
    frame_id: &'a str,
}

#[derive(serde::Serialize)]
struct JointState<'a> {
    header: Header<'a>,
    name: &'a [String],
    position: &'a [f64],
    velocity: &'a [f64],
    effort: &'a [f64],
}

/// Foxglove's `foxglove.Log` (the fields wmm writes; the viewers know it by name).
pub const LOG_SCHEMA: &str = r#"{
  "title": "foxglove.Log",
  "description": "A log message",
  "type": "object",
  "properties": {
    "timestamp": {"type": "object", "properties": {"sec": {"type": "integer"}, "nsec": {"type": "integer"}}},
    "level": {"type": "integer", "description": "0 unknown, 1 debug, 2 info, 3 warning, 4 error, 5 fatal"},
    "message": {"type": "string"},
    "name": {"type": "string"},
    "file": {"type": "string"},
    "line": {"type": "integer"}
  }
}"#;

/// JSON schemas of the two messages (the parts wmm writes; Foxglove knows them by name).
pub const FRAME_TRANSFORMS_SCHEMA: &str = r#"{
  "title": "foxglove.FrameTransforms",
  "type": "object",
  "properties": {
    "transforms": {"type": "array", "items": {"type": "object", "properties": {
      "timestamp": {"type": "object", "properties": {"sec": {"type": "integer"}, "nsec": {"type": "integer"}}},
      "parent_frame_id": {"type": "string"},
      "child_frame_id": {"type": "string"},
      "translation": {"type": "object", "properties": {"x": {"type": "number"}, "y": {"type": "number"}, "z": {"type": "number"}}},
      "rotation": {"type": "object", "properties": {"x": {"type": "number"}, "y": {"type": "number"}, "z": {"type": "number"}, "w": {"type": "number"}}}
    }}}
  }
}"#;

pub const SCENE_UPDATE_SCHEMA: &str = r#"{
  "title": "foxglove.SceneUpdate",
  "type": "object",
  "properties": {
    "deletions": {"type": "array"},
    "entities": {"type": "array", "items": {"type": "object", "properties": {
      "timestamp": {"type": "object"}, "frame_id": {"type": "string"}, "id": {"type": "string"},
      "lifetime": {"type": "object"}, "frame_locked": {"type": "boolean"},
      "cubes": {"type": "array"}, "spheres": {"type": "array"}, "cylinders": {"type": "array"},
      "lines": {"type": "array"}
    }}}
  }
}"#;

/// A log time (ns) as Foxglove's `{sec, nsec}`.
pub(crate) fn stamp(ns: u64) -> Value {
    let Stamp { sec, nsec } = Stamp::at(ns);
    json!({"sec": sec, "nsec": nsec})
}

fn vec3(v: &Vector3<f64>) -> Value {
    json!({"x": v.x, "y": v.y, "z": v.z})
}

fn quat(r: &UnitQuaternion<f64>) -> Value {
    json!({"x": r.i, "y": r.j, "z": r.k, "w": r.w})
}

fn pose(iso: &Isometry3<f64>) -> Value {
    json!({"position": vec3(&iso.translation.vector), "orientation": quat(&iso.rotation)})
}

fn color(r: f64, g: f64, b: f64, a: f64) -> Value {
    json!({"r": r, "g": g, "b": b, "a": a})
}

/// `foxglove.FrameTransforms`: each (parent, child) of `pairs` with its pose of `poses`,
/// JSON-encoded into `out` (cleared first): typed and borrowed, so that a tick allocates
/// nothing once `out` has grown to a message's size.
pub fn write_frame_transforms(
    out: &mut Vec<u8>,
    pairs: &[(String, String)],
    poses: &[Isometry3<f64>],
    ns: u64,
) -> Result<(), serde_json::Error> {
    out.clear();
    serde_json::to_writer(
        out,
        &FrameTransforms {
            transforms: Transforms {
                pairs,
                poses,
                stamp: Stamp::at(ns),
            },
        },
    )
}

#[derive(serde::Serialize)]
struct FrameTransforms<'a> {
    transforms: Transforms<'a>,
}

/// Each pair with its pose, as a `foxglove.FrameTransform`.
struct Transforms<'a> {
    pairs: &'a [(String, String)],
    poses: &'a [Isometry3<f64>],
    stamp: Stamp,
}

impl serde::Serialize for Transforms<'_> {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        use serde::ser::SerializeSeq;
        let n = self.pairs.len().min(self.poses.len());
        let mut seq = s.serialize_seq(Some(n))?;
        for ((parent, child), frame) in self.pairs.iter().zip(self.poses) {
            seq.serialize_element(&Transform {
                timestamp: self.stamp,
                parent_frame_id: parent,
                child_frame_id: child,
                translation: Xyz {
                    x: frame.translation.x,
                    y: frame.translation.y,
                    z: frame.translation.z,
                },
                rotation: Xyzw {
                    x: frame.rotation.i,
                    y: frame.rotation.j,
                    z: frame.rotation.k,
                    w: frame.rotation.w,
                },
            })?;
        }
        seq.end()
    }
}

#[derive(serde::Serialize, Clone, Copy)]
struct Stamp {
    sec: u64,
    nsec: u64,
}

impl Stamp {
    /// At a log time, ns.
    fn at(ns: u64) -> Stamp {
        Stamp {
            sec: ns / 1_000_000_000,
            nsec: ns % 1_000_000_000,
        }
    }
}

#[derive(serde::Serialize)]
struct Transform<'a> {
    timestamp: Stamp,
    parent_frame_id: &'a str,
    child_frame_id: &'a str,
    translation: Xyz,
    rotation: Xyzw,
}

#[derive(serde::Serialize)]
struct Xyz {
    x: f64,
    y: f64,
    z: f64,
}

#[derive(serde::Serialize)]
struct Xyzw {
    x: f64,
    y: f64,
    z: f64,
    w: f64,
}

fn entity(id: &str, frame: &str, ns: u64, parts: Value) -> Value {
    let mut e = json!({
        "timestamp": stamp(ns),
        "frame_id": frame,
        "id": id,
        "lifetime": {"sec": 0, "nsec": 0},
        "frame_locked": true,
        "metadata": [],
        "arrows": [], "cubes": [], "spheres": [], "cylinders": [], "lines": [],
        "triangles": [], "texts": [], "models": []
    });
    if let (Some(obj), Some(parts)) = (e.as_object_mut(), parts.as_object()) {
        for (k, v) in parts {
            obj.insert(k.clone(), v.clone());
        }
    }
    e
}

/// The scene's boards (thin boxes) and obstacles (cylinders), in `world`, forever.
pub fn static_scene(scene: Option<&Scene>, ns: u64) -> Value {
    let mut entities = Vec::new();
    if let Some(scene) = scene {
        for s in &scene.surfaces {
            let n = s.unit_normal();
            // The box's x along the normal, y along the horizontal tangent.
            let rot = UnitQuaternion::rotation_between(&Vector3::x(), &n).unwrap_or_else(|| {
                UnitQuaternion::from_axis_angle(&Vector3::z_axis(), std::f64::consts::PI)
            });
            let iso = Isometry3::from_parts(
                (Vector3::new(s.point.0, s.point.1, s.point.2) - n * 0.01).into(),
                rot,
            );
            entities.push(entity(
                &format!("surface/{}", s.name),
                WORLD_FRAME,
                ns,
                json!({"cubes": [{"pose": pose(&iso), "size": {"x": 0.02, "y": s.width, "z": s.height},
                                  "color": color(0.6, 0.45, 0.3, 0.8)}]}),
            ));
        }
        for o in &scene.obstacles {
            let h = o.height.max(0.02);
            let iso = Isometry3::translation(o.position.0, o.position.1, h / 2.0);
            let d = (2.0 * o.radius).max(0.02);
            entities.push(entity(
                &format!("obstacle/{}", o.name),
                WORLD_FRAME,
                ns,
                json!({"cylinders": [{"pose": pose(&iso), "size": {"x": d, "y": d, "z": h},
                                      "bottom_scale": 1.0, "top_scale": 1.0,
                                      "color": color(0.8, 0.2, 0.2, 0.7)}]}),
            ));
        }
    }
    json!({"deletions": [], "entities": entities})
}

/// The robot, published once, for a viewer without the URDF: every entity is locked to a
/// frame of the TF tree (the footprint and wheels to the platform's link, each link to the
/// frame it leaves from, the set-point sphere to `set_point`), so that the transforms alone
/// animate it. `names` are the links of [`Wmm::frames`] ([`Description::frames`]). A link runs
/// from its frame's origin to the next frame's origin at zero joint value (exact for revolute
/// joints).
///
/// [`Description::frames`]: crate::files::description::Description::frames
pub fn robot_scene(model: &Wmm, names: &[String], ns: u64) -> Value {
    let platform = names.first().map_or("base_link", String::as_str);
    let radius = model.footprint.radius();
    let [cx, cy] = model.footprint.centre();
    let footprint = Isometry3::translation(cx, cy, 0.1);
    let wheels: Vec<Value> = model
        .wheels
        .iter()
        .map(|w| {
            let (s, c) = w.alpha.sin_cos();
            // The cylinder's axis along the axle (cos(α+β), sin(α+β), 0).
            let (sa, ca) = (w.alpha + w.beta).sin_cos();
            let axle = UnitQuaternion::rotation_between(&Vector3::z(), &Vector3::new(ca, sa, 0.0))
                .unwrap_or_else(UnitQuaternion::identity);
            let iso =
                Isometry3::from_parts(nalgebra::Translation3::new(w.l * c, w.l * s, w.r), axle);
            json!({"pose": pose(&iso), "size": {"x": 2.0 * w.r, "y": 2.0 * w.r, "z": 0.04},
                   "bottom_scale": 1.0, "top_scale": 1.0, "color": color(0.1, 0.1, 0.1, 1.0)})
        })
        .collect();
    let mut entities = vec![
        entity(
            "robot/platform",
            platform,
            ns,
            json!({
                "cylinders": [{"pose": pose(&footprint), "size": {"x": 2.0 * radius, "y": 2.0 * radius, "z": 0.2},
                               "bottom_scale": 1.0, "top_scale": 1.0, "color": color(0.2, 0.4, 0.8, 0.6)}],
            }),
        ),
        entity("robot/wheels", platform, ns, json!({"cylinders": wheels})),
        entity(
            "robot/set-point",
            "set_point",
            ns,
            json!({
                "spheres": [{"pose": pose(&Isometry3::identity()), "size": {"x": 0.03, "y": 0.03, "z": 0.03},
                             "color": color(0.1, 0.8, 0.2, 1.0)}],
            }),
        ),
    ];
    // Links: from the arm's base to joint 0, joint k to joint k + 1, the last joint to the tool.
    let joints = &model.arm.joints;
    for k in 0..=joints.len() {
        let end = match joints.get(k) {
            Some(j) => j.placement.translation.vector,
            None => model.arm.tool.translation.vector,
        };
        let zero = Vector3::zeros();
        entities.push(entity(
            &format!("robot/link{k}"),
            names.get(1 + k).map_or(platform, String::as_str),
            ns,
            json!({"lines": [{"type": 0, "pose": pose(&Isometry3::identity()), "thickness": 0.03,
                              "scale_invariant": false, "points": [vec3(&zero), vec3(&end)],
                              "color": color(0.9, 0.6, 0.1, 1.0), "colors": [], "indices": []}]}),
        ));
    }
    json!({"deletions": [], "entities": entities})
}
