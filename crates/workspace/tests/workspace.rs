//! The integration tests of `ftw-workspace`, one test binary made of modules
//! (ripgrep's `tests/tests.rs` habit): the brute-force oracles exist once, in
//! [`oracle`], and every comparison imports them; the validation robots of
//! DESIGN.md section 8 exist once, in [`robots`].
//!
//! - [`validation`]: the planar and T1 cases of DESIGN.md section 8;
//! - [`planar`], [`spatial`], [`pose`]: each estimator against its oracle and
//!   by its invariants, with the regression cases of the defects found next to
//!   the comparison that found them.
//!
//! Run one part by its module path, e.g.
//! `cargo test -p ftw-workspace --test workspace pose::brute_force::`; the
//! ignored (long or known-defect) tests with `-- --ignored`. `Cargo.toml` sets
//! `autotests = false` so that these files are modules of this binary, not
//! binaries of their own: a new test file needs a `mod` line here.
//!
//! Tests run concurrently in this one process. None depends on per-process
//! state: tests that compare thread counts build their own rayon pools, the
//! estimator's results do not depend on the global pool's size, the one shared
//! run (`spatial::membership`'s DOR-2 comparison) is a `OnceLock` read by
//! two tests, and the only environment variable read (`FTW_SPREAD_CASES`) is
//! read by an ignored test.

mod oracle;
mod planar;
mod pose;
mod robots;
mod spatial;
mod validation;
