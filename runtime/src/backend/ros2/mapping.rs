//! Which ROS 2 topics and joints stand for the robot file's coordinates, inputs and signals
//! (docs/ros2.md): a RON file, every field with its default.
//!
//! ```ron
//! Mapping(
//!     joint_states: "joint_states",
//!     odometry: "odom",
//!     wrench: Some("wrench"),
//!     arm_command: "arm_controller/commands",
//!     platform_command: "cmd_vel",
//!     platform_stamped: false,
//!     steering_command: "steering_controller/commands",
//!     effort_command: "effort_controller/commands",
//!     joints: {"j1": "shoulder_pan_joint"},
//!     signals: {"door_open": Bool("door/open")},
//! )
//! ```

use std::collections::BTreeMap;

use serde::Deserialize;

use crate::model::Wmm;

/// The topics (relative to the robot's namespace unless absolute) and names.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Mapping {
    /// `sensor_msgs/JointState`: the arm joints' and the wheels' positions and velocities.
    pub joint_states: String,
    /// `nav_msgs/Odometry`: the platform's pose in the odometry frame and its twist in its own.
    pub odometry: String,
    /// `geometry_msgs/WrenchStamped`: the tool's force, world frame (`None`: no sensor).
    pub wrench: Option<String>,
    /// `std_msgs/Float64MultiArray` of the arm joints' velocities, rad/s (m/s for a prismatic
    /// joint), in the robot file's order: a `JointGroupVelocityController`'s `commands`.
    pub arm_command: String,
    /// `geometry_msgs/Twist` of the platform, its own frame (`linear.x`, `linear.y`,
    /// `angular.z`): the mobility inputs η through Σ(β).
    pub platform_command: String,
    /// Whether the platform's command is a `geometry_msgs/TwistStamped` (Jazzy's
    /// `diff_drive_controller`; stamped with the robot's last state, frame `base_link`)
    /// rather than a `Twist`.
    pub platform_stamped: bool,
    /// `std_msgs/Float64MultiArray` of the steering rates, rad/s, in the robot file's order of
    /// steerable wheels (robots with steerable wheels only).
    pub steering_command: String,
    /// `std_msgs/Float64MultiArray` of the actuators' efforts under `control torque`, N·m or N,
    /// in the robot's actuator order (arm joints, then the driven wheels): a
    /// `JointGroupEffortController`'s `commands`.
    pub effort_command: String,
    /// A robot file joint or wheel name → its name in `JointState.name` (the same name by
    /// default). A wheel's spin is the wheel's name, its steering angle `NAME_steering`, a
    /// castor's swivel `NAME_swivel`.
    pub joints: BTreeMap<String, String>,
    /// A mission signal → its topic (`Float64` or `Bool`; by default `Float64` on the signal's
    /// name).
    pub signals: BTreeMap<String, SignalTopic>,
}

/// A signal's topic and type.
#[derive(Debug, Clone, PartialEq, Deserialize)]
pub enum SignalTopic {
    Float64(String),
    Bool(String),
}

impl Default for Mapping {
    fn default() -> Self {
        Mapping {
            joint_states: "joint_states".into(),
            odometry: "odom".into(),
            wrench: Some("wrench".into()),
            arm_command: "arm_controller/commands".into(),
            platform_command: "cmd_vel".into(),
            platform_stamped: false,
            steering_command: "steering_controller/commands".into(),
            effort_command: "effort_controller/commands".into(),
            joints: BTreeMap::new(),
            signals: BTreeMap::new(),
        }
    }
}

impl Mapping {
    /// A mapping file's contents; the reason (with its place) otherwise.
    pub fn parse(src: &str) -> Result<Self, String> {
        ron::from_str(src).map_err(|e| {
            format!(
                "line {}, column {}: {}",
                e.span.start.line, e.span.start.col, e.code
            )
        })
    }

    /// The `JointState` name of a robot-file name.
    pub fn joint<'a>(&'a self, name: &'a str) -> &'a str {
        self.joints.get(name).map_or(name, String::as_str)
    }

    /// The `JointState` names of q's coordinates that it carries, with their index in q: the
    /// arm joints, the wheels' spins, the castors' swivels, the steering angles (x, y and the
    /// heading come from the odometry).
    pub fn coordinates(&self, m: &Wmm) -> Vec<(usize, String)> {
        m.joint_coordinates()
            .into_iter()
            .map(|(k, name)| (k, self.joint(&name).to_string()))
            .collect()
    }

    /// The topic and type of a mission signal.
    pub fn signal(&self, name: &str) -> SignalTopic {
        self.signals
            .get(name)
            .cloned()
            .unwrap_or_else(|| SignalTopic::Float64(name.to_string()))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_mapping_file_overrides_the_defaults_and_bad_fields_are_placed() {
        let m = Mapping::parse(
            "Mapping(odometry: \"base/odom\", joints: {\"j1\": \"shoulder\"}, signals: {\"door\": Bool(\"door_open\")})",
        )
        .expect("parses");
        assert_eq!(m.odometry, "base/odom");
        assert_eq!(m.joint_states, "joint_states");
        assert_eq!(m.joint("j1"), "shoulder");
        assert_eq!(m.joint("j2"), "j2");
        assert_eq!(m.signal("door"), SignalTopic::Bool("door_open".into()));
        assert_eq!(m.signal("x"), SignalTopic::Float64("x".into()));
        let e = Mapping::parse("Mapping(\n  odom: \"x\")").expect_err("unknown field");
        assert!(e.starts_with("line 2"), "{e}");
    }
}
