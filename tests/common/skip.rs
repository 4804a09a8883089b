//! Visible skips. A test that cannot check what it is for here (its third-party data is
//! absent, or the machine refuses a privilege it needs) prints why and records itself in
//! `target/tmp/skipped-tests/`, which `.ci/run` counts and lists at the end of the run:
//! cargo shows such a test as `ok`, so without the record a skip would pass unseen.
//!
//! Shared by the test crates of the workspace (`#[path]`-included, no crate of its own).

#![allow(dead_code)]

use std::path::PathBuf;

/// Folder of the records: one file per skipped test, named after it, holding the reason.
pub fn folder() -> PathBuf {
    PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("skipped-tests")
}

/// Records that `test` (`crate_test_file::test_name`) skipped its check for `reason`.
pub fn record(test: &str, reason: &str) {
    eprintln!("skipped: {test}: {reason}");
    let folder = folder();
    let written = std::fs::create_dir_all(&folder)
        .and_then(|()| std::fs::write(folder.join(test), format!("{reason}\n")));
    if let Err(e) = written {
        eprintln!("cannot record the skip in {}: {e}", folder.display());
    }
}
