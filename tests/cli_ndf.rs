//! `glints ndf`: the image it writes agrees with the evaluators, its layout follows the
//! documented convention, and bad arguments fail with a clear message.

use glam::DVec2;
use glints::ndf::procedural::{generate_normals, SurfaceKind};
use glints::ndf::{
    Addressing, ExactEvaluator, Footprint, NormalMap, PndfConfig, PndfEvaluator, PndfQuery,
    Precision,
};
use std::path::Path;
use std::process::Command;
use std::sync::Arc;

fn glints(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_glints"))
        .args(args)
        .output()
        .expect("run glints")
}

/// `glints ndf` on `map` over the footprint the 32×24 bumps map is checked at (centre
/// (10.5, 7.25), σ 3 × 1 turned 30°) in the window (0.05, −0.02) ± 0.4, with `flags`.
fn ndf_over_the_bumps_footprint(map: &Path, flags: &[&str]) -> std::process::Output {
    let mut args = vec![
        "ndf",
        map.to_str().unwrap(),
        "--center",
        "10.5,7.25",
        "--sigma",
        "3,1,30",
        "--window",
        "0.05,-0.02,0.4",
    ];
    args.extend_from_slice(flags);
    glints(&args)
}

/// Writes a signed float EXR normal map.
fn write_map(path: &Path, normals: &[[f32; 3]], w: usize, h: usize) {
    let rgb: Vec<f32> = normals.iter().flatten().copied().collect();
    glints::io::output::write_exr_rgb(path, w, h, &rgb).unwrap();
}

fn read_y(path: &Path) -> (usize, Vec<f32>) {
    let img = glints::io::read_image(path).unwrap();
    assert_eq!(img.channels, 1, "single-channel output");
    assert_eq!(img.width, img.height);
    (img.width, img.pixels)
}

#[test]
fn exact_image_matches_the_evaluator_and_its_layout() {
    let dir = tempfile::tempdir().unwrap();
    let map_path = dir.path().join("bumps.exr");
    let normals = generate_normals(SurfaceKind::Bumps, 32, 24, 3);
    write_map(&map_path, &normals, 32, 24);
    let out = dir.path().join("d.exr");
    let o = ndf_over_the_bumps_footprint(
        &map_path,
        &[
            "--roughness",
            "0.02",
            "--res",
            "24",
            "-o",
            out.to_str().unwrap(),
        ],
    );
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let stdout = String::from_utf8_lossy(&o.stdout);
    let (n, values) = read_y(&out);
    assert_eq!(n, 24);

    let map = Arc::new(NormalMap::from_normals(32, 24, &normals, Addressing::Wrap).unwrap());
    let ev = ExactEvaluator::new(map, PndfConfig::default()).unwrap();
    let footprint = Footprint::rotated(DVec2::new(10.5, 7.25), 3.0, 1.0, 30.0).unwrap();
    let step = 0.8 / 24.0;
    let mut sum = 0.0;
    for row in 0..n {
        for col in 0..n {
            // Column index increases with s; row 0 is the largest t.
            let s = DVec2::new(
                0.05 - 0.4 + (col as f64 + 0.5) * step,
                -0.02 + 0.4 - (row as f64 + 0.5) * step,
            );
            let want = ev.eval(&PndfQuery {
                footprint,
                sigma_r: 0.02,
                s,
            });
            let got = values[row * n + col] as f64;
            assert!(
                (got - want).abs() <= 1e-6 * want.abs() + 1e-9,
                "({col},{row}): {got} vs {want}"
            );
            sum += want;
        }
    }
    let integral = sum * step * step;
    assert!(
        stdout.contains(&format!("{integral:.6}")),
        "printed integral {stdout} vs {integral:.6}"
    );
}

/// `--precision compact` evaluates over the compact map (4 bytes per texel); the default
/// `exact` over the file's `f32` values; an unknown value is refused.
#[test]
fn precision_flag_chooses_the_map_storage() {
    let dir = tempfile::tempdir().unwrap();
    let map_path = dir.path().join("bumps.exr");
    let normals = generate_normals(SurfaceKind::Bumps, 32, 24, 3);
    write_map(&map_path, &normals, 32, 24);
    let exact = Arc::new(NormalMap::from_normals(32, 24, &normals, Addressing::Wrap).unwrap());
    let compact = Arc::new(exact.with_precision(Precision::Compact));
    let footprint = Footprint::rotated(DVec2::new(10.5, 7.25), 3.0, 1.0, 30.0).unwrap();
    let mut images = Vec::new();
    for precision in ["exact", "compact"] {
        let out = dir.path().join(format!("{precision}.exr"));
        let o = ndf_over_the_bumps_footprint(
            &map_path,
            &[
                "--roughness",
                "0.002",
                "--res",
                "8",
                "--precision",
                precision,
                "-o",
                out.to_str().unwrap(),
            ],
        );
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        images.push(read_y(&out).1);
    }
    let step = 0.8 / 8.0;
    for (map, values) in [(exact, &images[0]), (compact, &images[1])] {
        let ev = ExactEvaluator::new(map, PndfConfig::default()).unwrap();
        for (k, got) in values.iter().enumerate() {
            let (col, row) = (k % 8, k / 8);
            let s = DVec2::new(
                0.05 - 0.4 + (col as f64 + 0.5) * step,
                -0.02 + 0.4 - (row as f64 + 0.5) * step,
            );
            let want = ev.eval(&PndfQuery {
                footprint,
                sigma_r: 0.002,
                s,
            });
            assert!((f64::from(*got) - want).abs() <= 1e-6 * want.abs() + 1e-9);
        }
    }
    assert_ne!(
        images[0], images[1],
        "the two storages answer alike (no teeth)"
    );
    let o = glints(&[
        "ndf",
        map_path.to_str().unwrap(),
        "--center",
        "1,1",
        "--sigma",
        "1,1",
        "--roughness",
        "0.01",
        "--precision",
        "half",
        "-o",
        dir.path().join("x.exr").to_str().unwrap(),
    ]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        !o.status.success() && err.contains("--precision: unknown precision 'half'"),
        "{err}"
    );
}

