/*
 * Parameter blocks through the C API: one generic program shades several materials.
 *
 * A material library is often one shader graph with many sets of parameter values. This
 * example compiles the graph once with pxl_compile_generic, shades a small image of each
 * material with it (the material's values set on the packet with pxl_packet_set_param), then
 * compiles each material specialized on its values with pxl_compile and checks that the two
 * images are equal, bit for bit. The scene is its own: a ground plane of samples under a
 * point light, a sphere casting a shadow.
 *
 *   params [--size WxH] [--repeat N]
 *
 * Prints the ns per sample of both and "N materials: generic == specialized, bit for bit";
 * exits 1 on any difference. Built and run by capi/tests/c_example.rs and .ci/run:
 *   cc -std=c11 -O2 -ffp-contract=off -Icapi/include examples/c/params.c \
 *      target/release/libpoxel.a -lm -lpthread -ldl -o params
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
#define MATERIAL_COUNT 4
#define MAX_VALUES 3

static const float LIGHT_POSITION[3] = {-2.0f, 4.0f, 1.0f};
static const float LIGHT_INTENSITY[3] = {60.0f, 60.0f, 60.0f};
static const float OCCLUDER[3] = {0.0f, 0.8f, 3.0f};
static const float OCCLUDER_RADIUS = 0.6f;
static const float EYE[3] = {0.0f, 2.0f, -1.0f};

/* The materials: values for some of the graph's parameters (the rest keep their defaults). */
typedef struct Material {
    const char *name;
    size_t count;
    PxlParam values[MAX_VALUES];
} Material;

static const Material MATERIALS[MATERIAL_COUNT] = {
    {"default", 0, {{0}}},
    {"terracotta", 1, {{.name = "a", .ty = PXL_TYPE_COLOR, .value = {0.9f, 0.35f, 0.2f}}}},
    {"blue-yellow", 3,
     {{.name = "a", .ty = PXL_TYPE_COLOR, .value = {0.1f, 0.2f, 0.9f}},
      {.name = "b", .ty = PXL_TYPE_COLOR, .value = {0.9f, 0.9f, 0.1f}},
      {.name = "scale", .ty = PXL_TYPE_FLOAT, .value = {3.0f}}}},
    {"fine, dim ambient", 2,
     {{.name = "scale", .ty = PXL_TYPE_FLOAT, .value = {12.0f}},
      {.name = "intensity", .ty = PXL_TYPE_COLOR, .value = {0.01f, 0.01f, 0.02f}}}},
};

static void check(PxlStatus status, const char *what) {
    if (status != PXL_STATUS_OK) {
        fprintf(stderr, "params: %s failed (status %d):\n%s\n", what, (int)status,
                pxl_last_error());
        exit(1);
    }
}

static double now(void) {
    struct timespec t;
    clock_gettime(CLOCK_MONOTONIC, &t);
    return (double)t.tv_sec + (double)t.tv_nsec * 1e-9;
}

/* ---- the scene: samples on the plane y = 0, x in [-2, 2], z in [1, 5] -------------------- */

static void sample_point(size_t x, size_t y, size_t width, size_t height, float p[3]) {
    p[0] = ((float)x + 0.5f) / (float)width * 4.0f - 2.0f;
    p[1] = 0.0f;
    p[2] = 5.0f - ((float)y + 0.5f) / (float)height * 4.0f;
}

/* Component c of field `name` at plane point p (fields this scene does not know: 0). */
static float field_value(const char *name, const float p[3], uint32_t c) {
    if (!strcmp(name, "P")) return p[c];
    if (!strcmp(name, "N") || !strcmp(name, "Ng")) return c == 1 ? 1.0f : 0.0f;
    if (!strcmp(name, "I")) {
        float d[3] = {EYE[0] - p[0], EYE[1] - p[1], EYE[2] - p[2]};
        return d[c] / sqrtf(d[0] * d[0] + d[1] * d[1] + d[2] * d[2]);
    }
    if (!strcmp(name, "uv")) return c == 0 ? (p[0] + 2.0f) / 4.0f : (p[2] - 1.0f) / 4.0f;
    if (!strcmp(name, "kd")) return 0.8f;
    if (!strcmp(name, "ks")) return 0.04f;
    if (!strcmp(name, "roughness")) return 0.35f;
    if (!strcmp(name, "opacity")) return 1.0f;
    return 0.0f;
}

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
        l.x[i] = d[0] / len, l.y[i] = d[1] / len, l.z[i] = d[2] / len;
        cl.x[i] = LIGHT_INTENSITY[0] / len2;
        cl.y[i] = LIGHT_INTENSITY[1] / len2;
        cl.z[i] = LIGHT_INTENSITY[2] / len2;
        dist[i] = len;
        pdf[i] = INFINITY;
    }
}

