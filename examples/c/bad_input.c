/*
 * Bad input through the C API: every case must give its status and a message, never a crash.
 * Prints one line per case and "N passed, M failed"; exits 1 if any failed.
 * Built and run by capi/tests/c_example.rs and .ci/run.
 */
#include "poxel.h"

#include <math.h>
#include <stddef.h>
#include <stdio.h>
#include <string.h>

static int passed = 0, failed = 0;

/* Checks that `got` is `want` and, for a failure, that the message contains `needle`. */
static void expect(const char *what, PxlStatus got, PxlStatus want, const char *needle) {
    const char *message = got == PXL_STATUS_OK ? "" : pxl_last_error();
    int ok = got == want && (needle == NULL || strstr(message, needle) != NULL);
    printf("%s: %s (status %d%s%s)\n", ok ? "ok" : "FAILED", what, (int)got,
           *message ? ": " : "", message);
    if (ok) passed++;
    else failed++;
}

/* ---- a host with every callback, each counting its calls in user_data ----------------- */

enum { C_TEXTURE, C_VISIBLE, C_TRACE, C_RADIOSITY, C_LIGHT_COUNT, C_LIGHT_SAMPLE, C_LIGHT_PICK,
       C_BOUNCE, C_LIGHT_PDF, C_SAMPLE, C_RADIOSITY_INDIRECT, C_COUNT };

static void counted(void *user, int which) { ((int *)user)[which]++; }

static void fill(uint64_t active, size_t lanes, PxlLanes3Mut out, float value) {
    for (size_t i = 0; i < lanes; i++)
        if (active >> i & 1) out.x[i] = out.y[i] = out.z[i] = value;
}

static void texture_cb(void *user, uint32_t texture, uint64_t active, size_t lanes, const float *u,
                       const float *v, const float *width, PxlLanes4Mut out) {
    (void)texture, (void)u, (void)v, (void)width;
    counted(user, C_TEXTURE);
    for (size_t i = 0; i < lanes; i++)
        if (active >> i & 1) out.r[i] = out.g[i] = out.b[i] = out.a[i] = 1.0f;
}

static uint64_t visible_cb(void *user, uint64_t active, size_t lanes, PxlLanes3 p, PxlLanes3 l,
                           const float *dist) {
    (void)lanes, (void)p, (void)l, (void)dist;
    counted(user, C_VISIBLE);
    return active;
}

static void trace_cb(void *user, uint64_t active, size_t lanes, PxlLanes3 o, PxlLanes3 dir,
                     PxlLanes3Mut out) {
    (void)o, (void)dir;
    counted(user, C_TRACE);
    fill(active, lanes, out, 0.0f);
}

static void radiosity_cb(void *user, uint64_t active, size_t lanes, PxlLanes3 p, PxlLanes3 n,
                         PxlLanes3Mut out) {
    (void)p, (void)n;
    counted(user, C_RADIOSITY);
    fill(active, lanes, out, 0.25f);
}

static void radiosity_indirect_cb(void *user, uint64_t active, size_t lanes, PxlLanes3 p,
                                  PxlLanes3 n, PxlLanes3Mut out) {
    (void)p, (void)n;
    counted(user, C_RADIOSITY_INDIRECT);
    fill(active, lanes, out, 0.5f);
}

static uint32_t light_count_cb(void *user) {
    counted(user, C_LIGHT_COUNT);
    return 10;
}

/* Every light straight above, one unit away. */
static void overhead(uint64_t active, size_t lanes, PxlLanes3Mut l, PxlLanes3Mut cl, float *dist,
                     float *pdf) {
    for (size_t i = 0; i < lanes; i++) {
        if (!(active >> i & 1)) continue;
        l.x[i] = 0.0f, l.y[i] = 1.0f, l.z[i] = 0.0f;
        cl.x[i] = cl.y[i] = cl.z[i] = 1.0f;
        dist[i] = 1.0f;
        pdf[i] = INFINITY;
    }
}

static void light_sample_cb(void *user, uint64_t active, size_t lanes, const float *index,
                            PxlLanes3 p, PxlLanes3 n, PxlLanes3Mut l, PxlLanes3Mut cl, float *dist,
                            float *pdf) {
    (void)index, (void)p, (void)n;
    counted(user, C_LIGHT_SAMPLE);
    overhead(active, lanes, l, cl, dist, pdf);
}

static void light_pick_cb(void *user, uint64_t active, size_t lanes, const float *slot,
                          PxlLanes3 p, PxlLanes3 n, PxlLanes3Mut l, PxlLanes3Mut cl, float *dist,
                          float *pdf) {
    (void)slot, (void)p, (void)n;
    counted(user, C_LIGHT_PICK);
    overhead(active, lanes, l, cl, dist, pdf);
}

