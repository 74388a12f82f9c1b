// The few GLSL types and functions MaterialX's `mx_noise.glsl` uses, in C++, so that the
// library compiles unchanged (after `run.sh` turns `out`/`inout` parameters into references
// and gives float literals their `f`). Every operation is one f32 operation, as in GLSL.
#pragma once
#include <cmath>

using std::abs;
using std::floor;
using std::sqrt;
typedef unsigned int uint;

inline float max(float a, float b) { return a < b ? b : a; }

struct uvec3 {
    uint x, y, z;
};

struct vec2 {
    float x, y;
    vec2() : x(0), y(0) {}
    vec2(float a, float b) : x(a), y(b) {}
    vec2& operator+=(vec2 o) { x += o.x; y += o.y; return *this; }
    vec2& operator+=(float s) { x += s; y += s; return *this; }
    vec2& operator-=(float s) { x -= s; y -= s; return *this; }
    vec2& operator*=(float s) { x *= s; y *= s; return *this; }
};
inline vec2 operator+(vec2 a, vec2 b) { return vec2(a.x + b.x, a.y + b.y); }
inline vec2 operator-(vec2 a, vec2 b) { return vec2(a.x - b.x, a.y - b.y); }
inline vec2 operator*(vec2 a, float s) { return vec2(a.x * s, a.y * s); }
inline vec2 operator*(float s, vec2 a) { return vec2(s * a.x, s * a.y); }
inline float dot(vec2 a, vec2 b) { return a.x * b.x + a.y * b.y; }
inline vec2 sqrt(vec2 a) { return vec2(sqrt(a.x), sqrt(a.y)); }

struct vec3 {
    float x, y, z;
    vec3() : x(0), y(0), z(0) {}
    explicit vec3(float a) : x(a), y(a), z(a) {}
    vec3(float a, float b, float c) : x(a), y(b), z(c) {}
    vec3& operator+=(vec3 o) { x += o.x; y += o.y; z += o.z; return *this; }
    vec3& operator+=(float s) { x += s; y += s; z += s; return *this; }
    vec3& operator-=(float s) { x -= s; y -= s; z -= s; return *this; }
    vec3& operator*=(float s) { x *= s; y *= s; z *= s; return *this; }
};
inline vec3 operator+(vec3 a, vec3 b) { return vec3(a.x + b.x, a.y + b.y, a.z + b.z); }
inline vec3 operator-(vec3 a, vec3 b) { return vec3(a.x - b.x, a.y - b.y, a.z - b.z); }
inline vec3 operator*(vec3 a, float s) { return vec3(a.x * s, a.y * s, a.z * s); }
inline vec3 operator*(float s, vec3 a) { return vec3(s * a.x, s * a.y, s * a.z); }
inline float dot(vec3 a, vec3 b) { return a.x * b.x + a.y * b.y + a.z * b.z; }
inline vec3 sqrt(vec3 a) { return vec3(sqrt(a.x), sqrt(a.y), sqrt(a.z)); }

struct vec4 {
    float x, y, z, w;
    vec4(vec3 v, float f) : x(v.x), y(v.y), z(v.z), w(f) {}
};
