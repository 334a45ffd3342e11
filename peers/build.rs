//! Builds Box2D 2.3.1 — the paper's engine — for the fidelity peer, twice: the stock float32
//! build, and the same sources with `float32` as double (to tell rounding from algorithm).
//!
//! The sources are the ones the `wrapped2d` crate (=0.4.2, a dependency of this crate, so
//! cargo downloads and checksums them) bundles. They are copied into OUT_DIR with one change:
//! `b2_maxPolygonVertices` is raised from 8 to 20, as the paper's authors must have done to
//! simulate icosagons (SCIENCE.md §3). The double copy also maps float32 to double and the
//! float maths (sqrtf, atan2f, sinf, cosf, FLT_MAX, FLT_EPSILON) to their double versions, and
//! is compiled inside `namespace b2f64` so both builds link into one binary. Compiled with
//! upstream's release flags (-O3, NDEBUG), with our C interface `box2d231/shim.cpp`.
//! wrapped2d's own (8-vertex) build is never linked: this crate does not use its Rust API.
//!
//! `BOX2D_231_SRC` may point at a `Box2D/Box2D` directory of the 2.3.1 sources instead.

use std::fs;
use std::path::{Path, PathBuf};

const MAX_POLYGON_VERTICES: u32 = 20;

/// System headers Box2D includes, included before the namespace opens in the double build.
const PRELUDE: &str = "#include <limits.h>\n#include <new>\n#include <stdio.h>\n#include <string.h>\n#include <stdarg.h>\n#include <memory.h>\n#include <stddef.h>\n#include <stdlib.h>\n#include <assert.h>\n#include <math.h>\n#include <float.h>\n#include <memory>\n#include <algorithm>\n#include <limits>\n#include <stdint.h>\n#include <sys/time.h>\n";

fn main() {
    println!("cargo:rerun-if-changed=box2d231/shim.cpp");
    println!("cargo:rerun-if-changed=build.rs");
    println!("cargo:rerun-if-env-changed=BOX2D_231_SRC");
    let src = source_dir();
    let out = PathBuf::from(std::env::var("OUT_DIR").unwrap());
    let shim =
        PathBuf::from(std::env::var("CARGO_MANIFEST_DIR").unwrap()).join("box2d231/shim.cpp");

    // Stock float32.
    let f32_dir = out.join("box2d231-f32");
    copy_sources(&src, &f32_dir, &[]);
    let mut sources = cpp_files(&f32_dir);
    sources.push(shim.clone());
    compile("box2d231_f32", &f32_dir, &sources);

    // float32 = double, inside namespace b2f64.
    let f64_dir = out.join("box2d231-f64");
    copy_sources(
        &src,
        &f64_dir,
        &[
            (
                "Common/b2Settings.h",
                "typedef float float32;",
                "typedef double float32;",
            ),
            ("Common/b2Settings.h", "FLT_MAX", "DBL_MAX"),
            ("Common/b2Settings.h", "FLT_EPSILON", "DBL_EPSILON"),
            ("Common/b2Math.h", "sqrtf(x)", "sqrt(x)"),
            ("Common/b2Math.h", "atan2f(y, x)", "atan2(y, x)"),
            ("Common/b2Math.h", "sinf(angle)", "sin(angle)"),
            ("Common/b2Math.h", "cosf(angle)", "cos(angle)"),
            (
                "Common/b2Math.h",
                "return (ix & 0x7f800000) != 0x7f800000;",
                "(void)ix; return (x - x) == (x - x);",
            ),
        ],
    );
    unsuffix_float_literals(&f64_dir);
    let wrap = out.join("box2d231-f64-wrap");
    fs::create_dir_all(&wrap).unwrap();
    let mut wrapped = Vec::new();
    let mut all = cpp_files(&f64_dir);
    all.push(shim);
    for (k, f) in all.iter().enumerate() {
        let w = wrap.join(format!("w{k:02}.cpp"));
        let define = if f.ends_with("shim.cpp") {
            "#define B2S_TABLE b2d_table\n"
        } else {
            ""
        };
        fs::write(
            &w,
            format!(
                "{PRELUDE}{define}namespace b2f64 {{\n#include \"{}\"\n}}\n",
                f.display()
            ),
        )
        .unwrap();
        wrapped.push(w);
    }
    compile("box2d231_f64", &f64_dir, &wrapped);
}

fn compile(name: &str, include: &Path, files: &[PathBuf]) {
    cc::Build::new()
        .cpp(true)
        .include(include)
        .opt_level(3)
        .define("NDEBUG", None)
        .warnings(false)
        .files(files)
        .compile(name);
}