static void bounce_cb(void *user, uint64_t active, size_t lanes, PxlLanes3 o, PxlLanes3 dir,
                      PxlLanes3 n, const float *pdf, PxlLanes3Mut out) {
    (void)o, (void)dir, (void)n, (void)pdf;
    counted(user, C_BOUNCE);
    fill(active, lanes, out, 0.125f);
}

static void light_pdf_cb(void *user, uint64_t active, size_t lanes, float *out) {
    counted(user, C_LIGHT_PDF);
    for (size_t i = 0; i < lanes; i++)
        if (active >> i & 1) out[i] = 0.0f;
}

/* Lane i's sample: a different point of the unit cube in every lane. */
static void sample_cb(void *user, uint64_t active, size_t lanes, const float *dim,
                      PxlLanes3Mut out) {
    (void)dim;
    counted(user, C_SAMPLE);
    for (size_t i = 0; i < lanes; i++) {
        if (!(active >> i & 1)) continue;
        out.x[i] = ((float)i + 0.5f) / (float)lanes;
        out.y[i] = 1.0f - out.x[i];
        out.z[i] = 0.5f;
    }
}

static PxlHost every_callback(int *calls) {
    PxlHost host = {.struct_size = sizeof(PxlHost),
                    .user_data = calls,
                    .texture = texture_cb,
                    .visible = visible_cb,
                    .trace = trace_cb,
                    .radiosity = radiosity_cb,
                    .light_count = light_count_cb,
                    .light_sample = light_sample_cb,
                    .light_pick = light_pick_cb,
                    .bounce = bounce_cb,
                    .light_pdf = light_pdf_cb,
                    .sample = sample_cb,
                    .radiosity_indirect = radiosity_indirect_cb};
    return host;
}

/* Runs `program` on a packet of 8 white lanes facing up (N = +y, kd = 1, where it has those
 * fields) with `host`; C of lane 0 into c (zeros if the run fails). Returns pxl_run's status. */
static PxlStatus shade(const PxlProgram *program, const PxlHost *host, float c[3]) {
    PxlPacket *packet = NULL;
    float ones[8] = {1, 1, 1, 1, 1, 1, 1, 1};
    c[0] = c[1] = c[2] = 0.0f;
    if (pxl_packet_new(program, 8, &packet) != PXL_STATUS_OK) return PXL_STATUS_PANIC;
    /* PXL_STATUS_NO_FIELD for a program without the field: nothing to fill. */
    pxl_packet_set_lanes(packet, "N", 1, ones, 8);
    for (size_t k = 0; k < 3; k++) pxl_packet_set_lanes(packet, "kd", k, ones, 8);
    PxlStatus status = pxl_run(program, packet, host);
    if (status == PXL_STATUS_OK) pxl_packet_get(packet, "C", 0, c, 3);
    pxl_packet_free(packet);
    return status;
}

/* PXL_STATUS_OK if `holds`, else PXL_STATUS_PANIC: a boolean check as a case. */
static PxlStatus holds(int holds) { return holds ? PXL_STATUS_OK : PXL_STATUS_PANIC; }

static uint32_t two_hundred_lights(void *user) {
    counted(user, C_LIGHT_COUNT);
    return 200;
}

/* More lights than a program's light loops visit: refused, never cut short. */
static void light_count_cases(PxlSession *session) {
    PxlProgram *lit = NULL, *bounded = NULL;
    expect("the default light-loop bound is 64", holds(PXL_DEFAULT_LIGHT_LOOP_BOUND == 64),
           PXL_STATUS_OK, NULL);
    expect("compile lit", pxl_compile(session, "lit", PXL_LEVEL_O2, NULL, 0, NULL, &lit),
           PXL_STATUS_OK, NULL);
    int calls[C_COUNT] = {0};
    PxlHost host = every_callback(calls);
    host.light_count = two_hundred_lights;
    float c[3];
    expect("a host with more lights than the bound", shade(lit, &host, c),
           PXL_STATUS_TOO_MANY_LIGHTS, "200 lights, but the light loops of `lit` visit at most 64");
    expect("nothing ran", holds(calls[C_LIGHT_SAMPLE] == 0), PXL_STATUS_OK, NULL);
    PxlFacts facts = {.light_count = 100, .services = -1};
    expect("facts with more lights than the bound",
           pxl_compile(session, "lit", PXL_LEVEL_O2, NULL, 0, &facts, &bounded),
           PXL_STATUS_TOO_MANY_LIGHTS, "the facts give 100 lights");
    expect("a bound for 256 lights", pxl_session_set_light_loop_bound(session, 256), PXL_STATUS_OK,
           NULL);
    expect("compile lit for 256 lights",
           pxl_compile(session, "lit", PXL_LEVEL_O2, NULL, 0, NULL, &bounded), PXL_STATUS_OK, NULL);
    expect("200 lights within the bound", shade(bounded, &host, c), PXL_STATUS_OK, NULL);
    /* Each light above adds kd / pi: 200 of them, not 64 (20.4). */
    expect("all 200 lights visited", holds(c[0] > 63.6f && c[0] < 63.7f), PXL_STATUS_OK, NULL);
    expect("the bound back to the default",
           pxl_session_set_light_loop_bound(session, PXL_DEFAULT_LIGHT_LOOP_BOUND), PXL_STATUS_OK,
           NULL);
    pxl_program_free(lit);
    pxl_program_free(bounded);
}

