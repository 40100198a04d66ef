//! Build script: binds Debian's Embree 3 (bindgen over `rtcore.h`), compiles the small C shim
//! for what bindgen cannot bind (the inline `rtcInitIntersectContext`, the
//! `RTC_INVALID_GEOMETRY_ID` macro), and links `libembree3`.
//!
//! A missing Embree header or a missing libclang ends the build with one message that says
//! what to install.

use std::env;
use std::path::{Path, PathBuf};

/// The one piece of advice printed whenever a prerequisite is missing.
const ADVICE: &str =
    "penumbra needs Embree 3 and libclang: apt-get install -y libembree-dev libclang-dev";

fn fail(detail: &str) -> ! {
    panic!("\n\n{ADVICE}\n({detail})\n\n");
}

/// Finds the directory that holds `rtcore.h`. `EMBREE_INCLUDE_DIR` may name either that
/// directory itself or its parent (the one holding `embree3/`).
fn embree_header_dir() -> PathBuf {
    let candidates: Vec<PathBuf> = match env::var_os("EMBREE_INCLUDE_DIR") {
        Some(dir) => {
            let dir = PathBuf::from(dir);
            vec![dir.clone(), dir.join("embree3")]
        }
        None => vec![PathBuf::from("/usr/include/embree3")],
    };
    for dir in &candidates {
        if dir.join("rtcore.h").is_file() {
            return dir.clone();
        }
    }
    let tried: Vec<String> = candidates
        .iter()
        .map(|d| d.join("rtcore.h").display().to_string())
        .collect();
    fail(&format!(
        "Embree 3 header not found; looked for {} (set EMBREE_INCLUDE_DIR to override)",
        tried.join(", ")
    ));
}

fn generate_bindings(header_dir: &Path, out_file: &Path) {
    let header = header_dir.join("rtcore.h");
    let builder = bindgen::Builder::default()
        .header(header.to_string_lossy())
        .clang_arg(format!("-I{}", header_dir.display()))
        .allowlist_function("rtc.*")
        .allowlist_type("RTC.*")
        .allowlist_var("RTC.*")
        // Plain `pub const NAME: Enum = value;` constants, named as in C (RTC_ERROR_NONE, ...).
        .default_enum_style(bindgen::EnumVariation::Consts)
        .prepend_enum_name(false)
        .derive_default(true)
        .derive_copy(true)
        .derive_debug(true)
        .layout_tests(true)
        .generate_comments(false)
        .parse_callbacks(Box::new(bindgen::CargoCallbacks::new()));

    // bindgen panics (rather than returning an error) when it cannot load libclang; turn that
    // panic into the same advice as a missing header.
    // bindgen's own panic message (and backtrace) would bury the advice: silence it while
    // bindgen runs, then restore the default hook for our own message.
    let default_hook = std::panic::take_hook();
    std::panic::set_hook(Box::new(|_| {}));
    let result = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| builder.generate()));
    std::panic::set_hook(default_hook);
    let bindings = match result {
        Ok(Ok(bindings)) => bindings,
        Ok(Err(e)) => fail(&format!("bindgen failed on {}: {e}", header.display())),
        Err(panic) => {
            let msg = panic
                .downcast_ref::<String>()
                .cloned()
                .or_else(|| panic.downcast_ref::<&str>().map(|s| s.to_string()))
                .unwrap_or_else(|| "unknown panic".to_string());
            fail(&format!(
                "bindgen could not run (is libclang installed?): {msg}"
            ));
        }
    };
    bindings
        .write_to_file(out_file)
        .unwrap_or_else(|e| panic!("cannot write {}: {e}", out_file.display()));

    // The packet and single-ray structures must keep their C alignment, or Embree's SIMD
    // loads fault. Check the generated text rather than trusting it.
    let text = std::fs::read_to_string(out_file).expect("re-read bindings");
    for (name, align) in [
        ("RTCRay", 16),
        ("RTCHit", 16),
        ("RTCRayHit", 16),
        ("RTCRay8", 32),
        ("RTCRayHit8", 32),
        ("RTCRay16", 64),
        ("RTCRayHit16", 64),
    ] {
        let decl = format!("pub struct {name} {{");
        let pos = text
            .find(&decl)
            .unwrap_or_else(|| panic!("bindings lack struct {name}"));
        // The attributes are the `#[...]` lines right above the declaration.
        let attrs: Vec<&str> = text[..pos]
            .lines()
            .rev()
            .take_while(|l| l.trim_start().starts_with("#["))
            .collect();
        let attrs = attrs.join(" ");
        // bindgen 0.70 writes `#[repr(C)]` and `#[repr(align(N))]` as two attributes, which
        // mean the same as `#[repr(C, align(N))]`; accept either spelling.
        let wanted = format!("align({align})");
        assert!(
            attrs.contains("repr(C") && attrs.contains(&wanted),
            "generated {name} is not {wanted}; attributes were: {attrs}"
        );
    }
}

fn main() {
    println!("cargo:rerun-if-changed=build.rs");
    println!("cargo:rerun-if-changed=src/embree/shim.c");
    println!("cargo:rerun-if-env-changed=EMBREE_INCLUDE_DIR");
    println!("cargo:rerun-if-env-changed=EMBREE_LIB_DIR");

    let header_dir = embree_header_dir();
    println!(
        "cargo:rerun-if-changed={}",
        header_dir.join("rtcore.h").display()
    );

    let out_dir = PathBuf::from(env::var_os("OUT_DIR").expect("OUT_DIR is set by cargo"));
    generate_bindings(&header_dir, &out_dir.join("embree_bindings.rs"));

    cc::Build::new()
        .file("src/embree/shim.c")
        .include(&header_dir)
        .warnings(true)
        .compile("penumbra_embree_shim");

    if let Some(dir) = env::var_os("EMBREE_LIB_DIR") {
        println!(
            "cargo:rustc-link-search=native={}",
            PathBuf::from(dir).display()
        );
    }
    println!("cargo:rustc-link-lib=dylib=embree3");
}
