#!/usr/bin/env bash
# The build is conventional (issue 9): `cmake --install` into a temporary prefix gives a bounce that renders, with
# its docs, built-in scenes and licences; a build with -DBOUNCE_VIEWER=OFF -DBUILD_TESTING=OFF -DBOUNCE_BENCH=OFF
# compiles (no GLFW anywhere) and its bounce renders and refuses `view` with one line; the bench then builds without
# the tests.
source "$(dirname "$0")/cli.sh" "$@"
SRC=$(cd "$(dirname "$0")/.." && pwd)
BUILD=$(dirname "$1") # the bounce binary sits at the top of its build folder
P="$T/prefix"
expect "cmake --install into a temporary prefix" 0 cmake --install "$BUILD" --prefix "$P"
check "bin/bounce installed" "[ -x '$P/bin/bounce' ]"
check "bin/bounce_bench installed" "[ -x '$P/bin/bounce_bench' ] || ! [ -e '$BUILD/bounce_bench' ]"
check "README and docs installed" "[ -f '$P/share/doc/bounce/README.md' ] && [ -f '$P/share/doc/bounce/conventions.md' ]"
check "built-in scenes installed" "[ -f '$P/share/bounce/scenes/cornell.gltf' ] && [ -f '$P/share/bounce/scenes/prt-object.gltf' ]"
check "licences of the compiled-in libraries installed" "[ -f '$P/share/doc/bounce/licenses/libtinygltf-dev.copyright' ] && [ -f '$P/share/doc/bounce/licenses/libstb-dev.copyright' ]"
# The installed binary, not the build tree's (under ASan the preloads cli.sh took away are passed on explicitly).
installed() { LD_PRELOAD="${BOUNCE_PRELOAD:-}" "$P/bin/bounce" "$@"; }
expect "the installed bounce renders a built-in scene" 0 installed render cornell --size 32x18 --out "$T/installed.exr"
check "its EXR and PNG exist" "[ -s '$T/installed.exr' ] && [ -s '$T/installed.png' ]"
expect "the installed bounce renders an installed scene file" 0 installed render "$P/share/bounce/scenes/prt-object.gltf" --size 32x18 --out "$T/installed-file.exr"

# A build without the viewer, tests or benchmarks (plain Release, no sanitizers: it checks the build, not the code).
NB="$T/noviewer"
expect "configure -DBOUNCE_VIEWER=OFF -DBUILD_TESTING=OFF -DBOUNCE_BENCH=OFF" 0 \
    cmake -S "$SRC" -B "$NB" -G Ninja -DCMAKE_BUILD_TYPE=Release -DBOUNCE_WERROR=ON -DBOUNCE_VIEWER=OFF -DBUILD_TESTING=OFF -DBOUNCE_BENCH=OFF
expect "build without the viewer" 0 cmake --build "$NB" -j "$(nproc)"
check "no test programs or bench were built" "! [ -e '$NB/tests/test_gpu' ] && ! [ -e '$NB/bounce_bench' ]"
check "nothing links GLFW" "! grep -q glfw '$NB/build.ninja'"
expect "the viewer-less bounce renders" 0 "$NB/bounce" render cornell --size 32x18 --out "$T/noviewer.exr"
expect_one_error "the viewer-less bounce refuses view" "$NB/bounce" view
grep -q 'built without the viewer' "$T/err"; check "and says why" "[ $? = 0 ]"
"$NB/bounce" --help | grep -q '^  view '; check "its --help does not list view" "[ $? != 0 ]"
# The bench without the tests: it links the test beds (tests/support), which must then still be built. The same
# folder reconfigured, so only the bench and the test beds compile.
expect "reconfigure with -DBOUNCE_BENCH=ON (tests still off)" 0 cmake -S "$SRC" -B "$NB" -DBOUNCE_BENCH=ON
expect "the bench builds without the tests" 0 cmake --build "$NB" -j "$(nproc)"
check "bounce_bench built, no test program" "[ -x '$NB/bounce_bench' ] && ! [ -e '$NB/tests/test_gpu' ]"
finish
