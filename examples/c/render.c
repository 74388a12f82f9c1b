/*
 * A small C renderer that shades with poxel through its C API (capi/include/poxel.h).
 *
 * Two analytic spheres seen by a pinhole camera, one point light with shadow rays against the
 * spheres: the renderer's own geometry and lighting. It compiles a material of standard-library
 * shaders from .pxl source, fills packets with its samples (only the fields the program reads,
 * by name), runs them with its callbacks and writes the colour as a PFM image. It is the
 * renderer of examples/embed.rs, written again in C: capi/tests/c_example.rs checks that both
 * give the same bits.
 *
 *   render [-o OUT.pfm] [--size WxH] [--repeat N]
 *
 * Build (see .ci/run):
 *   cc -std=c11 -O2 -ffp-contract=off -Icapi/include examples/c/render.c \
 *      target/release/libpoxel.a -lm -lpthread -ldl -o render
 * -ffp-contract=off keeps a*b+c two roundings, as in Rust, so the geometry has the same bits.
 */
#define _POSIX_C_SOURCE 199309L
#include "poxel.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

static const char *SOURCE =
    "material plastic = checker(6.0) >> shadowed(lambert() >> blinn_phong()) >> ambient();";

#define PACKET_WIDTH 64
#define SPHERE_COUNT 2

static const float CENTERS[SPHERE_COUNT][3] = {{0.0f, 0.0f, 4.0f}, {1.1f, 1.0f, 2.8f}};
static const float RADII[SPHERE_COUNT] = {1.2f, 0.35f};
static const float LIGHT_POSITION[3] = {-3.0f, 4.0f, 0.0f};
static const float LIGHT_INTENSITY[3] = {120.0f, 120.0f, 120.0f};

/* Fails with the library's message. */
static void check(PxlStatus status, const char *what) {
    if (status != PXL_STATUS_OK) {
        fprintf(stderr, "render: %s failed (status %d):\n%s\n", what, (int)status, pxl_last_error());
        exit(1);
    }
}

/* The nearest t > 1e-4 where o + t*d meets sphere s, or -1. */
static float intersect_sphere(const float o[3], const float d[3], int s) {
    const float *c = CENTERS[s];
    float r = RADII[s];
    float oc[3] = {o[0] - c[0], o[1] - c[1], o[2] - c[2]};
    float b = oc[0] * d[0] + oc[1] * d[1] + oc[2] * d[2];
    float cc = (oc[0] * oc[0] + oc[1] * oc[1] + oc[2] * oc[2]) - r * r;
    float disc = b * b - cc;
    if (disc < 0.0f) return -1.0f;
    float root = sqrtf(disc);
    float near = -b - root;
    if (near > 1e-4f) return near;
    float far = -b + root;
    return far > 1e-4f ? far : -1.0f;
}

/* The nearest sphere the ray meets (its index, t in *t), or -1. */
static int intersect(const float o[3], const float d[3], float *t) {
    int best = -1;
    for (int s = 0; s < SPHERE_COUNT; s++) {
        float ts = intersect_sphere(o, d, s);
        if (ts > 0.0f && (best < 0 || ts < *t)) {
            best = s;
            *t = ts;
        }
    }
    return best;
}

typedef struct Hit {
    size_t pixel;
    float p[3], n[3], i[3], uv[2], t;
} Hit;

/* The fields this renderer can fill. */
typedef enum Known {
    F_P, F_N, F_I, F_UV, F_T, F_EYE, F_KD, F_KS, F_ROUGHNESS, F_IOR, F_OPACITY, F_RAY_PDF,
    F_UNKNOWN
} Known;

/* Which field `name` is (resolved once per field, not per lane). */
static Known known_field(const char *name) {
    static const struct { const char *name; Known id; } names[] = {
        {"P", F_P}, {"N", F_N}, {"Ng", F_N}, {"I", F_I}, {"uv", F_UV}, {"t", F_T},
        {"eye", F_EYE}, {"kd", F_KD}, {"ks", F_KS}, {"roughness", F_ROUGHNESS}, {"ior", F_IOR},
        {"opacity", F_OPACITY}, {"ray_pdf", F_RAY_PDF}};
    for (size_t i = 0; i < sizeof names / sizeof names[0]; i++)
        if (!strcmp(name, names[i].name)) return names[i].id;
    return F_UNKNOWN;
}

/* Component c of field `f` at a hit. */
static float field_value(const Hit *h, Known f, uint32_t c) {
    switch (f) {
    case F_P: return h->p[c];
    case F_N: return h->n[c];
    case F_I: return h->i[c];
    case F_UV: return c < 2 ? h->uv[c] : 0.0f;
    case F_T: return c == 0 ? h->t : 0.0f;
    case F_KD: return 0.8f;
    case F_KS: return 0.04f;
    case F_ROUGHNESS: return c == 0 ? 0.35f : 0.0f;
    case F_IOR: return c == 0 ? 1.5f : 0.0f;
    case F_OPACITY: return c == 0 ? 1.0f : 0.0f;
    case F_RAY_PDF: return c == 0 ? INFINITY : 0.0f;
    default: return 0.0f;
    }
}

