/* A host path tracer that uses glints only as a BRDF: its own camera, geometry (the square
 * y = 0, |x|, |z| <= 2, analytic), constant environment light, random numbers and pixel
 * footprints; glints samples and evaluates the glint material.
 *
 *   path_tracer [--spp N] [--wrong-pdf | --no-mis] OUT.pfm
 *
 * Per pixel, N jittered samples (Gaussian, sigma 0.5/sqrt 2 pixels, the pixel filter
 * shared between jitter and footprint as glints' own renderer does). At the hit, one
 * environment sample (uniform over the sphere) and one BRDF sample
 * (glints_material_sample_brdf_turning with the host's uniforms) combined by MIS with the
 * power heuristic: glints_material_eval_brdf_turning gives f for both (each direction with
 * its own half-vector gradient) and glints_material_pdf_brdf_turning the BRDF density of
 * the light sample: four P-NDF queries per sample. Rays leaving the plane upwards escape
 * (nothing else is in the scene), so this is the complete path tracer for it: every path
 * has two segments.
 *
 * --no-mis: the other mode, for a host without MIS: the BRDF sample alone
 * (glints_material_sample_brdf_without_pdf_turning, no P-NDF query at all) reaches the
 * environment, weight 1. A constant environment is the widest light there is, so this is
 * the estimator glints' own renderer picks for it (docs/sampling.md).
 *
 * Footprint: the host intersects the ray differentials through pixels (x + 1, y) and
 * (x, y + 1) with the plane, takes the UV change per pixel J = d(u, v)/d(pixel) and passes
 * the Gaussian N(uv, sigma_f^2 J J^T), sigma_f = 0.5/sqrt 2 pixel, in UV space.
 *
 * The half vector turns across the footprint: the same differentials (the UV change, the
 * hit point's motion and the view direction's change per pixel, in the tangent frame) fill
 * a GlintsPixelMotion, and glints_half_vector_gradient gives the gradient for each pair of
 * directions (the environment has no light point: light_distance = INFINITY). BRDF samples
 * are drawn with the gradient of the mirror direction, and the light sample's MIS weight
 * uses the density of that same draw.
 *
 * --wrong-pdf: the light samples' MIS weight ignores the BRDF's density (as if its pdf were
 * 0), so the two strategies' weights no longer sum to one: a biased image the Rust test
 * must reject.
 *
 * Writes OUT.pfm (pixel means) and OUT.var.pfm (the variance of each mean), and prints
 * "image W H", "mode mis|no-mis", "mean R G B", "lost FRACTION" and "albedo R G B"
 * (glints_material_albedo at the image centre). */
#include "common.h"

#include <math.h>
#include <stdint.h>
#include <string.h>

#define W 32
#define H 24
#define PI 3.14159265358979323846

static const double ENV_RADIANCE[3] = {1.0, 0.9, 0.8};
static const double EYE[3] = {0.0, 1.6, 4.0};
static const double LOOK_AT[3] = {0.0, 0.0, 0.0};
static const double FOV_Y_DEG = 40.0;
static const double PLANE_HALF = 2.0;
static const double FILTER_SIGMA = 0.5; /* pixels */

/* The host's own RNG: SplitMix64, one stream per pixel. Uniform doubles in [0, 1). */
static uint64_t rng_next(uint64_t *s) {
    uint64_t z = (*s += 0x9E3779B97F4A7C15ull);
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
    return z ^ (z >> 31);
}
static double uniform(uint64_t *s) { return (double)(rng_next(s) >> 11) * 0x1.0p-53; }

static void normalize(double v[3]) {
    double l = sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]);
    for (int i = 0; i < 3; ++i) v[i] /= l;
}
static void cross(const double a[3], const double b[3], double out[3]) {
    out[0] = a[1] * b[2] - a[2] * b[1];
    out[1] = a[2] * b[0] - a[0] * b[2];
    out[2] = a[0] * b[1] - a[1] * b[0];
}

/* A pinhole camera, as glints' scene camera: vertical field of view, film point (x, y) in
 * pixels from the top-left corner. */
typedef struct {
    double forward[3], right[3], up[3], tan_half_fov, aspect;
} Camera;

static Camera camera_new(void) {
    Camera c;
    const double world_up[3] = {0.0, 1.0, 0.0};
    for (int i = 0; i < 3; ++i) c.forward[i] = LOOK_AT[i] - EYE[i];
    normalize(c.forward);
    cross(c.forward, world_up, c.right);
    normalize(c.right);
    cross(c.right, c.forward, c.up);
    c.tan_half_fov = tan(0.5 * FOV_Y_DEG * PI / 180.0);
    c.aspect = (double)W / H;
    return c;
}

