//! `glints render` outputs: checked before rendering, committed together, never replacing
//! a non-regular file, and no temporary left behind by an error or a signal.

use std::path::Path;
use std::process::{Command, Output, Stdio};

const SCENE: &str = r#"
[camera]
position = [0, 2, 3]
look_at = [0, 0, 0]

[film]
width = WIDTH
height = HEIGHT

[materials.floor]
type = "diffuse"
albedo = 0.5

[[objects]]
mesh = "plane"
material = "floor"

[[lights]]
type = "point"
position = [0, 3, 0]
intensity = 5
"#;

/// Writes the scene at `width × height` into `dir` and returns its path.
fn scene(dir: &Path, width: usize, height: usize) -> std::path::PathBuf {
    let path = dir.join("s.toml");
    let text = SCENE
        .replace("WIDTH", &width.to_string())
        .replace("HEIGHT", &height.to_string());
    std::fs::write(&path, text).unwrap();
    path
}

fn glints(dir: &Path, args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_glints"))
        .current_dir(dir)
        .args(args)
        .output()
        .expect("run glints")
}

fn names(dir: &Path) -> Vec<String> {
    let mut v: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    v.sort();
    v
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

#[test]
fn a_bad_png_path_fails_before_rendering_and_keeps_the_old_exr() {
    let dir = tempfile::tempdir().unwrap();
    scene(dir.path(), 8, 6);
    std::fs::write(dir.path().join("out.exr"), b"old").unwrap();
    let o = glints(
        dir.path(),
        &[
            "render",
            "s.toml",
            "-q",
            "-o",
            "out.exr",
            "--png",
            "missing/out.png",
        ],
    );
    assert!(!o.status.success());
    assert!(stderr(&o).contains("does not exist"), "{}", stderr(&o));
    assert_eq!(std::fs::read(dir.path().join("out.exr")).unwrap(), b"old");
    assert_eq!(names(dir.path()), ["out.exr", "s.toml"]);
    // The same render with a good --png replaces both.
    let o = glints(
        dir.path(),
        &[
            "render", "s.toml", "-q", "-o", "out.exr", "--png", "out.png",
        ],
    );
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(names(dir.path()), ["out.exr", "out.png", "s.toml"]);
    let img = glints::io::read_image(&dir.path().join("out.exr")).unwrap();
    assert_eq!((img.width, img.height), (8, 6));
}

#[test]
fn the_same_output_under_two_spellings_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    scene(dir.path(), 8, 6);
    for (exr, png) in [("n.exr", "./n.exr"), ("./n.exr", "../d/n.exr")] {
        std::fs::create_dir_all(dir.path().join("d")).unwrap();
        let sub = dir.path().join("d");
        std::fs::copy(dir.path().join("s.toml"), sub.join("s.toml")).unwrap();
        let o = glints(&sub, &["render", "s.toml", "-q", "-o", exr, "--png", png]);
        assert!(!o.status.success(), "{exr} {png}");
        assert!(stderr(&o).contains("are the same file"), "{}", stderr(&o));
        assert_eq!(names(&sub), ["s.toml"]);
    }
}

#[test]
fn non_regular_targets_are_never_replaced() {
    let dir = tempfile::tempdir().unwrap();
    scene(dir.path(), 8, 6);
    let made = Command::new("mkfifo")
        .arg(dir.path().join("fifo.exr"))
        .status()
        .unwrap();
    assert!(made.success());
    let o = glints(dir.path(), &["render", "s.toml", "-q", "-o", "fifo.exr"]);
    assert!(!o.status.success());
    assert!(stderr(&o).contains("not a regular file"), "{}", stderr(&o));
    use std::os::unix::fs::FileTypeExt;
    let kind = std::fs::symlink_metadata(dir.path().join("fifo.exr"))
        .unwrap()
        .file_type();
    assert!(kind.is_fifo(), "the FIFO is still a FIFO");
    // A character device (like /dev/null) named as the PNG.
    if Command::new("mknod")
        .arg(dir.path().join("null"))
        .args(["c", "1", "3"])
        .status()
        .is_ok_and(|s| s.success())
    {
        let o = glints(
            dir.path(),
            &["render", "s.toml", "-q", "-o", "a.exr", "--png", "null"],
        );
        assert!(stderr(&o).contains("not a regular file"), "{}", stderr(&o));
        let kind = std::fs::symlink_metadata(dir.path().join("null"))
            .unwrap()
            .file_type();
        assert!(kind.is_char_device());
    }
    assert!(!dir.path().join("a.exr").exists());
}

