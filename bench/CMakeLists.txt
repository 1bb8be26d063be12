# The benchmark harness: one executable, suites in bench/suite_*.c registered in bench/suites.h.
file(GLOB BENCH_SRCS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.c)
if(BENCH_SRCS)
  add_executable(bounce_bench ${BENCH_SRCS})
  target_link_libraries(bounce_bench PRIVATE bounce_lib bn_test_support) # tests/support: the RSM reference
  target_include_directories(bounce_bench PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
  target_compile_definitions(bounce_bench PRIVATE BOUNCE_SOURCE_DIR="${CMAKE_SOURCE_DIR}"
                                                  BOUNCE_SHARED_DATA_DIR="${BOUNCE_SHARED_DATA}")
  set_target_properties(bounce_bench PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR})
  install(TARGETS bounce_bench RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
endif()

# --- optional: Intel Embree 3 (Debian libembree-dev) for the "rt" suite's same-run comparison (issue 4) -------------
# Only when the package is present; it is not a dependency of bounce (not in the Makefile's package list).
if(TARGET bounce_bench)
  find_package(embree 3 CONFIG QUIET)
  if(embree_FOUND)
    target_link_libraries(bounce_bench PRIVATE embree)
    target_compile_definitions(bounce_bench PRIVATE BOUNCE_HAVE_EMBREE=1)
    message(STATUS "bounce_bench: Embree ${embree_VERSION} found, suite rt compares against it")
  endif()
endif()

# The select suite runs render's model choice (the ray ladder, issue 12), which lives with the app but uses only the
# core library (passes, prt): compiled in here rather than linking bn_app (the viewer's GLFW).
if(TARGET bounce_bench)
  target_sources(bounce_bench PRIVATE ${CMAKE_SOURCE_DIR}/src/app/prt_model.c)
endif()
