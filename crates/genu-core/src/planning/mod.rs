//! Surgical planning on a TKA model: what a plan is ([`plan`]: the levers, soft-tissue
//! releases, objective and uncertainty settings, as a TOML file), the criteria a plan is
//! judged by ([`criteria`]), the objective auto-balance minimises ([`objective`], [`balance`]),
//! and how sure a plan's curves are ([`bands`]: a seeded Monte Carlo; [`sensitivity`]: which
//! lever or parameter moves the medial–lateral difference most). Headless: the app and the
//! command line call the same functions.

pub mod balance;
pub mod bands;
pub mod criteria;
pub mod objective;
pub mod plan;
pub mod sensitivity;

pub use plan::{Configuration, Plan};
