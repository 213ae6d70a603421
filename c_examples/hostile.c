/* hostile: a C host that misuses every glints function -- null pointers, unknown enum
 * values, NaN/Inf/huge numbers, overflowing counts, zero sizes, wrong struct_size --
 * and checks each call's code, that glints_last_error() agrees and that
 * glints_last_error_message() is non-empty and names what was wrong. Also: retain/release
 * in the allowed orders, an error callback that removes itself from inside a failing call,
 * cancelling from the progress callback and rendering another scene from inside it.
 * Built with -fsanitize=address,undefined (tests/capi_examples.rs runs it with
 * LeakSanitizer on). Exits non-zero on any unexpected result.
 *
 *   hostile        prints "hostile checks N failures 0" on success
 */
#include "common.h"
#include <float.h>
#include <math.h>
#include <stdint.h>
#include <string.h>

static int checks, failures;

/* `call` must return `want`; on failure the message must contain `needle`. */
static void expect(GlintsError got, GlintsError want, const char *needle, const char *what,
                   int line) {
    ++checks;
    const char *msg = glints_last_error_message();
    if (got != want) {
        fprintf(stderr, "hostile.c:%d: %s returned %s, expected %s (%s)\n", line, what,
                glints_error_name((uint32_t)got), glints_error_name((uint32_t)want), msg);
        ++failures;
        return;
    }
    if (want == GLINTS_OK) return;
    if (glints_last_error() != want) {
        fprintf(stderr, "hostile.c:%d: %s: glints_last_error() = %s\n", line, what,
                glints_error_name((uint32_t)glints_last_error()));
        ++failures;
    }
    if (msg == NULL || msg[0] == '\0' || (needle && !strstr(msg, needle))) {
        fprintf(stderr, "hostile.c:%d: %s: message \"%s\" does not mention \"%s\"\n", line,
                what, msg ? msg : "(null)", needle);
        ++failures;
    }
}
#define EXPECT(call, want, needle) expect((call), (want), (needle), #call, __LINE__)
#define OK(call) EXPECT(call, GLINTS_OK, NULL)
#define NUL GLINTS_ERROR_NULL_ARGUMENT
#define BAD GLINTS_ERROR_INVALID_ARGUMENT

static void truth(int ok, const char *what, int line) {
    ++checks;
    if (!ok) {
        fprintf(stderr, "hostile.c:%d: %s\n", line, what);
        ++failures;
    }
}
#define TRUE(cond) truth((cond), #cond, __LINE__)

/* --- the error callback: counts calls and removes itself on request --- */
typedef struct {
    int calls;
    int remove_self;
    GlintsError last;
} Watch;

static void on_error(void *user, GlintsError code, const char *message) {
    Watch *w = (Watch *)user;
    w->calls++;
    w->last = code;
    if (!message || !message[0]) w->last = GLINTS_ERROR_INTERNAL;
    /* Reading the message and removing the callback are allowed from inside it. */
    if (strcmp(glints_last_error_message(), message) != 0) w->last = GLINTS_ERROR_INTERNAL;
    if (w->remove_self) glints_set_error_callback(NULL, NULL);
}

/* --- progress callbacks --- */
static bool cancel_at_once(void *user, double fraction) {
    (void)fraction;
    ++*(int *)user;
    return false;
}

typedef struct {
    const GlintsScene *other;
    int nested_ok;
    int calls;
} Nest;

/* Renders another scene from inside a render's progress callback (allowed). */
static bool render_other(void *user, double fraction) {
    (void)fraction;
    Nest *n = (Nest *)user;
    if (n->calls++ == 0) {
        GlintsRenderSettings s;
        glints_render_settings_default(&s);
        s.width = 4, s.height = 3, s.threads = 2;
        float rgb[4 * 3 * 3];
        n->nested_ok = glints_scene_render(n->other, &s, rgb, NULL, NULL) == GLINTS_OK;
    }
    return true;
}

static void normal_maps(GlintsNormalMap **out_map) {
    float *data = example_map_normals(8, 8);
    GlintsNormalMapDesc d;
    GlintsNormalMap *m = NULL;
    EXPECT(glints_normal_map_desc_default(NULL), NUL, "out_desc");
    OK(glints_normal_map_desc_default(&d));
    EXPECT(glints_normal_map_new_from_buffer(NULL, 8, 8, 3, 0, &d, &m), NUL, "data");
    EXPECT(glints_normal_map_new_from_buffer(data, 8, 8, 3, 0, &d, NULL), NUL, "out_map");
    EXPECT(glints_normal_map_new_from_buffer(data, 0, 8, 3, 0, &d, &m), BAD, "width");
    EXPECT(glints_normal_map_new_from_buffer(data, 8, 0, 3, 0, &d, &m), BAD, "height");
    EXPECT(glints_normal_map_new_from_buffer(data, 8, 8, 1, 0, &d, &m), BAD, "channels");
    EXPECT(glints_normal_map_new_from_buffer(data, 8, 8, 5, 0, &d, &m), BAD, "channels");
    EXPECT(glints_normal_map_new_from_buffer(data, UINT32_MAX, UINT32_MAX, 4, 0, &d, &m), BAD,
           "×");
    EXPECT(glints_normal_map_new_from_buffer(data, 8, 8, 3, 7, &d, &m), BAD, "row_stride");
    EXPECT(glints_normal_map_new_from_buffer(data, 8, 8, 3, 4, &d, &m), BAD, "row_stride");
    EXPECT(glints_normal_map_new_from_buffer(data, 8, 8, 3, SIZE_MAX - 3, &d, &m), BAD, "");
    EXPECT(glints_normal_map_new_from_buffer((const float *)((const char *)data + 1), 8, 8, 3, 0,
                                             &d, &m), BAD, "aligned");
    GlintsNormalMapDesc bad = d;
    bad.struct_size = 3;
    EXPECT(glints_normal_map_new_from_buffer(data, 8, 8, 3, 0, &bad, &m), BAD, "struct_size");
    bad = d, bad.struct_size = 0;
    EXPECT(glints_normal_map_new_from_buffer(data, 8, 8, 3, 0, &bad, &m), BAD, "struct_size");
    bad = d, bad.encoding = 77;
    EXPECT(glints_normal_map_new_from_buffer(data, 8, 8, 3, 0, &bad, &m), BAD, "encoding");
    bad = d, bad.addressing = 0xFFFFFFFFu;
    EXPECT(glints_normal_map_new_from_buffer(data, 8, 8, 3, 0, &bad, &m), BAD, "addressing");
    TRUE(m == NULL); /* untouched on failure */
    /* NaN and Inf texels are not an error: they become invalid texels. */
    data[0] = NAN, data[4] = INFINITY;
    OK(glints_normal_map_new_from_buffer(data, 8, 8, 3, 0, NULL, &m));
    GlintsNormalMapInfo info;
    EXPECT(glints_normal_map_get_info(NULL, &info), NUL, "map");
    EXPECT(glints_normal_map_get_info(m, NULL), NUL, "out_info");
    OK(glints_normal_map_get_info(m, &info));
    TRUE(info.width == 8 && info.height == 8 && info.invalid_texels == 2);

    GlintsNormalMap *f = NULL;
    EXPECT(glints_normal_map_load(NULL, NULL, &f), NUL, "path");
    EXPECT(glints_normal_map_load("", NULL, &f), BAD, "path");
    EXPECT(glints_normal_map_load("/nonexistent/map.png", NULL, &f), GLINTS_ERROR_IO,
           "/nonexistent/map.png");
    EXPECT(glints_normal_map_load("/", NULL, &f), GLINTS_ERROR_IO, "directory");
    EXPECT(glints_normal_map_load("/dev/zero", NULL, &f), GLINTS_ERROR_IO, "regular");
    EXPECT(glints_normal_map_load("/dev/null", &bad, &f), BAD, "addressing");
    EXPECT(glints_normal_map_load("x.png", NULL, NULL), NUL, "out_map");
    EXPECT(glints_normal_map_load_height(NULL, 1.0, 0, &f), NUL, "path");
    EXPECT(glints_normal_map_load_height("/dev/null", NAN, 0, &f), BAD, "scale");
    EXPECT(glints_normal_map_load_height("/dev/null", INFINITY, 0, &f), BAD, "scale");
    EXPECT(glints_normal_map_load_height("/dev/null", 1.0, 9, &f), BAD, "addressing");
    EXPECT(glints_normal_map_load_height("/dev/null", 1.0, 0, &f), GLINTS_ERROR_IO, "regular");
    TRUE(f == NULL);

    /* From memory: a 2×2 binary PPM (flat normals, 128 128 255) and its corruptions. */
    static const unsigned char ppm[] = {'P', '6', '\n', '2', ' ', '2', '\n', '2', '5', '5', '\n',
                                        128, 128, 255, 128, 128, 255, 128, 128, 255, 128, 128, 255};
    EXPECT(glints_normal_map_load_from_memory(NULL, 4, "ppm", NULL, &f), NUL, "data");
    EXPECT(glints_normal_map_load_from_memory(ppm, sizeof ppm, NULL, NULL, &f), NUL, "format");
    EXPECT(glints_normal_map_load_from_memory(ppm, sizeof ppm, "", NULL, &f), BAD, "format");
    EXPECT(glints_normal_map_load_from_memory(ppm, sizeof ppm, "ppm", NULL, NULL), NUL, "out_map");
    EXPECT(glints_normal_map_load_from_memory(ppm, SIZE_MAX, "ppm", NULL, &f), BAD, "data");
    EXPECT(glints_normal_map_load_from_memory(ppm, sizeof ppm, "ppm", &bad, &f), BAD, "addressing");
    EXPECT(glints_normal_map_load_from_memory(ppm, sizeof ppm, "nosuch", NULL, &f), GLINTS_ERROR_IO,
           "no image format named 'nosuch'");
    EXPECT(glints_normal_map_load_from_memory(ppm, sizeof ppm, "sgi", NULL, &f), GLINTS_ERROR_IO,
           "memory");
    EXPECT(glints_normal_map_load_from_memory(ppm, sizeof ppm - 5, "ppm", NULL, &f), GLINTS_ERROR_IO,
           "in-memory ppm");
    EXPECT(glints_normal_map_load_from_memory(ppm, sizeof ppm, "png", NULL, &f), GLINTS_ERROR_IO,
           "in-memory png");
    EXPECT(glints_normal_map_load_height_from_memory(ppm, sizeof ppm, "ppm", NAN, 0, &f), BAD,
           "scale");
    EXPECT(glints_normal_map_load_height_from_memory(ppm, sizeof ppm, "ppm", 1.0, 9, &f), BAD,
           "addressing");
    EXPECT(glints_normal_map_load_height_from_memory(ppm, 3, "ppm", 1.0, 0, &f), GLINTS_ERROR_IO,
           "in-memory ppm");
    TRUE(f == NULL);
    OK(glints_normal_map_load_from_memory(ppm, sizeof ppm, "ppm", NULL, &f));
    OK(glints_normal_map_get_info(f, &info));
    TRUE(info.width == 2 && info.height == 2 && info.invalid_texels == 0);
    glints_normal_map_release(f), f = NULL;
    OK(glints_normal_map_load_height_from_memory(ppm, sizeof ppm, "ppm", 2.0, 1, &f));
    OK(glints_normal_map_get_info(f, &info));
    TRUE(info.width == 2 && info.height == 2);
    glints_normal_map_release(f);
    free(data);
    *out_map = m;
}