/* The unit direction of the ray through film point (x, y). */
static void camera_dir(const Camera *c, double x, double y, double d[3]) {
    double sx = (2.0 * x / W - 1.0) * c->tan_half_fov * c->aspect;
    double sy = (1.0 - 2.0 * y / H) * c->tan_half_fov;
    for (int i = 0; i < 3; ++i) d[i] = c->forward[i] + sx * c->right[i] + sy * c->up[i];
    normalize(d);
}

/* Where the ray from the eye along d meets the plane y = 0 (any x, z); 0 if it does not. */
static int plane_point(const double d[3], double p[3]) {
    if (!(d[1] < 0.0)) return 0;
    double t = -EYE[1] / d[1];
    for (int i = 0; i < 3; ++i) p[i] = EYE[i] + t * d[i];
    return 1;
}

/* The square's texture coordinates: u = (x + 2)/4, v = (2 - z)/4, so the tangent frame is
 * x along +u = world +x, y along +v = world -z, z = world +y. */
static void plane_uv(const double p[3], double uv[2]) {
    uv[0] = (p[0] + PLANE_HALF) / (2.0 * PLANE_HALF);
    uv[1] = (PLANE_HALF - p[2]) / (2.0 * PLANE_HALF);
}
static void to_local(const double v[3], double l[3]) {
    l[0] = v[0];
    l[1] = -v[2];
    l[2] = v[1];
}

/* The half vector's gradient across the footprint for the unit directions wo, wi (tangent
 * frame) under a light with no point (the environment, a BRDF sample's direction). */
static void gradient(const GlintsPixelMotion *motion, const double wo[3], const double wi[3],
                     double g[4]) {
    CHECK(glints_half_vector_gradient(motion, wo, wi, INFINITY, g));
}

/* One path's radiance through film point (x, y); *lost counts lost BRDF samples, and at a
 * hit turning[0] adds the sampling gradient's largest entry and turning[1] counts it. */
