//! Renders reuse one Embree device and one worker pool per thread count: repeated renders
//! leave exactly the pool's threads behind (not one exiting pool per render), give identical
//! images, and `RenderSettings::threads` beyond the cap is refused by `render` itself.

use glints::render::renderer::{render, Mode, RenderSettings, MAX_RENDER_THREADS};
use glints::scene::file::parse;
use glints::scene::SceneDesc;
use glints::trace::Device;
use std::path::Path;

const SCENE: &str = r#"
[camera]
position = [0, 1, 3]
look_at = [0, 0, 0]

[film]
width = 16
height = 12

[materials.floor]
type = "diffuse"
albedo = 0.5

[[objects]]
mesh = "cube"
material = "floor"

[[lights]]
type = "point"
position = [1, 3, 2]
intensity = 5
"#;

fn scene() -> SceneDesc {
    parse(SCENE, Path::new(".")).unwrap()
}

fn settings(threads: usize) -> RenderSettings {
    RenderSettings {
        width: 16,
        height: 12,
        spp: 1,
        filter_sigma: 0.5,
        mode: Mode::Pndf,
        integrator: glints::scene::Integrator::Direct,
        threads,
        progress: false,
        tile_size: 4,
    }
}

/// Threads of this process whose name starts with `glints-render` (the workers' names).
fn render_threads() -> usize {
    std::fs::read_dir("/proc/self/task")
        .unwrap()
        .filter_map(|t| std::fs::read_to_string(t.ok()?.path().join("comm")).ok())
        .filter(|name| name.starts_with("glints-render"))
        .count()
}

/// The number of render worker threads once it has settled: a new worker names itself when
/// it first runs, which under load can come after `render` returned, so the count is polled
/// (for up to 20 s) until it stops changing at `expected`; more than `expected` fails at
/// once.
fn settled_render_threads(expected: usize) -> usize {
    let start = std::time::Instant::now();
    loop {
        let n = render_threads();
        if n >= expected || start.elapsed().as_secs() >= 20 {
            return n;
        }
        std::thread::sleep(std::time::Duration::from_millis(20));
    }
}

#[test]
fn device_is_shared_and_created_once() {
    let a = Device::shared().unwrap();
    let b = Device::shared().unwrap();
    assert!(a.same_as(&b));
    // Negative control: a device of its own is a different one.
    assert!(!Device::new().unwrap().same_as(&a));
}

#[test]
fn repeated_renders_reuse_one_pool() {
    let desc = scene();
    let built = desc.build(&Device::shared().unwrap()).unwrap();
    let camera = desc.camera.camera(16, 12).unwrap();
    let (first, _) = render(&built, &camera, &settings(3)).unwrap();
    assert!(first.rgb.iter().flatten().any(|v| *v > 0.0), "blank image");
    assert_eq!(settled_render_threads(3), 3);
    for _ in 0..8 {
        let (film, _) = render(&built, &camera, &settings(3)).unwrap();
        assert_eq!(film.rgb, first.rgb);
        // Each render used to build its own pool, whose threads were still exiting after it
        // returned; now the same three workers serve every render.
        assert_eq!(settled_render_threads(3), 3);
    }
    // Concurrent renders share the pool too.
    std::thread::scope(|s| {
        let jobs: Vec<_> = (0..2)
            .map(|_| s.spawn(|| render(&built, &camera, &settings(3)).unwrap().0))
            .collect();
        for j in jobs {
            assert_eq!(j.join().unwrap().rgb, first.rgb);
        }
    });
    assert_eq!(settled_render_threads(3), 3);
}

#[test]
fn too_many_threads_are_refused_by_render() {
    let desc = scene();
    let built = desc.build(&Device::shared().unwrap()).unwrap();
    let camera = desc.camera.camera(16, 12).unwrap();
    let e = render(&built, &camera, &settings(MAX_RENDER_THREADS + 1)).unwrap_err();
    assert!(
        e.contains("threads = 257") && e.contains("at most 256"),
        "{e}"
    );
    let e = render(&built, &camera, &settings(usize::MAX)).unwrap_err();
    assert!(e.contains("threads"), "{e}");
}
