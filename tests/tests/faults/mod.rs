//! Helpers shared by the fault tests.
#![allow(dead_code)]

pub mod relay;
