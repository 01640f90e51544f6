//! The rerun SDK as the bridge uses it, under the names the `rerun` umbrella
//! crate gives them (`rerun/src/sdk.rs` of rerun 0.36.3 re-exports exactly
//! these): recording streams and blueprints from `re_sdk`, archetypes,
//! components and datatypes from `re_sdk_types`.
//!
//! The bridge depends on those two crates instead of `rerun`: even without
//! default features, `rerun` also builds the viewer side's entity database,
//! chunk store, redap client and video decoding, which the bridge never calls.
//! That was about 260 s of the workspace's 2,470 s of cold-build unit time on
//! this 2-core machine (`cargo test --workspace --no-run --timings`).
//!
//! ```
//! use linematch_rerun::rr;
//! let c = rr::Color::from_rgb(1, 2, 3);
//! assert_eq!(c.0.to_array(), [1, 2, 3, 255]);
//! ```

pub use re_sdk::*;
pub use re_sdk_types::archetypes::*;
pub use re_sdk_types::components::{Color, Radius, TextLogLevel};
pub use re_sdk_types::datatypes::{ChannelDatatype, Quaternion, Rgba32};
pub use re_sdk_types::{archetypes, components, datatypes};
