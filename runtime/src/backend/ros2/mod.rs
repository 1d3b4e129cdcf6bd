//! ROS 2 robots over Zenoh, as rmw_zenoh speaks it (docs/ros2.md): [`Ros2`], the backend of
//! `wmm run --backend ros2://…`, and [`serve`], the simulator as a ROS 2 robot (`wmm sim serve
//! --ros2`). The wire format is rmw_zenoh's: topics' key expressions
//! `<domain>/<topic>/<DDS type>/<type hash>`, liveliness tokens under `@ros2_lv` for the node
//! and each publisher and subscription, CDR payloads with their encapsulation header, and the
//! attachment (sequence number, timestamp, GID).

mod client;
pub mod graph;
pub mod mapping;
pub mod msg;
mod serve;

pub use client::Ros2;
pub use mapping::Mapping;
pub use serve::{Pace, Ros2Report, ServeRos2, serve};
