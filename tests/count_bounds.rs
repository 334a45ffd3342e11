//! Contract: count options are bounded and say the bound (issue 36 §5). `export --taps` takes
//! distinct stored taps only, no more than the run stores (and an estimated file above 4 GiB
//! is refused: `report::xyz`'s unit tests); `--realizations` of `reproduce` and `slurm` is 0
//! to 99 and refused at once, before anything is planned at length or written. Each refusal
//! is exit 2, one short line, nothing written (tests/common/refusal.rs).

mod common;
use common::bin;
use common::refusal::expect_refused_watching;
use std::time::{Duration, Instant};

#[test]
fn export_takes_distinct_stored_taps_only() {
    let run = common::scratch_path("count_bounds", "run");
    let o = bin()
        .args([
            "run",
            "--preset",
            "tiny",
            "--states-every",
            "1",
            "--quiet",
            "--out",
        ])
        .arg(&run)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let stored = std::fs::read_to_string(run.join("states/index.csv"))
        .unwrap()
        .lines()
        .count()
        - 1;
    assert!(stored > 2, "{stored} stored states");
    // One argument of 50 000 taps (under Linux's 128 KiB limit on one argument).
    let many = vec!["0"; 50_000].join(",");
    let over = (0..=stored)
        .map(|t| t.to_string())
        .collect::<Vec<_>>()
        .join(",");
    for (name, taps, needle) in [
        (
            "a tap twice",
            "0,0".to_string(),
            "--taps lists tap 0 more than once (allowed: distinct stored taps)".to_string(),
        ),
        (
            "a tap twice, apart",
            "2,0,1,0".into(),
            "--taps lists tap 0 more than once".into(),
        ),
        (
            "50 000 taps",
            many,
            format!(
                "--taps lists 50000 taps, but the run stores {stored} (allowed: distinct stored taps, at most {stored})"
            ),
        ),
        (
            "one more than stored",
            over,
            format!("but the run stores {stored}"),
        ),
        (
            "not stored",
            "0,99999".into(),
            "tap 99999 is not stored".into(),
        ),
    ] {
        let args = [
            "export",
            "{dir}",
            "--xyz",
            "{dir}/frames.xyz",
            "--taps",
            &taps,
        ]
        .map(String::from);
        expect_refused_watching(bin(), name, &run, &[], &args, 2, &needle);
    }
    // Distinct stored taps, in any order, are fine.
    let xyz = run.join("frames.xyz");
    let o = bin()
        .arg("export")
        .arg(&run)
        .arg("--xyz")
        .arg(&xyz)
        .args(["--taps", "2,0"])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let text = std::fs::read_to_string(&xyz).unwrap();
    assert_eq!(text.matches(" tap=").count(), 2);
}

#[test]
fn realizations_are_bounded_and_refused_at_once() {
    let dir = common::scratch("count_bounds", "realizations");
    for cmd in ["reproduce", "slurm"] {
        for n in ["100", "4000000000"] {
            let args = [
                cmd,
                "--preset",
                "tiny",
                "--realizations",
                n,
                "--out",
                "{dir}/r",
            ]
            .map(String::from);
            let started = Instant::now();
            expect_refused_watching(
                bin(),
                &format!("{cmd} --realizations {n}"),
                &dir,
                &[],
                &args,
                2,
                &format!("--realizations {n} is too many (allowed: 0 to 99)"),
            );
            assert!(
                started.elapsed() < Duration::from_secs(2),
                "{cmd} --realizations {n}: {:?}",
                started.elapsed()
            );
        }
    }
}
