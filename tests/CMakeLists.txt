# Every tests/test_<area>.c is one executable and one ctest; every tests/cli_<name>.sh is a ctest that drives
# the bounce binary. Exit code 77 = skipped (missing shared data, no Xvfb).
# GPU tests run on whatever device Vulkan offers (CI: lavapipe) with the validation layer on; any validation
# message fails them.
file(GLOB TEST_SRCS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/test_*.c)
# bn_test_support (the test beds, included as "support/<name>.h") comes from support/CMakeLists.txt.
set(TEST_ENV
  "BOUNCE_SHARED_DATA=${BOUNCE_SHARED_DATA}"
  "BOUNCE_VALIDATE=sync"
  "LSAN_OPTIONS=suppressions=${CMAKE_CURRENT_SOURCE_DIR}/lsan.supp:print_suppressions=0"
  "UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1")
# Under AddressSanitizer, LeakSanitizer checks every test and every bounce run at exit. The Vulkan loader
# unloads the driver and the validation layer at vkDestroyInstance, so their own leaks (synchronization validation
# leaves some) would show up at addresses of whatever was mapped there later and escape lsan.supp: a preloaded
# dlclose that does nothing (support/keep_loaded.c, built without sanitizers) keeps every library mapped, and
# lavapipe is preloaded as well. (Not the validation layer itself: it exports the vk* entry points, and preloaded it
# would capture GLFW's lookups.)
if(BOUNCE_SANITIZE MATCHES "address")
  add_library(bounce_keep_loaded SHARED ${CMAKE_CURRENT_SOURCE_DIR}/support/keep_loaded.c)
  set_target_properties(bounce_keep_loaded PROPERTIES COMPILE_OPTIONS "" LINK_OPTIONS "")
  set(PRELOAD $<TARGET_FILE:bounce_keep_loaded>)
  find_library(LVP_LIBRARY vulkan_lvp)
  if(LVP_LIBRARY)
    string(APPEND PRELOAD " ${LVP_LIBRARY}")
  endif()
  list(APPEND TEST_ENV "ASAN_OPTIONS=verify_asan_link_order=0:detect_leaks=1" "LD_PRELOAD=${PRELOAD}")
endif()
foreach(src ${TEST_SRCS})
  get_filename_component(name ${src} NAME_WE)
  add_executable(${name} ${src})
  target_link_libraries(${name} PRIVATE bounce_lib bn_test_support)
  target_include_directories(${name} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
  target_compile_definitions(${name} PRIVATE BOUNCE_SHARED_DATA_DIR="${BOUNCE_SHARED_DATA}"
                                             BOUNCE_TEST_TMP="${CMAKE_CURRENT_BINARY_DIR}/tmp")
  add_test(NAME ${name} COMMAND ${name})
  set_tests_properties(${name} PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 600 ENVIRONMENT "${TEST_ENV}")
endforeach()

# Tests with a part that needs ../shared/data run that part as a second ctest entry, NAME_shared (the program with
# the argument "shared"), which exits 77 when the data is absent: a missing part shows as skipped, never as passed.
foreach(name test_cubemap test_image test_prt_render test_rsm test_sh_gpu test_rsm_path test_rt test_rt_gpu test_gltf_pbr test_env_decompose)
  add_test(NAME ${name}_shared COMMAND ${name} shared)
  set_tests_properties(${name}_shared PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 600 ENVIRONMENT "${TEST_ENV}")
endforeach()
# test_path_gltf_shared (issue 13), the path tracer's glTF material on the shared PBR samples, is its own program
# (test_path_gltf_shared.c, from the glob above); it exits 77 when the samples are absent.

file(GLOB CLI_TESTS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/cli_*.sh)
if(NOT TARGET bounce_bench) # -DBOUNCE_BENCH=OFF
  list(FILTER CLI_TESTS EXCLUDE REGEX "/cli_bench\\.sh$")
endif()
foreach(script ${CLI_TESTS})
  get_filename_component(name ${script} NAME_WE)
  add_test(NAME ${name} COMMAND bash ${script} $<TARGET_FILE:bounce> ${CMAKE_CURRENT_BINARY_DIR}/tmp/${name})
  set_tests_properties(${name} PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 900 ENVIRONMENT "${TEST_ENV}")
endforeach()
file(MAKE_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR}/tmp)

