/*
 * Bad input through the C API: every case must give its status and a message, never a crash.
 * Prints one line per case and "N passed, M failed"; exits 1 if any failed.
 * Built and run by capi/tests/c_example.rs and .ci/run.
 */
#include "poxel.h"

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
                                  "material e = emission();\n"),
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
    expect("a packet of another program", pxl_run(program, foreign, NULL), PXL_STATUS_WRONG_PROGRAM,
           "`e`");
    expect("a run with an empty scene", pxl_run(program, packet, NULL), PXL_STATUS_OK, NULL);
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
    expect("free the packet of e", pxl_packet_free(foreign), PXL_STATUS_OK, NULL);
    expect("free the session", pxl_session_free(session), PXL_STATUS_OK, NULL);
    expect("a freed session", pxl_session_add_source(session, "a.pxl", "material z = lambert();"),
           PXL_STATUS_INVALID_HANDLE, "not a live");

    printf("%d passed, %d failed\n", passed, failed);
    return failed ? 1 : 0;
}
