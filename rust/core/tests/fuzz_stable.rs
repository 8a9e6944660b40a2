//! The fuzz targets of `rust/core/fuzz/` run on stable: the same bodies
//! (`wheelleg_core::protocol::fuzz_checks`) over
//! - the checked-in seed corpus (`fuzz/corpus/<target>/seed_*`),
//! - 100 000 proptest inputs of arbitrary bytes per target,
//! - 200 000 deterministic mutations of the seeds per target (bit flips,
//!   byte sets, truncation, extension), which reach the accept paths that
//!   random bytes almost never do.
//!
//! `WHEELLEG_FUZZ_CASES=N` scales both counts (N proptest cases, 2·N
//! mutations).
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::indexing_slicing, clippy::panic, clippy::float_cmp)]

use proptest::prelude::*;
use proptest::test_runner::FileFailurePersistence;
use std::path::PathBuf;
use wheelleg_core::protocol::fuzz_checks::{c620_body, can_frame_from_bytes, cybergear_body, dbus_body, Verdict};
use wheelleg_core::protocol::{c620, cybergear, dbus};

type Body = fn(&[u8]) -> Verdict;
type Accepts = fn(&[u8]) -> bool;

const TARGETS: [(&str, Body, Accepts); 3] = [
    ("dbus_parse", dbus_body, |b| dbus::parse_dbus(b).is_ok()),
    ("cybergear_decode", cybergear_body, |b| {
        let f = can_frame_from_bytes(b);
        cybergear::decode_feedback(&f).is_ok() || cybergear::decode_command(&f).is_ok()
    }),
    ("c620_decode", c620_body, |b| {
        let f = can_frame_from_bytes(b);
        c620::decode_feedback(&f).is_ok() || c620::decode_command(&f).is_ok()
    }),
];

fn cases() -> u32 {
    std::env::var("WHEELLEG_FUZZ_CASES").ok().and_then(|s| s.parse().ok()).unwrap_or(100_000)
}

fn corpus(target: &str) -> Vec<Vec<u8>> {
    let dir: PathBuf = [env!("CARGO_MANIFEST_DIR"), "fuzz", "corpus", target].iter().collect();
    let mut files: Vec<_> = std::fs::read_dir(&dir)
        .unwrap_or_else(|e| panic!("{}: {e}", dir.display()))
        .map(|e| e.unwrap().path())
        .filter(|p| p.file_name().unwrap().to_string_lossy().starts_with("seed_"))
        .collect();
    files.sort();
    files.into_iter().map(|p| std::fs::read(p).unwrap()).collect()
}

#[test]
fn seed_corpus_replays_clean() {
    for (target, body, accepts) in TARGETS {
        let seeds = corpus(target);
        assert!(seeds.len() >= 5, "{target}: only {} seeds", seeds.len());
        let accepted = seeds.iter().filter(|s| accepts(s)).count();
        for s in &seeds {
            body(s).unwrap_or_else(|why| panic!("{target}: {why} on {s:02x?}"));
        }
        // the corpus holds both good and bad frames.
        assert!(accepted > 0 && accepted < seeds.len(), "{target}: {accepted}/{} accepted", seeds.len());
    }
}

/// xorshift64*: deterministic, no dependency.
struct Rng(u64);

impl Rng {
    fn next(&mut self) -> u64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        self.0.wrapping_mul(0x2545_F491_4F6C_DD1D)
    }
    fn below(&mut self, n: usize) -> usize {
        (self.next() % n as u64) as usize
    }
}

fn mutate(rng: &mut Rng, seed: &[u8]) -> Vec<u8> {
    let mut v = seed.to_vec();
    for _ in 0..1 + rng.below(3) {
        match rng.below(8) {
            0..=3 if !v.is_empty() => {
                let i = rng.below(v.len());
                v[i] ^= 1 << rng.below(8);
            }
            4 | 5 if !v.is_empty() => {
                let i = rng.below(v.len());
                v[i] = rng.next() as u8;
            }
            6 if !v.is_empty() => v.truncate(rng.below(v.len())),
            _ => v.push(rng.next() as u8),
        }
    }
    v
}

