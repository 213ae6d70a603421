//! Builds the C/C++ examples in `c_examples/` with `make` against the `cdylib` and
//! `staticlib` that `cargo test --release` builds next to this test (both crate types are
//! declared in Cargo.toml), runs them, also under AddressSanitizer, and checks their numbers
//! against the Rust API. Then installs into a temporary prefix with `scripts/install.sh` and
//! builds an example through `pkg-config` (shared and static) and CMake's `find_package`.
//!
//! Needs `make`, `cc`, `c++`, `pkg-config` and `cmake` (scripts/setup.sh installs them).

use glam::{DMat2, DVec2};
use glints::ndf::{
    Addressing, ExactEvaluator, Footprint, NormalMap, PndfConfig, PndfEvaluator, PndfQuery,
};
use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use std::sync::{Arc, OnceLock};

const ROOT: &str = env!("CARGO_MANIFEST_DIR");

/// Where cargo put this test binary: `<target>/release/deps`, which also holds the freshly
/// built `libglints.so` and `libglints.a` (the uplifted copies in `<target>/release` are
/// only refreshed by `cargo build`).
fn deps_dir() -> PathBuf {
    std::env::current_exe()
        .unwrap()
        .parent()
        .unwrap()
        .to_path_buf()
}

/// A private copy of the libraries and the examples built against it, made once per run.
struct Built {
    lib_dir: PathBuf,
    out: PathBuf,
}

/// Runs `cmd` without cargo's `LD_LIBRARY_PATH` (which points at `<target>/release/deps`
/// and would win over the examples' runpath to the private library copy).
fn run(cmd: &mut Command) -> Output {
    let out = cmd
        .env_remove("LD_LIBRARY_PATH")
        .output()
        .unwrap_or_else(|e| panic!("cannot run {cmd:?}: {e}"));
    out
}

fn check(cmd: &mut Command) -> String {
    let out = run(cmd);
    assert!(
        out.status.success(),
        "{cmd:?} failed ({}):\n--- stdout\n{}\n--- stderr\n{}",
        out.status,
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8(out.stdout).unwrap()
}

fn built() -> &'static Built {
    static BUILT: OnceLock<Built> = OnceLock::new();
    BUILT.get_or_init(|| {
        let work = deps_dir().join("../capi-examples");
        let _ = std::fs::remove_dir_all(&work);
        let lib_dir = work.join("lib");
        std::fs::create_dir_all(&lib_dir).unwrap();
        // Copy first: a target directory shared with other checkouts may rebuild the
        // libraries under us; the copy is then checked to be this crate's C API.
        for name in ["libglints.so", "libglints.a"] {
            let src = deps_dir().join(name);
            std::fs::copy(&src, lib_dir.join(name))
                .unwrap_or_else(|e| panic!("{} not built by cargo test: {e}", src.display()));
            let bytes = std::fs::read(lib_dir.join(name)).unwrap();
            let needle = b"glints_material_eval_pndf_points";
            assert!(
                bytes.windows(needle.len()).any(|w| w == needle),
                "{} does not export the C API (overwritten by a build of another checkout \
                 sharing CARGO_TARGET_DIR?)",
                src.display()
            );
        }
        let out = work.join("bin");
        check(
            Command::new("make")
                .arg("-C")
                .arg(Path::new(ROOT).join("c_examples"))
                .arg("-j2")
                .arg(format!("GLINTS_LIB_DIR={}", lib_dir.display()))
                .arg(format!("OUT={}", out.display())),
        );
        Built { lib_dir, out }
    })
}

/// `key value...` lines of an example's output.
fn fields(stdout: &str) -> HashMap<String, Vec<String>> {
    stdout
        .lines()
        .filter_map(|l| {
            let mut it = l.split_whitespace();
            Some((it.next()?.to_owned(), it.map(str::to_owned).collect()))
        })
        .collect()
}

fn number(f: &HashMap<String, Vec<String>>, key: &str) -> f64 {
    f.get(key)
        .and_then(|v| v.first())
        .unwrap_or_else(|| panic!("no `{key}` line"))
        .parse()
        .unwrap()
}

/// Runs an example; under ASan, any report fails the run (and LeakSanitizer is on).
fn run_example(name: &str) -> String {
    run_example_with(name, &[])
}

