//! The configuration of the fuzz tests (issue #15): a fixed seed, so that CI
//! runs the same cases every time, and the number of cases each test names,
//! both unless the environment sets them (`PROPTEST_RNG_SEED`,
//! `PROPTEST_CASES`).

use proptest::test_runner::{Config, RngSeed};

/// The seed without `PROPTEST_RNG_SEED`.
pub const SEED: u64 = 15;

/// `cases` and [`SEED`] unless the environment sets them; no failure files
/// (the fixed seed reproduces a failure).
#[must_use]
pub fn config(cases: u32) -> Config {
    let default = Config::default();
    let set = |name: &str| std::env::var_os(name).is_some();
    Config {
        cases: if set("PROPTEST_CASES") {
            default.cases
        } else {
            cases
        },
        rng_seed: if set("PROPTEST_RNG_SEED") {
            default.rng_seed
        } else {
            RngSeed::Fixed(SEED)
        },
        failure_persistence: None,
        ..default
    }
}
