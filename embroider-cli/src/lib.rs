//! The library half of the `embroider` command line: the checks the binary runs before any
//! work, kept here as plain functions so tests can call them directly.
//!
//! Everything here is internal to the command line and outside semver.
//!
//! ```
//! use embroider_cli::paths::{Role, find_conflict};
//! use std::path::Path;
//!
//! let inputs = [Role::new("the input design", Path::new("design.json"))];
//! let outputs = [Role::new("--report", Path::new("./design.json"))];
//! let conflict = find_conflict(&inputs, &outputs).expect("the same file");
//! assert_eq!(conflict.to_string(), "--report ./design.json is the input design (design.json)");
//! ```

pub mod paths;