/// [`run_example`] with command-line arguments.
fn run_example_with(name: &str, args: &[&Path]) -> String {
    let mut cmd = Command::new(built().out.join(name));
    cmd.args(args);
    cmd.env("ASAN_OPTIONS", "detect_leaks=1:halt_on_error=1:exitcode=86");
    let out = run(&mut cmd);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(
        out.status.success() && !stderr.contains("Sanitizer"),
        "{name} failed ({}):\n{}\n{stderr}",
        out.status,
        String::from_utf8_lossy(&out.stdout)
    );
    String::from_utf8(out.stdout).unwrap()
}

/// The examples' procedural map (c_examples/common.h), rebuilt in Rust.
fn example_map() -> NormalMap {
    NormalMap::from_fn(64, 64, Addressing::Wrap, |i, j| {
        let a = ((i * 37 + j * 11) % 64) as f64 / 63.0 - 0.5;
        let b = ((i * 13 + j * 29) % 64) as f64 / 63.0 - 0.5;
        [(0.4 * a) as f32, (0.4 * b) as f32, 1.0]
    })
    .unwrap()
}

/// ndf_query's window sum over `map`, computed with the Rust API.
fn ndf_query_checksum_for(map: NormalMap) -> f64 {
    let eval = ExactEvaluator::new(Arc::new(map), PndfConfig::default()).unwrap();
    let fp = Footprint::new(
        DVec2::new(32.3, 17.8),
        DMat2::from_cols(DVec2::new(2.0, 0.5), DVec2::new(0.5, 1.0)),
    )
    .unwrap();
    let (n, half) = (24, 0.6);
    let cell = 2.0 * half / n as f64;
    let points: Vec<DVec2> = (0..n * n)
        .map(|k| {
            DVec2::new(
                -half + ((k % n) as f64 + 0.5) * cell,
                -half + ((k / n) as f64 + 0.5) * cell,
            )
        })
        .collect();
    let mut values = vec![0.0; n * n];
    eval.eval_many(&fp, 0.02, &points, &mut values);
    values.iter().sum()
}

/// ndf_query's window sum over its built-in map.
fn ndf_query_checksum() -> f64 {
    ndf_query_checksum_for(example_map())
}

fn assert_close(got: f64, want: f64, rel: f64, what: &str) {
    assert!(
        (got - want).abs() <= rel * want.abs(),
        "{what}: C gives {got}, Rust {want}"
    );
}

#[test]
fn ndf_query_matches_the_rust_api_shared_static_and_under_asan() {
    let want = ndf_query_checksum();
    for exe in ["ndf_query", "ndf_query_static", "ndf_query_asan"] {
        let f = fields(&run_example(exe));
        assert_eq!(f["version"], [env!("CARGO_PKG_VERSION")], "{exe}");
        assert_eq!(f["map"], ["64", "64", "invalid", "0"], "{exe}");
        assert_eq!(f["method"][0], "exact", "{exe}");
        assert_close(number(&f, "checksum"), want, 1e-12, exe);
        // The window holds the whole lobe: the integral is 1 (no invalid texels).
        let integral = number(&f, "integral");
        assert!((integral - 1.0).abs() < 1e-3, "{exe}: integral {integral}");
        assert!(f["error"].join(" ").contains("positive definite"), "{exe}");
    }
}

#[test]
fn hostile_host_under_asan_gets_an_error_for_every_misuse() {
    // c_examples/hostile.c: every C function with nulls, bad enums, NaN/Inf/huge numbers,
    // overflowing counts, zero sizes and wrong struct_size (each code, glints_last_error and
    // the message's mention of the argument checked), retain/release orders, an error
    // callback removing itself, cancelling and a nested render from progress callbacks.
    // Under AddressSanitizer + UBSan with LeakSanitizer on; any report fails the run.
    let out = run_example("hostile_asan");
    let f = fields(&out);
    let line: Vec<&str> = f["hostile"].iter().map(String::as_str).collect();
    assert_eq!(line[0], "checks", "{out}");
    assert_eq!(line[2..], ["failures", "0"], "{out}");
    let checks: usize = line[1].parse().unwrap();
    assert!(checks >= 290, "{out}");
}