#[test]
fn reference_image_agrees_with_exact_within_noise() {
    let dir = tempfile::tempdir().unwrap();
    let map_path = dir.path().join("flakes.exr");
    let normals = generate_normals(SurfaceKind::Flakes, 24, 24, 5);
    write_map(&map_path, &normals, 24, 24);
    let run = |method: &str, out: &Path| {
        let o = glints(&[
            "ndf",
            map_path.to_str().unwrap(),
            "--center",
            "12,12",
            "--sigma",
            "2,2",
            "--roughness",
            "0.05",
            "--res",
            "32",
            "--method",
            method,
            "--samples",
            "2000000",
            "-o",
            out.to_str().unwrap(),
        ]);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        read_y(out).1
    };
    let exact = run("exact", &dir.path().join("e.exr"));
    let reference = run("reference", &dir.path().join("r.exr"));
    let mass: f64 = exact.iter().map(|&v| v as f64).sum();
    let l1: f64 = exact
        .iter()
        .zip(&reference)
        .map(|(a, b)| (a - b).abs() as f64)
        .sum();
    // 2e6 samples over a 32×32 window of the whole disk: the reference's relative L1 noise
    // is about 1e-2 here; a wrong layout or method would differ by O(1).
    assert!(l1 / mass < 0.03, "relative L1 {}", l1 / mass);
}

#[test]
fn bad_arguments_fail_with_a_clear_message() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("d.exr");
    let missing = dir.path().join("missing.exr");
    let cases: [(&[&str], &str); 4] = [
        (
            &["--center", "1,2", "--sigma", "1,1", "--roughness", "0.01"],
            "missing.exr",
        ),
        (
            &["--center", "1", "--sigma", "1,1", "--roughness", "0.01"],
            "comma-separated",
        ),
        (
            &["--center", "1,2", "--sigma", "0,1", "--roughness", "0.01"],
            "--sigma",
        ),
        (
            &["--center", "1,2", "--sigma", "1,1", "--roughness", "-1"],
            "--roughness",
        ),
    ];
    for (args, needle) in cases {
        let mut all = vec!["ndf", missing.to_str().unwrap()];
        all.extend_from_slice(args);
        all.extend_from_slice(&["-o", out.to_str().unwrap()]);
        let o = glints(&all);
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(
            !o.status.success() && err.contains(needle),
            "{args:?}: {err}"
        );
        assert!(!err.contains("panicked"), "{err}");
    }
    assert!(!out.exists(), "no output on error");
}

#[test]
fn devices_fifos_huge_inputs_and_clashing_outputs_are_refused() {
    let dir = tempfile::tempdir().unwrap();
    let map = dir.path().join("m.exr");
    write_map(
        &map,
        &generate_normals(SurfaceKind::Bumps, 16, 16, 1),
        16,
        16,
    );
    let fifo = dir.path().join("fifo.exr");
    assert!(Command::new("mkfifo")
        .arg(&fifo)
        .status()
        .unwrap()
        .success());
    let out = dir.path().join("d.exr");
    // `extra` may replace the default centre and roughness.
    let run = |map: &Path, extra: &[&str]| {
        let mut all = vec!["ndf", map.to_str().unwrap(), "--sigma", "1,1", "--res", "4"];
        if !extra.contains(&"--center") {
            all.extend_from_slice(&["--center", "1,2"]);
        }
        if !extra.contains(&"--roughness") {
            all.extend_from_slice(&["--roughness", "0.05"]);
        }
        all.extend_from_slice(extra);
        let o = glints(&all);
        assert!(!o.status.success(), "{extra:?} succeeded");
        String::from_utf8_lossy(&o.stderr).into_owned()
    };
    let o = out.to_str().unwrap();
    // These blocked forever (the FIFO) or streamed without end (/dev/zero).
    let e = run(Path::new("/dev/zero"), &["-o", o]);
    assert!(e.contains("not a regular file"), "{e}");
    let e = run(&fifo, &["-o", o]);
    assert!(e.contains("not a regular file"), "{e}");
    // A centre so far out that every value came out 0.
    let e = run(&map, &["-o", o, "--center", "1e300,1"]);
    assert!(e.contains("--center must be within ±1e8 texels"), "{e}");
    let e = run(
        &map,
        &[
            "-o",
            o,
            "--method",
            "reference",
            "--samples",
            "100000000000000",
        ],
    );
    assert!(e.contains("--samples must be in 1..=1000000000"), "{e}");
    // A roughness of a whole disk unit.
    let e = run(&map, &["-o", o, "--roughness", "1"]);
    assert!(e.contains("--roughness must be in [0, 1)"), "{e}");
    // The PNG clashes with the EXR, or cannot be written: nothing is computed or written.
    let e = run(
        &map,
        &[
            "-o",
            o,
            "--png",
            &format!("{}/./d.exr", dir.path().display()),
        ],
    );
    assert!(e.contains("same file"), "{e}");
    let e = run(&map, &["-o", o, "--png", "/nonexistent-dir/d.png"]);
    assert!(e.contains("does not exist"), "{e}");
    let mut left: Vec<String> = std::fs::read_dir(dir.path())
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    left.sort();
    assert_eq!(left, ["fifo.exr", "m.exr"]);
}