/* The version-2 fields (prefilter, half_vector, uv_transform), the sizes the material desc
   takes, and procedural maps. `d` is a filled default desc. */
static void versions(GlintsNormalMap *map, const GlintsMaterialDesc *d) {
    GlintsMaterialDesc b;
    GlintsMaterial *m = NULL;
    TRUE(d->struct_size == sizeof(GlintsMaterialDesc));
    TRUE(d->prefilter == 0 && d->half_vector == GLINTS_HALF_VECTOR_TURNING);
    TRUE(d->uv_transform[0][0] == 1.0 && d->uv_transform[1][1] == 1.0 &&
         d->uv_transform[0][2] == 0.0);
#define BAD_V2(field, value, needle)                           \
    do {                                                       \
        b = *d;                                                \
        b.field = value;                                       \
        EXPECT(glints_material_new(map, &b, &m), BAD, needle); \
    } while (0)
    BAD_V2(uv_transform[0][0], NAN, "uv_transform: entry NaN is not finite");
    BAD_V2(uv_transform[1][2], INFINITY, "uv_transform: entry inf is not finite");
    BAD_V2(uv_transform[0][1], 2e4, "is not finite or outside");
    BAD_V2(uv_transform[1][1], 0.0, "the linear part is singular");
    BAD_V2(half_vector, 2, "half_vector = 2 is not a GlintsHalfVector");
    BAD_V2(half_vector, UINT32_MAX, "half_vector");
    BAD_V2(method, 4, "10 prefiltered");
    BAD_V2(method, GLINTS_METHOD_PREFILTERED + 1, "method = 11");
    /* Swapping u and 1 − v mirrors the map: invertible, taken. */
    b = *d, b.uv_transform[0][0] = 0.0, b.uv_transform[0][1] = 1.0;
    b.uv_transform[1][0] = 1.0, b.uv_transform[1][1] = 0.0;
    OK(glints_material_new(map, &b, &m));
    glints_material_release(m), m = NULL;
    b = *d, b.method = GLINTS_METHOD_PREFILTERED, b.tolerance = 1e-4;
    EXPECT(glints_material_new(map, &b, &m), BAD, "tolerance");
    b.tolerance = 0.05, b.prefilter = 7; /* any nonzero value turns the prefilter on */
    OK(glints_material_new(map, &b, &m));
    glints_material_release(m), m = NULL;
    /* Sizes: a version-1 desc is read as such (its later bytes never looked at); sizes
       between the versions and past the library's, with a non-zero tail, are refused. */
    b = *d, b.struct_size = GLINTS_MATERIAL_DESC_SIZE_V1;
    b.half_vector = 99, b.uv_transform[0][0] = NAN;
    OK(glints_material_new(map, &b, &m));
    glints_material_release(m), m = NULL;
    BAD_V2(struct_size, GLINTS_MATERIAL_DESC_SIZE_V1 - 8, "an earlier version's");
    BAD_V2(struct_size, GLINTS_MATERIAL_DESC_SIZE_V1 + 8, "struct_size");
    BAD_V2(struct_size, sizeof(GlintsMaterialDesc) - 4, "struct_size");
#undef BAD_V2
    EXPECT(glints_material_desc_init(NULL, sizeof b), NUL, "out_desc");
    memset(&b, 0x5A, sizeof b);
    EXPECT(glints_material_desc_init(&b, 0), BAD, "struct_size = 0");
    EXPECT(glints_material_desc_init(&b, GLINTS_MATERIAL_DESC_SIZE_V1 + 4), BAD, "struct_size");
    EXPECT(glints_material_desc_init(&b, 4097), BAD, "at most 4096");
    TRUE(b.struct_size == 0x5A5A5A5Au); /* untouched */
    OK(glints_material_desc_init(&b, GLINTS_MATERIAL_DESC_SIZE_V1));
    TRUE(b.struct_size == GLINTS_MATERIAL_DESC_SIZE_V1 && b.prefilter == 0x5A5A5A5Au);
    {
        struct {
            GlintsMaterialDesc known;
            unsigned char tail[16];
        } newer;
        memset(&newer, 0x5A, sizeof newer);
        OK(glints_material_desc_init(&newer.known, (uint32_t)sizeof newer));
        TRUE(newer.known.struct_size == sizeof newer && newer.tail[15] == 0);
        OK(glints_material_new(map, &newer.known, &m));
        glints_material_release(m), m = NULL;
        newer.tail[3] = 1;
        EXPECT(glints_material_new(map, &newer.known, &m), BAD, "is not zero");
    }
    TRUE(m == NULL);

    /* Procedural maps. */
    GlintsNormalMap *p = NULL;
    GlintsNormalMapInfo info;
    EXPECT(glints_normal_map_new_procedural(GLINTS_SURFACE_KIND_BUMPS, 8, 1, NULL), NUL,
           "out_map");
    EXPECT(glints_normal_map_new_procedural(6, 8, 1, &p), BAD, "GlintsSurfaceKind");
    EXPECT(glints_normal_map_new_procedural(UINT32_MAX, 8, 1, &p), BAD, "kind");
    EXPECT(glints_normal_map_new_procedural(GLINTS_SURFACE_KIND_FLAKES, 0, 1, &p), BAD,
           "size: procedural size must be in 1..=8192, got 0");
    EXPECT(glints_normal_map_new_procedural(GLINTS_SURFACE_KIND_FLAKES, 8193, 1, &p), BAD,
           "got 8193");
    EXPECT(glints_normal_map_new_procedural(GLINTS_SURFACE_KIND_FLAKES, UINT32_MAX, 1, &p), BAD,
           "size");
    TRUE(p == NULL);
    OK(glints_normal_map_new_procedural(GLINTS_SURFACE_KIND_HAMMERED, 1, UINT64_MAX, &p));
    OK(glints_normal_map_get_info(p, &info));
    TRUE(info.width == 1 && info.height == 1 && info.addressing == GLINTS_ADDRESSING_WRAP);

    /* A compact copy of a map. */
    GlintsNormalMap *c = NULL;
    EXPECT(glints_normal_map_new_compact(NULL, &c), NUL, "map");
    EXPECT(glints_normal_map_new_compact(p, NULL), NUL, "out_map");
    TRUE(c == NULL);
    OK(glints_normal_map_new_compact(p, &c));
    OK(glints_normal_map_get_info(c, &info));
    TRUE(info.width == 1 && info.height == 1 && info.addressing == GLINTS_ADDRESSING_WRAP);
    glints_normal_map_release(c);
    glints_normal_map_release(p);
}