/// `hostile.c` calls every function the header declares (the sampling calls and the
/// environment light had been added to the API without it).
#[test]
fn hostile_host_calls_every_declared_function() {
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR"));
    let header = std::fs::read_to_string(root.join("include/glints.h")).unwrap();
    let host = std::fs::read_to_string(root.join("c_examples/hostile.c")).unwrap();
    let declared: Vec<&str> = header
        .lines()
        .filter(|l| !l.starts_with(' ') && !l.starts_with('#'))
        .filter_map(|l| {
            let (_, rest) = l.split_once(" glints_").or(l.split_once("*glints_"))?;
            rest.split_once('(').map(|(n, _)| n)
        })
        .filter(|n| n.chars().all(|c| c.is_ascii_alphanumeric() || c == '_'))
        .collect();
    assert!(declared.len() >= 43, "{declared:?}");
    let missing: Vec<&&str> = declared
        .iter()
        .filter(|n| !host.contains(&format!("glints_{n}(")))
        .collect();
    assert!(missing.is_empty(), "hostile.c never calls {missing:?}");
}

#[test]
fn ndf_query_loads_a_file_like_the_rust_api() {
    use glints::io::{load_normal_map, write_exr_rgb, NormalMapOptions};
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("flakes.exr");
    let (w, h) = (48, 40);
    let normals = glints::ndf::procedural::generate_normals(
        glints::ndf::procedural::SurfaceKind::Flakes,
        w,
        h,
        3,
    );
    write_exr_rgb(&path, w, h, normals.as_flattened()).unwrap();
    let want =
        ndf_query_checksum_for(load_normal_map(&path, &NormalMapOptions::default()).unwrap());
    let f = fields(&check(
        Command::new(built().out.join("ndf_query")).arg(&path),
    ));
    assert_eq!(f["map"], ["48", "40", "invalid", "0"]);
    assert_close(number(&f, "checksum"), want, 1e-12, "ndf_query with a file");
    // A missing file is reported with glints' message and a nonzero exit.
    let out = run(Command::new(built().out.join("ndf_query")).arg(dir.path().join("none.png")));
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("GLINTS_ERROR_IO") && err.contains("none.png"),
        "{err}"
    );
}

#[test]
fn eight_threads_agree_with_one_and_with_the_rust_api() {
    let eval = ExactEvaluator::new(Arc::new(example_map()), PndfConfig::default()).unwrap();
    let want: f64 = (0..256)
        .map(|q| {
            let qf = q as f64;
            let fp = Footprint::new(
                DVec2::new(qf * 0.37, qf * 0.11),
                DMat2::from_cols(
                    DVec2::new(0.25 + 0.1 * (q % 7) as f64, 0.02 * ((q % 5) - 2) as f64),
                    DVec2::new(0.02 * ((q % 5) - 2) as f64, 0.25 + 0.1 * (q % 5) as f64),
                ),
            )
            .unwrap();
            let h = [
                0.002 * ((q % 101) - 50) as f64,
                0.002 * ((q % 89) - 44) as f64,
                1.0,
            ];
            let len = (h[0] * h[0] + h[1] * h[1] + h[2] * h[2]).sqrt();
            eval.eval(&PndfQuery {
                footprint: fp,
                sigma_r: 0.03,
                s: DVec2::new(h[0] / len, h[1] / len),
            })
        })
        .sum();
    for exe in ["threads", "threads_static", "threads_asan"] {
        let f = fields(&run_example(exe));
        assert_eq!(
            f["threads"],
            ["8", "queries", "512", "mismatches", "0"],
            "{exe}"
        );
        assert_close(number(&f, "checksum"), want, 1e-12, exe);
    }
}

