#!/bin/sh
# Regenerates vm/tests/data/mx_noise_oracle.txt: MaterialX's own noise library
# (genglsl/lib/mx_noise.glsl of MaterialX 1.39.5, `pip install materialx==1.39.5`) compiled as
# C++ with gcc (f32 arithmetic, no FMA contraction) and run on the cases of oracle.cpp.
#
#   tools/mx_noise_oracle/run.sh [path/to/mx_noise.glsl]
set -eu
here=$(cd "$(dirname "$0")" && pwd)
glsl=${1:-/tmp/mx/lib/python3.11/site-packages/MaterialX/libraries/stdlib/genglsl/lib/mx_noise.glsl}
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
# GLSL to C++: `out T x` / `inout T x` parameters become `T& x`; float literals get their `f`
# (GLSL's `1.0` is a float, C++'s a double).
sed -E \
    -e 's/\b(in)?out ([A-Za-z0-9_]+) /\2\& /g' \
    -e 's/([0-9]+\.[0-9]+)([^0-9fe]|$)/\1f\2/g' \
    "$glsl" > "$work/mx_noise.hpp"
g++ -std=c++17 -O1 -ffp-contract=off -fno-fast-math -I"$here" -I"$work" \
    -o "$work/oracle" "$here/oracle.cpp"
"$work/oracle" > "$here/../../vm/tests/data/mx_noise_oracle.txt"
echo "wrote vm/tests/data/mx_noise_oracle.txt ($(wc -l < "$here/../../vm/tests/data/mx_noise_oracle.txt") lines)"
