# Fuzz targets (tests/fuzz/README.md). Each target is one source with LLVMFuzzerTestOneInput():
#   fuzz_gltf       scene_load on .gltf / .glb bytes
#   fuzz_exr        image_load on .exr bytes     (fuzz_image.c)
#   fuzz_hdr        image_load on .hdr bytes     (fuzz_image.c)
#   fuzz_prt_cache  prt_cache_validate / prt_cache_read_any, checksums as given and recomputed
#   fuzz_prt_part   prt_part_read (sharded bakes' part files), checksums as given and recomputed
#   fuzz_prt_haar_cache  prt_haar_cache_validate / prt_haar_cache_read (the Haar transport cache), the same way
# BOUNCE_FUZZ=ON (clang only; `make fuzz`): libFuzzer binaries, the whole build instrumented (top-level
# CMakeLists.txt). Otherwise: the same sources with replay_main.c, and one ctest per target that replays
# tests/fuzz/regress/<target>/ (the inputs fuzzing found, plus the seeds the project made), so every `make test`
# runs them (under ASan + UBSan in CI).
set(FUZZ_TARGETS fuzz_gltf fuzz_exr fuzz_hdr fuzz_prt_cache fuzz_prt_part fuzz_prt_haar_cache)
set(FUZZ_SRC_fuzz_gltf fuzz_gltf.c)
set(FUZZ_SRC_fuzz_exr fuzz_image.c)
set(FUZZ_SRC_fuzz_hdr fuzz_image.c)
set(FUZZ_SRC_fuzz_prt_cache fuzz_prt_cache.c)
set(FUZZ_SRC_fuzz_prt_part fuzz_prt_part.c)
set(FUZZ_SRC_fuzz_prt_haar_cache fuzz_prt_haar_cache.c)
set(FUZZ_LIBS_fuzz_gltf bn_scene bn_core)
set(FUZZ_LIBS_fuzz_exr bn_image bn_core)
set(FUZZ_LIBS_fuzz_hdr bn_image bn_core)
set(FUZZ_LIBS_fuzz_prt_cache bn_prt bn_scene bn_core)
set(FUZZ_LIBS_fuzz_prt_part bn_prt bn_scene bn_core)
set(FUZZ_LIBS_fuzz_prt_haar_cache bn_prt bn_scene bn_core)

add_custom_target(fuzz_targets)
foreach(t ${FUZZ_TARGETS})
  if(BOUNCE_FUZZ)
    add_executable(${t} ${FUZZ_SRC_${t}})
    target_link_options(${t} PRIVATE -fsanitize=fuzzer)
  else()
    add_executable(${t} ${FUZZ_SRC_${t}} replay_main.c)
  endif()
  target_link_libraries(${t} PRIVATE ${FUZZ_LIBS_${t}})
  target_include_directories(${t} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
  add_dependencies(fuzz_targets ${t})
  if(NOT BOUNCE_FUZZ)
    string(REPLACE "fuzz_" "" area ${t})
    add_test(NAME fuzz_regress_${area} COMMAND ${t} ${CMAKE_CURRENT_SOURCE_DIR}/regress/${area})
    set(env ${TEST_ENV} "TMPDIR=${CMAKE_BINARY_DIR}/tests/tmp")
    if(BOUNCE_SANITIZE MATCHES "address")
      # A single allocation above 3 GiB aborts: a small file must not make a reader allocate what the largest
      # image it may declare needs (exr/huge-no-chunks.exr did). Later entries override TEST_ENV's ASAN_OPTIONS.
      list(APPEND env "ASAN_OPTIONS=verify_asan_link_order=0:detect_leaks=1:max_allocation_size_mb=3072")
    endif()
    set_tests_properties(fuzz_regress_${area} PROPERTIES TIMEOUT 300 ENVIRONMENT "${env}")
  endif()
endforeach()
target_compile_definitions(fuzz_exr PRIVATE FUZZ_SUFFIX=".exr")
target_compile_definitions(fuzz_hdr PRIVATE FUZZ_SUFFIX=".hdr")

# The seed maker of the PRT cache corpus (make_prt_seed.c); not a test.
if(NOT BOUNCE_FUZZ)
  add_executable(make_prt_seed make_prt_seed.c)
  target_link_libraries(make_prt_seed PRIVATE bn_prt bn_scene bn_core)
endif()
