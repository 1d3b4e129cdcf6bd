//! The control core: what the executor asks for (`setpoint`), the limits of the actuators
//! (`limits`), the kinematic and hybrid force/velocity commands (`kinematic`), computed torque
//! (`torque`), the steering of steerable wheels (`steering`) and the reactive layer of the paper's §4 that resolves the redundancy
//! (`reactive`), the safety layer beneath it all (`safety`), and on/off conditions reported by
//! their changes (`edge`). Reads no clock, opens no file, allocates nothing per tick.

pub mod edge;
pub mod kinematic;
pub mod limits;
pub mod reactive;
pub mod safety;
pub mod setpoint;
pub mod steering;
pub mod torque;
