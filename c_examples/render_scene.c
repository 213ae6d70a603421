/* render_scene: builds a small scene with the glints C API -- a glinty aluminium plane (with
 * a dull Lambert base, its map turned a quarter and shifted by a UV transform) and a glinty
 * gold sphere (both over the 64x64 procedural map of common.h, exact method, set explicitly), lit
 * by one point light -- renders it at 64x48 and writes a PFM.
 *
 *   render_scene [out.pfm]     (default: render_scene.pfm)
 *
 * Output (one "key value..." per line): image W H, progress calls N last F, checksum S
 * (the sum of all RGB values), pfm PATH. The PFM is written to PATH.tmp, then renamed.
 */
#include "common.h"
#include <math.h>
#include <stdint.h>
#include <string.h>

#define WIDTH 64
#define HEIGHT 48
#define SEGMENTS 32 /* sphere: longitude divisions; latitude has half as many */

static const double PI = 3.14159265358979323846;

typedef struct {
    int calls;
    double last;
    int monotonic;
} Progress;

/* Counts the progress calls (they come one at a time) and checks they increase. */
static bool on_progress(void *user, double fraction) {
    Progress *p = (Progress *)user;
    if (fraction < p->last || fraction > 1.0) p->monotonic = 0;
    p->last = fraction;
    p->calls++;
    return true; /* continue (false cancels) */
}

/* A UV sphere of radius r at c: u = phi / 2pi around +y, v from 0 (south) to 1 (north). */
static void add_sphere(GlintsScene *scene, const double c[3], double r, uint32_t material) {
    const unsigned n_phi = SEGMENTS, n_theta = SEGMENTS / 2, row = SEGMENTS + 1;
    const unsigned nv = (n_theta + 1) * row;
    float *pos = malloc(sizeof(float) * 3 * nv), *nrm = malloc(sizeof(float) * 3 * nv);
    float *uv = malloc(sizeof(float) * 2 * nv);
    uint32_t *idx = malloc(sizeof(uint32_t) * 6 * n_phi * n_theta);
    if (!pos || !nrm || !uv || !idx) exit(1);
    for (unsigned j = 0; j <= n_theta; ++j) {
        double v = (double)j / n_theta, theta = PI * (1.0 - v);
        for (unsigned i = 0; i <= n_phi; ++i) {
            double u = (double)i / n_phi, phi = 2.0 * PI * u;
            double n[3] = {sin(theta) * cos(phi), cos(theta), -sin(theta) * sin(phi)};
            unsigned k = j * row + i;
            for (int a = 0; a < 3; ++a) {
                pos[3 * k + a] = (float)(c[a] + r * n[a]);
                nrm[3 * k + a] = (float)n[a];
            }
            uv[2 * k] = (float)u;
            uv[2 * k + 1] = (float)v;
        }
    }
    size_t nt = 0;
    for (unsigned j = 0; j < n_theta; ++j)
        for (unsigned i = 0; i < n_phi; ++i) {
            uint32_t a = j * row + i, b = a + 1, cc = a + row, d = b + row;
            if (j > 0) { idx[3 * nt] = a; idx[3 * nt + 1] = b; idx[3 * nt + 2] = d; ++nt; }
            if (j + 1 < n_theta) { idx[3 * nt] = a; idx[3 * nt + 1] = d; idx[3 * nt + 2] = cc; ++nt; }
        }
    CHECK(glints_scene_add_mesh(scene, pos, nv, uv, nrm, idx, nt, material));
    free(pos), free(nrm), free(uv), free(idx); /* the scene holds its own copies */
}

/* Writes a little-endian PFM (rows bottom to top) to path.tmp, then renames it. */
static int write_pfm(const char *path, const float *rgb, int w, int h) {
    char tmp[4096];
    if (snprintf(tmp, sizeof tmp, "%s.tmp", path) >= (int)sizeof tmp) return 0;
    FILE *f = fopen(tmp, "wb");
    if (!f) return 0;
    int ok = fprintf(f, "PF\n%d %d\n-1.0\n", w, h) > 0;
    for (int y = h - 1; y >= 0 && ok; --y)
        ok = fwrite(rgb + (size_t)3 * w * y, sizeof(float), (size_t)3 * w, f) == (size_t)3 * w;
    ok = (fclose(f) == 0) && ok;
    if (!ok || rename(tmp, path) != 0) {
        remove(tmp);
        return 0;
    }
    return 1;
}

