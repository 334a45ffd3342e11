//! Contract: peers/FIDELITY.md's yardstick is computed, not assumed — the block between its
//! markers is what `tradeoff::fidelity::yardstick` makes of the committed runs in
//! peers/fidelity-data (every Σz² against the null of the statistic as computed, with each
//! standard error from the seeds), and the prose quotes the final comparison's numbers as the
//! block gives them. (The null itself is tested on synthetic data in `tradeoff::stats`.)

use polytap::tradeoff::fidelity::{self, DOC_BEGIN, DOC_END};
use std::path::Path;

fn root() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR"))
}

#[test]
fn fidelity_md_shows_the_yardstick_of_the_committed_runs() {
    let block = fidelity::yardstick(&root().join("peers/fidelity-data"), 20).unwrap();
    let doc = std::fs::read_to_string(root().join("peers/FIDELITY.md")).unwrap();
    assert_eq!(
        polytap::tradeoff::table::between(&doc, DOC_BEGIN, DOC_END),
        Some(block.trim()),
        "peers/FIDELITY.md's yardstick is not the committed runs' (regenerate it with `cargo run --release --example fidelity_null -- --doc peers/FIDELITY.md`)"
    );
}

/// The final comparison as FIDELITY.md's result states it: Σz² 30.1 over 25 cells, 3 beyond
/// 2 SE, against a null whose median is about 42 and whose mean count is about 2.9 — and the
/// normal yardstick it replaces (25 ± 7.1, 1.2 beyond) is not what the statistic does.
#[test]
fn the_final_comparison_sits_inside_its_calibrated_null() {
    let dir = root().join("peers/fidelity-data/final");
    let (a, b) = (
        fidelity::read_engine(&dir.join("box2d"), 20).unwrap(),
        fidelity::read_engine(&dir.join("polytap"), 20).unwrap(),
    );
    let s = fidelity::score(fidelity::pair_cells(&a, &b));
    assert_eq!((s.cells.len(), s.beyond), (25, 3));
    assert!((s.sum_z2 - 30.1).abs() < 0.05, "{}", s.sum_z2);
    let median = s.null.sum_quantile(0.5);
    assert!((40.0..44.0).contains(&median), "{median}");
    assert!((s.null.mean_beyond() - 2.9).abs() < 0.1);
    assert!(
        s.null.p_sum(s.sum_z2) > 0.5,
        "the engines are not found to disagree"
    );
    let doc = std::fs::read_to_string(root().join("peers/FIDELITY.md")).unwrap();
    let readme = std::fs::read_to_string(root().join("README.md")).unwrap();
    for gone in ["25 ± 7.1 expected", "1.2 expected", "4 ± 2.8", "15 ± 5.5"] {
        assert!(
            !doc.contains(gone),
            "FIDELITY.md still uses the normal yardstick: {gone}"
        );
    }
    assert!(
        !readme.contains("25 ± 7 is expected"),
        "README.md still uses the normal yardstick"
    );
}

#[test]
fn a_directory_without_runs_is_an_error_naming_it() {
    let e = fidelity::read_engine(&root().join("src"), 20).unwrap_err();
    assert!(e.contains("no runs"), "{e}");
}
