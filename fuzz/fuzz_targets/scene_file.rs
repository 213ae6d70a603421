//! Scene text through `glints::scene::file::validate`, the bounded parse-and-check entry
//! (no map generation, pixel decoding or OBJ reading). It must return, without panicking,
//! an `Ok` or an error that says something; libFuzzer's `-timeout` catches unbounded work.
//!
//! Run: `cargo +nightly fuzz run scene_file corpus/scene_file -- -timeout=10 -max_len=4096`
//! (seeds: `fuzz/seeds/scene_file/`).

#![no_main]

use libfuzzer_sys::fuzz_target;
use std::path::Path;

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    // Relative asset paths resolve under a directory that does not exist: a referenced file
    // is an error, never a read of whatever the fuzzer names.
    if let Err(e) = glints::scene::file::validate(text, Path::new("/nonexistent/glints-fuzz")) {
        assert!(e.trim().len() > 3, "empty error {e:?} for {text:?}");
    }
});
