# Test beds that are no part of the product: the RSM CPU reference and its evaluation, Haar transport rows built on
# the CPU (haar_rows.c), a cache folder emptied (cache_dir.c), the glTF glossy brute-force twins (gltf_brute.c), linked by the tests and the benchmark harness, included as "support/<name>.h".
# (keep_loaded.c is the tests' preload, built in tests/.)
# Header-only (static inline): path_bed.h, rsm_render.h and prt_image.h, which CHECK (check.h's counters belong to
# each test's own translation unit), and path_gltf_twin.h, over the static inline shader headers.
add_library(bn_test_support STATIC rsm_eval.c rsm_reference.c haar_rows.c cache_dir.c gltf_brute.c)
target_include_directories(bn_test_support PUBLIC ${CMAKE_SOURCE_DIR}/tests)
target_link_libraries(bn_test_support PUBLIC bounce_lib)