/// render_scene's scene (c_examples/render_scene.c) through the Rust API: its image, row by
/// row from the top, interleaved RGB.
fn render_scene_image() -> Vec<f32> {
    use glam::{DVec3, Vec2, Vec3};
    use glints::bsdf::{GlintConductor, Material, Metal, UvTransform};
    use glints::ndf::method::{Method, MethodOptions};
    use glints::render::{render, Mode, RenderSettings};
    use glints::scene::light::Light;
    use glints::scene::{CameraSpec, FilmSpec, Object, SceneDesc};
    use glints::trace::{Device, TriangleMesh};
    use std::f64::consts::PI;

    let map = Arc::new(example_map());
    let glint = |metal: Metal, rows: [[f64; 3]; 2], tiling: DVec2, base: f64| {
        let options = MethodOptions {
            reference_samples: 1 << 16,
            seed: 0,
            ..Default::default()
        };
        let mut g =
            GlintConductor::new(metal.ior(), map.clone(), 0.02, Method::Exact, &options).unwrap();
        let transform = glints::limits::uv_transform_rows(&rows).unwrap();
        g.uv_transform = transform.then(&UvTransform::tiling(tiling));
        g.base = DVec3::splat(base);
        Material::Glint(g)
    };
    let plane = TriangleMesh {
        positions: [
            [-2.0, 0.0, 2.0],
            [2.0, 0.0, 2.0],
            [2.0, 0.0, -2.0],
            [-2.0, 0.0, -2.0],
        ]
        .map(Vec3::from_array)
        .to_vec(),
        indices: vec![[0, 1, 2], [0, 2, 3]],
        uvs: Some(
            [[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]]
                .map(Vec2::from_array)
                .to_vec(),
        ),
        normals: Some(vec![Vec3::Y; 4]),
    };
    // The C example's sphere, with the same arithmetic.
    let (n_phi, n_theta, row) = (32u32, 16u32, 33u32);
    let (c, r) = ([0.0, 0.7, 0.0], 0.7);
    let mut sphere = TriangleMesh {
        uvs: Some(Vec::new()),
        normals: Some(Vec::new()),
        ..Default::default()
    };
    for j in 0..=n_theta {
        let v = j as f64 / n_theta as f64;
        let theta = PI * (1.0 - v);
        for i in 0..=n_phi {
            let u = i as f64 / n_phi as f64;
            let phi = 2.0 * PI * u;
            let n = [
                theta.sin() * phi.cos(),
                theta.cos(),
                -theta.sin() * phi.sin(),
            ];
            sphere.positions.push(Vec3::from_array(
                [0, 1, 2].map(|a| (c[a] + r * n[a]) as f32),
            ));
            sphere
                .normals
                .as_mut()
                .unwrap()
                .push(Vec3::from_array(n.map(|x| x as f32)));
            sphere
                .uvs
                .as_mut()
                .unwrap()
                .push(Vec2::new(u as f32, v as f32));
        }
    }
    for j in 0..n_theta {
        for i in 0..n_phi {
            let (a, b) = (j * row + i, j * row + i + 1);
            if j > 0 {
                sphere.indices.push([a, b, b + row]);
            }
            if j + 1 < n_theta {
                sphere.indices.push([a, b + row, a + row]);
            }
        }
    }
    let (w, h) = (64, 48);
    let desc = SceneDesc {
        integrator: glints::scene::Integrator::Direct,
        camera: CameraSpec {
            position: DVec3::new(0.0, 1.6, 4.0),
            look_at: DVec3::new(0.0, 0.4, 0.0),
            up: DVec3::Y,
            fov_deg: 40.0,
            aperture_radius: 0.0,
            focus_distance: 1.0,
        },
        film: FilmSpec {
            width: w,
            height: h,
            filter_sigma: 0.5,
            spp: 1,
            background: DVec3::ZERO,
        },
        objects: vec![
            Object {
                name: "plane".into(),
                mesh: plane,
                material: 0,
            },
            Object {
                name: "sphere".into(),
                mesh: sphere,
                material: 1,
            },
        ],
        materials: vec![
            glint(
                Metal::Aluminium,
                [[0.0, -1.0, 0.25], [1.0, 0.0, 0.5]],
                DVec2::splat(3.0),
                0.05,
            ),
            glint(
                Metal::Gold,
                [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0]],
                DVec2::new(4.0, 2.0),
                0.0,
            ),
        ],
        lights: vec![Light::Point {
            position: DVec3::new(1.0, 2.5, -0.5),
            intensity: DVec3::new(20.0, 19.0, 18.0),
        }],
        setup: Default::default(),
    };
    let device = Device::new().unwrap();
    let scene = desc.build(&device).unwrap();
    let camera = desc.camera.camera(w, h).unwrap();
    let settings = RenderSettings {
        width: w,
        height: h,
        spp: 1,
        filter_sigma: 0.5,
        mode: Mode::Pndf,
        integrator: glints::scene::Integrator::Direct,
        threads: 2,
        progress: false,
        tile_size: 16,
    };
    render(&scene, &camera, &settings).unwrap().0.interleaved()
}