/* Shadow rays against the occluding sphere. */
static uint64_t visible(void *user, uint64_t active, size_t lanes, PxlLanes3 p, PxlLanes3 l,
                        const float *dist) {
    (void)user;
    uint64_t out = 0;
    for (size_t i = 0; i < lanes; i++) {
        if (!(active >> i & 1)) continue;
        float oc[3] = {p.x[i] - OCCLUDER[0], p.y[i] - OCCLUDER[1], p.z[i] - OCCLUDER[2]};
        float b = oc[0] * l.x[i] + oc[1] * l.y[i] + oc[2] * l.z[i];
        float cc = oc[0] * oc[0] + oc[1] * oc[1] + oc[2] * oc[2] - OCCLUDER_RADIUS * OCCLUDER_RADIUS;
        float disc = b * b - cc;
        int blocked = disc >= 0.0f && -b - sqrtf(disc) > 0.0f && -b - sqrtf(disc) < dist[i];
        if (!blocked) out |= (uint64_t)1 << i;
    }
    return out;
}

/* The number of floats a value of PxlType `ty` has. */
static size_t components_of(uint32_t ty) {
    return ty == PXL_TYPE_COLOR || ty == PXL_TYPE_VEC3 ? 3 : ty == PXL_TYPE_VEC2 ? 2 : 1;
}

/* The inputs of the fields a program reads, for every sample: made before the clock starts. */
typedef struct Input {
    const char *name;
    uint32_t components;
    float *values; /* component c of sample i at values[c * samples + i] */
} Input;

static size_t inputs_of(const PxlProgram *program, size_t width, size_t height, Input *inputs,
                        size_t capacity) {
    size_t field_count = 0, count = 0, samples = width * height;
    check(pxl_program_field_count(program, &field_count), "pxl_program_field_count");
    for (size_t f = 0; f < field_count && count < capacity; f++) {
        PxlField field;
        check(pxl_program_field(program, f, &field), "pxl_program_field");
        if (!field.read) continue;
        Input *in = &inputs[count++];
        in->name = field.name;
        in->components = field.components;
        in->values = malloc(samples * field.components * sizeof(float));
        for (size_t i = 0; i < samples; i++) {
            float p[3];
            sample_point(i % width, i / width, width, height, p);
            for (uint32_t c = 0; c < field.components; c++)
                in->values[c * samples + i] = field_value(field.name, p, c);
        }
    }
    return count;
}

/* Shades the image with `program`; with `material` non-NULL, its values are set on the packet
 * first (the generic program). Returns the seconds spent: making the packet, setting the
 * values, filling, running and reading back every packet. */
static double shade(const PxlProgram *program, const Material *material, size_t width,
                    size_t height, float *image) {
    Input inputs[32];
    size_t input_count = inputs_of(program, width, height, inputs, 32);
    size_t total = width * height;
    double start = now();
    PxlPacket *packet = NULL;
    check(pxl_packet_new(program, PACKET_WIDTH, &packet), "pxl_packet_new");
    if (material) {
        for (size_t k = 0; k < material->count; k++) {
            const PxlParam *v = &material->values[k];
            size_t components = components_of(v->ty);
            check(pxl_packet_set_param(packet, v->name, v->value, components),
                  "pxl_packet_set_param");
        }
    }
    PxlHost host = {.struct_size = sizeof(PxlHost),
                    .visible = visible,
                    .light_count = light_count,
                    .light_sample = light_sample};
    float lanes[PACKET_WIDTH];
    for (size_t first = 0; first < total; first += PACKET_WIDTH) {
        size_t n = total - first < PACKET_WIDTH ? total - first : PACKET_WIDTH;
        /* The parameter values set above stay through the clear. */
        check(pxl_packet_clear(packet), "pxl_packet_clear");
        check(pxl_packet_set_len(packet, n), "pxl_packet_set_len");
        for (size_t k = 0; k < input_count; k++)
            for (uint32_t c = 0; c < inputs[k].components; c++)
                check(pxl_packet_set_lanes(packet, inputs[k].name, c,
                                           inputs[k].values + c * total + first, n),
                      "pxl_packet_set_lanes");
        check(pxl_run(program, packet, &host), "pxl_run");
        for (size_t c = 0; c < 3; c++) {
            check(pxl_packet_get_lanes(packet, "C", c, lanes, n), "pxl_packet_get_lanes");
            for (size_t lane = 0; lane < n; lane++) image[(first + lane) * 3 + c] = lanes[lane];
        }
    }
    double seconds = now() - start;
    if (material) {
        for (size_t k = 0; k < material->count; k++) {
            const PxlParam *v = &material->values[k];
            float back[3];
            size_t components = components_of(v->ty);
            check(pxl_packet_get_param(packet, v->name, back, components),
                  "pxl_packet_get_param");
            if (memcmp(back, v->value, components * sizeof(float))) {
                fprintf(stderr, "params: `%s` reads back another value\n", v->name);
                exit(1);
            }
        }
    }
    check(pxl_packet_free(packet), "pxl_packet_free");
    for (size_t k = 0; k < input_count; k++) free(inputs[k].values);
    return seconds;
}

