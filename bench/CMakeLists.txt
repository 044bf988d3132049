find_package(benchmark QUIET)
if(NOT benchmark_FOUND)
  message(STATUS "Google Benchmark not found: bench/ skipped")
  return()
endif()
file(GLOB BENCH_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/bench_*.cpp)
foreach(src ${BENCH_SOURCES})
  get_filename_component(name ${src} NAME_WE)
  add_executable(${name} ${src})
  target_link_libraries(${name} PRIVATE contact_core benchmark::benchmark_main)
  target_compile_options(${name} PRIVATE ${CONTACT_WARNINGS})
  target_compile_definitions(${name} PRIVATE CONTACT_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
endforeach()
# The daemon's benchmarks run the whole pipeline on synthetic joint states.
target_link_libraries(bench_daemon PRIVATE contactd_testing)
target_link_libraries(bench_daemon_latency PRIVATE contactd_testing)
# The bare LCM echo that bench_latency.sh measures beside contactd.
add_executable(lcm_echo lcm_echo.cpp)
target_link_libraries(lcm_echo PRIVATE contactd_lib)
target_compile_options(lcm_echo PRIVATE ${CONTACT_WARNINGS})

# The benchmarks' command lines (tests/bench): registered here, where the
# benchmarks are built (the sanitizer build has them off).
if(CONTACT_PYTHON AND CONTACT_BUILD_TESTS)
  add_test(NAME bench_cli
    COMMAND ${CONTACT_PYTHON} -m pytest -q -p no:cacheprovider ${PROJECT_SOURCE_DIR}/tests/bench)
  set_tests_properties(bench_cli PROPERTIES
    LABELS python TIMEOUT 300
    ENVIRONMENT "CONTACT_BUILD_DIR=${CMAKE_BINARY_DIR}")
endif()
