//! Build script: finds Debian's Embree (3 or 4), runs bindgen over its header, and compiles
//! the OpenImageIO C++ shim into a small shared object that the crate embeds and loads on
//! first use (`src/io/oiio.rs`), so a process that never reads or writes an image through
//! OpenImageIO does not pay for loading its 260 libraries (about 0.6 s per start).
//!
//! Environment:
//! - `EMBREE_INCLUDE_DIR`: directory that holds `embree3/rtcore.h` or `embree4/rtcore.h`
//!   (default: `/usr/include`, then `/usr/local/include`).
//! - `EMBREE_LIB_DIR`: extra library search path for `libembree3`/`libembree4`.
//! - `OIIO_INCLUDE_DIR`, `OIIO_LIB_DIR`: the same for OpenImageIO (default: pkg-config).
//!
//! Sets `cfg(embree_major = "3")` or `cfg(embree_major = "4")`.

use std::env;
use std::path::{Path, PathBuf};

fn main() {
    println!("cargo::rustc-check-cfg=cfg(embree_major, values(\"3\", \"4\"))");
    for var in [
        "EMBREE_INCLUDE_DIR",
        "EMBREE_LIB_DIR",
        "OIIO_INCLUDE_DIR",
        "OIIO_LIB_DIR",
    ] {
        println!("cargo:rerun-if-env-changed={var}");
    }
    let out = PathBuf::from(env::var("OUT_DIR").expect("OUT_DIR"));
    embree(&out);
    oiio(&out);
}

/// Locates `embreeN/rtcore.h`; prefers Embree 4 when both are present.
fn find_embree() -> (PathBuf, u32) {
    let mut roots: Vec<PathBuf> = Vec::new();
    if let Ok(dir) = env::var("EMBREE_INCLUDE_DIR") {
        roots.push(dir.into());
    }
    roots.push("/usr/include".into());
    roots.push("/usr/local/include".into());
    for root in &roots {
        for major in [4u32, 3] {
            let header = root.join(format!("embree{major}/rtcore.h"));
            if header.is_file() {
                return (root.clone(), major);
            }
        }
    }
    panic!(
        "Embree headers not found (looked for embree4/rtcore.h and embree3/rtcore.h in {roots:?}). \
         Install them with `apt-get install libembree-dev`, or set EMBREE_INCLUDE_DIR."
    );
}

fn embree(out: &Path) {
    let (root, major) = find_embree();
    println!("cargo:rustc-cfg=embree_major=\"{major}\"");
    if let Ok(dir) = env::var("EMBREE_LIB_DIR") {
        println!("cargo:rustc-link-search=native={dir}");
    }
    println!("cargo:rustc-link-lib=dylib=embree{major}");
    let header = root.join(format!("embree{major}/rtcore.h"));
    println!("cargo:rerun-if-changed={}", header.display());
    let bindings = bindgen::Builder::default()
        .header(header.to_string_lossy())
        .clang_arg(format!("-I{}", root.display()))
        .allowlist_function("rtc.*")
        .allowlist_type("RTC.*")
        .allowlist_var("RTC.*")
        .prepend_enum_name(false)
        .default_enum_style(bindgen::EnumVariation::Consts)
        .derive_default(true)
        .layout_tests(true)
        .generate()
        .expect("bindgen failed on the Embree header");
    bindings
        .write_to_file(out.join("embree_bindings.rs"))
        .expect("cannot write Embree bindings");
}

/// Builds `$OUT_DIR/libglints_oiio_shim.so`, linked against OpenImageIO.
fn oiio(out: &Path) {
    let shim = "src/io/oiio_shim.cpp";
    println!("cargo:rerun-if-changed={shim}");
    let mut build = cc::Build::new();
    build.cpp(true).std("c++17").pic(true).warnings(true);
    if let Ok(dir) = env::var("OIIO_INCLUDE_DIR") {
        build.include(dir);
    }
    let mut cmd = build.get_compiler().to_command();
    cmd.args(["-shared", "-g0", "-Wl,--as-needed", "-o"])
        .arg(out.join("libglints_oiio_shim.so"))
        .arg(shim);
    if let Ok(dir) = env::var("OIIO_LIB_DIR") {
        cmd.arg(format!("-L{dir}"));
    }
    cmd.args(["-lOpenImageIO", "-lOpenImageIO_Util"]);
    let status = cmd
        .status()
        .unwrap_or_else(|e| panic!("cannot run the C++ compiler for {shim}: {e}"));
    assert!(
        status.success(),
        "compiling {shim} into a shared object failed ({status}): is libopenimageio-dev installed?"
    );
}