# --- test_gltf_corpus_asan (scene module, issue 2) -------------------------------------------------------------------
# The glTF corpus test once more, with the loader, the tinygltf shim and the core compiled with AddressSanitizer and
# UndefinedBehaviorSanitizer inside an otherwise normal build, so every `ctest` runs the bad-glTF corpus sanitized.
# Built from sources (core + scene; image.h is used for its limits only) rather than from the bn_* libraries, which
# are not sanitized here. Skipped when the whole build is sanitized (BOUNCE_SANITIZE): test_gltf_corpus already is.
if(NOT BOUNCE_SANITIZE)
  file(GLOB GLTF_ASAN_SRCS CONFIGURE_DEPENDS ${CMAKE_SOURCE_DIR}/src/core/*.c ${CMAKE_SOURCE_DIR}/src/scene/*.c
       ${CMAKE_SOURCE_DIR}/src/scene/*.cpp)
  add_executable(test_gltf_corpus_asan ${CMAKE_CURRENT_SOURCE_DIR}/test_gltf_corpus.c ${GLTF_ASAN_SRCS})
  target_include_directories(test_gltf_corpus_asan PRIVATE ${CMAKE_SOURCE_DIR}/src ${CMAKE_CURRENT_SOURCE_DIR})
  target_compile_options(test_gltf_corpus_asan PRIVATE -fsanitize=address,undefined -fno-sanitize-recover=undefined
                         -fno-omit-frame-pointer)
  target_link_options(test_gltf_corpus_asan PRIVATE -fsanitize=address,undefined)
  target_link_libraries(test_gltf_corpus_asan PRIVATE TinyGLTF::TinyGLTF PkgConfig::STB ZLIB::ZLIB Threads::Threads m)
  target_compile_definitions(test_gltf_corpus_asan PRIVATE BOUNCE_SHARED_DATA_DIR="${BOUNCE_SHARED_DATA}"
                                                           BOUNCE_TEST_TMP="${CMAKE_CURRENT_BINARY_DIR}/tmp")
  add_test(NAME test_gltf_corpus_asan COMMAND test_gltf_corpus_asan)
  set_tests_properties(test_gltf_corpus_asan PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 600 ENVIRONMENT "${TEST_ENV}")
endif()
add_subdirectory(fuzz)

# test_path_target's heavy-tailed case (issue 12): --strategy bsdf under a sun-lit sky, where the rounds must stop at
# the cap and say so, the predictor still agreeing with the achieved error.
add_test(NAME test_path_target_bsdf_sun COMMAND test_path_target)
set_tests_properties(test_path_target_bsdf_sun PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 600
                     ENVIRONMENT "${TEST_ENV};PATH_TARGET_CASE=bsdf-sun")

# test_rsm_flux (issue 14, flux importance sampling): its near-ceiling check on the shared box as a second entry.
add_test(NAME test_rsm_flux_shared COMMAND test_rsm_flux shared)
set_tests_properties(test_rsm_flux_shared PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 600 ENVIRONMENT "${TEST_ENV}")

# test_rt_wide (issue 15, the 4-wide occlusion walk): the shared models as a second entry.
add_test(NAME test_rt_wide_shared COMMAND test_rt_wide shared)
set_tests_properties(test_rt_wide_shared PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 600 ENVIRONMENT "${TEST_ENV}")
# test_brdf_aniso and test_raster_aniso_shared (issue 13, KHR_materials_anisotropy in raster) come from the glob
# above; test_raster_aniso_shared exits 77 when ../shared is absent.
# test_prt_gltf_shared (issue 13, PRT glossy transport of the glTF BRDF on EnvironmentTest): a 13,794-vertex CPU bake
# (47 s in a Release build on the loaded 2-core machine, several times that under ASan) and 33 path-traced spheres.
set_tests_properties(test_prt_gltf_shared PROPERTIES TIMEOUT 2400)
# test_rsm_vis (issue 14, indirect visibility): the march costs K steps per gathered texel; under ASan on a shared
# 2-core machine the program took 7 minutes, more than the default 600 s leaves room for.
set_tests_properties(test_rsm_vis PROPERTIES TIMEOUT 1500)
# test_rsm_temporal (issue 14, the filter relaxing with the history): 64 + 32 + 32 accumulated frames and the move;
# 5 minutes under ASan on the loaded 2-core machine, too close to the default 600 s.
set_tests_properties(test_rsm_temporal PROPERTIES TIMEOUT 1500)
# cli_bench (every suite's smoke run) took 889 s of the default 900 s under ASan on the loaded 2-core machine
# (2026-12-25, after the roofline's bake rows and the rsm_target suite were added).
if(TARGET bounce_bench)
  set_tests_properties(cli_bench PROPERTIES TIMEOUT 1800)
endif()
# test_prt_gltf_aniso (issue 13, anisotropic PRT glossy transport of the glTF BRDF) comes from the glob above; it needs
# no shared data (the AnisotropyRotationTest numbers in docs/prt.md were measured with the bounce binary).