static GlintsMaterial *materials(GlintsNormalMap *map) {
    GlintsMaterialDesc d, b;
    GlintsMaterial *m = NULL;
    EXPECT(glints_material_desc_default(NULL), NUL, "out_desc");
    OK(glints_material_desc_default(&d));
    EXPECT(glints_material_new(NULL, &d, &m), NUL, "map");
    EXPECT(glints_material_new(map, &d, NULL), NUL, "out_material");
#define BAD_DESC(field, value, needle)                         \
    do {                                                       \
        b = d;                                                 \
        b.field = value;                                       \
        EXPECT(glints_material_new(map, &b, &m), BAD, needle); \
    } while (0)
    BAD_DESC(struct_size, 1, "struct_size");
    BAD_DESC(struct_size, UINT32_MAX, "struct_size");
    BAD_DESC(method, 3, "method");
    BAD_DESC(method, 0xDEADBEEF, "method");
    BAD_DESC(sigma_r, NAN, "sigma_r");
    BAD_DESC(sigma_r, -1e-300, "sigma_r"); /* [0, 1): 0 is the normal field's own density */
    BAD_DESC(sigma_r, 1.0, "sigma_r");
    BAD_DESC(sigma_r, -INFINITY, "sigma_r");
    BAD_DESC(sigma_r, INFINITY, "sigma_r");
    BAD_DESC(subdivision, 0, "subdivision");
    BAD_DESC(subdivision, 9, "subdivision");
    BAD_DESC(kappa_p, INFINITY, "kappa_p");
    BAD_DESC(kappa_r, -1.0, "kappa_r");
    BAD_DESC(kappa_r, 1.4365985405121096e-229, "kappa_r"); /* fuzz/capi_sequence */
    BAD_DESC(kappa_p, 0.5 * GLINTS_MIN_KAPPA, "kappa_p");
    BAD_DESC(tiling[0], 0.0, "tiling");
    BAD_DESC(tiling[1], NAN, "tiling");
    BAD_DESC(tolerance, 2.0, "tolerance");
    BAD_DESC(lod_threshold, -1.0, "lod_threshold");
    BAD_DESC(base_albedo[1], INFINITY, "base_albedo");
    BAD_DESC(base_albedo[2], 1e13, "base_albedo");
    BAD_DESC(fresnel.metal, 77, "metal");
    b = d, b.method = GLINTS_METHOD_REFERENCE, b.reference_samples = 0;
    EXPECT(glints_material_new(map, &b, &m), BAD, "reference_samples");
    b.reference_samples = (uint64_t)GLINTS_MAX_REFERENCE_SAMPLES + 1;
    EXPECT(glints_material_new(map, &b, &m), BAD, "reference_samples");
    b = d, b.fresnel.metal = GLINTS_METAL_CUSTOM, b.fresnel.eta[0] = NAN;
    EXPECT(glints_material_new(map, &b, &m), BAD, "eta");
    b.fresnel.eta[0] = 1.5, b.fresnel.k[2] = -1.0;
    EXPECT(glints_material_new(map, &b, &m), BAD, "k");
    TRUE(m == NULL);
    /* Cut-offs beyond GLINTS_MAX_KAPPA act as it: the same answer, bounded work (found by
       fuzz/capi_sequence as a hang at kappa_p = 1e300 with yan14). */
    {
        GlintsMaterial *huge = NULL, *cap = NULL;
        GlintsFootprint fp = {{0.1875, -3.0625}, {0.1875, 0.0, 0.1875}, GLINTS_SPACE_TEXELS};
        double h[3] = {0.0, 0.0, 1.0}, vh = -1.0, vc = -2.0;
        b = d, b.method = GLINTS_METHOD_YAN14, b.kappa_p = 1e300, b.kappa_r = 1e300;
        OK(glints_material_new(map, &b, &huge));
        b.kappa_p = GLINTS_MAX_KAPPA, b.kappa_r = GLINTS_MAX_KAPPA;
        OK(glints_material_new(map, &b, &cap));
        OK(glints_material_eval_pndf(huge, &fp, h, &vh));
        OK(glints_material_eval_pndf(cap, &fp, h, &vc));
        TRUE(isfinite(vh) && vh >= 0.0 && vh == vc);
        glints_material_release(huge);
        glints_material_release(cap);
    }
    versions(map, &d);
    OK(glints_material_new(map, &d, &m));
    return m;
}

static void queries(GlintsMaterial *m) {
    GlintsFootprint fp = {{4.0, 4.0}, {1.0, 0.0, 1.0}, GLINTS_SPACE_TEXELS};
    double h[3] = {0.0, 0.0, 1.0}, wi[3] = {0.1, 0.0, 1.0}, wo[3] = {-0.1, 0.0, 1.0};
    double v = -1.0, rgb[3];
    EXPECT(glints_material_eval_pndf(NULL, &fp, h, &v), NUL, "material");
    EXPECT(glints_material_eval_pndf(m, NULL, h, &v), NUL, "footprint");
    EXPECT(glints_material_eval_pndf(m, &fp, NULL, &v), NUL, "half_vector");
    EXPECT(glints_material_eval_pndf(m, &fp, h, NULL), NUL, "out_value");
    GlintsFootprint bad = fp;
    bad.space = 2;
    EXPECT(glints_material_eval_pndf(m, &bad, h, &v), BAD, "space");
    bad = fp, bad.center[0] = NAN;
    EXPECT(glints_material_eval_pndf(m, &bad, h, &v), BAD, "center");
    bad = fp, bad.cov[0] = -1.0;
    EXPECT(glints_material_eval_pndf(m, &bad, h, &v), BAD, "cov");
    bad = fp, bad.cov[1] = 2.0; /* not positive definite */
    EXPECT(glints_material_eval_pndf(m, &bad, h, &v), BAD, "cov");
    bad = fp, bad.cov[2] = INFINITY;
    EXPECT(glints_material_eval_pndf(m, &bad, h, &v), BAD, "cov");
    double hz[3] = {0.0, 0.0, 0.0}, hn[3] = {0.0, NAN, 1.0};
    EXPECT(glints_material_eval_pndf(m, &fp, hz, &v), BAD, "half_vector");
    EXPECT(glints_material_eval_pndf(m, &fp, hn, &v), BAD, "half_vector");
    TRUE(v == -1.0);
    /* Huge but valid numbers answer finite values. */
    GlintsFootprint far = {{1e300, -1e300}, {1e300, 0.0, 1e-300}, GLINTS_SPACE_TEXELS};
    GlintsError far_code = glints_material_eval_pndf(m, &far, h, &v);
    TRUE(far_code == GLINTS_OK ? (isfinite(v) && v >= 0.0) : glints_last_error_message()[0] != 0);
    OK(glints_material_eval_pndf(m, &fp, h, &v));
    TRUE(isfinite(v) && v > 0.0);
    /* No index memory at all (and any value, even 0): the same answer, tiles rebuilt per
       query; UINT64_MAX lifts the bound again. */
    {
        double bounded = -1.0;
        glints_set_index_memory_budget(0);
        OK(glints_material_eval_pndf(m, &fp, h, &bounded));
        TRUE(bounded == v);
        glints_set_index_memory_budget(UINT64_MAX);
        TRUE(glints_set_index_memory_budget(UINT64_MAX) > 0);
    }

    EXPECT(glints_material_eval_brdf(m, &fp, NULL, wo, rgb), NUL, "wi");
    EXPECT(glints_material_eval_brdf(m, &fp, wi, NULL, rgb), NUL, "wo");
    EXPECT(glints_material_eval_brdf(m, &fp, wi, wo, NULL), NUL, "out_rgb");
    EXPECT(glints_material_eval_brdf(m, &fp, hn, wo, rgb), BAD, "wi");
    EXPECT(glints_material_eval_brdf(m, &fp, wi, hz, rgb), BAD, "wo");
    OK(glints_material_eval_brdf(m, &fp, wi, wo, rgb));
    TRUE(isfinite(rgb[0]) && rgb[0] >= 0.0);

    GlintsPndfQuery q[2] = {{fp, {0.0, 0.0, 1.0}}, {fp, {0.0, 0.0, 0.0}}};
    double out[2] = {-1.0, -1.0};
    OK(glints_material_eval_pndf_batch(m, NULL, 0, NULL));
    EXPECT(glints_material_eval_pndf_batch(m, NULL, 1, out), NUL, "queries");
    EXPECT(glints_material_eval_pndf_batch(m, q, 1, NULL), NUL, "out_values");
    EXPECT(glints_material_eval_pndf_batch(m, q, SIZE_MAX / 8, out), BAD, "overflow");
    EXPECT(glints_material_eval_pndf_batch(m, q, SIZE_MAX, out), BAD, "overflow");
    EXPECT(glints_material_eval_pndf_batch(m, q, 2, out), BAD, "1");
    TRUE(out[0] == -1.0); /* untouched when any query is bad */
    OK(glints_material_eval_pndf_batch(m, q, 1, out));

    double pts[4] = {0.0, 0.0, NAN, 0.5};
    OK(glints_material_eval_pndf_points(m, &fp, NULL, 0, NULL));
    EXPECT(glints_material_eval_pndf_points(m, &fp, NULL, 2, out), NUL, "points");
    EXPECT(glints_material_eval_pndf_points(m, &fp, pts, SIZE_MAX / 2, out), BAD, "overflow");
    EXPECT(glints_material_eval_pndf_points(m, &fp, pts, 2, out), BAD, "points");
    OK(glints_material_eval_pndf_points(m, &fp, pts, 1, out));

    GlintsBrdfQuery bq[1] = {{fp, {0.1, 0.0, 1.0}, {0.0, 0.0, 0.0}}};
    double brgb[3];
    EXPECT(glints_material_eval_brdf_batch(m, NULL, 1, brgb), NUL, "queries");
    EXPECT(glints_material_eval_brdf_batch(m, bq, SIZE_MAX / 4, brgb), BAD, "");
    EXPECT(glints_material_eval_brdf_batch(m, bq, 1, brgb), BAD, "wo");
    OK(glints_material_eval_brdf_batch(m, NULL, 0, NULL));
}

