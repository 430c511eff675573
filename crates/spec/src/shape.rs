//! What the reader of `format.rs` needs to know of a file type beyond its
//! serde shape ([`FileShape`]): the robot file (`file.rs`) and the job file
//! (`job.rs`) each implement it beside their fields, so that one reader
//! serves both and reports their errors alike.

use crate::kind::Kind;
use serde::de::DeserializeOwned;

/// An entry of a file that must be a table of named fields: serde would
/// also read a struct from an array, by position, and a file has named
/// fields only.
pub(crate) struct Table {
    /// The top-level key.
    pub(crate) key: &'static str,
    /// How the user writes one (`a [[joint]] table`).
    pub(crate) written: &'static str,
    /// True when the key holds an array of such tables (`[[joint]]`).
    pub(crate) array: bool,
}

/// What the reader needs to know of a file type beyond its serde shape.
pub(crate) trait FileShape: DeserializeOwned {
    /// The file in messages: `a robot file`.
    const WHAT: &'static str;
    /// Its kind, to tell it from the other kind when it fails to read.
    const KIND: Kind;
    /// The entries that must be tables.
    const TABLES: &'static [Table];
    /// serde's names of the file's types (`struct JointEntry`) in the words
    /// of the file (`a [[joint]] table`).
    const TYPES: &'static [(&'static str, &'static str)];
    /// What a required field holds, for the "missing" message.
    fn required_hint(field: &str) -> Option<&'static str>;
}

/// The hint of a missing `task`, for every file that has one.
pub(crate) const TASK_HINT: &str =
    "one of planar-position, planar-pose, spatial-position, spatial-pose";

/// The `[[joint]]` tables of a robot or job file.
pub(crate) const JOINTS: Table = Table {
    key: "joint",
    written: "a [[joint]] table",
    array: true,
};

/// The `[estimator]` table of a robot or job file.
pub(crate) const ESTIMATOR: Table = Table {
    key: "estimator",
    written: "an [estimator] table",
    array: false,
};