/// A little-endian PFM's pixels, row by row from the top, interleaved RGB.
fn read_pfm(path: &Path) -> (usize, usize, Vec<f32>) {
    let bytes = std::fs::read(path).unwrap();
    let mut lines = bytes.splitn(4, |b| *b == b'\n');
    let mut line = || {
        std::str::from_utf8(lines.next().unwrap())
            .unwrap()
            .to_owned()
    };
    assert_eq!(line(), "PF");
    let size: Vec<usize> = line().split(' ').map(|v| v.parse().unwrap()).collect();
    assert_eq!(line(), "-1.0", "little-endian scale");
    let data = lines.next().unwrap();
    let (w, h) = (size[0], size[1]);
    assert_eq!(data.len(), w * h * 12);
    let values: Vec<f32> = data
        .chunks_exact(4)
        .map(|b| f32::from_le_bytes(b.try_into().unwrap()))
        .collect();
    let top_first = values
        .chunks_exact(w * 3)
        .rev()
        .flatten()
        .copied()
        .collect();
    (w, h, top_first)
}

#[test]
fn render_scene_matches_the_rust_api_shared_static_and_under_asan() {
    let want = render_scene_image();
    let want_sum: f64 = want.iter().map(|v| *v as f64).sum();
    // The plane's dull base lights much of the image; glints are far brighter than it.
    let lit = want.iter().filter(|v| **v > 0.0).count();
    let glints = want.iter().filter(|v| **v > 0.5).count();
    assert!(lit > want.len() / 4, "{lit} of {} values lit", want.len());
    assert!(glints > 100, "{glints} glint values");
    let dir = tempfile::tempdir().unwrap();
    for exe in ["render_scene", "render_scene_static", "render_scene_asan"] {
        let path = dir.path().join(format!("{exe}.pfm"));
        let f = fields(&run_example_with(exe, &[&path]));
        assert_eq!(f["image"], ["64", "48"], "{exe}");
        assert_eq!(
            f["progress"][..2],
            // 64×48 pixels in at least 64 tiles: 6-pixel tiles, 11 × 8 of them.
            ["calls".to_owned(), "88".to_owned()],
            "{exe}"
        );
        assert_close(number(&f, "checksum"), want_sum, 1e-12, exe);
        let (w, h, got) = read_pfm(&path);
        assert_eq!((w, h), (64, 48), "{exe}");
        let differ = got.iter().zip(&want).filter(|(a, b)| a != b).count();
        assert_eq!(
            differ, 0,
            "{exe}: {differ} values differ from the Rust render"
        );
        assert!(
            !path.with_extension("pfm.tmp").exists(),
            "{exe} left its temp file"
        );
    }
}

#[test]
fn cpp_example_compiles_and_matches_the_closed_form() {
    let f = fields(&run_example("cpp_include"));
    let v = &f["pndf"];
    let (got, want): (f64, f64) = (v[0].parse().unwrap(), v[2].parse().unwrap());
    assert!(got > 9.0 && (got - want).abs() <= 1e-5 * want, "{v:?}");
}