/* Many distinct programs compiled and freed: the session keeps at most its cache capacity of
 * them (counted, not measured in RSS), and pxl_session_clear_cache drops them all. */
static void cache_cases(PxlSession *session) {
    expect("the default cache capacity is 256", holds(PXL_DEFAULT_CACHE_CAPACITY == 256),
           PXL_STATUS_OK, NULL);
    size_t cached = 0;
    expect("cached programs, NULL session", pxl_session_cached_programs(NULL, &cached),
           PXL_STATUS_NULL_ARGUMENT, "session");
    expect("cached programs, NULL out", pxl_session_cached_programs(session, NULL),
           PXL_STATUS_NULL_ARGUMENT, "out");
    expect("clear the cache of NULL", pxl_session_clear_cache(NULL), PXL_STATUS_NULL_ARGUMENT,
           "session");
    int failures = 0;
    size_t most = 0;
    for (int i = 0; i < 400; i++) {
        PxlParam scale = {.name = "scale", .ty = PXL_TYPE_FLOAT, .value = {(float)i + 0.5f}};
        PxlProgram *program = NULL;
        failures += pxl_compile_generic(session, "p", PXL_LEVEL_O2, &scale, 1, NULL, &program) !=
                    PXL_STATUS_OK;
        failures += pxl_program_free(program) != PXL_STATUS_OK;
        failures += pxl_session_cached_programs(session, &cached) != PXL_STATUS_OK;
        if (cached > most) most = cached;
    }
    expect("400 distinct generic programs compiled and freed", holds(failures == 0), PXL_STATUS_OK,
           NULL);
    expect("the session kept at most 256", holds(most == PXL_DEFAULT_CACHE_CAPACITY),
           PXL_STATUS_OK, NULL);
    expect("clear the cache", pxl_session_clear_cache(session), PXL_STATUS_OK, NULL);
    pxl_session_cached_programs(session, &cached);
    expect("nothing kept after the clear", holds(cached == 0), PXL_STATUS_OK, NULL);
    expect("a capacity of 8", pxl_session_set_cache_capacity(session, 8), PXL_STATUS_OK, NULL);
    for (int i = 0; i < 20; i++) {
        PxlParam scale = {.name = "scale", .ty = PXL_TYPE_FLOAT, .value = {(float)i + 0.25f}};
        PxlProgram *program = NULL;
        pxl_compile_generic(session, "p", PXL_LEVEL_O2, &scale, 1, NULL, &program);
        pxl_program_free(program);
    }
    pxl_session_cached_programs(session, &cached);
    expect("at most 8 kept", holds(cached == 8), PXL_STATUS_OK, NULL);
    expect("the capacity back to the default",
           pxl_session_set_cache_capacity(session, PXL_DEFAULT_CACHE_CAPACITY), PXL_STATUS_OK, NULL);
}

/* Light-loop bounds the VM cannot take are refused by the setter; a program the VM's verifier
 * refuses is a compile error with the reason, never PXL_STATUS_PANIC. */
static void bound_cases(PxlSession *session) {
    expect("a bound of 2097151", pxl_session_set_light_loop_bound(session, 2097151),
           PXL_STATUS_OUT_OF_RANGE, "above 65536");
    expect("a bound of 4194304", pxl_session_set_light_loop_bound(session, 4194304),
           PXL_STATUS_OUT_OF_RANGE, "above 65536");
    expect("a bound of UINT32_MAX", pxl_session_set_light_loop_bound(session, UINT32_MAX),
           PXL_STATUS_OUT_OF_RANGE, "most iterations");
    expect("the largest bound", pxl_session_set_light_loop_bound(session, PXL_MAX_LIGHT_LOOP_BOUND),
           PXL_STATUS_OK, NULL);
    PxlProgram *program = NULL;
    expect("lit at the largest bound",
           pxl_compile(session, "lit", PXL_LEVEL_O2, NULL, 0, NULL, &program), PXL_STATUS_OK, NULL);
    pxl_program_free(program);
    /* 1200 statements run up to 65537 x 61 times: more than the VM's cost bound. */
    static char text[64 * 1200];
    size_t at = (size_t)snprintf(text, sizeof text, "shader heavy() {\n");
    for (int i = 0; i < 1200; i++)
        at += (size_t)snprintf(text + at, sizeof text - at, "    C += C * %d.5;\n", i);
    snprintf(text + at, sizeof text - at,
             "}\nmaterial costly = each_light(while C.x < 1e30 max 60 do heavy());\n");
    expect("costly source", pxl_session_add_source(session, "costly.pxl", text), PXL_STATUS_OK,
           NULL);
    expect("a program the verifier refuses",
           pxl_compile(session, "costly", PXL_LEVEL_O0, NULL, 0, NULL, &program),
           PXL_STATUS_COMPILE_ERROR, "does not verify");
    expect("the bound back to the default",
           pxl_session_set_light_loop_bound(session, PXL_DEFAULT_LIGHT_LOOP_BOUND), PXL_STATUS_OK,
           NULL);
}

