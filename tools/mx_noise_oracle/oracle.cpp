// Prints MaterialX's noise functions on a fixed set of cases, one per line:
//   NAME INPUTS... = OUTPUTS...
// floats with 9 significant digits (they read back as the same f32), integers as integers.
// vm/tests/mx_noise.rs reads the table and compares poxel's kernels with it bit for bit.
#include <cstdio>
#include "glsl.hpp"
#include "mx_noise.hpp"

static void f(float x) { std::printf(" %.9g", x); }
static void i(int x) { std::printf(" %d", x); }
static void eq() { std::printf(" ="); }
static void end() { std::printf("\n"); }

// Coordinates: lattice points and their neighbours, negatives, large values, and a
// deterministic spread over [-40, 40).
static float coords[48];
static void make_coords() {
    const float fixed[] = {0.0f, 1.0f, -1.0f, 0.5f, -0.5f, 0.999999f, -1e-6f, 2.25f, -3.75f,
                           1000.3f, -12345.678f, 65536.5f, 7.0f, 0.3333333f, -0.1f, 3.5e5f};
    int n = sizeof fixed / sizeof fixed[0];
    for (int k = 0; k < n; ++k) coords[k] = fixed[k];
    uint s = 12345u;
    for (int k = n; k < 48; ++k) {
        s = s * 1664525u + 1013904223u;
        coords[k] = float(s >> 8) / 16777216.0f * 80.0f - 40.0f;
    }
}
static float c(int k) { return coords[k % 48]; }
// The spread only: fractal octaves multiply the position, and beyond 2^31 GLSL's int(floor(x))
// is undefined.
static float r(int k) { return coords[16 + k % 32]; }

int main() {
    make_coords();
    for (int k = 0; k < 48; ++k) {
        vec2 p2(c(k), c(k * 7 + 3));
        vec3 p3(c(k), c(k * 7 + 3), c(k * 11 + 5));
        std::printf("perlin2"); f(p2.x); f(p2.y); eq(); f(mx_perlin_noise_float(p2)); end();
        std::printf("perlin3"); f(p3.x); f(p3.y); f(p3.z); eq(); f(mx_perlin_noise_float(p3)); end();
        vec3 v = mx_perlin_noise_vec3(p2);
        std::printf("perlin3_2"); f(p2.x); f(p2.y); eq(); f(v.x); f(v.y); f(v.z); end();
        v = mx_perlin_noise_vec3(p3);
        std::printf("perlin3_3"); f(p3.x); f(p3.y); f(p3.z); eq(); f(v.x); f(v.y); f(v.z); end();
        std::printf("cell1"); f(p3.x); eq(); f(mx_cell_noise_float(p3.x)); end();
        std::printf("cell2"); f(p2.x); f(p2.y); eq(); f(mx_cell_noise_float(p2)); end();
        std::printf("cell3"); f(p3.x); f(p3.y); f(p3.z); eq(); f(mx_cell_noise_float(p3)); end();
    }
    struct { int octaves; float lacunarity, diminish; } fractal[] = {
        {3, 2.0f, 0.5f}, {1, 2.0f, 0.5f}, {0, 2.0f, 0.5f}, {6, 2.17f, 0.43f},
        {8, 1.5f, 0.8f}, {16, 2.0f, 0.5f}, {2, -1.3f, 1.7f}};
    for (auto fr : fractal) {
        for (int k = 0; k < 12; ++k) {
            vec2 p2(r(k * 3 + 1), r(k * 5 + 2));
            vec3 p3(r(k * 3 + 1), r(k * 5 + 2), r(k * 13 + 7));
            int o = fr.octaves;
            float l = fr.lacunarity, d = fr.diminish;
            std::printf("fractal2"); f(p2.x); f(p2.y); i(o); f(l); f(d); eq();
            f(mx_fractal2d_noise_float(p2, o, l, d)); end();
            std::printf("fractal3"); f(p3.x); f(p3.y); f(p3.z); i(o); f(l); f(d); eq();
            f(mx_fractal3d_noise_float(p3, o, l, d)); end();
            vec3 v = mx_fractal2d_noise_vec3(p2, o, l, d);
            std::printf("fractal3_2"); f(p2.x); f(p2.y); i(o); f(l); f(d); eq();
            f(v.x); f(v.y); f(v.z); end();
            v = mx_fractal3d_noise_vec3(p3, o, l, d);
            std::printf("fractal3_3"); f(p3.x); f(p3.y); f(p3.z); i(o); f(l); f(d); eq();
            f(v.x); f(v.y); f(v.z); end();
            vec2 w = mx_fractal2d_noise_vec2(p2, o, l, d);
            std::printf("fractal2_2"); f(p2.x); f(p2.y); i(o); f(l); f(d); eq(); f(w.x); f(w.y); end();
            w = mx_fractal3d_noise_vec2(p3, o, l, d);
            std::printf("fractal2_3"); f(p3.x); f(p3.y); f(p3.z); i(o); f(l); f(d); eq();
            f(w.x); f(w.y); end();
        }
    }
    const float jitters[] = {1.0f, 0.5f, 0.0f, 1.3f};
    for (float j : jitters) {
        for (int style = 0; style < 2; ++style) {
            for (int metric = 0; metric < 4; ++metric) {
                for (int k = 0; k < 6; ++k) {
                    vec2 p2(c(k * 5 + 3), c(k * 3 + 8));
                    vec3 p3(c(k * 5 + 3), c(k * 3 + 8), c(k * 17 + 9));
                    std::printf("worley1_2"); f(p2.x); f(p2.y); f(j); i(style); i(metric); eq();
                    f(mx_worley_noise_float(p2, j, style, metric)); end();
                    vec2 w = mx_worley_noise_vec2(p2, j, style, metric);
                    std::printf("worley2_2"); f(p2.x); f(p2.y); f(j); i(style); i(metric); eq();
                    f(w.x); f(w.y); end();
                    vec3 v = mx_worley_noise_vec3(p2, j, style, metric);
                    std::printf("worley3_2"); f(p2.x); f(p2.y); f(j); i(style); i(metric); eq();
                    f(v.x); f(v.y); f(v.z); end();
                    std::printf("worley1_3"); f(p3.x); f(p3.y); f(p3.z); f(j); i(style); i(metric);
                    eq(); f(mx_worley_noise_float(p3, j, style, metric)); end();
                    w = mx_worley_noise_vec2(p3, j, style, metric);
                    std::printf("worley2_3"); f(p3.x); f(p3.y); f(p3.z); f(j); i(style); i(metric);
                    eq(); f(w.x); f(w.y); end();
                    v = mx_worley_noise_vec3(p3, j, style, metric);
                    std::printf("worley3_3"); f(p3.x); f(p3.y); f(p3.z); f(j); i(style); i(metric);
                    eq(); f(v.x); f(v.y); f(v.z); end();
                }
            }
        }
    }
    return 0;
}
