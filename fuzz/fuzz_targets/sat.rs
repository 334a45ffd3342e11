//! Fuzz target `sat`: two arbitrary polygons/disks in the safe range, collided both ways; the
//! manifold invariants are those of `polytap::fuzzing::check_sat`.
#![no_main]

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    if let Err(e) = polytap::fuzzing::check_sat(data) {
        panic!("manifold invariant broken: {e}");
    }
});