#[test]
fn installed_package_works_with_pkg_config_and_cmake() {
    let b = built();
    let prefix = b.lib_dir.parent().unwrap().join("prefix");
    check(
        Command::new(Path::new(ROOT).join("scripts/install.sh"))
            .arg("--prefix")
            .arg(&prefix)
            .arg("--lib-dir")
            .arg(&b.lib_dir),
    );
    let pc_path = prefix.join("lib/pkgconfig");
    let pkg = |args: &[&str]| -> Vec<String> {
        check(
            Command::new("pkg-config")
                .args(args)
                .arg("glints")
                .env("PKG_CONFIG_PATH", &pc_path),
        )
        .split_whitespace()
        .map(str::to_owned)
        .collect()
    };
    assert_eq!(pkg(&["--modversion"]), [env!("CARGO_PKG_VERSION")]);
    let libdir = pkg(&["--variable=libdir"]).remove(0);
    let example = Path::new(ROOT).join("c_examples/ndf_query.c");
    let want = ndf_query_checksum();

    // Shared: exactly the documented line, plus an rpath for the temporary prefix.
    let shared_exe = prefix.join("ndf_query_pc");
    let mut cc = Command::new("cc");
    cc.arg(&example)
        .arg("-o")
        .arg(&shared_exe)
        .args(pkg(&["--cflags", "--libs"]))
        .arg("-lm")
        .arg(format!("-Wl,-rpath,{libdir}"));
    check(&mut cc);
    // Static: the archive plus Libs.private; no rpath, so it must not need libglints.so.
    let static_exe = prefix.join("ndf_query_pc_static");
    let mut cc = Command::new("cc");
    cc.arg(&example)
        .arg("-o")
        .arg(&static_exe)
        .args(pkg(&["--cflags"]))
        .arg(format!("{libdir}/libglints.a"))
        .args(pkg(&["--static", "--libs"]));
    check(&mut cc);
    for exe in [&shared_exe, &static_exe] {
        let f = fields(&check(&mut Command::new(exe)));
        assert_close(
            number(&f, "checksum"),
            want,
            1e-12,
            &exe.display().to_string(),
        );
    }

    // CMake: find_package(glints) with both imported targets.
    let src = prefix.join("cmake-src");
    std::fs::create_dir_all(&src).unwrap();
    for f in ["ndf_query.c", "common.h"] {
        std::fs::copy(Path::new(ROOT).join("c_examples").join(f), src.join(f)).unwrap();
    }
    std::fs::write(
        src.join("CMakeLists.txt"),
        "cmake_minimum_required(VERSION 3.16)\nproject(host C)\n\
         find_package(glints 0.1 REQUIRED)\n\
         add_executable(q ndf_query.c)\ntarget_link_libraries(q PRIVATE glints::glints m)\n\
         add_executable(qs ndf_query.c)\ntarget_link_libraries(qs PRIVATE glints::glints_static)\n",
    )
    .unwrap();
    let bdir = prefix.join("cmake-build");
    check(
        Command::new("cmake")
            .arg("-S")
            .arg(&src)
            .arg("-B")
            .arg(&bdir)
            .arg(format!("-DCMAKE_PREFIX_PATH={}", prefix.display())),
    );
    check(Command::new("cmake").arg("--build").arg(&bdir));
    for exe in ["q", "qs"] {
        let f = fields(&check(&mut Command::new(bdir.join(exe))));
        assert_close(number(&f, "checksum"), want, 1e-12, exe);
    }
    // A version the package does not provide is refused.
    std::fs::write(
        src.join("CMakeLists.txt"),
        "cmake_minimum_required(VERSION 3.16)\nproject(host C)\nfind_package(glints 0.2 REQUIRED)\n",
    )
    .unwrap();
    let out = run(Command::new("cmake")
        .arg("-S")
        .arg(&src)
        .arg("-B")
        .arg(prefix.join("cmake-build-2"))
        .arg(format!("-DCMAKE_PREFIX_PATH={}", prefix.display())));
    assert!(
        !out.status.success(),
        "find_package(glints 0.2) accepted 0.1"
    );
}

