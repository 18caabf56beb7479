//! Build script of `synthesis`: links the `lmi` binary with the code a solve runs placed
//! together, by LLD's `--symbol-ordering-file` and the list `hot-text.txt`.
//!
//! Why: a solve of a small SDPLIB file runs about 540 functions (800 kB) scattered over the
//! 5.7 MB of the binary's code. The kernel maps file pages 64 kB at a time around each
//! fault (fault-around), so the process mapped some 2 MB of code, and every page mapped is
//! also unmapped at exit (about 0.5 µs a page on the 2-core KVM machine, 2026-12-21). With
//! the functions of the list first, in one run of pages, fewer are mapped, faulted and
//! unmapped. The order changes no instruction of any function, so no result: the answers
//! are the same to the bit (`scripts/compare_answers.py`).
//!
//! The list holds mangled names, which depend on the build's features and flags and, for
//! some local functions (`.llvm.` suffixes), on the code: a name not in the binary is
//! ignored (`--no-warn-symbol-ordering`), and the list is made again by
//! `scripts/hot-text.sh` when too few of its names are found (the script reports how many).
//! It is made for the binary of `cargo build --release`: a build of all targets (`cargo test
//! --workspace`) unifies the dev-dependencies' features into the dependencies', which gives
//! them other hashes, so that binary matches only the standard library's names.
//! Only for the default target with its LLD linker (rust-lld, the default of
//! `x86_64-unknown-linux-gnu` since Rust 1.90); elsewhere nothing is added.

fn main() {
    println!("cargo:rerun-if-changed=hot-text.txt");
    println!("cargo:rerun-if-changed=build.rs");
    println!("cargo:rerun-if-env-changed=LMI_NO_SYMBOL_ORDER");
    let target = std::env::var("TARGET").unwrap_or_default();
    let Ok(dir) = std::env::var("CARGO_MANIFEST_DIR") else {
        return;
    };
    let list = std::path::Path::new(&dir).join("hot-text.txt");
    // LMI_NO_SYMBOL_ORDER: the default layout, for a linker without the option or to
    // measure what the order gains (`scripts/hot-text.sh`).
    if target != "x86_64-unknown-linux-gnu"
        || !list.is_file()
        || std::env::var_os("LMI_NO_SYMBOL_ORDER").is_some()
        || !links_with_rust_lld()
    {
        return;
    }
    println!(
        "cargo:rustc-link-arg-bin=lmi=-Wl,--symbol-ordering-file={}",
        list.display()
    );
    println!("cargo:rustc-link-arg-bin=lmi=-Wl,--no-warn-symbol-ordering");
}

/// Whether the binary is linked by rust-lld, which knows `--symbol-ordering-file`: a rustc of
/// 1.90 or later (the first to link `x86_64-unknown-linux-gnu` with it by default, through
/// `cc`) and no flag that chooses the linker (`-C linker=…`, `-C linker-features=…`,
/// `-C link-self-contained=…`, `-C linker-flavor=…`, cargo's `target.<triple>.linker`),
/// which may name one that does not (GNU `ld` stops on the option).
fn links_with_rust_lld() -> bool {
    // A linker named in cargo's configuration (`target.<triple>.linker`) reaches the build
    // script as RUSTC_LINKER.
    if std::env::var_os("RUSTC_LINKER").is_some() {
        return false;
    }
    let flags = std::env::var("CARGO_ENCODED_RUSTFLAGS").unwrap_or_default();
    if flags.split('\x1f').any(|f| {
        ["linker", "link-self-contained"]
            .iter()
            .any(|k| f.starts_with(k) || f.starts_with(&format!("-C{k}")))
    }) {
        return false;
    }
    let rustc = std::env::var("RUSTC").unwrap_or_else(|_| "rustc".into());
    let Ok(out) = std::process::Command::new(rustc).arg("--version").output() else {
        return false;
    };
    // "rustc 1.95.0 (59807616e 2026-04-14)"
    let version = String::from_utf8_lossy(&out.stdout);
    let mut parts = version
        .split_whitespace()
        .nth(1)
        .unwrap_or("")
        .split('.')
        .map(|p| p.parse::<u32>().unwrap_or(0));
    let (major, minor) = (parts.next().unwrap_or(0), parts.next().unwrap_or(0));
    (major, minor) >= (1, 90)
}