static void trace(const GlintsMaterial *mat, const Camera *cam, double x, double y,
                  double sigma_f, int wrong_pdf, int no_mis, uint64_t *rng, double out[3],
                  long *lost, double turning[2]) {
    double d[3], p[3];
    camera_dir(cam, x, y, d);
    if (!plane_point(d, p) || fabs(p[0]) > PLANE_HALF || fabs(p[2]) > PLANE_HALF) {
        memcpy(out, ENV_RADIANCE, sizeof ENV_RADIANCE); /* the environment, seen directly */
        return;
    }
    double neg_d[3] = {-d[0], -d[1], -d[2]}, wo[3];
    to_local(neg_d, wo);
    /* Footprint from ray differentials, in UV space, and how the pixel's rays move: per
     * pixel step, the UV change, the hit point's motion and the unit view direction's change
     * (tangent frame). A neighbour ray missing the plane leaves that step zero (no extent,
     * no turning). */
    double uv[2], duv[2][2];
    GlintsPixelMotion motion;
    CHECK(glints_pixel_motion_default(&motion));
    double *point_d[2] = {motion.point_dx, motion.point_dy};
    double *view_d[2] = {motion.view_dx, motion.view_dy};
    plane_uv(p, uv);
    for (int k = 0; k < 2; ++k) {
        double dk[3], pk[3], uvk[2];
        camera_dir(cam, x + (k == 0), y + (k == 1), dk);
        duv[k][0] = duv[k][1] = 0.0;
        if (plane_point(dk, pk)) {
            plane_uv(pk, uvk);
            duv[k][0] = uvk[0] - uv[0];
            duv[k][1] = uvk[1] - uv[1];
            double dp[3] = {pk[0] - p[0], pk[1] - p[1], pk[2] - p[2]};
            double neg_dk[3] = {-dk[0], -dk[1], -dk[2]}, wok[3];
            to_local(dp, point_d[k]);
            to_local(neg_dk, wok);
            for (int i = 0; i < 3; ++i) view_d[k][i] = wok[i] - wo[i];
        }
    }
    memcpy(motion.footprint_dx, duv[0], sizeof duv[0]);
    memcpy(motion.footprint_dy, duv[1], sizeof duv[1]);
    /* Plus a tiny isotropic floor (1e-12 uv^2, a few hundredths of a texel wide) so the
     * covariance stays positive definite. */
    double s2 = sigma_f * sigma_f;
    GlintsFootprint fp = {
        {uv[0], uv[1]},
        {s2 * (duv[0][0] * duv[0][0] + duv[1][0] * duv[1][0]) + 1e-12,
         s2 * (duv[0][0] * duv[0][1] + duv[1][0] * duv[1][1]),
         s2 * (duv[0][1] * duv[0][1] + duv[1][1] * duv[1][1]) + 1e-12},
        GLINTS_SPACE_UV};
    /* BRDF samples are drawn with the gradient of the mirror direction (the sampled one is
     * not known before the draw); their density is that draw's. */
    double mirror[3] = {-wo[0], -wo[1], wo[2]}, g_sample[4];
    gradient(&motion, wo, mirror, g_sample);
    double largest = 0.0;
    for (int i = 0; i < 4; ++i) largest = fmax(largest, fabs(g_sample[i]));
    turning[0] += largest;
    turning[1] += 1.0;
    const double pdf_light = 1.0 / (4.0 * PI); /* uniform sphere */
    out[0] = out[1] = out[2] = 0.0;
    double u[GLINTS_BRDF_SAMPLE_DIMENSIONS];
    GlintsBrdfSample s;

    if (no_mis) {
        /* The BRDF sample alone, without its pdf: the lobe's weight times the light. */
        for (int k = 0; k < GLINTS_BRDF_SAMPLE_DIMENSIONS; ++k) u[k] = uniform(rng);
        CHECK(glints_material_sample_brdf_without_pdf_turning(mat, &fp, g_sample, wo, u, &s));
        if (!s.valid) {
            ++*lost;
            return;
        }
        for (int c = 0; c < 3; ++c) out[c] = ENV_RADIANCE[c] * s.weight[c];
        return;
    }

    /* Light sample: a uniform direction on the sphere, MIS-weighted against the BRDF; f
     * with the light direction's own gradient, the BRDF density with the sampling one. */
    double z = 1.0 - 2.0 * uniform(rng), phi = 2.0 * PI * uniform(rng);
    double r = sqrt(fmax(0.0, 1.0 - z * z));
    double w_world[3] = {r * cos(phi), z, r * sin(phi)}, wi[3];
    to_local(w_world, wi);
    if (wi[2] > 0.0) {
        double f[3], pdf_brdf, g_light[4];
        gradient(&motion, wo, wi, g_light);
        CHECK(glints_material_eval_brdf_turning(mat, &fp, g_light, wi, wo, f));
        CHECK(glints_material_pdf_brdf_turning(mat, &fp, g_sample, wi, wo, &pdf_brdf));
        if (wrong_pdf) pdf_brdf = 0.0;
        double mis = pdf_light * pdf_light / (pdf_light * pdf_light + pdf_brdf * pdf_brdf);
        for (int c = 0; c < 3; ++c)
            out[c] += ENV_RADIANCE[c] * f[c] * wi[2] / pdf_light * mis;
    }

    /* BRDF sample with the host's uniforms; the direction leaves upwards and escapes. Its f
     * with its own gradient, as the light sample's, over the density it was drawn with. */
    for (int k = 0; k < GLINTS_BRDF_SAMPLE_DIMENSIONS; ++k) u[k] = uniform(rng);
    CHECK(glints_material_sample_brdf_turning(mat, &fp, g_sample, wo, u, &s));
    if (!s.valid) {
        ++*lost; /* contributes nothing */
        return;
    }
    double f[3], g_own[4];
    gradient(&motion, wo, s.wi, g_own);
    CHECK(glints_material_eval_brdf_turning(mat, &fp, g_own, s.wi, wo, f));
    double mis = s.pdf * s.pdf / (s.pdf * s.pdf + pdf_light * pdf_light);
    for (int c = 0; c < 3; ++c) out[c] += ENV_RADIANCE[c] * f[c] * s.wi[2] / s.pdf * mis;
}

/* Writes a little-endian PFM (bottom row first) of W x H RGB floats given top row first. */
static void write_pfm(const char *path, const float *rgb) {
    FILE *f = fopen(path, "wb");
    if (!f) {
        fprintf(stderr, "cannot write %s\n", path);
        exit(1);
    }
    fprintf(f, "PF\n%d %d\n-1.0\n", W, H);
    for (int y = H - 1; y >= 0; --y) fwrite(rgb + 3 * W * y, sizeof(float), 3 * W, f);
    if (fclose(f) != 0) {
        fprintf(stderr, "cannot write %s\n", path);
        exit(1);
    }
}