/// path_tracer's scene (c_examples/path_tracer.c) rendered by glints' own path tracer:
/// the same camera, square, glint material and constant environment, the same pixel filter
/// split between jitter and footprint. Pixel means and their variances, top row first.
fn path_tracer_reference(width: usize, height: usize, spp: u32) -> (Vec<f32>, Vec<f32>) {
    use glam::{DVec3, Vec2, Vec3};
    use glints::bsdf::{GlintConductor, Material, Metal};
    use glints::lights::Environment;
    use glints::ndf::method::{Method, MethodOptions};
    use glints::render::{render, Mode, RenderSettings};
    use glints::scene::light::Light;
    use glints::scene::{CameraSpec, FilmSpec, Integrator, Object, SceneDesc};
    use glints::trace::{Device, TriangleMesh};

    let options = MethodOptions {
        reference_samples: 1 << 16,
        seed: 0,
        ..Default::default()
    };
    let mut glint = GlintConductor::new(
        Metal::Aluminium.ior(),
        Arc::new(example_map()),
        0.02,
        Method::Auto,
        &options,
    )
    .unwrap();
    glint.base = DVec3::splat(0.1);
    let square = TriangleMesh {
        positions: [
            [-2.0, 0.0, 2.0],
            [2.0, 0.0, 2.0],
            [2.0, 0.0, -2.0],
            [-2.0, 0.0, -2.0],
        ]
        .map(Vec3::from_array)
        .to_vec(),
        indices: vec![[0, 1, 2], [0, 2, 3]],
        uvs: Some(
            [[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]]
                .map(Vec2::from_array)
                .to_vec(),
        ),
        normals: Some(vec![Vec3::Y; 4]),
    };
    let integrator = Integrator::Path { max_depth: 8 };
    let desc = SceneDesc {
        integrator,
        camera: CameraSpec {
            position: DVec3::new(0.0, 1.6, 4.0),
            look_at: DVec3::ZERO,
            up: DVec3::Y,
            fov_deg: 40.0,
            aperture_radius: 0.0,
            focus_distance: 1.0,
        },
        film: FilmSpec {
            width,
            height,
            filter_sigma: 0.5,
            spp,
            background: DVec3::ZERO,
        },
        objects: vec![Object {
            name: "square".into(),
            mesh: square,
            material: 0,
        }],
        materials: vec![Material::Glint(glint)],
        lights: vec![Light::Environment(Arc::new(Environment::Constant {
            radiance: DVec3::new(1.0, 0.9, 0.8),
        }))],
        setup: Default::default(),
    };
    let device = Device::new().unwrap();
    let scene = desc.build(&device).unwrap();
    let camera = desc.camera.camera(width, height).unwrap();
    let settings = RenderSettings {
        width,
        height,
        spp,
        filter_sigma: 0.5,
        mode: Mode::Pndf,
        integrator,
        threads: 2,
        progress: false,
        tile_size: 16,
    };
    let film = render(&scene, &camera, &settings).unwrap().0;
    let flat = |v: &[[f32; 3]]| v.iter().flatten().copied().collect();
    (flat(&film.rgb), flat(&film.mean_variance))
}

/// The largest |z| over the 4×4 blocks and channels of two images with per-pixel variances
/// of their means (interleaved RGB, `width` pixels a row), and the image-mean z per channel.
fn block_z(width: usize, a: (&[f32], &[f32]), b: (&[f32], &[f32])) -> (f64, [f64; 3]) {
    let height = a.0.len() / (3 * width);
    let z = |pixels: &mut dyn Iterator<Item = usize>, c: usize| {
        let (mut d, mut v) = (0.0, 0.0);
        for p in pixels {
            let i = 3 * p + c;
            d += a.0[i] as f64 - b.0[i] as f64;
            v += a.1[i] as f64 + b.1[i] as f64;
        }
        d / v.sqrt()
    };
    let mut worst: f64 = 0.0;
    for by in 0..height / 4 {
        for bx in 0..width / 4 {
            for c in 0..3 {
                let mut block = (0..16).map(|k| (4 * by + k / 4) * width + 4 * bx + k % 4);
                worst = worst.max(z(&mut block, c).abs());
            }
        }
    }
    let image = [0, 1, 2].map(|c| z(&mut (0..width * height), c));
    (worst, image)
}