#[test]
fn too_many_threads_and_stability_csv_are_refused() {
    let dir = tempfile::tempdir().unwrap();
    scene(dir.path(), 8, 6);
    let o = glints(
        dir.path(),
        &["render", "s.toml", "-q", "--threads", "10000"],
    );
    assert!(!o.status.success());
    assert!(
        stderr(&o).contains("--threads must be at most 256"),
        "{}",
        stderr(&o)
    );
    let o = glints(dir.path(), &["bench", "--stability", "--csv", "t.csv"]);
    assert!(!o.status.success());
    assert!(stderr(&o).contains("--csv"), "{}", stderr(&o));
    assert_eq!(names(dir.path()), ["s.toml"]);
}

#[test]
fn a_signal_during_the_write_removes_the_temporary() {
    use std::os::unix::process::ExitStatusExt;
    let dir = tempfile::tempdir().unwrap();
    // Large enough that the EXR takes a while to encode.
    scene(dir.path(), 2048, 2048);
    let mut child = Command::new(env!("CARGO_BIN_EXE_glints"))
        .current_dir(dir.path())
        .args(["render", "s.toml", "-q", "-o", "big.exr"])
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let temp_written = || {
        std::fs::read_dir(dir.path()).unwrap().any(|e| {
            let e = e.unwrap();
            e.file_name().to_string_lossy().contains(".tmp-")
                && e.metadata().is_ok_and(|m| m.len() > 0)
        })
    };
    let start = std::time::Instant::now();
    while !temp_written() {
        assert!(
            child.try_wait().unwrap().is_none(),
            "finished before its temporary was seen"
        );
        assert!(start.elapsed().as_secs() < 120, "no temporary appeared");
        std::thread::sleep(std::time::Duration::from_millis(1));
    }
    let killed = Command::new("kill")
        .args(["-TERM", &child.id().to_string()])
        .status()
        .unwrap();
    assert!(killed.success());
    let status = child.wait().unwrap();
    assert_eq!(status.signal(), Some(15), "ended by the signal: {status:?}");
    assert_eq!(names(dir.path()), ["s.toml"]);
}

#[test]
fn film_and_sample_overrides_are_capped() {
    let dir = tempfile::tempdir().unwrap();
    scene(dir.path(), 8, 6);
    for (args, needle) in [
        (&["--spp", "4294967295"][..], "spp must be in 1..=65536"),
        (&["--width", "32768", "--height", "32768"][..], "pixels"),
        (&["--method", "reference", "--spp", "70000"][..], "spp"),
    ] {
        let mut all = vec!["render", "s.toml", "-q"];
        all.extend_from_slice(args);
        let o = glints(dir.path(), &all);
        assert!(!o.status.success(), "{args:?}");
        assert!(stderr(&o).contains(needle), "{args:?}: {}", stderr(&o));
    }
    assert_eq!(names(dir.path()), ["s.toml"]);
}

#[test]
fn extreme_valid_inputs_give_finite_non_negative_pixels() {
    let dir = tempfile::tempdir().unwrap();
    // The largest allowed intensity and background, the sharpest allowed lobes, the light
    // in the mirror direction of the image centre.
    for material in [
        "type = \"smooth\"\nmetal = \"silver\"\nroughness = ROUGH",
        "type = \"glint\"\nmetal = \"silver\"\nsigma_r = ROUGH\nprocedural = { kind = \"bumps\", size = 16 }",
    ] {
        for rough in ["1e-300", "1e-12", "0.001"] {
            let text = SCENE
                .replace("WIDTH", "16")
                .replace("HEIGHT", "16")
                .replace("type = \"diffuse\"\nalbedo = 0.5", &material.replace("ROUGH", rough))
                .replace("position = [0, 3, 0]", "position = [0, 2, -3]")
                .replace("intensity = 5", "intensity = 1e12")
                .replace("height = 16", "height = 16\nbackground = [1e12, 0, 1e12]");
            std::fs::write(dir.path().join("s.toml"), &text).unwrap();
            let o = glints(dir.path(), &["render", "s.toml", "-q", "-o", "x.exr"]);
            if !o.status.success() {
                assert_ne!(rough, "0.001", "{}", stderr(&o));
                // Refusing an input is fine as long as the message names it.
                assert!(
                    stderr(&o).contains("roughness") || stderr(&o).contains("sigma_r"),
                    "{rough}: {}",
                    stderr(&o)
                );
                continue;
            }
            let img = glints::io::read_image(&dir.path().join("x.exr")).unwrap();
            let bad = img.pixels.iter().filter(|v| !(v.is_finite() && **v >= 0.0)).count();
            assert_eq!(bad, 0, "{material} {rough}: {bad} bad values");
            let peak = img.pixels.iter().copied().fold(0.0f32, f32::max);
            assert!(peak >= 1e12, "the background shows: {peak}");
        }
    }
}
