/* threads: 8 POSIX threads query one shared material at the same time; every result must
 * equal the single-threaded one bit for bit, and each thread's last-error message must be
 * its own. The material uses the exact method. Prints the single-threaded
 * checksum and "threads 8 queries Q mismatches M", and exits 0 only when M = 0. */
#include "common.h"
#include <pthread.h>
#include <string.h>

#define THREADS 8
#define QUERIES 256
#define ROUNDS 2

static GlintsMaterial *material;
static GlintsPndfQuery queries[QUERIES];
static double expected[QUERIES];

typedef struct {
    int id;
    long mismatches;
} Worker;

static void *work(void *arg) {
    Worker *w = (Worker *)arg;
    double batch[QUERIES];
    for (int round = 0; round < ROUNDS; ++round) {
        /* Half the rounds one call per query, half in one batch, in a thread-specific order. */
        if ((round + w->id) % 2 == 0) {
            for (int k = 0; k < QUERIES; ++k) {
                int q = (k * 7 + w->id * 131) % QUERIES;
                double d = -1.0;
                if (glints_material_eval_pndf(material, &queries[q].footprint,
                                              queries[q].half_vector, &d) != GLINTS_OK ||
                    memcmp(&d, &expected[q], sizeof d) != 0)
                    ++w->mismatches;
            }
        } else {
            if (glints_material_eval_pndf_batch(material, queries, QUERIES, batch) != GLINTS_OK)
                w->mismatches += QUERIES;
            else
                for (int q = 0; q < QUERIES; ++q)
                    if (memcmp(&batch[q], &expected[q], sizeof batch[q]) != 0) ++w->mismatches;
        }
        /* A failing call on this thread sets this thread's message only. */
        GlintsFootprint bad = queries[0].footprint;
        bad.center[0] = 1000.0 + w->id;
        bad.cov[2] = -1.0;
        double d;
        char want[64];
        snprintf(want, sizeof want, "[%d.0,", 1000 + w->id);
        if (glints_material_eval_pndf(material, &bad, queries[0].half_vector, &d) !=
                GLINTS_ERROR_INVALID_ARGUMENT ||
            strstr(glints_last_error_message(), want) == NULL)
            ++w->mismatches;
    }
    return NULL;
}

int main(void) {
    const unsigned w = 64, h = 64;
    float *normals = example_map_normals(w, h);
    GlintsNormalMap *map = NULL;
    GlintsNormalMapDesc map_desc;
    CHECK(glints_normal_map_desc_default(&map_desc));
    map_desc.encoding = GLINTS_ENCODING_SIGNED;
    CHECK(glints_normal_map_new_from_buffer(normals, w, h, 3, 0, &map_desc, &map));
    free(normals);
    GlintsMaterialDesc desc;
    CHECK(glints_material_desc_default(&desc)); /* auto method, aluminium, shadowing on */
    desc.method = GLINTS_METHOD_EXACT;      /* these examples check exact values bit for bit */
    desc.sigma_r = 0.03;
    CHECK(glints_material_new(map, &desc, &material));
    glints_normal_map_release(map);

    for (int q = 0; q < QUERIES; ++q) {
        GlintsPndfQuery *x = &queries[q];
        x->footprint.center[0] = (q * 0.37);
        x->footprint.center[1] = (q * 0.11);
        x->footprint.cov[0] = 0.25 + 0.1 * (q % 7);
        x->footprint.cov[1] = 0.02 * ((q % 5) - 2);
        x->footprint.cov[2] = 0.25 + 0.1 * (q % 5);
        x->footprint.space = GLINTS_SPACE_TEXELS;
        x->half_vector[0] = 0.002 * ((q % 101) - 50);
        x->half_vector[1] = 0.002 * ((q % 89) - 44);
        x->half_vector[2] = 1.0;
    }
    CHECK(glints_material_eval_pndf_batch(material, queries, QUERIES, expected));
    double sum = 0.0;
    for (int q = 0; q < QUERIES; ++q) sum += expected[q];

    pthread_t threads[THREADS];
    Worker workers[THREADS];
    for (int t = 0; t < THREADS; ++t) {
        workers[t].id = t;
        workers[t].mismatches = 0;
        if (pthread_create(&threads[t], NULL, work, &workers[t]) != 0) return 1;
    }
    long mismatches = 0;
    for (int t = 0; t < THREADS; ++t) {
        pthread_join(threads[t], NULL);
        mismatches += workers[t].mismatches;
    }
    glints_material_release(material);
    printf("checksum %.17g\n", sum);
    printf("threads %d queries %d mismatches %ld\n", THREADS, QUERIES * ROUNDS, mismatches);
    return mismatches == 0 && sum > 0.0 ? 0 : 1;
}