/* The host cases: every callback of the Rust Host trait, a NULL one refused by name, a host
 * compiled against an older, smaller PxlHost. */
static void host_cases(PxlSession *session) {
    expect("the header's version is the library's", holds(pxl_version() == PXL_VERSION),
           PXL_STATUS_OK, NULL);
    expect("host source",
           pxl_session_add_source(session, "host.pxl",
                                  "material lit = shadowed(lambert());\n"
                                  "material path = path_lambert();\n"
                                  "material drawn = sample_lights(4, lambert());\n"
                                  "material glow = emission();\n"
                                  "shader rad() { C += radiosity() + radiosity_indirect(); }\n"
                                  "material rad = rad();\n"),
           PXL_STATUS_OK, NULL);
    PxlProgram *lit = NULL, *path = NULL, *drawn = NULL, *glow = NULL, *rad = NULL;
    expect("compile lit", pxl_compile(session, "lit", PXL_LEVEL_O2, NULL, 0, NULL, &lit),
           PXL_STATUS_OK, NULL);
    expect("compile path", pxl_compile(session, "path", PXL_LEVEL_O2, NULL, 0, NULL, &path),
           PXL_STATUS_OK, NULL);
    expect("compile drawn", pxl_compile(session, "drawn", PXL_LEVEL_O2, NULL, 0, NULL, &drawn),
           PXL_STATUS_OK, NULL);
    expect("compile glow", pxl_compile(session, "glow", PXL_LEVEL_O0, NULL, 0, NULL, &glow),
           PXL_STATUS_OK, NULL);
    expect("compile rad", pxl_compile(session, "rad", PXL_LEVEL_O2, NULL, 0, NULL, &rad),
           PXL_STATUS_OK, NULL);

    int calls[C_COUNT] = {0};
    PxlHost all = every_callback(calls), host;
    float c[3];
    expect("a NULL host for a program that calls services", shade(lit, NULL, c),
           PXL_STATUS_MISSING_SERVICE, "`visible`");
    expect("check_host with a NULL host", pxl_program_check_host(lit, NULL),
           PXL_STATUS_MISSING_SERVICE, "PXL_SERVICE_VISIBLE");
    expect("check_host with every callback", pxl_program_check_host(lit, &all), PXL_STATUS_OK,
           NULL);
    expect("check_host of a NULL program", pxl_program_check_host(NULL, &all),
           PXL_STATUS_NULL_ARGUMENT, "program");
    host = all, host.struct_size = 0;
    expect("a host with struct_size 0", shade(lit, &host, c), PXL_STATUS_OUT_OF_RANGE,
           "struct_size");
    host = all, host.struct_size = offsetof(PxlHost, user_data);
    expect("a host too small for user_data", pxl_program_check_host(lit, &host),
           PXL_STATUS_OUT_OF_RANGE, "sizeof(PxlHost)");
    host = all, host.visible = NULL;
    expect("a host without visible", shade(lit, &host, c), PXL_STATUS_MISSING_SERVICE,
           "`visible` callback is NULL");
    host = all, host.light_count = NULL;
    expect("a host without light_count", shade(lit, &host, c), PXL_STATUS_MISSING_SERVICE,
           "`light_count`");
    expect("lit with every callback", shade(lit, &all, c), PXL_STATUS_OK, NULL);
    expect("lit is lit by the host's lights",
           holds(c[0] > 0.0f && calls[C_LIGHT_COUNT] > 0 && calls[C_VISIBLE] > 0), PXL_STATUS_OK,
           NULL);

    /* The path tracer asks the host's sampler and bounce, not a default. */
    host = all, host.bounce = NULL, host.sample = NULL;
    expect("a path tracer without bounce", shade(path, &host, c), PXL_STATUS_MISSING_SERVICE,
           "`bounce` (PXL_SERVICE_TRACE)");
    host = all, host.sample = NULL;
    expect("a path tracer without the sampler", shade(path, &host, c),
           PXL_STATUS_MISSING_SERVICE, "`sample` (PXL_SERVICE_SAMPLER)");
    expect("a path tracer with every callback", shade(path, &all, c), PXL_STATUS_OK, NULL);
    expect("the path tracer called sample and bounce",
           holds(calls[C_SAMPLE] > 0 && calls[C_BOUNCE] > 0), PXL_STATUS_OK, NULL);

    /* Lights drawn by importance: the host's light_pick. */
    host = all, host.light_pick = NULL;
    expect("light selection without light_pick", shade(drawn, &host, c),
           PXL_STATUS_MISSING_SERVICE, "`light_pick` (PXL_SERVICE_LIGHT_SELECTION)");
    expect("light selection with every callback", shade(drawn, &all, c), PXL_STATUS_OK, NULL);
    expect("the drawn lights light the point", holds(c[0] > 0.0f && calls[C_LIGHT_PICK] > 0),
           PXL_STATUS_OK, NULL);

    host = all, host.light_pdf = NULL;
    expect("emission without light_pdf", shade(glow, &host, c), PXL_STATUS_MISSING_SERVICE,
           "`light_pdf`");
    expect("emission with every callback", shade(glow, &all, c), PXL_STATUS_OK, NULL);

    host = all, host.radiosity_indirect = NULL;
    expect("radiosity without radiosity_indirect", shade(rad, &host, c),
           PXL_STATUS_MISSING_SERVICE, "`radiosity_indirect`");
    expect("radiosity with every callback", shade(rad, &all, c), PXL_STATUS_OK, NULL);
    expect("C is the two radiosity answers", holds(c[0] == 0.75f && c[2] == 0.75f),
           PXL_STATUS_OK, NULL);

    /* A host compiled against a PxlHost that ended after light_sample: what lies past its
     * struct_size is not read (here: callbacks that would count), so a program that needs it
     * is refused and one that does not runs. */
    int before = calls[C_BOUNCE];
    host = all, host.struct_size = offsetof(PxlHost, light_pick);
    expect("an older host runs what it has", shade(lit, &host, c), PXL_STATUS_OK, NULL);
    expect("an older host lacks bounce", shade(path, &host, c), PXL_STATUS_MISSING_SERVICE,
           "struct_size");
    expect("what lies past struct_size is not called", holds(calls[C_BOUNCE] == before),
           PXL_STATUS_OK, NULL);

    /* A renderer without lights says so in the facts: the program then calls none. */
    PxlProgram *unlit = NULL;
    PxlFacts no_lights = {.light_count = -1, .services = PXL_SERVICE_VISIBLE};
    expect("compile lit for a host without lights",
           pxl_compile(session, "lit", PXL_LEVEL_O2, NULL, 0, &no_lights, &unlit), PXL_STATUS_OK,
           NULL);
    expect("which then runs with no host", shade(unlit, NULL, c), PXL_STATUS_OK, NULL);

    PxlProgram *programs[] = {lit, path, drawn, glow, rad, unlit};
    for (size_t i = 0; i < sizeof programs / sizeof programs[0]; i++) pxl_program_free(programs[i]);
}

