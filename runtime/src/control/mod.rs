//! The control core: what the executor asks for (`setpoint`), the limits of the actuators
//! (`limits`), the kinematic and hybrid force/velocity commands (`kinematic`), computed torque
//! (`torque`), the steering of steerable wheels (`steering`) and the reactive layer of the paper's §4 that resolves the redundancy
//! (`reactive`), and the safety layer beneath it all (`safety`). Reads no clock, opens no file, allocates nothing per tick.

pub mod kinematic;
pub mod limits;
pub mod reactive;
pub mod safety;
pub mod setpoint;
pub mod steering;
pub mod torque;
