//! Contract: every input in the committed fuzz corpus and every crash reproducer the fuzzer
//! ever saved still passes its target's check, in an ordinary `cargo test` (no nightly). The
//! checks are the same functions the fuzz targets call (`polytap::fuzzing`).

use std::path::Path;

fn replay(target: &str, check: fn(&[u8]) -> Result<(), String>) {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("fuzz");
    let mut seen = 0;
    let mut failures = Vec::new();
    for dir in ["corpus", "artifacts"] {
        let d = root.join(dir).join(target);
        let Ok(entries) = std::fs::read_dir(&d) else {
            continue;
        };
        let mut files: Vec<_> = entries
            .filter_map(|e| e.ok())
            .map(|e| e.path())
            .filter(|p| p.is_file())
            .collect();
        files.sort();
        for f in files {
            if f.file_name()
                .is_some_and(|n| n.to_string_lossy().starts_with('.'))
            {
                continue;
            }
            let data = std::fs::read(&f).expect("read corpus file");
            seen += 1;
            if let Err(e) = check(&data) {
                failures.push(format!("{}: {e}", f.display()));
            }
        }
    }
    assert!(seen > 0, "no corpus files found for fuzz target {target}");
    assert!(
        failures.is_empty(),
        "{} of {seen} inputs fail:\n{}",
        failures.len(),
        failures.join("\n")
    );
}

#[test]
fn sat_corpus_and_crash_reproducers_pass() {
    replay("sat", polytap::fuzzing::check_sat);
}
