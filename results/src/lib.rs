//! LineMatch's inspection results database and SPC.
//!
//! | module | role |
//! |---|---|
//! | [`record`] | one inspected part as rows: the part, its features (with their limits), defects, files |
//! | [`schema`] | the schema as versioned migrations, one list for SQLite and PostgreSQL |
//! | [`store`] | open (`PATH`, `sqlite:PATH`, `postgres://…`), migrate, insert, query |
//! | [`spc`] | per-feature statistics: mean, sigma, Cp/Cpk, Pp/Ppk, yield, I-MR limits |
//! | [`run_rules`] | the Western Electric run rules on the I chart |
//! | [`chart`] | the I-MR control chart PNG |
//!
//! A crate of its own so that `inspect` stays free of database clients.

pub mod chart;
mod error;
pub mod record;
pub mod run_rules;
pub mod schema;
pub mod spc;
pub mod store;

pub use error::{Error, Result};
pub use record::PartRecord;
pub use store::Store;
