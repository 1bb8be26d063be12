# Every tests/test_<area>.c is one executable and one ctest; every tests/cli_<name>.sh is a ctest that drives
# the bounce binary. Exit code 77 = skipped (missing shared data, no Xvfb).
# GPU tests run on whatever device Vulkan offers (CI: lavapipe) with the validation layer on; any validation
# message fails them.
file(GLOB TEST_SRCS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/test_*.c)
set(TEST_ENV
  "BOUNCE_SHARED_DATA=${BOUNCE_SHARED_DATA}"
  "BOUNCE_VALIDATE=1"
  "LSAN_OPTIONS=suppressions=${CMAKE_CURRENT_SOURCE_DIR}/lsan.supp:print_suppressions=0"
  "UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1")
foreach(src ${TEST_SRCS})
  get_filename_component(name ${src} NAME_WE)
  add_executable(${name} ${src})
  target_link_libraries(${name} PRIVATE bounce_lib)
  target_include_directories(${name} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
  target_compile_definitions(${name} PRIVATE BOUNCE_SHARED_DATA_DIR="${BOUNCE_SHARED_DATA}"
                                             BOUNCE_TEST_TMP="${CMAKE_CURRENT_BINARY_DIR}/tmp")
  add_test(NAME ${name} COMMAND ${name})
  set_tests_properties(${name} PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 600 ENVIRONMENT "${TEST_ENV}")
endforeach()

file(GLOB CLI_TESTS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/cli_*.sh)
foreach(script ${CLI_TESTS})
  get_filename_component(name ${script} NAME_WE)
  add_test(NAME ${name} COMMAND bash ${script} $<TARGET_FILE:bounce> ${CMAKE_CURRENT_BINARY_DIR}/tmp/${name})
  set_tests_properties(${name} PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 900 ENVIRONMENT "${TEST_ENV}")
endforeach()
file(MAKE_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR}/tmp)