static void sampling(GlintsMaterial *m) {
    GlintsFootprint fp = {{4.0, 4.0}, {1.0, 0.0, 1.0}, GLINTS_SPACE_TEXELS};
    double wo[3] = {0.3, 0.1, 1.0}, z3[3] = {0.0, 0.0, 0.0}, nan3[3] = {0.0, NAN, 1.0};
    double u[GLINTS_BRDF_SAMPLE_DIMENSIONS], ub[GLINTS_BRDF_SAMPLE_DIMENSIONS];
    for (int i = 0; i < GLINTS_BRDF_SAMPLE_DIMENSIONS; ++i) u[i] = 0.5;
    GlintsBrdfSample smp;
    memset(&smp, 0, sizeof smp);
    smp.valid = 7;
    EXPECT(glints_material_sample_brdf(NULL, &fp, wo, u, &smp), NUL, "material");
    EXPECT(glints_material_sample_brdf(m, NULL, wo, u, &smp), NUL, "footprint");
    EXPECT(glints_material_sample_brdf(m, &fp, NULL, u, &smp), NUL, "wo");
    EXPECT(glints_material_sample_brdf(m, &fp, wo, NULL, &smp), NUL, "`u`");
    EXPECT(glints_material_sample_brdf(m, &fp, wo, u, NULL), NUL, "out_sample");
    EXPECT(glints_material_sample_brdf(m, &fp, z3, u, &smp), BAD, "wo");
    EXPECT(glints_material_sample_brdf(m, &fp, nan3, u, &smp), BAD, "wo");
    memcpy(ub, u, sizeof u), ub[0] = 1.0;
    EXPECT(glints_material_sample_brdf(m, &fp, wo, ub, &smp), BAD, "u[0]");
    memcpy(ub, u, sizeof u), ub[3] = NAN;
    EXPECT(glints_material_sample_brdf(m, &fp, wo, ub, &smp), BAD, "u[3]");
    GlintsFootprint bad = fp;
    bad.cov[1] = 2.0; /* not positive definite */
    EXPECT(glints_material_sample_brdf(m, &bad, wo, u, &smp), BAD, "footprint");
    TRUE(smp.valid == 7); /* untouched on failure */
    OK(glints_material_sample_brdf(m, &fp, wo, u, &smp));
    TRUE(smp.valid <= 1);
    double p = -1.0;
    if (smp.valid) {
        OK(glints_material_pdf_brdf(m, &fp, smp.wi, wo, &p));
        TRUE(p > 0.0 && p == smp.pdf);
        TRUE(isfinite(smp.weight[0]) && smp.weight[0] >= 0.0);
    }

    /* Without the pdf: the same checks, the same direction, pdf 0. */
    GlintsBrdfSample nopdf;
    memset(&nopdf, 0, sizeof nopdf);
    nopdf.valid = 7;
    EXPECT(glints_material_sample_brdf_without_pdf(NULL, &fp, wo, u, &nopdf), NUL, "material");
    EXPECT(glints_material_sample_brdf_without_pdf(m, NULL, wo, u, &nopdf), NUL, "footprint");
    EXPECT(glints_material_sample_brdf_without_pdf(m, &fp, NULL, u, &nopdf), NUL, "wo");
    EXPECT(glints_material_sample_brdf_without_pdf(m, &fp, wo, NULL, &nopdf), NUL, "`u`");
    EXPECT(glints_material_sample_brdf_without_pdf(m, &fp, wo, u, NULL), NUL, "out_sample");
    EXPECT(glints_material_sample_brdf_without_pdf(m, &fp, nan3, u, &nopdf), BAD, "wo");
    memcpy(ub, u, sizeof u), ub[4] = -0.5;
    EXPECT(glints_material_sample_brdf_without_pdf(m, &fp, wo, ub, &nopdf), BAD, "u[4]");
    EXPECT(glints_material_sample_brdf_without_pdf(m, &bad, wo, u, &nopdf), BAD, "footprint");
    TRUE(nopdf.valid == 7); /* untouched on failure */
    OK(glints_material_sample_brdf_without_pdf(m, &fp, wo, u, &nopdf));
    TRUE(nopdf.pdf == 0.0 && nopdf.valid <= 1);
    if (smp.valid) TRUE(nopdf.valid && memcmp(nopdf.wi, smp.wi, sizeof smp.wi) == 0);
    TRUE(isfinite(nopdf.weight[0]) && nopdf.weight[0] >= 0.0);

    p = -1.0;
    EXPECT(glints_material_pdf_brdf(NULL, &fp, wo, wo, &p), NUL, "material");
    EXPECT(glints_material_pdf_brdf(m, NULL, wo, wo, &p), NUL, "footprint");
    EXPECT(glints_material_pdf_brdf(m, &fp, NULL, wo, &p), NUL, "wi");
    EXPECT(glints_material_pdf_brdf(m, &fp, wo, NULL, &p), NUL, "wo");
    EXPECT(glints_material_pdf_brdf(m, &fp, wo, wo, NULL), NUL, "out_pdf");
    EXPECT(glints_material_pdf_brdf(m, &fp, nan3, wo, &p), BAD, "wi");
    EXPECT(glints_material_pdf_brdf(m, &fp, wo, z3, &p), BAD, "wo");
    TRUE(p == -1.0);
    /* Directions grazing the horizon from opposite sides: finite and >= 0 (found by
       fuzz/capi_sequence as a NaN pdf). */
    double gi[3] = {2.0613e-178, 1.5104e-200, 1e-300}, go[3] = {-4.2931e300, 3.3493e-240, 2.375};
    OK(glints_material_pdf_brdf(m, &fp, gi, go, &p));
    TRUE(isfinite(p) && p >= 0.0);
    double huge[3] = {1e200, -1e200, 1e200}, tiny[3] = {1e-200, 0.0, 1e-200};
    OK(glints_material_pdf_brdf(m, &fp, huge, tiny, &p));
    TRUE(isfinite(p) && p >= 0.0);

    double a[3] = {-1.0, -1.0, -1.0};
    EXPECT(glints_material_albedo(NULL, &fp, wo, a), NUL, "material");
    EXPECT(glints_material_albedo(m, NULL, wo, a), NUL, "footprint");
    EXPECT(glints_material_albedo(m, &fp, NULL, a), NUL, "wo");
    EXPECT(glints_material_albedo(m, &fp, wo, NULL), NUL, "out_rgb");
    double inf3[3] = {0.0, 0.0, INFINITY};
    EXPECT(glints_material_albedo(m, &fp, inf3, a), BAD, "wo");
    TRUE(a[0] == -1.0);
    OK(glints_material_albedo(m, &fp, wo, a));
    TRUE(a[0] >= 0.0 && a[0] <= 1.0 && a[1] >= 0.0 && a[2] >= 0.0);

    GlintsBrdfSampleQuery sq[2];
    sq[0].footprint = fp, memcpy(sq[0].wo, wo, sizeof wo), memcpy(sq[0].u, u, sizeof u);
    sq[1] = sq[0], sq[1].u[2] = -0.25;
    GlintsBrdfSample out[2];
    memset(out, 0, sizeof out);
    out[0].valid = out[1].valid = 7;
    OK(glints_material_sample_brdf_batch(m, NULL, 0, NULL));
    EXPECT(glints_material_sample_brdf_batch(NULL, sq, 1, out), NUL, "material");
    EXPECT(glints_material_sample_brdf_batch(m, NULL, 1, out), NUL, "queries");
    EXPECT(glints_material_sample_brdf_batch(m, sq, 1, NULL), NUL, "out_samples");
    EXPECT(glints_material_sample_brdf_batch(m, sq, SIZE_MAX, out), BAD, "");
    EXPECT(glints_material_sample_brdf_batch(m, sq, SIZE_MAX / sizeof sq[0] + 1, out), BAD, "");
    EXPECT(glints_material_sample_brdf_batch(m, sq, 2, out), BAD, "queries[1].u[2]");
    TRUE(out[0].valid == 7 && out[1].valid == 7);
    OK(glints_material_sample_brdf_batch(m, sq, 1, out));
    TRUE(out[0].valid <= 1);
    GlintsBrdfSample bare[2];
    memset(bare, 0, sizeof bare);
    bare[0].valid = bare[1].valid = 7;
    OK(glints_material_sample_brdf_without_pdf_batch(m, NULL, 0, NULL));
    EXPECT(glints_material_sample_brdf_without_pdf_batch(NULL, sq, 1, bare), NUL, "material");
    EXPECT(glints_material_sample_brdf_without_pdf_batch(m, NULL, 1, bare), NUL, "queries");
    EXPECT(glints_material_sample_brdf_without_pdf_batch(m, sq, 1, NULL), NUL, "out_samples");
    EXPECT(glints_material_sample_brdf_without_pdf_batch(m, sq, SIZE_MAX, bare), BAD, "");
    EXPECT(glints_material_sample_brdf_without_pdf_batch(m, sq, 2, bare), BAD, "queries[1].u[2]");
    TRUE(bare[0].valid == 7 && bare[1].valid == 7);
    OK(glints_material_sample_brdf_without_pdf_batch(m, sq, 1, bare));
    TRUE(bare[0].valid == out[0].valid && bare[0].pdf == 0.0);
    TRUE(!bare[0].valid || (bare[0].wi[0] == out[0].wi[0] && bare[0].wi[2] == out[0].wi[2]));

    GlintsBrdfQuery pq[2] = {{fp, {0.1, 0.0, 1.0}, {0.3, 0.1, 1.0}},
                             {fp, {0.0, 0.0, 0.0}, {0.3, 0.1, 1.0}}};
    double pdfs[2] = {-1.0, -1.0};
    OK(glints_material_pdf_brdf_batch(m, NULL, 0, NULL));
    EXPECT(glints_material_pdf_brdf_batch(NULL, pq, 1, pdfs), NUL, "material");
    EXPECT(glints_material_pdf_brdf_batch(m, NULL, 1, pdfs), NUL, "queries");
    EXPECT(glints_material_pdf_brdf_batch(m, pq, 1, NULL), NUL, "out_pdfs");
    EXPECT(glints_material_pdf_brdf_batch(m, pq, SIZE_MAX / 8, pdfs), BAD, "");
    EXPECT(glints_material_pdf_brdf_batch(m, pq, 2, pdfs), BAD, "queries[1].wi");
    TRUE(pdfs[0] == -1.0);
    OK(glints_material_pdf_brdf_batch(m, pq, 1, pdfs));
    TRUE(isfinite(pdfs[0]) && pdfs[0] >= 0.0);

    /* f and pdf together: the two batches' values, both outputs untouched on failure. */
    double frgb[6] = {-1.0, -1.0, -1.0, -1.0, -1.0, -1.0}, fpdf[2] = {-1.0, -1.0};
    OK(glints_material_eval_brdf_pdf_batch(m, NULL, 0, NULL, NULL));
    EXPECT(glints_material_eval_brdf_pdf_batch(NULL, pq, 1, frgb, fpdf), NUL, "material");
    EXPECT(glints_material_eval_brdf_pdf_batch(m, NULL, 1, frgb, fpdf), NUL, "queries");
    EXPECT(glints_material_eval_brdf_pdf_batch(m, pq, 1, NULL, fpdf), NUL, "out_rgb");
    EXPECT(glints_material_eval_brdf_pdf_batch(m, pq, 1, frgb, NULL), NUL, "out_pdfs");
    EXPECT(glints_material_eval_brdf_pdf_batch(m, pq, SIZE_MAX, frgb, fpdf), BAD, "count");
    EXPECT(glints_material_eval_brdf_pdf_batch(m, pq, SIZE_MAX / 8, frgb, fpdf), BAD, "");
    EXPECT(glints_material_eval_brdf_pdf_batch(m, pq, 2, frgb, frgb + 5), BAD, "overlap");
    EXPECT(glints_material_eval_brdf_pdf_batch(m, pq, 2, frgb, fpdf), BAD, "queries[1].wi");
    TRUE(frgb[0] == -1.0 && fpdf[0] == -1.0);
    OK(glints_material_eval_brdf_pdf_batch(m, pq, 1, frgb, fpdf));
    TRUE(fpdf[0] == pdfs[0] && isfinite(frgb[0]) && frgb[0] >= 0.0);
}

