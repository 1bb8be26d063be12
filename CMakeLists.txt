# bounce: real-time global illumination (PRT + RSM) in C on Vulkan.
cmake_minimum_required(VERSION 3.25)
project(bounce VERSION 0.1.0 LANGUAGES C CXX)

set(CMAKE_C_STANDARD 17)
set(CMAKE_C_STANDARD_REQUIRED ON)
set(CMAKE_C_EXTENSIONS ON)          # gnu17: M_PI, clock_gettime, mkstemp without feature macros
set(CMAKE_CXX_STANDARD 17)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE RelWithDebInfo CACHE STRING "" FORCE)
endif()

option(BOUNCE_WERROR "Treat warnings as errors" OFF)
set(BOUNCE_SANITIZE "" CACHE STRING "Sanitizers for the whole build, e.g. address,undefined")
option(BOUNCE_VIEWER "Build the GLFW viewer into the bounce executable" ON)
option(BOUNCE_BENCH "Build the benchmark harness (bounce_bench)" ON)
include(GNUInstallDirs)
# libFuzzer build (`make fuzz`, tests/fuzz/README.md): clang only; everything instrumented for coverage and built
# with AddressSanitizer + UBSan; the fuzz targets become libFuzzer binaries.
option(BOUNCE_FUZZ "Build tests/fuzz targets as libFuzzer binaries (clang)" OFF)

add_compile_options(-Wall -Wextra -Wno-unused-parameter -Wno-missing-field-initializers)
if(BOUNCE_WERROR)
  add_compile_options(-Werror)
endif()
if(BOUNCE_FUZZ)
  if(NOT CMAKE_C_COMPILER_ID STREQUAL "Clang" OR NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
    message(FATAL_ERROR "BOUNCE_FUZZ needs clang: configure with CC=clang CXX=clang++ in a fresh build folder")
  endif()
  add_compile_options(-fsanitize=fuzzer-no-link,address,undefined -fno-sanitize-recover=undefined -fno-omit-frame-pointer)
  add_link_options(-fsanitize=address,undefined)
elseif(BOUNCE_SANITIZE)
  add_compile_options(-fsanitize=${BOUNCE_SANITIZE} -fno-omit-frame-pointer -fno-sanitize-recover=undefined)
  add_link_options(-fsanitize=${BOUNCE_SANITIZE})
endif()

find_package(Vulkan 1.3 REQUIRED COMPONENTS glslangValidator)
find_package(OpenEXR 3.1 CONFIG REQUIRED)
find_package(TinyGLTF CONFIG REQUIRED)
find_package(ZLIB REQUIRED)
find_package(Threads REQUIRED)
find_package(PkgConfig REQUIRED)
pkg_check_modules(STB REQUIRED IMPORTED_TARGET stb)
if(BOUNCE_VIEWER)
  find_package(glfw3 3.3 REQUIRED)
endif()

# Where the third-party test data lives (beside the checkout); tests skip when it is absent.
set(BOUNCE_SHARED_DATA "${CMAKE_SOURCE_DIR}/../shared/data" CACHE PATH "Third-party test data")

add_subdirectory(shaders)
add_subdirectory(src)

# BUILD_TESTING (CTest's option, default ON): the test programs and the ctest entries.
include(CTest)
# The test beds (tests/support: the RSM CPU reference and its evaluation), no part of the product: linked by the
# tests and by the benchmark harness, so built when either is.
if(BUILD_TESTING OR BOUNCE_BENCH)
  add_subdirectory(tests/support)
endif()
if(BOUNCE_BENCH)
  add_subdirectory(bench)
endif()
if(BUILD_TESTING)
  add_subdirectory(tests)
endif()

# --- install: `cmake --install BUILD --prefix PREFIX` (or `make install PREFIX=...`) ---------------------------------
# bin/bounce (+ bin/bounce_bench), the built-in scenes as glTF files, the documentation, and the licences of the
# libraries compiled into the binaries (tinygltf with its bundled nlohmann json, stb; from Debian's copyright files).
install(DIRECTORY docs/ DESTINATION ${CMAKE_INSTALL_DOCDIR})
install(FILES README.md DESTINATION ${CMAKE_INSTALL_DOCDIR})
install(DIRECTORY scenes/ DESTINATION ${CMAKE_INSTALL_DATADIR}/bounce/scenes)
foreach(pkg libtinygltf-dev libstb-dev)
  if(EXISTS /usr/share/doc/${pkg}/copyright)
    install(FILES /usr/share/doc/${pkg}/copyright DESTINATION ${CMAKE_INSTALL_DOCDIR}/licenses RENAME ${pkg}.copyright)
  endif()
endforeach()
