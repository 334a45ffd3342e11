//! The vector paths: which implementation of [`Lanes`] the batched passes run on, chosen once
//! per process from the processor's features (or forced), and the x86-64 implementations.
//!
//! | path | registers | where |
//! |---|---|---|
//! | [`Path::Avx2`] | one 256-bit register per four lanes | x86-64 with AVX2, detected at run time (`is_x86_feature_detected!`) |
//! | [`Path::Sse2`] | two 128-bit registers per four lanes | every x86-64 (SSE2 is its baseline) |
//! | [`Path::Scalar`] | none: lane by lane ([`Wide`] itself) | every target; the reference |
//!
//! Every path gives the same bits (`num/wide.rs` says why; the tests below check each
//! operation against the scalar one, and `tests/vector_paths.rs` replays every golden scene on
//! every path). The choice is a speed choice only: `POLYTAP_SIMD=scalar|sse2|avx2|auto` forces
//! it for a process (a path the processor lacks falls back to the best one below it), and
//! [`with_path`] for one thread (tests). Unforced, optimised builds run the best path; builds
//! with debug assertions (the `checked` test profile) run the scalar one, whose operations are
//! overflow-checked natively ([`Path::default_for_build`]).
//!
//! A pass is written once, generic over `R: Lanes`, marked `#[inline(always)]`, and called
//! through a dispatcher that runs it with `S::Avx2` inside a `#[target_feature(enable =
//! "avx2")]` function, with `S::Sse2`, or with `Wide<S>` (`soft.rs`, `solver.rs`,
//! `constraint.rs`). The AVX2 instructions are only ever reached through that function, after
//! [`active`] has seen the processor report AVX2.
//!
//! [`Lanes`]: super::wide::Lanes
//! [`Wide`]: super::wide::Wide

#[cfg(target_arch = "x86_64")]
pub(crate) mod avx2;
#[cfg(target_arch = "x86_64")]
pub(crate) mod sse2;
#[cfg(test)]
mod tests;

use core::cell::Cell;
use core::sync::atomic::{AtomicU8, Ordering};

/// A vector implementation of the batched passes.
#[derive(Copy, Clone, Debug, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum Path {
    /// Lane by lane, no vector registers: the reference, on every target.
    Scalar,
    /// Two 128-bit registers per four lanes (x86-64's baseline).
    Sse2,
    /// One 256-bit register per four lanes (x86-64 with AVX2).
    Avx2,
}

/// What `POLYTAP_SIMD` allows.
pub const PATH_NAMES: &str = "\"auto\", \"avx2\", \"sse2\" or \"scalar\"";

impl Path {
    pub const ALL: [Path; 3] = [Path::Scalar, Path::Sse2, Path::Avx2];

    pub fn name(self) -> &'static str {
        match self {
            Path::Scalar => "scalar",
            Path::Sse2 => "sse2",
            Path::Avx2 => "avx2",
        }
    }

    /// Whether this processor can run the path.
    pub fn available(self) -> bool {
        match self {
            Path::Scalar => true,
            #[cfg(target_arch = "x86_64")]
            Path::Sse2 => true,
            #[cfg(target_arch = "x86_64")]
            Path::Avx2 => std::is_x86_feature_detected!("avx2"),
            #[cfg(not(target_arch = "x86_64"))]
            _ => false,
        }
    }

    /// The best path this processor runs.
    pub fn best() -> Path {
        Path::ALL
            .into_iter()
            .rev()
            .find(|p| p.available())
            .unwrap_or(Path::Scalar)
    }

    /// The path a process runs when `POLYTAP_SIMD` is unset or "auto": the best one in
    /// optimised builds; the scalar lane-by-lane path in builds with debug assertions (the
    /// `checked` test profile), where every operation of it is overflow-checked natively
    /// instead of each vector operation being recomputed by [`verify`] (about three times the cost of
    /// a step). The vector paths run there when forced, verified lane by lane:
    /// `tests/vector_paths.rs` replays every golden on them.
    pub fn default_for_build() -> Path {
        if cfg!(debug_assertions) {
            Path::Scalar
        } else {
            Path::best()
        }
    }

    /// This path if the processor runs it, else the best one below it.
    pub fn or_below(self) -> Path {
        Path::ALL
            .into_iter()
            .rev()
            .find(|&p| p <= self && p.available())
            .unwrap_or(Path::Scalar)
    }

    /// The path `POLYTAP_SIMD` asks for: `Ok(None)` when unset or "auto", an error naming the
    /// value and what is allowed otherwise.
    pub fn from_env() -> Result<Option<Path>, String> {
        match std::env::var("POLYTAP_SIMD") {
            Err(std::env::VarError::NotPresent) => Ok(None),
            Err(std::env::VarError::NotUnicode(v)) => Err(format!(
                "POLYTAP_SIMD={v:?} is not a vector path (allowed: {PATH_NAMES})"
            )),
            Ok(v) => Path::parse(&v).ok_or_else(|| {
                format!("POLYTAP_SIMD={v:?} is not a vector path (allowed: {PATH_NAMES})")
            }),
        }
    }

    /// "auto" → `None`, a path's name → that path.
    pub fn parse(name: &str) -> Option<Option<Path>> {
        if name == "auto" {
            return Some(None);
        }
        Path::ALL.into_iter().find(|p| p.name() == name).map(Some)
    }
}

