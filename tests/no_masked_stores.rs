//! No masked store in the machine code of the kernel's and the sampler's SSE2 and AVX2 paths.
//!
//! The batch kernel commits a step's plain lanes through `Simd::store_masked`. Written as a
//! blend with memory and a plain store, LLVM may fold it into `vmaskmovpd` (as rustc 1.95 with
//! LLVM 22 did in `run_avx2`), which AMD's Zen 1 to 3 run as microcode, about 42 micro-ops and
//! one per 12 cycles. This test reads the release binary's disassembly
//! (`objdump -d --no-show-raw-insn -C`) and fails on `vmaskmov`, `vpmaskmov` or `maskmovdqu` in
//! any function of `trainsweep::sim` or `trainsweep::sample` outside the AVX-512 paths (whose
//! `k`-masked stores are their own instructions and cheap), so that a toolchain change cannot
//! bring them back unseen. It is skipped, saying so, only where `objdump` (GNU binutils) is
//! missing.

#![cfg(target_arch = "x86_64")]

use std::io::{BufRead, BufReader};
use std::path::PathBuf;
use std::process::{Command, Stdio};

/// The mnemonics of the masked stores (and loads) of SSE2, AVX and AVX2.
const MASKED: [&str; 3] = ["vmaskmov", "vpmaskmov", "maskmovdqu"];

/// The release binary: the one cargo built for this test in a release test run (the only
/// profile whose machine code matters), else `target/release/trainsweep`, built first (a
/// no-op when it is up to date).
fn release_binary() -> PathBuf {
    let exe = PathBuf::from(env!("CARGO_BIN_EXE_trainsweep"));
    if !cfg!(debug_assertions) {
        return exe;
    }
    let cargo = std::env::var("CARGO").unwrap_or_else(|_| "cargo".to_string());
    let status = Command::new(cargo)
        .args(["build", "--release", "--locked", "--bin", "trainsweep"])
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .status()
        .expect("cargo build --release runs");
    assert!(status.success(), "cargo build --release failed: {status}");
    let profile_dir = exe
        .parent()
        .and_then(|d| d.parent())
        .expect("target/PROFILE/");
    profile_dir
        .join("release")
        .join(exe.file_name().expect("a file name"))
}

/// Whether a function (as `objdump -C` names it) is one the test checks: the kernel's and the
/// sampler's own functions and methods (`trainsweep::sim::batch::run_avx2`,
/// `<trainsweep::sim::Decimator as trainsweep::sim::Sink>::point`,
/// `trainsweep::sample::batch::<impl trainsweep::sample::Lhs>::points`), except the AVX-512
/// paths; not the library code instantiated for their types (`drop_in_place<..>`, rayon's jobs).
fn checked(name: &str) -> bool {
    let own = name.trim_start_matches('<');
    (own.starts_with("trainsweep::sim::") || own.starts_with("trainsweep::sample::"))
        && !name.contains("avx512")
}

#[test]
fn the_sse2_and_avx2_paths_hold_no_masked_store() {
    let bin = release_binary();
    let child = Command::new("objdump")
        .args(["-d", "--no-show-raw-insn", "-C"])
        .arg(&bin)
        .stdout(Stdio::piped())
        .stderr(Stdio::null())
        .spawn();
    let mut child = match child {
        Ok(c) => c,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => {
            eprintln!(
                "SKIPPED: objdump (GNU binutils) is not installed, so the machine code of {} \
                 was not checked for masked stores; install binutils to run this test",
                bin.display()
            );
            return;
        }
        Err(e) => panic!("objdump could not start: {e}"),
    };
    let out = BufReader::new(child.stdout.take().expect("piped stdout"));
    // The function being read (from lines `ADDRESS <NAME>:`), whether it is checked, and what
    // was found.
    let mut current = String::new();
    let mut in_checked = false;
    let mut found_functions: Vec<String> = Vec::new();
    let mut hits: Vec<String> = Vec::new();
    for line in out.lines() {
        let line = line.expect("objdump's output is text");
        if let Some(name) = line
            .strip_suffix(">:")
            .and_then(|l| l.split_once(" <"))
            .map(|(_, n)| n)
        {
            current = name.to_string();
            in_checked = checked(name);
            if in_checked {
                found_functions.push(current.clone());
            }
            continue;
        }
        if in_checked {
            // `  ADDRESS:\tMNEMONIC OPERANDS`
            let insn = line.split('\t').nth(1).unwrap_or("").trim_start();
            if MASKED.iter().any(|m| insn.starts_with(m)) {
                hits.push(format!("{current}: {}", line.trim()));
            }
        }
    }
    let status = child.wait().expect("objdump ran");
    assert!(
        status.success(),
        "objdump -d {} failed: {status}",
        bin.display()
    );

    // The paths this test is about must be there, or it would pass on nothing.
    for needle in [
        "trainsweep::sim::batch::run_avx2",
        "trainsweep::sim::batch::run_sse2",
        "trainsweep::sample::",
    ] {
        assert!(
            found_functions.iter().any(|f| f.contains(needle)),
            "no function `{needle}` in the disassembly of {} (renamed? then update this test); \
             checked {} functions",
            bin.display(),
            found_functions.len()
        );
    }
    assert!(
        hits.is_empty(),
        "{} masked store(s) in the SSE2/AVX2 kernel or sampler code of {} (see \
         `Simd::store_masked` in src/sim/simd.rs):\n{}",
        hits.len(),
        bin.display(),
        hits.join("\n")
    );
}