int main(int argc, char **argv) {
    const char *out_path = argc > 1 ? argv[1] : "render_scene.pfm";

    /* One normal map, two glint materials over it. */
    float *normals = example_map_normals(64, 64);
    GlintsNormalMapDesc map_desc;
    CHECK(glints_normal_map_desc_default(&map_desc));
    map_desc.encoding = GLINTS_ENCODING_SIGNED;
    GlintsNormalMap *map = NULL;
    CHECK(glints_normal_map_new_from_buffer(normals, 64, 64, 3, 0, &map_desc, &map));
    free(normals);

    GlintsMaterialDesc desc;
    CHECK(glints_material_desc_default(&desc)); /* auto method, aluminium, shadowing on */
    desc.method = GLINTS_METHOD_EXACT;      /* these examples check exact values bit for bit */
    desc.sigma_r = 0.02;
    desc.tiling[0] = desc.tiling[1] = 3.0;
    desc.base_albedo[0] = desc.base_albedo[1] = desc.base_albedo[2] = 0.05; /* a dull base */
    /* The plate's map turned a quarter and shifted before tiling: (s, t) = tiling ⊙
       (A·(u, 1 − v) + offset), rows [a, b, offset_s] and [d, e, offset_t] (a scene file's
       uv_transform = [[0, -1, 0.25], [1, 0, 0.5]]). */
    const double quarter_turn[2][3] = {{0.0, -1.0, 0.25}, {1.0, 0.0, 0.5}};
    memcpy(desc.uv_transform, quarter_turn, sizeof quarter_turn);
    GlintsMaterial *plate = NULL, *ball = NULL;
    CHECK(glints_material_new(map, &desc, &plate));
    const double identity[2][3] = {{1.0, 0.0, 0.0}, {0.0, 1.0, 0.0}};
    memcpy(desc.uv_transform, identity, sizeof identity);
    desc.base_albedo[0] = desc.base_albedo[1] = desc.base_albedo[2] = 0.0;
    desc.fresnel.metal = GLINTS_METAL_GOLD;
    desc.tiling[0] = 4.0;
    desc.tiling[1] = 2.0;
    CHECK(glints_material_new(map, &desc, &ball));
    glints_normal_map_release(map);

    GlintsScene *scene = NULL;
    CHECK(glints_scene_new(&scene));
    uint32_t plate_id, ball_id;
    CHECK(glints_scene_add_glint_material(scene, plate, &plate_id));
    CHECK(glints_scene_add_glint_material(scene, ball, &ball_id));
    glints_material_release(plate); /* the scene keeps what it needs */
    glints_material_release(ball);

    /* The plane y = 0, [-2, 2]^2, u along +x and v along -z. */
    const float plane_pos[] = {-2, 0, 2, 2, 0, 2, 2, 0, -2, -2, 0, -2};
    const float plane_uv[] = {0, 0, 1, 0, 1, 1, 0, 1};
    const float plane_n[] = {0, 1, 0, 0, 1, 0, 0, 1, 0, 0, 1, 0};
    const uint32_t plane_idx[] = {0, 1, 2, 0, 2, 3};
    CHECK(glints_scene_add_mesh(scene, plane_pos, 4, plane_uv, plane_n, plane_idx, 2, plate_id));
    const double centre[3] = {0.0, 0.7, 0.0};
    add_sphere(scene, centre, 0.7, ball_id);

    const double light_pos[3] = {1.0, 2.5, -0.5}, light_i[3] = {20.0, 19.0, 18.0};
    CHECK(glints_scene_add_point_light(scene, light_pos, light_i));
    const double eye[3] = {0.0, 1.6, 4.0}, at[3] = {0.0, 0.4, 0.0}, up[3] = {0.0, 1.0, 0.0};
    CHECK(glints_scene_set_camera(scene, eye, at, up, 40.0));

    GlintsRenderSettings settings;
    CHECK(glints_render_settings_default(&settings));
    settings.width = WIDTH;
    settings.height = HEIGHT;
    settings.spp = 1;
    settings.threads = 2;
    static float rgb[3 * WIDTH * HEIGHT];
    Progress progress = {0, 0.0, 1};
    CHECK(glints_scene_render(scene, &settings, rgb, on_progress, &progress));
    glints_scene_release(scene);

    double sum = 0.0;
    for (int k = 0; k < 3 * WIDTH * HEIGHT; ++k) sum += rgb[k];
    if (!progress.monotonic || progress.last != 1.0) {
        fprintf(stderr, "progress went %s, last %g\n", progress.monotonic ? "up" : "down",
                progress.last);
        return 1;
    }
    if (!write_pfm(out_path, rgb, WIDTH, HEIGHT)) {
        fprintf(stderr, "cannot write %s\n", out_path);
        return 1;
    }
    printf("image %d %d\n", WIDTH, HEIGHT);
    printf("progress calls %d last %.17g\n", progress.calls, progress.last);
    printf("checksum %.17g\n", sum);
    printf("pfm %s\n", out_path);
    return 0;
}