#[test]
fn mutated_seeds_never_break_an_invariant() {
    let n = 2 * cases() as usize;
    for (k, (target, body, accepts)) in TARGETS.into_iter().enumerate() {
        let seeds = corpus(target);
        let mut rng = Rng(0x9E37_79B9_7F4A_7C15 ^ k as u64);
        let mut accepted = 0usize;
        for _ in 0..n {
            let pick = rng.below(seeds.len());
            let input = mutate(&mut rng, &seeds[pick]);
            if accepts(&input) {
                accepted += 1;
            }
            body(&input).unwrap_or_else(|why| panic!("{target}: {why} on {input:02x?}"));
        }
        eprintln!("{target}: {n} mutated inputs, {accepted} accepted");
        // mutations must keep reaching the accept path.
        assert!(accepted * 100 > n, "{target}: only {accepted}/{n} accepted");
    }
}

proptest! {
    #![proptest_config(ProptestConfig {
        cases: cases(),
        failure_persistence: Some(Box::new(FileFailurePersistence::Direct("tests/fuzz_stable.proptest-regressions"))),
        ..ProptestConfig::default()
    })]

    #[test]
    fn dbus_arbitrary_bytes(bytes in proptest::collection::vec(any::<u8>(), 0..40)) {
        dbus_body(&bytes).map_err(TestCaseError::fail)?;
    }

    #[test]
    fn dbus_arbitrary_18_byte_frames(bytes in any::<[u8; 18]>()) {
        dbus_body(&bytes).map_err(TestCaseError::fail)?;
    }

    #[test]
    fn cybergear_arbitrary_bytes(bytes in proptest::collection::vec(any::<u8>(), 0..20)) {
        cybergear_body(&bytes).map_err(TestCaseError::fail)?;
    }

    #[test]
    fn c620_arbitrary_bytes(bytes in proptest::collection::vec(any::<u8>(), 0..20)) {
        c620_body(&bytes).map_err(TestCaseError::fail)?;
    }
}

// ---- controller_step: the chassis controller over arbitrary periods ----

#[path = "common/controller_step.rs"]
mod controller_step;

use controller_step::{controller_step_body, PERIOD_BYTES};
use wheelleg_core::controller::Mode;

/// A clean period: enabled, everything fresh, no perturbation.
fn clean_period() -> [u8; PERIOD_BYTES] {
    let mut p = [0u8; PERIOD_BYTES];
    p[0] = 0b0101; // enable, turn compensation, 2 ms
    p[1] = 0x7F;
    p
}

#[test]
fn controller_step_body_reaches_balance_from_clean_periods() {
    let bytes: Vec<u8> = (0..300).flat_map(|_| clean_period()).collect();
    let (n, modes) = controller_step_body(&bytes).unwrap();
    assert_eq!(n, 300);
    assert!(modes & (1 << Mode::Balance.code()) != 0, "modes visited: {modes:#b}");
}

fn controller_cases() -> u32 {
    (cases() / 200).max(16)
}

proptest! {
    #![proptest_config(ProptestConfig {
        cases: controller_cases(),
        failure_persistence: Some(Box::new(FileFailurePersistence::Direct("tests/fuzz_stable.proptest-regressions"))),
        ..ProptestConfig::default()
    })]

    /// Arbitrary bytes, 0..200 periods.
    #[test]
    fn controller_step_arbitrary_bytes(bytes in proptest::collection::vec(any::<u8>(), 0..200 * PERIOD_BYTES)) {
        controller_step_body(&bytes).map_err(TestCaseError::fail)?;
    }

    /// Clean periods with a few perturbed ones: reaches the balance law and
    /// hits it with spikes, stale devices and raw f32 values.
    #[test]
    fn controller_step_perturbed_balance(
        hits in proptest::collection::vec((0usize..300, any::<[u8; PERIOD_BYTES]>()), 0..30)
    ) {
        let mut periods = vec![clean_period(); 300];
        for (k, p) in hits {
            periods[k] = p;
        }
        let bytes: Vec<u8> = periods.concat();
        controller_step_body(&bytes).map_err(TestCaseError::fail)?;
    }
}
