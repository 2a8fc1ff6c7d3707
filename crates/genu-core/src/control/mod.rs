//! Controllers and setpoints for driven scenarios: quintic trajectories, the PID controller
//! that turns a position error into a muscle force, and its tuning rules (thesis §2.4).

pub mod pid;
pub mod trajectory;
pub mod tuning;