/// Copy `Box2D/` from `src` to `dir`, raise the vertex limit and apply `edits` (file, from, to).
fn copy_sources(src: &Path, dir: &Path, edits: &[(&str, &str, &str)]) {
    let _ = fs::remove_dir_all(dir);
    copy_tree(&src.join("Box2D"), &dir.join("Box2D"));
    let vertices = (
        "Common/b2Settings.h",
        "#define b2_maxPolygonVertices\t8",
        format!("#define b2_maxPolygonVertices\t{MAX_POLYGON_VERTICES}"),
    );
    let mut all: Vec<(&str, &str, String)> = vec![vertices];
    all.extend(edits.iter().map(|&(f, a, b)| (f, a, b.to_string())));
    for (file, from, to) in all {
        let path = dir.join("Box2D").join(file);
        let text = fs::read_to_string(&path).unwrap();
        assert!(
            text.contains(from),
            "{}: expected `{from}` (is this Box2D 2.3.1?)",
            path.display()
        );
        fs::write(&path, text.replace(from, &to)).unwrap();
    }
}

/// In every source under `dir`, turn float literals (`0.5f`) into double ones (`0.5`), so that
/// no constant is rounded to float in the double build.
fn unsuffix_float_literals(dir: &Path) {
    fn strip(text: &str) -> String {
        let b = text.as_bytes();
        let mut out = String::with_capacity(text.len());
        let mut i = 0;
        while i < b.len() {
            let c = b[i] as char;
            let starts = c.is_ascii_digit()
                && (i == 0 || !(b[i - 1] as char).is_ascii_alphanumeric() && b[i - 1] != b'_');
            if starts {
                let mut j = i;
                while j < b.len() && b[j].is_ascii_digit() {
                    j += 1;
                }
                if j < b.len() && b[j] == b'.' {
                    j += 1;
                    while j < b.len() && b[j].is_ascii_digit() {
                        j += 1;
                    }
                    let ends = j + 1 >= b.len() || !(b[j + 1] as char).is_ascii_alphanumeric();
                    if j < b.len() && b[j] == b'f' && ends {
                        out.push_str(&text[i..j]);
                        i = j + 1;
                        continue;
                    }
                }
                out.push_str(&text[i..j]);
                i = j;
                continue;
            }
            out.push(c);
            i += 1;
        }
        out
    }
    for e in fs::read_dir(dir).unwrap().flatten() {
        let p = e.path();
        if p.is_dir() {
            unsuffix_float_literals(&p);
        } else if p.extension().is_some_and(|x| x == "h" || x == "cpp") {
            let text = fs::read_to_string(&p).unwrap();
            fs::write(&p, strip(&text)).unwrap();
        }
    }
}

/// The `Box2D/Box2D` directory of wrapped2d 0.4.2's bundled sources.
fn source_dir() -> PathBuf {
    if let Ok(p) = std::env::var("BOX2D_231_SRC") {
        return PathBuf::from(p);
    }
    let home = std::env::var_os("CARGO_HOME")
        .map(PathBuf::from)
        .or_else(|| std::env::var_os("HOME").map(|h| PathBuf::from(h).join(".cargo")))
        .expect("CARGO_HOME or HOME must be set to find wrapped2d's sources");
    let registry = home.join("registry/src");
    let mut found = Vec::new();
    if let Ok(entries) = fs::read_dir(&registry) {
        for e in entries.flatten() {
            let p = e.path().join("wrapped2d-0.4.2/Box2D/Box2D");
            if p.join("Box2D/Box2D.h").exists() {
                found.push(p);
            }
        }
    }
    found.sort();
    found.into_iter().next().unwrap_or_else(|| {
        panic!(
            "Box2D 2.3.1 sources not found under {}/*/wrapped2d-0.4.2 (set BOX2D_231_SRC to its Box2D/Box2D directory)",
            registry.display()
        )
    })
}

fn copy_tree(from: &Path, to: &Path) {
    fs::create_dir_all(to).unwrap();
    for e in fs::read_dir(from).unwrap().flatten() {
        let (p, q) = (e.path(), to.join(e.file_name()));
        if p.is_dir() {
            copy_tree(&p, &q);
        } else {
            fs::copy(&p, &q).unwrap();
        }
    }
}

fn cpp_files(dir: &Path) -> Vec<PathBuf> {
    fn walk(dir: &Path, out: &mut Vec<PathBuf>) {
        for e in fs::read_dir(dir).unwrap().flatten() {
            let p = e.path();
            if p.is_dir() {
                walk(&p, out);
            } else if p.extension().is_some_and(|x| x == "cpp") {
                out.push(p);
            }
        }
    }
    let mut out = Vec::new();
    walk(dir, &mut out);
    out.sort();
    assert!(
        out.len() > 40,
        "only {} Box2D sources in {}",
        out.len(),
        dir.display()
    );
    out
}