static const char *type_name(uint32_t ty) {
    static const char *names[] = {"float", "int", "bool", "vec2", "vec3", "color", "string"};
    return ty < sizeof names / sizeof names[0] ? names[ty] : "?";
}

int main(int argc, char **argv) {
    size_t width = 64, height = 48, repeat = 1;
    for (int i = 1; i < argc; i++) {
        if (!strcmp(argv[i], "--size") && i + 1 < argc &&
            sscanf(argv[++i], "%zux%zu", &width, &height) == 2 && width > 0 && height > 0 &&
            width <= 16384 && height <= 16384) {}
        else if (!strcmp(argv[i], "--repeat") && i + 1 < argc) repeat = strtoul(argv[++i], NULL, 10);
        else {
            fprintf(stderr, "usage: params [--size WxH] [--repeat N]\n");
            return 2;
        }
    }
    if (repeat == 0) repeat = 1;

    PxlSession *session = NULL;
    check(pxl_session_new(&session), "pxl_session_new");
    check(pxl_session_add_source(session, "params.pxl", SOURCE), "pxl_session_add_source");

    /* One generic program for every material of the graph. */
    PxlProgram *generic = NULL;
    check(pxl_compile_generic(session, "plastic", PXL_LEVEL_O2, NULL, 0, NULL, &generic),
          "pxl_compile_generic");
    bool specialized = true;
    check(pxl_program_is_specialized(generic, &specialized), "pxl_program_is_specialized");
    size_t slots = 0;
    check(pxl_program_param_slot_count(generic, &slots), "pxl_program_param_slot_count");
    if (specialized || slots == 0) {
        fprintf(stderr, "params: the generic program has no run-time parameters\n");
        return 1;
    }
    printf("generic program: %zu run-time parameters:", slots);
    for (size_t i = 0; i < slots; i++) {
        PxlParamSlot slot;
        check(pxl_program_param_slot(generic, i, &slot), "pxl_program_param_slot");
        printf(" %s (%s, default", slot.name, type_name(slot.ty));
        for (uint32_t c = 0; c < slot.components; c++) printf(" %g", slot.value[c]);
        printf(")%s", i + 1 < slots ? "," : "\n");
    }

    size_t floats = width * height * 3;
    float *images[MATERIAL_COUNT];
    float *expected = malloc(floats * sizeof *expected);
    int failures = 0;
    double generic_seconds = 0.0, specialized_seconds = 0.0;
    for (size_t m = 0; m < MATERIAL_COUNT; m++) {
        const Material *material = &MATERIALS[m];
        images[m] = malloc(floats * sizeof *images[m]);
        for (size_t r = 0; r < repeat; r++)
            generic_seconds += shade(generic, material, width, height, images[m]);

        PxlProgram *own = NULL;
        check(pxl_compile(session, "plastic", PXL_LEVEL_O2, material->values, material->count,
                          NULL, &own),
              "pxl_compile");
        check(pxl_program_is_specialized(own, &specialized), "pxl_program_is_specialized");
        check(pxl_program_param_slot_count(own, &slots), "pxl_program_param_slot_count");
        if (!specialized || slots != 0) {
            fprintf(stderr, "params: `%s` compiled specialized keeps parameters\n",
                    material->name);
            failures++;
        }
        for (size_t r = 0; r < repeat; r++)
            specialized_seconds += shade(own, NULL, width, height, expected);
        check(pxl_program_free(own), "pxl_program_free");

        size_t differ = 0;
        for (size_t i = 0; i < floats; i++) {
            uint32_t a, b;
            memcpy(&a, &images[m][i], sizeof a);
            memcpy(&b, &expected[i], sizeof b);
            differ += a != b;
        }
        printf("%-18s generic and specialized: %s\n", material->name,
               differ ? "DIFFERENT" : "the same bits");
        if (differ) failures++;
        for (size_t k = 0; k < m; k++)
            if (!memcmp(images[k], images[m], floats * sizeof(float))) {
                printf("%s and %s give the same image: their values do nothing\n",
                       MATERIALS[k].name, material->name);
                failures++;
            }
    }
    double samples = (double)(width * height * repeat * MATERIAL_COUNT);
    printf("shading %zux%zu, %zu times: generic %.1f ns per sample, specialized %.1f ns per "
           "sample\n",
           width, height, repeat, generic_seconds * 1e9 / samples,
           specialized_seconds * 1e9 / samples);
    for (size_t m = 0; m < MATERIAL_COUNT; m++) free(images[m]);
    free(expected);
    check(pxl_program_free(generic), "pxl_program_free");
    check(pxl_session_free(session), "pxl_session_free");
    if (failures) {
        printf("%d failures\n", failures);
        return 1;
    }
    printf("%d materials: generic == specialized, bit for bit\n", MATERIAL_COUNT);
    return 0;
}