/* The turning half vector: the gradient helper and the _turning queries. */
static void turning(GlintsMaterial *m) {
    GlintsFootprint fp = {{4.0, 4.0}, {1.0, 0.0, 1.0}, GLINTS_SPACE_TEXELS};
    double wo[3] = {-0.1, 0.0, 1.0}, wi[3] = {0.1, 0.0, 1.0}, h[3] = {0.0, 0.0, 1.0};
    double z3[3] = {0.0, 0.0, 0.0}, nan3[3] = {0.0, NAN, 1.0};

    GlintsPixelMotion motion, bad;
    EXPECT(glints_pixel_motion_default(NULL), NUL, "out_motion");
    OK(glints_pixel_motion_default(&motion));
    TRUE(motion.struct_size == sizeof motion && motion.point_dx[0] == 0.0);
    double g[4] = {-1.0, -1.0, -1.0, -1.0};
    /* No motion (the defaults): a zero gradient. */
    OK(glints_half_vector_gradient(&motion, wo, wi, 2.0, g));
    TRUE(g[0] == 0.0 && g[1] == 0.0 && g[2] == 0.0 && g[3] == 0.0);
    motion.footprint_dx[0] = 2.0, motion.footprint_dy[1] = 2.0;
    motion.point_dx[0] = 0.01, motion.point_dy[1] = 0.01;
    motion.view_dx[0] = 0.004, motion.view_dy[1] = 0.004;
    g[0] = -1.0;
    EXPECT(glints_half_vector_gradient(NULL, wo, wi, 2.0, g), NUL, "motion");
    EXPECT(glints_half_vector_gradient(&motion, NULL, wi, 2.0, g), NUL, "wo");
    EXPECT(glints_half_vector_gradient(&motion, wo, NULL, 2.0, g), NUL, "wi");
    EXPECT(glints_half_vector_gradient(&motion, wo, wi, 2.0, NULL), NUL, "out_gradient");
    EXPECT(glints_half_vector_gradient(&motion, z3, wi, 2.0, g), BAD, "wo");
    EXPECT(glints_half_vector_gradient(&motion, wo, nan3, 2.0, g), BAD, "wi");
    EXPECT(glints_half_vector_gradient(&motion, wo, wi, 0.0, g), BAD, "light_distance");
    EXPECT(glints_half_vector_gradient(&motion, wo, wi, -INFINITY, g), BAD, "light_distance");
    EXPECT(glints_half_vector_gradient(&motion, wo, wi, NAN, g), BAD, "light_distance");
    bad = motion, bad.struct_size = 4;
    EXPECT(glints_half_vector_gradient(&bad, wo, wi, 2.0, g), BAD, "struct_size");
    bad = motion, bad.struct_size = 0;
    EXPECT(glints_half_vector_gradient(&bad, wo, wi, 2.0, g), BAD, "struct_size");
    bad = motion, bad.struct_size = UINT32_MAX;
    EXPECT(glints_half_vector_gradient(&bad, wo, wi, 2.0, g), BAD, "struct_size");
    bad = motion, bad.footprint_dy[0] = NAN;
    EXPECT(glints_half_vector_gradient(&bad, wo, wi, 2.0, g), BAD, "footprint_dy");
    bad = motion, bad.point_dx[2] = INFINITY;
    EXPECT(glints_half_vector_gradient(&bad, wo, wi, 2.0, g), BAD, "point_dx");
    bad = motion, bad.view_dy[1] = -INFINITY;
    EXPECT(glints_half_vector_gradient(&bad, wo, wi, 2.0, g), BAD, "view_dy");
    EXPECT(glints_half_vector_gradient((const GlintsPixelMotion *)((const char *)&motion + 1), wo,
                                       wi, 2.0, g), BAD, "aligned");
    TRUE(g[0] == -1.0); /* untouched on failure */
    OK(glints_half_vector_gradient(&motion, wo, wi, INFINITY, g));
    OK(glints_half_vector_gradient(&motion, wo, wi, 1e300, g));
    OK(glints_half_vector_gradient(&motion, wo, wi, 2.0, g));
    TRUE(isfinite(g[0]) && isfinite(g[3]) && (g[0] != 0.0 || g[3] != 0.0));
    /* Huge and tiny motions answer finite gradients (or zero where undefined). */
    bad = motion, bad.footprint_dx[0] = 1e-300, bad.footprint_dy[1] = 1e-300;
    OK(glints_half_vector_gradient(&bad, wo, wi, 2.0, g));
    TRUE(isfinite(g[0]) && isfinite(g[1]) && isfinite(g[2]) && isfinite(g[3]));
    bad = motion, bad.point_dx[0] = 1e300, bad.view_dy[1] = -1e300;
    OK(glints_half_vector_gradient(&bad, wo, wi, 1e-300, g));
    TRUE(isfinite(g[0]) && isfinite(g[1]) && isfinite(g[2]) && isfinite(g[3]));
    OK(glints_half_vector_gradient(&motion, wo, wi, 2.0, g));

    double gz[4] = {0.0, 0.0, 0.0, 0.0}, gn[4] = {0.0, NAN, 0.0, 0.0};
    double gh[4] = {1e300, -1e300, 1e300, DBL_MAX};
    double v = -1.0, c = -2.0, rgb[3] = {-1.0, -1.0, -1.0};
    /* The gradient's own checks; the other arguments are checked as by the constant calls,
       and the footprint before its gradient. */
    EXPECT(glints_material_eval_pndf_turning(m, &fp, NULL, h, &v), NUL, "half_vector_gradient");
    EXPECT(glints_material_eval_pndf_turning(m, &fp, gn, h, &v), BAD, "half_vector_gradient");
    const double *unaligned = (const double *)((const char *)g + 1);
    EXPECT(glints_material_eval_pndf_turning(m, &fp, unaligned, h, &v), BAD, "aligned");
    GlintsFootprint badfp = fp;
    badfp.cov[1] = 2.0;
    EXPECT(glints_material_eval_pndf_turning(m, &badfp, gn, h, &v), BAD, "footprint");
    TRUE(v == -1.0);
    EXPECT(glints_material_eval_pndf_turning(NULL, &fp, g, h, &v), NUL, "material");
    EXPECT(glints_material_eval_pndf_turning(m, &fp, g, z3, &v), BAD, "half_vector");
    EXPECT(glints_material_eval_pndf_turning(m, &fp, g, h, NULL), NUL, "out_value");
    TRUE(v == -1.0);
    /* A zero gradient is the constant half vector, bit for bit; huge ones stay finite. */
    OK(glints_material_eval_pndf_turning(m, &fp, gz, h, &v));
    OK(glints_material_eval_pndf(m, &fp, h, &c));
    TRUE(v == c);
    OK(glints_material_eval_pndf_turning(m, &fp, gh, h, &v));
    TRUE(isfinite(v) && v >= 0.0);
    OK(glints_material_eval_pndf_turning(m, &fp, g, h, &v));
    TRUE(isfinite(v) && v >= 0.0);

    double pts[4] = {0.0, 0.0, NAN, 0.5}, out[2] = {-1.0, -1.0};
    OK(glints_material_eval_pndf_points_turning(m, &fp, g, NULL, 0, NULL));
    EXPECT(glints_material_eval_pndf_points_turning(m, &fp, NULL, pts, 1, out), NUL,
           "half_vector_gradient");
    EXPECT(glints_material_eval_pndf_points_turning(m, &fp, gn, pts, 1, out), BAD,
           "half_vector_gradient");
    EXPECT(glints_material_eval_pndf_points_turning(m, &fp, g, pts, 2, out), BAD, "points");
    EXPECT(glints_material_eval_pndf_points_turning(m, &fp, g, pts, SIZE_MAX / 2, out), BAD,
           "overflow");
    TRUE(out[0] == -1.0);
    OK(glints_material_eval_pndf_points_turning(m, &fp, g, pts, 1, out));

    GlintsPndfQuery q[2] = {{fp, {0.0, 0.0, 1.0}}, {fp, {0.1, 0.0, 1.0}}};
    double gs[8] = {0, 0, 0, 0, 0, 0, 0, 0};
    memcpy(gs + 4, gn, sizeof gn);
    out[0] = out[1] = -1.0;
    OK(glints_material_eval_pndf_batch_turning(m, NULL, NULL, 0, NULL));
    EXPECT(glints_material_eval_pndf_batch_turning(NULL, q, gs, 1, out), NUL, "material");
    EXPECT(glints_material_eval_pndf_batch_turning(m, NULL, gs, 1, out), NUL, "queries");
    EXPECT(glints_material_eval_pndf_batch_turning(m, q, NULL, 1, out), NUL,
           "half_vector_gradients");
    EXPECT(glints_material_eval_pndf_batch_turning(m, q, gs, 1, NULL), NUL, "out_values");
    EXPECT(glints_material_eval_pndf_batch_turning(m, q, gs, SIZE_MAX / 8, out), BAD, "overflow");
    EXPECT(glints_material_eval_pndf_batch_turning(m, q, gs, 2, out), BAD,
           "half_vector_gradients[1]");
    TRUE(out[0] == -1.0); /* untouched when any query is bad */
    OK(glints_material_eval_pndf_batch_turning(m, q, gs, 1, out));

    EXPECT(glints_material_eval_brdf_turning(m, &fp, NULL, wi, wo, rgb), NUL,
           "half_vector_gradient");
    EXPECT(glints_material_eval_brdf_turning(m, &fp, gn, wi, wo, rgb), BAD,
           "half_vector_gradient");
    EXPECT(glints_material_eval_brdf_turning(m, &fp, g, nan3, wo, rgb), BAD, "wi");
    EXPECT(glints_material_eval_brdf_turning(m, &fp, g, wi, z3, rgb), BAD, "wo");
    EXPECT(glints_material_eval_brdf_turning(m, &fp, g, wi, wo, NULL), NUL, "out_rgb");
    TRUE(rgb[0] == -1.0);
    OK(glints_material_eval_brdf_turning(m, &fp, g, wi, wo, rgb));
    TRUE(isfinite(rgb[0]) && rgb[0] >= 0.0);

    GlintsBrdfQuery bq[2] = {{fp, {0.1, 0.0, 1.0}, {-0.1, 0.0, 1.0}},
                             {fp, {0.1, 0.0, 1.0}, {-0.1, 0.0, 1.0}}};
    double brgb[6] = {-1.0, -1.0, -1.0, -1.0, -1.0, -1.0};
    OK(glints_material_eval_brdf_batch_turning(m, NULL, NULL, 0, NULL));
    EXPECT(glints_material_eval_brdf_batch_turning(m, bq, NULL, 2, brgb), NUL,
           "half_vector_gradients");
    EXPECT(glints_material_eval_brdf_batch_turning(m, bq, gs, 2, brgb), BAD,
           "half_vector_gradients[1]");
    EXPECT(glints_material_eval_brdf_batch_turning(m, bq, gs, SIZE_MAX / 4, brgb), BAD, "");
    TRUE(brgb[0] == -1.0);
    OK(glints_material_eval_brdf_batch_turning(m, bq, gs, 1, brgb));
    double bpdf[2] = {-1.0, -1.0}, brgb2[6] = {-1.0, -1.0, -1.0, -1.0, -1.0, -1.0};
    OK(glints_material_eval_brdf_pdf_batch_turning(m, NULL, NULL, 0, NULL, NULL));
    EXPECT(glints_material_eval_brdf_pdf_batch_turning(m, bq, NULL, 2, brgb2, bpdf), NUL,
           "half_vector_gradients");
    EXPECT(glints_material_eval_brdf_pdf_batch_turning(m, bq, gs, 2, brgb2, bpdf), BAD,
           "half_vector_gradients[1]");
    EXPECT(glints_material_eval_brdf_pdf_batch_turning(m, bq, gs, 1, brgb2, NULL), NUL,
           "out_pdfs");
    EXPECT(glints_material_eval_brdf_pdf_batch_turning(m, bq, gs, SIZE_MAX / 4, brgb2, bpdf),
           BAD, "");
    TRUE(brgb2[0] == -1.0 && bpdf[0] == -1.0);
    OK(glints_material_eval_brdf_pdf_batch_turning(m, bq, gs, 1, brgb2, bpdf));
    TRUE(brgb2[0] == brgb[0] && brgb2[1] == brgb[1] && brgb2[2] == brgb[2]);

    double u[GLINTS_BRDF_SAMPLE_DIMENSIONS] = {0.5, 0.5, 0.5, 0.5, 0.5};
    GlintsBrdfSample smp, nopdf;
    memset(&smp, 0, sizeof smp);
    smp.valid = 7;
    nopdf = smp;
    EXPECT(glints_material_sample_brdf_turning(m, &fp, NULL, wo, u, &smp), NUL,
           "half_vector_gradient");
    EXPECT(glints_material_sample_brdf_turning(m, &fp, gn, wo, u, &smp), BAD,
           "half_vector_gradient");
    EXPECT(glints_material_sample_brdf_turning(m, &fp, g, wo, u, NULL), NUL, "out_sample");
    EXPECT(glints_material_sample_brdf_without_pdf_turning(m, &fp, NULL, wo, u, &nopdf), NUL,
           "half_vector_gradient");
    EXPECT(glints_material_sample_brdf_without_pdf_turning(m, &fp, gn, wo, u, &nopdf), BAD,
           "half_vector_gradient");
    EXPECT(glints_material_sample_brdf_without_pdf_turning(m, &fp, g, nan3, u, &nopdf), BAD,
           "wo");
    TRUE(smp.valid == 7 && nopdf.valid == 7); /* untouched on failure */
    OK(glints_material_sample_brdf_turning(m, &fp, g, wo, u, &smp));
    OK(glints_material_sample_brdf_without_pdf_turning(m, &fp, g, wo, u, &nopdf));
    TRUE(smp.valid <= 1 && nopdf.valid == smp.valid && nopdf.pdf == 0.0);
    double p = -1.0;
    EXPECT(glints_material_pdf_brdf_turning(m, &fp, NULL, wi, wo, &p), NUL,
           "half_vector_gradient");
    EXPECT(glints_material_pdf_brdf_turning(m, &fp, gn, wi, wo, &p), BAD, "half_vector_gradient");
    EXPECT(glints_material_pdf_brdf_turning(m, &fp, g, wi, wo, NULL), NUL, "out_pdf");
    TRUE(p == -1.0);
    if (smp.valid) {
        OK(glints_material_pdf_brdf_turning(m, &fp, g, smp.wi, wo, &p));
        TRUE(p > 0.0 && p == smp.pdf);
    }
    OK(glints_material_pdf_brdf_turning(m, &fp, gh, wi, wo, &p));
    TRUE(isfinite(p) && p >= 0.0);
}

