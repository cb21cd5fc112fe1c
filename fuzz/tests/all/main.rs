//! # slung_fuzz's integration tests, one test binary
//!
//! One binary instead of one per file: each separately linked test binary repeats the link and
//! the code generation of everything it uses from the dependencies (issue 13: the test command's
//! time). One module per former `tests/NAME.rs` (`cargo test -p slung_fuzz --test all NAME::`
//! runs one); a new test file goes here and gets its `mod` line below (a file left in
//! `tests/` still runs, as its own binary).

mod fuzz_bounded;
mod fuzz_regressions;
