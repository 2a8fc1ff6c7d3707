//! Controllers and setpoints for driven scenarios: quintic trajectories, the PID controller
//! that turns a position error into a muscle force, the controller that measures that error
//! (sensor, setpoint, law, and their derivatives), and its tuning rules (thesis §2.4).

pub mod controller;
pub mod pid;
pub mod trajectory;
pub mod tuning;
