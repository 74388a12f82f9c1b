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
    expect("a run with the value", pxl_run(generic, gp, NULL), PXL_STATUS_OK, NULL);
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

    expect("free the packet of e", pxl_packet_free(foreign), PXL_STATUS_OK, NULL);
    expect("free the session", pxl_session_free(session), PXL_STATUS_OK, NULL);
    expect("a freed session", pxl_session_add_source(session, "a.pxl", "material z = lambert();"),
           PXL_STATUS_INVALID_HANDLE, "not a live");

    printf("%d passed, %d failed\n", passed, failed);
    return failed ? 1 : 0;
}
