# The benchmark harness: one executable, suites in bench/suite_*.c registered in bench/suites.h.
file(GLOB BENCH_SRCS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.c)
if(BENCH_SRCS)
  add_executable(bounce_bench ${BENCH_SRCS})
  target_link_libraries(bounce_bench PRIVATE bounce_lib)
  target_include_directories(bounce_bench PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
  target_compile_definitions(bounce_bench PRIVATE BOUNCE_SOURCE_DIR="${CMAKE_SOURCE_DIR}"
                                                  BOUNCE_SHARED_DATA_DIR="${BOUNCE_SHARED_DATA}")
  set_target_properties(bounce_bench PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR})
endif()