/* The camera ray through pixel (x, y) and what it hits. */
static int camera_hit(size_t x, size_t y, size_t width, size_t height, Hit *h) {
    float aspect = (float)width / (float)height;
    float sx = (((float)x + 0.5f) / (float)width * 2.0f - 1.0f) * aspect;
    float sy = 1.0f - ((float)y + 0.5f) / (float)height * 2.0f;
    float sz = 1.5f;
    float len = sqrtf(sx * sx + sy * sy + sz * sz);
    float d[3] = {sx / len, sy / len, sz / len};
    float o[3] = {0.0f, 0.0f, 0.0f};
    float t = 0.0f;
    int s = intersect(o, d, &t);
    if (s < 0) return 0;
    h->pixel = y * width + x;
    h->t = t;
    for (int c = 0; c < 3; c++) h->p[c] = d[c] * t;
    for (int c = 0; c < 3; c++) h->n[c] = (h->p[c] - CENTERS[s][c]) / RADII[s];
    for (int c = 0; c < 3; c++) h->i[c] = -d[c];
    h->uv[0] = 0.5f + 0.5f * h->n[0];
    h->uv[1] = 0.5f + 0.5f * h->n[1];
    return 1;
}

/* ---- the renderer's services --------------------------------------------------------- */

static uint32_t light_count(void *user) {
    (void)user;
    return 1;
}

static void light_sample(void *user, uint64_t active, size_t lanes, const float *index,
                         PxlLanes3 p, PxlLanes3 n, PxlLanes3Mut l, PxlLanes3Mut cl, float *dist,
                         float *pdf) {
    (void)user, (void)index, (void)n;
    for (size_t i = 0; i < lanes; i++) {
        if (!(active >> i & 1)) continue;
        float d[3] = {LIGHT_POSITION[0] - p.x[i], LIGHT_POSITION[1] - p.y[i],
                      LIGHT_POSITION[2] - p.z[i]};
        float len2 = d[0] * d[0] + d[1] * d[1] + d[2] * d[2];
        float len = sqrtf(len2);
        l.x[i] = d[0] / len;
        l.y[i] = d[1] / len;
        l.z[i] = d[2] / len;
        cl.x[i] = LIGHT_INTENSITY[0] / len2;
        cl.y[i] = LIGHT_INTENSITY[1] / len2;
        cl.z[i] = LIGHT_INTENSITY[2] / len2;
        dist[i] = len;
        pdf[i] = INFINITY; /* a point light: no sampled direction finds it */
    }
}

static uint64_t visible(void *user, uint64_t active, size_t lanes, PxlLanes3 p, PxlLanes3 l,
                        const float *dist) {
    (void)user;
    uint64_t out = 0;
    for (size_t i = 0; i < lanes; i++) {
        if (!(active >> i & 1)) continue;
        float d[3] = {l.x[i], l.y[i], l.z[i]};
        float o[3] = {p.x[i] + d[0] * 1e-3f, p.y[i] + d[1] * 1e-3f, p.z[i] + d[2] * 1e-3f};
        int blocked = 0;
        for (int s = 0; s < SPHERE_COUNT && !blocked; s++) {
            float t = intersect_sphere(o, d, s);
            blocked = t > 0.0f && t < dist[i];
        }
        if (!blocked) out |= (uint64_t)1 << i;
    }
    return out;
}

/* ---- shading ------------------------------------------------------------------------- */

typedef struct Input {
    const char *name;
    Known id;
    uint32_t components;
} Input;

static double now(void) {
    struct timespec t;
    clock_gettime(CLOCK_MONOTONIC, &t);
    return (double)t.tv_sec + (double)t.tv_nsec * 1e-9;
}

/* Shades every hit: image gets linear RGB, row by row from the top. Returns the seconds spent
 * shading (filling packets, running them, reading them back), camera rays excluded. */