/* A unit quad at y = 0 with UVs, material `mat`. */
static GlintsError add_quad(GlintsScene *s, uint32_t mat) {
    const float pos[12] = {-1, 0, -1, 1, 0, -1, 1, 0, 1, -1, 0, 1};
    const float uv[8] = {0, 0, 1, 0, 1, 1, 0, 1};
    const uint32_t idx[6] = {0, 1, 2, 0, 2, 3};
    return glints_scene_add_mesh(s, pos, 4, uv, NULL, idx, 2, mat);
}

static void scenes(GlintsMaterial *glint) {
    GlintsScene *s = NULL, *other = NULL;
    EXPECT(glints_scene_new(NULL), NUL, "out_scene");
    OK(glints_scene_new(&s));
    OK(glints_scene_new(&other));
    uint32_t gi = 99, di = 99, ci = 99, other_di = 99;
    double albedo[3] = {0.5, 0.5, 0.5}, nan3[3] = {NAN, 0, 0}, neg3[3] = {-1, 0, 0};
    double huge3[3] = {1e13, 0, 0};
    EXPECT(glints_scene_add_glint_material(NULL, glint, &gi), NUL, "scene");
    EXPECT(glints_scene_add_glint_material(s, NULL, &gi), NUL, "material");
    EXPECT(glints_scene_add_glint_material(s, glint, NULL), NUL, "out_index");
    EXPECT(glints_scene_add_diffuse_material(s, NULL, &di), NUL, "albedo");
    EXPECT(glints_scene_add_diffuse_material(s, nan3, &di), BAD, "albedo");
    EXPECT(glints_scene_add_diffuse_material(s, neg3, &di), BAD, "albedo");
    EXPECT(glints_scene_add_diffuse_material(s, huge3, &di), BAD, "albedo");
    GlintsSmoothConductorDesc c, cb;
    EXPECT(glints_smooth_conductor_desc_default(NULL), NUL, "out_desc");
    OK(glints_smooth_conductor_desc_default(&c));
    EXPECT(glints_scene_add_smooth_conductor(s, NULL, &ci), NUL, "desc");
    cb = c, cb.struct_size = 8;
    EXPECT(glints_scene_add_smooth_conductor(s, &cb, &ci), BAD, "struct_size");
    cb = c, cb.alpha = 0.0;
    EXPECT(glints_scene_add_smooth_conductor(s, &cb, &ci), BAD, "alpha");
    cb = c, cb.alpha = 0.5 * GLINTS_MIN_ROUGHNESS;
    EXPECT(glints_scene_add_smooth_conductor(s, &cb, &ci), BAD, "alpha");
    cb = c, cb.alpha = 2.0 * GLINTS_MAX_ALPHA;
    EXPECT(glints_scene_add_smooth_conductor(s, &cb, &ci), BAD, "alpha");
    cb = c, cb.distribution = 5;
    EXPECT(glints_scene_add_smooth_conductor(s, &cb, &ci), BAD, "distribution");
    cb = c, cb.fresnel.metal = 6;
    EXPECT(glints_scene_add_smooth_conductor(s, &cb, &ci), BAD, "metal");
    TRUE(gi == 99 && di == 99 && ci == 99);
    OK(glints_scene_add_glint_material(s, glint, &gi));
    OK(glints_scene_add_diffuse_material(s, albedo, &di));
    OK(glints_scene_add_smooth_conductor(s, &c, &ci));
    OK(glints_scene_add_diffuse_material(other, albedo, &other_di));

    const float pos[9] = {0, 0, 0, 1, 0, 0, 0, 1, 0}, bad_pos[9] = {0, 0, 0, NAN, 0, 0, 0, 1, 0};
    const float far_pos[9] = {0, 0, 0, 1e30f, 0, 0, 0, 1, 0};
    const uint32_t idx[3] = {0, 1, 2}, bad_idx[3] = {0, 1, 3};
    EXPECT(glints_scene_add_mesh(NULL, pos, 3, NULL, NULL, idx, 1, di), NUL, "scene");
    EXPECT(glints_scene_add_mesh(s, NULL, 3, NULL, NULL, idx, 1, di), NUL, "positions");
    EXPECT(glints_scene_add_mesh(s, pos, 3, NULL, NULL, NULL, 1, di), NUL, "indices");
    EXPECT(glints_scene_add_mesh(s, pos, 0, NULL, NULL, idx, 1, di), BAD, "vertex_count");
    EXPECT(glints_scene_add_mesh(s, pos, 3, NULL, NULL, idx, 0, di), BAD, "triangle_count");
    EXPECT(glints_scene_add_mesh(s, pos, SIZE_MAX / 2, NULL, NULL, idx, 1, di), BAD,
           "vertex_count");
    EXPECT(glints_scene_add_mesh(s, pos, 3, NULL, NULL, idx, SIZE_MAX / 3 + 1, di), BAD,
           "triangle_count");
    EXPECT(glints_scene_add_mesh(s, pos, 3, NULL, NULL, bad_idx, 1, di), BAD, "indices");
    EXPECT(glints_scene_add_mesh(s, bad_pos, 3, NULL, NULL, idx, 1, di), BAD, "positions");
    EXPECT(glints_scene_add_mesh(s, far_pos, 3, NULL, NULL, idx, 1, di), BAD, "positions");
    EXPECT(glints_scene_add_mesh(s, pos, 3, NULL, NULL, idx, 1, 42), BAD, "material");
    EXPECT(glints_scene_add_mesh(s, pos, 3, NULL, NULL, idx, 1, gi), BAD, "uvs");
    OK(add_quad(s, gi));
    OK(add_quad(other, other_di));

    double p[3] = {0, 2, 0}, i3[3] = {5, 5, 5}, d3[3] = {0, 1, 0}, z3[3] = {0, 0, 0};
    EXPECT(glints_scene_add_point_light(s, NULL, i3), NUL, "position");
    EXPECT(glints_scene_add_point_light(s, nan3, i3), BAD, "position");
    EXPECT(glints_scene_add_point_light(s, p, neg3), BAD, "intensity");
    EXPECT(glints_scene_add_point_light(s, p, huge3), BAD, "intensity");
    EXPECT(glints_scene_add_directional_light(s, z3, i3, 0.0), BAD, "direction");
    EXPECT(glints_scene_add_directional_light(s, d3, i3, 2.0), BAD, "angular_radius");
    EXPECT(glints_scene_add_directional_light(s, d3, i3, NAN), BAD, "angular_radius");
    EXPECT(glints_scene_add_directional_light(s, d3, nan3, 0.0), BAD, "irradiance");
    EXPECT(glints_scene_add_sphere_light(s, p, 0.0, i3), BAD, "radius");
    EXPECT(glints_scene_add_sphere_light(s, p, INFINITY, i3), BAD, "radius");
    EXPECT(glints_scene_add_sphere_light(s, p, 0.1, NULL), NUL, "intensity");
    double far3[3] = {0, 2.0 * GLINTS_MAX_COORD, 0};
    EXPECT(glints_scene_add_point_light(s, far3, i3), BAD, "position");
    EXPECT(glints_scene_add_sphere_light(s, far3, 0.1, i3), BAD, "center");
    /* A constant environment: validated like lights, at most one per scene. */
    {
        GlintsScene *e = NULL;
        OK(glints_scene_new(&e));
        double inf3[3] = {0, INFINITY, 0}, sky[3] = {0.5, 0.6, 0.7};
        EXPECT(glints_scene_add_constant_environment(NULL, sky), NUL, "scene");
        EXPECT(glints_scene_add_constant_environment(e, NULL), NUL, "radiance");
        EXPECT(glints_scene_add_constant_environment(e, nan3), BAD, "radiance");
        EXPECT(glints_scene_add_constant_environment(e, neg3), BAD, "radiance");
        EXPECT(glints_scene_add_constant_environment(e, inf3), BAD, "radiance");
        EXPECT(glints_scene_add_constant_environment(e, huge3), BAD, "radiance");
        OK(glints_scene_add_constant_environment(e, sky));
        EXPECT(glints_scene_add_constant_environment(e, sky), BAD, "environment");
        glints_scene_release(e);
    }
    OK(glints_scene_add_point_light(s, p, i3));
    OK(glints_scene_add_point_light(other, p, i3));

    GlintsRenderSettings r, rb;
    float rgb[8 * 6 * 3];
    EXPECT(glints_render_settings_default(NULL), NUL, "out_settings");
    OK(glints_render_settings_default(&r));
    r.width = 8, r.height = 6, r.threads = 2;
    EXPECT(glints_scene_render(s, &r, rgb, NULL, NULL), BAD, "camera");
    double eye[3] = {0, 2, 3}, at[3] = {0, 0, 0}, up[3] = {0, 1, 0}, dir[3] = {0, -2, -3};
    EXPECT(glints_scene_set_camera(s, eye, eye, up, 40.0), BAD, "look_at");
    EXPECT(glints_scene_set_camera(s, eye, at, dir, 40.0), BAD, "up");
    EXPECT(glints_scene_set_camera(s, eye, at, z3, 40.0), BAD, "up");
    EXPECT(glints_scene_set_camera(s, eye, at, up, 0.0), BAD, "fov");
    EXPECT(glints_scene_set_camera(s, eye, at, up, 180.0), BAD, "fov");
    EXPECT(glints_scene_set_camera(s, eye, at, up, NAN), BAD, "fov");
    EXPECT(glints_scene_set_camera(s, nan3, at, up, 40.0), BAD, "position");
    EXPECT(glints_scene_set_camera(s, eye, far3, up, 40.0), BAD, "look_at");
    OK(glints_scene_set_camera(s, eye, at, up, 40.0));
    OK(glints_scene_set_camera(other, eye, at, up, 40.0));

    EXPECT(glints_scene_render(NULL, &r, rgb, NULL, NULL), NUL, "scene");
    EXPECT(glints_scene_render(s, &r, NULL, NULL, NULL), NUL, "rgb_out");
#define BAD_SETTINGS(field, value, needle)                                 \
    do {                                                                   \
        rb = r;                                                            \
        rb.field = value;                                                  \
        EXPECT(glints_scene_render(s, &rb, rgb, NULL, NULL), BAD, needle); \
    } while (0)
    BAD_SETTINGS(struct_size, 4, "struct_size");
    BAD_SETTINGS(width, 0, "width");
    BAD_SETTINGS(height, GLINTS_MAX_IMAGE_SIDE + 1, "height");
    BAD_SETTINGS(spp, 0, "spp");
    BAD_SETTINGS(spp, GLINTS_MAX_SPP + 1, "spp");
    BAD_SETTINGS(threads, GLINTS_MAX_THREADS + 1, "threads");
    BAD_SETTINGS(threads, UINT32_MAX, "threads");
    BAD_SETTINGS(filter_sigma, 0.0, "filter_sigma");
    BAD_SETTINGS(filter_sigma, NAN, "filter_sigma");
    BAD_SETTINGS(filter_sigma, 1e4, "filter_sigma");
    BAD_SETTINGS(background[0], -1.0, "background");
    BAD_SETTINGS(background[1], INFINITY, "background");
    int calls = 0;
    EXPECT(glints_scene_render(s, &r, rgb, cancel_at_once, &calls), GLINTS_ERROR_CANCELLED,
           "cancel");
    TRUE(calls >= 1);
    Nest nest = {other, 0, 0};
    OK(glints_scene_render(s, &r, rgb, render_other, &nest));
    TRUE(nest.nested_ok && nest.calls >= 1);
    int finite = 1;
    for (int i = 0; i < 8 * 6 * 3; ++i) finite &= isfinite(rgb[i]) && rgb[i] >= 0.0f;
    TRUE(finite);

    /* Retain and release in the allowed orders: two more references, three releases. */
    glints_scene_retain(s);
    glints_scene_retain(s);
    glints_scene_release(s);
    glints_scene_release(s);
    OK(glints_scene_render(s, &r, rgb, NULL, NULL));
    glints_scene_release(s);
    glints_scene_release(other);
    glints_scene_release(NULL);
    glints_scene_retain(NULL);
}