/// The process's path, once chosen (0: not yet; else the path's index + 1).
static CHOSEN: AtomicU8 = AtomicU8::new(0);

thread_local! {
    static FORCED: Cell<Option<Path>> = const { Cell::new(None) };
    /// Passes this thread ran on each path (what [`dispatched`] reports).
    static RUNS: Cell<[u64; 3]> = const { Cell::new([0; 3]) };
}

/// How many batched passes this thread has run on `path` (tests: proof that a forced path was
/// the one that ran).
pub fn dispatched(path: Path) -> u64 {
    RUNS.with(Cell::get)[path as usize]
}

/// The path the passes run on now: this thread's [`with_path`], else the process's —
/// `POLYTAP_SIMD` (an invalid value counts as "auto"; the command line refuses it first) or
/// the build's default ([`Path::default_for_build`]) — limited to what the processor runs. Called by the
/// dispatchers once per pass, and counted ([`dispatched`]).
#[inline]
pub fn active() -> Path {
    let p = FORCED.with(Cell::get).unwrap_or_else(process_path);
    RUNS.with(|r| {
        let mut n = r.get();
        n[p as usize] += 1;
        r.set(n);
    });
    p
}

/// The process's path (chosen on first use).
fn process_path() -> Path {
    match CHOSEN.load(Ordering::Relaxed) {
        0 => {
            let p = Path::from_env()
                .ok()
                .flatten()
                .map_or_else(Path::default_for_build, Path::or_below);
            CHOSEN.store(p as u8 + 1, Ordering::Relaxed);
            p
        }
        i => Path::ALL[i as usize - 1],
    }
}

/// Run `f` with this thread's passes on `path` (or the best path below it that the processor
/// runs); returns what `f` returns and the path used.
pub fn with_path<T>(path: Path, f: impl FnOnce() -> T) -> (T, Path) {
    let p = path.or_below();
    let before = FORCED.with(|c| c.replace(Some(p)));
    struct Restore(Option<Path>);
    impl Drop for Restore {
        fn drop(&mut self) {
            FORCED.with(|c| c.set(self.0));
        }
    }
    let _restore = Restore(before);
    (f(), p)
}

/// In builds with debug assertions (the `checked` test profile): each lane of a vector
/// operation's result must have the bits of the scalar operation `want` on that lane's inputs,
/// which also panics where the scalar operation overflows. Nothing in other builds.
#[inline(always)]
pub(crate) fn verify<S: super::Scalar>(got: [S; 4], want: impl Fn(usize) -> S, op: &str) {
    if cfg!(debug_assertions) {
        for (l, g) in got.iter().enumerate() {
            let w = want(l);
            // Bit for bit; a NaN may differ in its payload (no valid state holds one).
            #[allow(clippy::eq_op)]
            let both_nan = *g != *g && w != w;
            assert!(
                g.to_le_bytes() == w.to_le_bytes() || both_nan,
                "vector {op}, lane {l}: {g:?}, the scalar operation gives {w:?}"
            );
        }
    }
}

/// [`verify`] for a comparison.
#[inline(always)]
pub(crate) fn verify_mask(got: [bool; 4], want: impl Fn(usize) -> bool, op: &str) {
    if cfg!(debug_assertions) {
        for (l, &g) in got.iter().enumerate() {
            assert!(
                g == want(l),
                "vector {op}, lane {l}: {g}, the scalar comparison gives {}",
                want(l)
            );
        }
    }
}