static double render(const PxlProgram *program, size_t width, size_t height, float *image) {
    size_t field_count = 0;
    check(pxl_program_field_count(program, &field_count), "pxl_program_field_count");
    Input *inputs = calloc(field_count ? field_count : 1, sizeof *inputs);
    size_t input_count = 0;
    for (size_t f = 0; f < field_count; f++) {
        PxlField field;
        check(pxl_program_field(program, f, &field), "pxl_program_field");
        /* Only the fields the program reads, and of those the ones this renderer knows. */
        Known id = known_field(field.name);
        if (field.read && id != F_UNKNOWN)
            inputs[input_count++] = (Input){field.name, id, field.components};
    }

    Hit *hits = malloc(width * height * sizeof *hits);
    size_t hit_count = 0;
    for (size_t y = 0; y < height; y++)
        for (size_t x = 0; x < width; x++)
            if (camera_hit(x, y, width, height, &hits[hit_count])) hit_count++;
    memset(image, 0, width * height * 3 * sizeof *image);
    double start = now();

    PxlPacket *packet = NULL;
    check(pxl_packet_new(program, PACKET_WIDTH, &packet), "pxl_packet_new");
    /* The services this renderer has; the others stay NULL, and pxl_run refuses a program that
     * would call them (checked once below rather than at the first packet). struct_size lets a
     * newer library see which callbacks this renderer was compiled with. */
    PxlHost host = {.struct_size = sizeof(PxlHost),
                    .visible = visible,
                    .light_count = light_count,
                    .light_sample = light_sample};
    check(pxl_program_check_host(program, &host), "pxl_program_check_host");
    float lanes[PACKET_WIDTH];
    for (size_t start = 0; start < hit_count; start += PACKET_WIDTH) {
        size_t n = hit_count - start < PACKET_WIDTH ? hit_count - start : PACKET_WIDTH;
        const Hit *chunk = hits + start;
        check(pxl_packet_clear(packet), "pxl_packet_clear");
        check(pxl_packet_set_len(packet, n), "pxl_packet_set_len");
        for (size_t k = 0; k < input_count; k++) {
            for (uint32_t c = 0; c < inputs[k].components; c++) {
                for (size_t lane = 0; lane < n; lane++)
                    lanes[lane] = field_value(&chunk[lane], inputs[k].id, c);
                check(pxl_packet_set_lanes(packet, inputs[k].name, c, lanes, n),
                      "pxl_packet_set_lanes");
            }
        }
        check(pxl_run(program, packet, &host), "pxl_run");
        for (int c = 0; c < 3; c++) {
            check(pxl_packet_get_lanes(packet, "C", (size_t)c, lanes, n), "pxl_packet_get_lanes");
            for (size_t lane = 0; lane < n; lane++) image[chunk[lane].pixel * 3 + c] = lanes[lane];
        }
    }
    check(pxl_packet_free(packet), "pxl_packet_free");
    double seconds = now() - start;
    free(hits);
    free(inputs);
    return seconds;
}

/* Writes a PFM (little-endian floats, rows from the bottom as the format has them). */
static int write_pfm(const char *path, const float *image, size_t width, size_t height) {
    FILE *f = fopen(path, "wb");
    if (!f) return 0;
    int ok = fprintf(f, "PF\n%zu %zu\n-1.0\n", width, height) > 0;
    for (size_t y = height; ok && y-- > 0;)
        ok = fwrite(image + y * width * 3, sizeof(float), width * 3, f) == width * 3;
    return fclose(f) == 0 && ok;
}

int main(int argc, char **argv) {
    const char *out = NULL;
    size_t width = 64, height = 32, repeat = 20;
    for (int i = 1; i < argc; i++) {
        if (!strcmp(argv[i], "-o") && i + 1 < argc) out = argv[++i];
        else if (!strcmp(argv[i], "--size") && i + 1 < argc &&
                 sscanf(argv[++i], "%zux%zu", &width, &height) == 2 && width > 0 && height > 0 &&
                 width <= 16384 && height <= 16384) {}
        else if (!strcmp(argv[i], "--repeat") && i + 1 < argc) repeat = strtoul(argv[++i], NULL, 10);
        else {
            fprintf(stderr, "usage: render [-o OUT.pfm] [--size WxH] [--repeat N]\n");
            return 2;
        }
    }
    if (repeat == 0) repeat = 1;

    /* The library linked must be the one the header describes (PxlHost and the statuses). */
    if (pxl_version() >> 8 != PXL_VERSION >> 8) {
        fprintf(stderr, "render: built with poxel.h %d.%d, linked with libpoxel %u.%u\n",
                PXL_VERSION_MAJOR, PXL_VERSION_MINOR, pxl_version() >> 16,
                pxl_version() >> 8 & 0xff);
        return 1;
    }
    PxlSession *session = NULL;
    check(pxl_session_new(&session), "pxl_session_new");
    check(pxl_session_add_source(session, "embed.pxl", SOURCE), "pxl_session_add_source");
    /* A parameter value: the checker's first colour. */
    PxlParam params[1] = {{.name = "a", .ty = PXL_TYPE_COLOR, .value = {0.9f, 0.35f, 0.2f}}};
    PxlProgram *program = NULL;
    check(pxl_compile(session, "plastic", PXL_LEVEL_O2, params, 1, NULL, &program), "pxl_compile");
    check(pxl_session_free(session), "pxl_session_free");

    float *image = malloc(width * height * 3 * sizeof *image);
    double start = now(), shading = 0.0;
    for (size_t r = 0; r < repeat; r++) shading += render(program, width, height, image);
    double seconds = now() - start;
    double samples = (double)repeat * (double)width * (double)height;
    printf("%.1f ns per sample shading, %.1f ns per sample in all (%zux%zu, %zu frames)\n",
           shading * 1e9 / samples, seconds * 1e9 / samples, width, height, repeat);
    check(pxl_program_free(program), "pxl_program_free");

    if (out && !write_pfm(out, image, width, height)) {
        fprintf(stderr, "render: cannot write %s\n", out);
        return 1;
    }
    free(image);
    return 0;
}
