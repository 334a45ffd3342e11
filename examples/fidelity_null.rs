//! Print the calibrated yardstick of peers/FIDELITY.md from the committed fidelity runs:
//! every engine comparison's Σz² and count beyond 2 SE against the null of the statistic as it
//! is computed (each standard error from the seeds), and what the final comparison can detect
//! per Γ (`polytap::tradeoff::fidelity`). With `--doc FILE`, write it into FILE between the
//! lines `<!-- calibrated yardstick begin -->` and `<!-- calibrated yardstick end -->`.
//!
//! ```sh
//! cargo run --release --example fidelity_null                      # print it
//! cargo run --release --example fidelity_null -- --doc peers/FIDELITY.md
//! cargo run --release --example fidelity_null -- DIR KEEP          # other runs, last KEEP taps
//! ```
use polytap::tradeoff::{fidelity, table};

fn fail(msg: &str) -> ! {
    eprintln!("error: {msg}");
    std::process::exit(2);
}

fn main() {
    let mut args: Vec<String> = std::env::args().skip(1).collect();
    let doc = match args.iter().position(|a| a == "--doc") {
        Some(i) if i + 1 < args.len() => {
            let f = args.remove(i + 1);
            args.remove(i);
            Some(f)
        }
        Some(_) => fail("--doc needs a FILE"),
        None => None,
    };
    let root = args
        .first()
        .cloned()
        .unwrap_or_else(|| concat!(env!("CARGO_MANIFEST_DIR"), "/peers/fidelity-data").into());
    let keep = match args.get(1).map(|k| k.parse::<usize>()) {
        None => 20,
        Some(Ok(k)) if k > 0 => k,
        Some(_) => fail("KEEP must be a number of taps, 1 or more"),
    };
    let block = fidelity::yardstick(std::path::Path::new(&root), keep).unwrap_or_else(|e| fail(&e));
    match doc {
        None => print!("{block}"),
        Some(f) => {
            let page = std::fs::read_to_string(&f).unwrap_or_else(|e| fail(&format!("{f}: {e}")));
            let text = table::splice_between(&page, fidelity::DOC_BEGIN, fidelity::DOC_END, &block)
                .unwrap_or_else(|e| fail(&format!("{f}: {e}")));
            std::fs::write(&f, text).unwrap_or_else(|e| fail(&format!("{f}: {e}")));
        }
    }
}