int main(void) {
    PxlSession *session = NULL;
    expect("a session", pxl_session_new(&session), PXL_STATUS_OK, NULL);
    expect("NULL out pointer", pxl_session_new(NULL), PXL_STATUS_NULL_ARGUMENT, "out");
    expect("NULL session", pxl_session_add_source(NULL, "a.pxl", "material m = lambert();"),
           PXL_STATUS_NULL_ARGUMENT, "session");
    expect("NULL text", pxl_session_add_source(session, "a.pxl", NULL),
           PXL_STATUS_NULL_ARGUMENT, "text");
    expect("a made-up handle", pxl_session_add_source((PxlSession *)(uintptr_t)0x12340,
                                                      "a.pxl", "material m = lambert();"),
           PXL_STATUS_INVALID_HANDLE, "not a live");
    expect("source with errors",
           pxl_session_add_source(session, "broken.pxl", "material m = lambert(;\n"),
           PXL_STATUS_SOURCE_ERROR, "broken.pxl:1:");
    expect("invalid UTF-8", pxl_session_add_source(session, "u.pxl", "material \xff = x;"),
           PXL_STATUS_INVALID_UTF8, "UTF-8");
    expect("good source",
           pxl_session_add_source(session, "good.pxl",
                                  "material m = shadowed(lambert());\n"
                                  "material e = emission();\n"
                                  "material p = checker(4.0) >> shadowed(lambert());\n"),
           PXL_STATUS_OK, NULL);

    PxlProgram *program = NULL, *other = NULL;
    expect("an unknown material", pxl_compile(session, "nope", PXL_LEVEL_O1, NULL, 0, NULL, &program),
           PXL_STATUS_COMPILE_ERROR, "nope");
    expect("a level out of range", pxl_compile(session, "m", 7, NULL, 0, NULL, &program),
           PXL_STATUS_OUT_OF_RANGE, "level");
    PxlParam unknown = {.name = "no_such_param", .ty = PXL_TYPE_FLOAT, .value = {1.0f}};
    expect("an unknown parameter", pxl_compile(session, "m", PXL_LEVEL_O2, &unknown, 1, NULL, &program),
           PXL_STATUS_COMPILE_ERROR, "no_such_param");
    PxlParam bad_type = {.name = "a", .ty = 99, .value = {1.0f}};
    expect("a parameter type out of range",
           pxl_compile(session, "m", PXL_LEVEL_O2, &bad_type, 1, NULL, &program),
           PXL_STATUS_OUT_OF_RANGE, "PxlType");
    expect("params NULL with a count", pxl_compile(session, "m", PXL_LEVEL_O2, NULL, 1, NULL, &program),
           PXL_STATUS_NULL_ARGUMENT, "params");
    PxlFacts facts = {.light_count = -5, .services = -1};
    expect("facts out of range", pxl_compile(session, "m", PXL_LEVEL_O2, NULL, 0, &facts, &program),
           PXL_STATUS_OUT_OF_RANGE, "light_count");
    expect("compile m", pxl_compile(session, "m", PXL_LEVEL_O2, NULL, 0, NULL, &program),
           PXL_STATUS_OK, NULL);
    expect("compile e", pxl_compile(session, "e", PXL_LEVEL_O0, NULL, 0, NULL, &other),
           PXL_STATUS_OK, NULL);
    expect("a session handle as a program", pxl_program_free((PxlProgram *)session),
           PXL_STATUS_INVALID_HANDLE, "session");

    size_t count = 0;
    expect("field count", pxl_program_field_count(program, &count), PXL_STATUS_OK, NULL);
    PxlField field;
    expect("a field index out of range", pxl_program_field(program, count, &field),
           PXL_STATUS_OUT_OF_RANGE, "field");

    PxlPacket *packet = NULL, *foreign = NULL;
    expect("a width that is none of the VM's", pxl_packet_new(program, 12, &packet),
           PXL_STATUS_OUT_OF_RANGE, "width");
    expect("a packet", pxl_packet_new(program, 16, &packet), PXL_STATUS_OK, NULL);
    expect("a packet of e", pxl_packet_new(other, 8, &foreign), PXL_STATUS_OK, NULL);
    float v[4] = {0.0f, 1.0f, 0.0f, 0.0f};
    expect("a lane out of range", pxl_packet_set(packet, "N", 16, v, 3), PXL_STATUS_OUT_OF_RANGE,
           "lane 16");
    expect("too few components", pxl_packet_set(packet, "N", 0, v, 2), PXL_STATUS_OUT_OF_RANGE,
           "components");
    expect("an unknown field", pxl_packet_set(packet, "nope", 0, v, 1), PXL_STATUS_NO_FIELD, "nope");
    expect("a misaligned pointer",
           pxl_packet_set(packet, "N", 0, (const float *)((const char *)v + 1), 3),
           PXL_STATUS_MISALIGNED, "aligned");
    expect("NULL values", pxl_packet_set_lanes(packet, "N", 0, NULL, 4), PXL_STATUS_NULL_ARGUMENT,
           "values");
    expect("a component out of range", pxl_packet_set_lanes(packet, "N", 3, v, 4),
           PXL_STATUS_OUT_OF_RANGE, "component");
    float many[65] = {0};
    expect("more lanes than the width", pxl_packet_set_lanes(packet, "N", 0, many, 65),
           PXL_STATUS_OUT_OF_RANGE, "lane");
    expect("a length past the width", pxl_packet_set_len(packet, 17), PXL_STATUS_OUT_OF_RANGE, "17");
    /* Counts no array can match are refused before the pointer is looked at (a slice of the
     * caller's count made first would be undefined behaviour; a debug build aborts). */
    expect("set_lanes with a count of SIZE_MAX", pxl_packet_set_lanes(packet, "N", 0, v, SIZE_MAX),
           PXL_STATUS_OUT_OF_RANGE, "more than the packet's 16 lanes");
    expect("set_lanes with NULL and SIZE_MAX", pxl_packet_set_lanes(packet, "N", 0, NULL, SIZE_MAX),
           PXL_STATUS_OUT_OF_RANGE, "count 18446744073709551615");
    expect("get_lanes with a count of SIZE_MAX", pxl_packet_get_lanes(packet, "N", 0, many, SIZE_MAX),
           PXL_STATUS_OUT_OF_RANGE, "more than the packet's 16 lanes");
    expect("set with a count of SIZE_MAX", pxl_packet_set(packet, "N", 0, v, SIZE_MAX),
           PXL_STATUS_OUT_OF_RANGE, "the 3 components a value has at most");
    expect("get with a count of SIZE_MAX", pxl_packet_get(packet, "N", 0, many, SIZE_MAX),
           PXL_STATUS_OUT_OF_RANGE, "count is 18446744073709551615");
    PxlProgram *unused = NULL;
    expect("compile with a parameter count of SIZE_MAX",
           pxl_compile(session, "m", PXL_LEVEL_O2, &unknown, SIZE_MAX, NULL, &unused),
           PXL_STATUS_OUT_OF_RANGE, "more than an array can hold");
    int calls[C_COUNT] = {0};
    PxlHost host = every_callback(calls);
    expect("a packet of another program", pxl_run(program, foreign, &host),
           PXL_STATUS_WRONG_PROGRAM, "`e`");
    expect("a run without the services it calls", pxl_run(program, packet, NULL),
           PXL_STATUS_MISSING_SERVICE, "`visible`");
    expect("a run with the host's services", pxl_run(program, packet, &host), PXL_STATUS_OK, NULL);
    float c[3];
    expect("C read back", pxl_packet_get(packet, "C", 0, c, 3), PXL_STATUS_OK, NULL);

    expect("free the packet", pxl_packet_free(packet), PXL_STATUS_OK, NULL);
    expect("a freed packet", pxl_packet_set_len(packet, 1), PXL_STATUS_INVALID_HANDLE, "not a live");
    expect("a packet freed twice", pxl_packet_free(packet), PXL_STATUS_INVALID_HANDLE, NULL);
    expect("free NULL", pxl_packet_free(NULL), PXL_STATUS_OK, NULL);
    expect("free the program", pxl_program_free(program), PXL_STATUS_OK, NULL);
    expect("a freed program", pxl_packet_new(program, 8, &packet), PXL_STATUS_INVALID_HANDLE,
           "not a live");
    /* The packet of e outlives e's handle. */
    expect("free e", pxl_program_free(other), PXL_STATUS_OK, NULL);
    expect("a packet whose program handle is freed", pxl_packet_set_len(foreign, 3), PXL_STATUS_OK,
           NULL);
    /* Parameter blocks. */
    PxlProgram *generic = NULL, *special = NULL;
    expect("a generic level out of range",
           pxl_compile_generic(session, "p", 4, NULL, 0, NULL, &generic), PXL_STATUS_OUT_OF_RANGE,
           "level");
    expect("a generic unknown material",
           pxl_compile_generic(session, "nope", PXL_LEVEL_O2, NULL, 0, NULL, &generic),
           PXL_STATUS_COMPILE_ERROR, "nope");
    expect("a generic NULL out", pxl_compile_generic(session, "p", PXL_LEVEL_O2, NULL, 0, NULL, NULL),
           PXL_STATUS_NULL_ARGUMENT, "out");
    expect("compile p generic",
           pxl_compile_generic(session, "p", PXL_LEVEL_O2, NULL, 0, NULL, &generic), PXL_STATUS_OK,
           NULL);
    expect("compile p specialized",
           pxl_compile(session, "p", PXL_LEVEL_O2, NULL, 0, NULL, &special), PXL_STATUS_OK, NULL);
    bool is_specialized = true;
    expect("is_specialized NULL out", pxl_program_is_specialized(generic, NULL),
           PXL_STATUS_NULL_ARGUMENT, "out");
    expect("is_specialized of a packet handle",
           pxl_program_is_specialized((const PxlProgram *)foreign, &is_specialized),
           PXL_STATUS_INVALID_HANDLE, "a packet");
    expect("is_specialized of a freed program", pxl_program_is_specialized(program, &is_specialized),
           PXL_STATUS_INVALID_HANDLE, "not a live");
    size_t slots = 0;
    expect("param slot count", pxl_program_param_slot_count(generic, &slots), PXL_STATUS_OK, NULL);
    PxlParamSlot slot;
    expect("a param slot index out of range", pxl_program_param_slot(generic, slots, &slot),
           PXL_STATUS_OUT_OF_RANGE, "run-time parameter");
    expect("a param slot of a specialized program", pxl_program_param_slot(special, 0, &slot),
           PXL_STATUS_OUT_OF_RANGE, "0 run-time parameters");
    expect("a param slot NULL out", pxl_program_param_slot(generic, 0, NULL),
           PXL_STATUS_NULL_ARGUMENT, "out");
    expect("param slot count NULL out", pxl_program_param_slot_count(generic, NULL),
           PXL_STATUS_NULL_ARGUMENT, "out");

    PxlPacket *gp = NULL, *sp = NULL;
    expect("a generic packet", pxl_packet_new(generic, 8, &gp), PXL_STATUS_OK, NULL);
    expect("a specialized packet", pxl_packet_new(special, 8, &sp), PXL_STATUS_OK, NULL);
    float red[4] = {0.9f, 0.1f, 0.1f, 0.0f};
    expect("set a parameter", pxl_packet_set_param(gp, "a", red, 3), PXL_STATUS_OK, NULL);
    expect("a parameter folded into a specialized program", pxl_packet_set_param(sp, "a", red, 3),
           PXL_STATUS_SPECIALIZED, "request a generic program");
    expect("get a parameter of a specialized program", pxl_packet_get_param(sp, "a", red, 3),
           PXL_STATUS_SPECIALIZED, "compiled specialized");
    expect("an unknown parameter", pxl_packet_set_param(gp, "nope", red, 1), PXL_STATUS_NO_PARAM,
           "nope");
    expect("an unknown parameter of a specialized program", pxl_packet_set_param(sp, "nope", red, 1),
           PXL_STATUS_NO_PARAM, "nope");
    expect("set_param with a count of SIZE_MAX", pxl_packet_set_param(gp, "a", red, SIZE_MAX),
           PXL_STATUS_OUT_OF_RANGE, "the 3 components a value has at most");
    expect("get_param with a count of SIZE_MAX", pxl_packet_get_param(gp, "a", red, SIZE_MAX),
           PXL_STATUS_OUT_OF_RANGE, "count is 18446744073709551615");
    expect("too few parameter components", pxl_packet_set_param(gp, "a", red, 2),
           PXL_STATUS_OUT_OF_RANGE, "3 components");
    expect("too many parameter components", pxl_packet_set_param(gp, "scale", red, 3),
           PXL_STATUS_OUT_OF_RANGE, "1 component)");
    expect("a NULL parameter name", pxl_packet_set_param(gp, NULL, red, 3),
           PXL_STATUS_NULL_ARGUMENT, "name");
    expect("NULL parameter values", pxl_packet_set_param(gp, "a", NULL, 3),
           PXL_STATUS_NULL_ARGUMENT, "value");
    expect("misaligned parameter values",
           pxl_packet_set_param(gp, "a", (const float *)((const char *)red + 1), 3),
           PXL_STATUS_MISALIGNED, "aligned");
    expect("a non-UTF-8 parameter name", pxl_packet_set_param(gp, "\xff", red, 1),
           PXL_STATUS_INVALID_UTF8, "UTF-8");
    expect("a parameter on a program handle", pxl_packet_set_param((PxlPacket *)generic, "a", red, 3),
           PXL_STATUS_INVALID_HANDLE, "a program");
    expect("a parameter on a made-up packet",
           pxl_packet_set_param((PxlPacket *)(uintptr_t)0x77770, "a", red, 3),
           PXL_STATUS_INVALID_HANDLE, "not a live");
    float back[3] = {0};
    expect("get a parameter with the wrong count", pxl_packet_get_param(gp, "a", back, 1),
           PXL_STATUS_OUT_OF_RANGE, "count is 1");
    expect("get a parameter into NULL", pxl_packet_get_param(gp, "a", NULL, 3),
           PXL_STATUS_NULL_ARGUMENT, "out");
    expect("clear keeps the value", pxl_packet_clear(gp), PXL_STATUS_OK, NULL);
    expect("get the parameter", pxl_packet_get_param(gp, "a", back, 3), PXL_STATUS_OK, NULL);
    expect("the value set reads back", back[0] == red[0] && back[1] == red[1] && back[2] == red[2]
                                           ? PXL_STATUS_OK : PXL_STATUS_PANIC,
           PXL_STATUS_OK, NULL);
    expect("a run with the value", pxl_run(generic, gp, &host), PXL_STATUS_OK, NULL);
    expect("reset a NULL packet", pxl_packet_reset_params(NULL), PXL_STATUS_NULL_ARGUMENT, "packet");
    expect("reset the parameters", pxl_packet_reset_params(gp), PXL_STATUS_OK, NULL);
    expect("get the reset parameter", pxl_packet_get_param(gp, "a", back, 3), PXL_STATUS_OK, NULL);
    expect("the reset value is the default", back[0] == 0.9f && back[1] == 0.9f && back[2] == 0.9f
                                                 ? PXL_STATUS_OK : PXL_STATUS_PANIC,
           PXL_STATUS_OK, NULL);
    expect("free the generic packet", pxl_packet_free(gp), PXL_STATUS_OK, NULL);
    expect("a parameter on a freed packet", pxl_packet_set_param(gp, "a", red, 3),
           PXL_STATUS_INVALID_HANDLE, "not a live");
    expect("reset a freed packet", pxl_packet_reset_params(gp), PXL_STATUS_INVALID_HANDLE,
           "not a live");
    expect("free the specialized packet", pxl_packet_free(sp), PXL_STATUS_OK, NULL);
    expect("free the generic program", pxl_program_free(generic), PXL_STATUS_OK, NULL);
    expect("slots of a freed program", pxl_program_param_slot_count(generic, &slots),
           PXL_STATUS_INVALID_HANDLE, "not a live");
    expect("free the specialized program", pxl_program_free(special), PXL_STATUS_OK, NULL);

    host_cases(session);
    light_count_cases(session);
    bound_cases(session);
    cache_cases(session);

    expect("free the packet of e", pxl_packet_free(foreign), PXL_STATUS_OK, NULL);
    expect("free the session", pxl_session_free(session), PXL_STATUS_OK, NULL);
    expect("a freed session", pxl_session_add_source(session, "a.pxl", "material z = lambert();"),
           PXL_STATUS_INVALID_HANDLE, "not a live");

    printf("%d passed, %d failed\n", passed, failed);
    return failed ? 1 : 0;
}