int main(void) {
    TRUE(glints_version() != NULL && glints_version()[0] != '\0');
    TRUE(strcmp(glints_error_name(0), "GLINTS_OK") == 0);
    TRUE(strcmp(glints_error_name(7), "GLINTS_ERROR_INTERNAL") == 0);
    TRUE(strcmp(glints_error_name(8), "unknown") == 0);
    TRUE(strcmp(glints_error_name(UINT32_MAX), "unknown") == 0);

    /* The error callback sees each failing call once, and may remove itself. */
    Watch w = {0, 0, GLINTS_OK};
    glints_set_error_callback(on_error, &w);
    EXPECT(glints_scene_new(NULL), NUL, "out_scene");
    TRUE(w.calls == 1 && w.last == NUL);
    GlintsRenderSettings r;
    OK(glints_render_settings_default(&r));
    TRUE(w.calls == 1);
    w.remove_self = 1;
    EXPECT(glints_material_desc_default(NULL), NUL, "out_desc");
    TRUE(w.calls == 2);
    EXPECT(glints_material_desc_default(NULL), NUL, "out_desc");
    TRUE(w.calls == 2); /* removed */

    GlintsNormalMap *map = NULL;
    normal_maps(&map);
    GlintsMaterial *m = materials(map);
    /* The material keeps its own reference to the map's texels. */
    glints_normal_map_retain(map);
    glints_normal_map_release(map);
    glints_normal_map_release(map);
    glints_normal_map_release(NULL);
    glints_material_retain(m);
    queries(m);
    sampling(m);
    turning(m);
    glints_material_release(m);
    scenes(m);
    glints_material_release(m);
    glints_material_release(NULL);

    printf("hostile checks %d failures %d\n", checks, failures);
    return failures == 0 ? 0 : 1;
}