int main(int argc, char **argv) {
    int spp = 16, wrong_pdf = 0, no_mis = 0;
    const char *out_path = NULL;
    for (int i = 1; i < argc; ++i) {
        if (strcmp(argv[i], "--spp") == 0 && i + 1 < argc) {
            spp = atoi(argv[++i]);
        } else if (strcmp(argv[i], "--wrong-pdf") == 0) {
            wrong_pdf = 1;
        } else if (strcmp(argv[i], "--no-mis") == 0) {
            no_mis = 1;
        } else {
            out_path = argv[i];
        }
    }
    if (!out_path || spp < 2 || (wrong_pdf && no_mis)) {
        fprintf(stderr, "usage: path_tracer [--spp N >= 2] [--wrong-pdf | --no-mis] OUT.pfm\n");
        return 2;
    }

    /* The examples' 64 x 64 map, once over the square (about 2 texels a pixel): aluminium
     * glints with a dull Lambert base, the auto method. */
    float *normals = example_map_normals(64, 64);
    GlintsNormalMap *map = NULL;
    CHECK(glints_normal_map_new_from_buffer(normals, 64, 64, 3, 0, NULL, &map));
    free(normals);
    GlintsMaterialDesc desc;
    CHECK(glints_material_desc_default(&desc));
    desc.sigma_r = 0.02;
    desc.tiling[0] = desc.tiling[1] = 1.0;
    desc.base_albedo[0] = desc.base_albedo[1] = desc.base_albedo[2] = 0.1;
    GlintsMaterial *mat = NULL;
    CHECK(glints_material_new(map, &desc, &mat));
    glints_normal_map_release(map);

    Camera cam = camera_new();
    double jitter = FILTER_SIGMA / sqrt(2.0), sigma_f = FILTER_SIGMA / sqrt(2.0);
    float *mean = malloc(sizeof(float) * 3 * W * H), *var = malloc(sizeof(float) * 3 * W * H);
    if (!mean || !var) {
        fprintf(stderr, "out of memory\n");
        return 1;
    }
    double total[3] = {0.0, 0.0, 0.0};
    long lost = 0;
    double turning[2] = {0.0, 0.0};
    for (int y = 0; y < H; ++y) {
        for (int x = 0; x < W; ++x) {
            uint64_t rng = 0x6c696e7473ull * (uint64_t)(y * W + x + 1);
            double sum[3] = {0, 0, 0}, sum2[3] = {0, 0, 0};
            for (int k = 0; k < spp; ++k) {
                /* Gaussian jitter by Box-Muller. */
                double u1 = 1.0 - uniform(&rng), u2 = uniform(&rng);
                double rr = sqrt(-2.0 * log(u1));
                double jx = rr * cos(2.0 * PI * u2), jy = rr * sin(2.0 * PI * u2);
                double l[3];
                trace(mat, &cam, x + 0.5 + jitter * jx, y + 0.5 + jitter * jy, sigma_f,
                      wrong_pdf, no_mis, &rng, l, &lost, turning);
                for (int c = 0; c < 3; ++c) {
                    sum[c] += l[c];
                    sum2[c] += l[c] * l[c];
                }
            }
            for (int c = 0; c < 3; ++c) {
                double m = sum[c] / spp;
                double v = (sum2[c] / spp - m * m) * spp / (spp - 1.0) / spp;
                mean[3 * (y * W + x) + c] = (float)m;
                var[3 * (y * W + x) + c] = (float)fmax(v, 0.0);
                total[c] += m;
            }
        }
    }
    char var_path[4096];
    snprintf(var_path, sizeof var_path, "%s.var.pfm", out_path);
    write_pfm(out_path, mean);
    write_pfm(var_path, var);

    /* Directional albedo at the image centre (what Russian roulette would use). */
    double d[3], p[3], uv[2], neg_d[3], wo[3], albedo[3];
    camera_dir(&cam, 0.5 * W, 0.5 * H, d);
    if (!plane_point(d, p)) return 1;
    plane_uv(p, uv);
    for (int i = 0; i < 3; ++i) neg_d[i] = -d[i];
    to_local(neg_d, wo);
    GlintsFootprint centre = {{uv[0], uv[1]}, {1e-4, 0.0, 1e-4}, GLINTS_SPACE_UV};
    CHECK(glints_material_albedo(mat, &centre, wo, albedo));

    printf("image %d %d\n", W, H);
    printf("mode %s\n", no_mis ? "no-mis" : "mis");
    printf("mean %.9g %.9g %.9g\n", total[0] / (W * H), total[1] / (W * H), total[2] / (W * H));
    printf("lost %.6g\n", (double)lost / ((double)W * H * spp));
    printf("albedo %.9g %.9g %.9g\n", albedo[0], albedo[1], albedo[2]);
    printf("gradient %.9g\n", turning[1] > 0.0 ? turning[0] / turning[1] : 0.0);
    free(mean);
    free(var);
    glints_material_release(mat);
    return 0;
}
