/* ndf_query: evaluates one P-NDF window with the glints C API and prints a checksum and
 * its integral over the window.
 *
 *   ndf_query [normal-map-file]
 *
 * Without a file, the map is the 64x64 procedural map of common.h, passed as a float
 * buffer. The material uses the exact method. Output (one "key value..." per line):
 *   version, map W H invalid N, method, window N half R, checksum S, integral I
 * where S is the sum of D over the N x N cell centres of [-R, R]^2 and I = S * cell area.
 */
#include "common.h"
#include <math.h>
#include <string.h>

#define WINDOW 24
#define HALF 0.6

int main(int argc, char **argv) {
    printf("version %s\n", glints_version());
    if (strcmp(glints_version(), "") == 0 || GLINTS_VERSION_MAJOR > 1000) return 1;

    GlintsNormalMapDesc map_desc;
    CHECK(glints_normal_map_desc_default(&map_desc));
    GlintsNormalMap *map = NULL;
    if (argc > 1) {
        CHECK(glints_normal_map_load(argv[1], &map_desc, &map)); /* GLINTS_ENCODING_AUTO */
    } else {
        const unsigned w = 64, h = 64;
        float *normals = example_map_normals(w, h);
        map_desc.encoding = GLINTS_ENCODING_SIGNED;
        CHECK(glints_normal_map_new_from_buffer(normals, w, h, 3, 0, &map_desc, &map));
        free(normals); /* the map holds its own copy */
    }
    GlintsNormalMapInfo info;
    CHECK(glints_normal_map_get_info(map, &info));
    printf("map %u %u invalid %llu\n", info.width, info.height,
           (unsigned long long)info.invalid_texels);

    GlintsMaterialDesc mat_desc;
    CHECK(glints_material_desc_default(&mat_desc)); /* auto method, aluminium, shadowing on */
    mat_desc.method = GLINTS_METHOD_EXACT;      /* these examples check exact values bit for bit */
    mat_desc.sigma_r = 0.02;
    GlintsMaterial *material = NULL;
    CHECK(glints_material_new(map, &mat_desc, &material));
    glints_normal_map_release(map); /* the material keeps what it needs */
    printf("method %s sigma_r %.17g\n", mat_desc.method == GLINTS_METHOD_EXACT ? "exact" : "other",
           mat_desc.sigma_r);

    GlintsFootprint fp = {{32.3, 17.8}, {2.0, 0.5, 1.0}, GLINTS_SPACE_TEXELS};
    static double points[2 * WINDOW * WINDOW];
    static double values[WINDOW * WINDOW];
    const double cell = 2.0 * HALF / WINDOW;
    for (int b = 0; b < WINDOW; ++b)
        for (int a = 0; a < WINDOW; ++a) {
            points[2 * (b * WINDOW + a)] = -HALF + (a + 0.5) * cell;
            points[2 * (b * WINDOW + a) + 1] = -HALF + (b + 0.5) * cell;
        }
    CHECK(glints_material_eval_pndf_points(material, &fp, points, WINDOW * WINDOW, values));
    double sum = 0.0;
    for (int k = 0; k < WINDOW * WINDOW; ++k) sum += values[k];

    /* The single query agrees with the window at one point: the half vector over disk
     * point (s, t) is (s, t, sqrt(1 - s^2 - t^2)), here scaled by 2 (glints normalises). */
    const double s = points[200], t = points[201];
    double h3[3] = {2.0 * s, 2.0 * t, 2.0 * sqrt(1.0 - s * s - t * t)};
    double one = -1.0;
    CHECK(glints_material_eval_pndf(material, &fp, h3, &one));
    if (fabs(one - values[100]) > 1e-9 * (1.0 + values[100])) {
        fprintf(stderr, "single query %.17g differs from window value %.17g\n", one, values[100]);
        return 1;
    }

    /* A bad argument is an error code with a message, not a crash. */
    GlintsFootprint bad = fp;
    bad.cov[0] = -1.0;
    if (glints_material_eval_pndf(material, &bad, h3, &one) != GLINTS_ERROR_INVALID_ARGUMENT) {
        fprintf(stderr, "a negative covariance was accepted\n");
        return 1;
    }
    printf("error %s\n", glints_last_error_message());

    printf("window %d half %.17g\n", WINDOW, HALF);
    printf("checksum %.17g\n", sum);
    printf("integral %.17g\n", sum * cell * cell);
    glints_material_release(material);
    return 0;
}