#[test]
fn path_tracer_host_matches_the_rust_path_integrator_within_noise() {
    // A C host using glints only as a BRDF (its own tracer, environment light, RNG, MIS and
    // footprints, the half vector turning across them by glints_half_vector_gradient of its
    // ray differentials; glints_material_sample_brdf_turning, _eval_brdf_turning,
    // _pdf_brdf_turning, _albedo; and in its --no-mis mode
    // glints_material_sample_brdf_without_pdf_turning alone) against glints' path
    // integrator on the same scene (whose camera pixels turn the half vector too). 48 block-channel z-scores (4×4 blocks of a
    // 32×24 image, 16 spp) and 3 image-mean ones: |z| < 5 each (Gaussian, family-wise
    // false alarm below 3e-5). Negative control: the host's --wrong-pdf (MIS weights that do
    // not sum to one) is rejected by the same test.
    let (w, h, spp) = (32, 24, 16);
    let want = path_tracer_reference(w, h, spp);
    let dir = tempfile::tempdir().unwrap();
    let read = |path: &Path| {
        let (pw, ph, mean) = read_pfm(path);
        assert_eq!((pw, ph), (w, h));
        let (_, _, var) = read_pfm(&path.with_extension("pfm.var.pfm"));
        (mean, var)
    };
    let path = dir.path().join("path.pfm");
    let f = fields(&run_example_with("path_tracer", &[&path]));
    assert_eq!(f["image"], ["32", "24"]);
    let got = read(&path);
    let (worst, image) = block_z(w, (&got.0, &got.1), (&want.0, &want.1));
    eprintln!("path_tracer vs Rust path: worst block |z| {worst:.2}, image z {image:.2?}");
    assert!(worst < 5.0, "worst block |z| = {worst}");
    assert!(image.iter().all(|z| z.abs() < 5.0), "image z = {image:?}");
    // The printed mean is the image's.
    let mean_r: f64 = got.0.iter().step_by(3).map(|v| *v as f64).sum::<f64>() / (w * h) as f64;
    assert_close(number(&f, "mean"), mean_r, 1e-6, "path_tracer mean");
    // Under a constant environment L a surface of directional albedo a reflects a·L: the
    // image mean (red, L = 1) is near the albedo the host printed for the image centre
    // (aluminium's ~0.95 plus the 0.1 base; the albedo varies across the view angles).
    let albedo: Vec<f64> = f["albedo"].iter().map(|v| v.parse().unwrap()).collect();
    assert!(albedo.iter().all(|a| (0.95..1.1).contains(a)), "{albedo:?}");
    assert!(
        (mean_r - albedo[0]).abs() < 0.1,
        "mean {mean_r}, albedo {albedo:?}"
    );
    let lost = number(&f, "lost");
    assert!((0.0..0.05).contains(&lost), "lost fraction {lost}");
    // The host's gradients are there: the view turns by about 0.03 rad a pixel, over about
    // 0.01 uv a pixel (disk units per uv unit).
    let gradient = number(&f, "gradient");
    assert!((0.1..100.0).contains(&gradient), "mean gradient {gradient}");

    // The mode for hosts without MIS: BRDF samples alone, without their pdf (no P-NDF
    // query), match the same reference (the constant environment is the widest light).
    let no_mis = dir.path().join("no-mis.pfm");
    let f_no_mis = fields(&run_example_with(
        "path_tracer",
        &[Path::new("--no-mis"), &no_mis],
    ));
    assert_eq!(f["mode"], ["mis"]);
    assert_eq!(f_no_mis["mode"], ["no-mis"]);
    let got = read(&no_mis);
    let (worst, image) = block_z(w, (&got.0, &got.1), (&want.0, &want.1));
    eprintln!("path_tracer --no-mis vs Rust path: worst block |z| {worst:.2}, image z {image:.2?}");
    assert!(worst < 5.0, "--no-mis: worst block |z| = {worst}");
    assert!(
        image.iter().all(|z| z.abs() < 5.0),
        "--no-mis: image z = {image:?}"
    );

    let wrong = dir.path().join("wrong.pfm");
    run_example_with("path_tracer", &[Path::new("--wrong-pdf"), &wrong]);
    let bad = read(&wrong);
    let (worst_bad, image_bad) = block_z(w, (&bad.0, &bad.1), (&want.0, &want.1));
    eprintln!("--wrong-pdf: worst block |z| {worst_bad:.2}, image z {image_bad:.2?}");
    assert!(
        worst_bad >= 5.0 || image_bad.iter().any(|z| z.abs() >= 5.0),
        "the wrong pdf passed: worst block |z| {worst_bad}, image z {image_bad:?}"
    );

    // Under AddressSanitizer (few samples: numbers checked above).
    let small = dir.path().join("asan.pfm");
    run_example_with(
        "path_tracer_asan",
        &[Path::new("--spp"), Path::new("2"), &small],
    );
}
