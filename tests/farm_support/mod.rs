//! The scene the render-farm tests split into tiles and frames: a scratched glint plate and a
//! diffuse sphere under a point light and a small sphere light, and a five-frame move of its
//! camera and point light.
#![allow(dead_code)]

/// The plate scene with a `width × height` film and `spp` samples per pixel.
pub fn plate_scene(width: u32, height: u32, spp: u32) -> String {
    PLATE
        .replace("WIDTH", &width.to_string())
        .replace("HEIGHT", &height.to_string())
        .replace("SPP", &spp.to_string())
}

const PLATE: &str = r#"
[camera]
position = [0.0, 1.2, 3.0]
look_at = [0.0, 0.2, 0.0]
fov = 40

[film]
width = WIDTH
height = HEIGHT
spp = SPP

[materials.plate]
type = "glint"
metal = "silver"
procedural = { kind = "scratches", size = 64, seed = 3 }
tiling = 3
sigma_r = 0.01

[materials.ball]
type = "diffuse"
albedo = 0.6

[[objects]]
mesh = "plane"
material = "plate"
scale = 2

[[objects]]
mesh = "sphere"
material = "ball"
translate = [0.0, 0.5, 0.0]
scale = 0.5

[[lights]]
type = "point"
position = [-2.0, 3.0, 2.0]
intensity = 20

[[lights]]
type = "sphere"
center = [1.0, 2.0, -2.0]
radius = 0.05
intensity = 30
"#;

/// An `[animation]` table for the plate scene: five frames, the camera and the point light
/// moving between two keys.
pub const PLATE_ANIMATION: &str = r#"
[animation]
frames = 5

[[animation.keys]]
frame = 0
camera_position = [0.0, 1.2, 3.0]
camera_look_at = [0.0, 0.2, 0.0]
light = 0
light_position = [-2.0, 3.0, 2.0]

[[animation.keys]]
frame = 4
camera_position = [1.0, 1.5, 2.5]
camera_look_at = [0.0, 0.3, 0.0]
light = 0
light_position = [2.0, 3.0, 2.0]
"#;
