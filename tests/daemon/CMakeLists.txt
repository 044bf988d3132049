# Tests of contactd (daemon/): the pipeline, replay, memq and udpm
# integration, malloc freedom, configuration errors, and the fuzz corpus.
include(GoogleTest)

# Zero heap allocations on the live path: its own executable, because it
# replaces malloc and operator new for the whole process.
add_executable(daemon_malloc_test test_pipeline_malloc.cpp)
target_link_libraries(daemon_malloc_test PRIVATE contactd_testing GTest::gtest_main)
target_compile_options(daemon_malloc_test PRIVATE ${CONTACT_WARNINGS})
target_compile_definitions(daemon_malloc_test PRIVATE CONTACT_SOURCE_DIR="${PROJECT_SOURCE_DIR}" EIGEN_RUNTIME_NO_MALLOC)
add_test(NAME daemon_malloc COMMAND daemon_malloc_test)
set_tests_properties(daemon_malloc PROPERTIES LABELS daemon TIMEOUT 300)

# The pipeline alone, and over memq://.
add_executable(daemon_tests test_pipeline.cpp test_memq.cpp)
target_link_libraries(daemon_tests PRIVATE contactd_testing GTest::gtest_main)
target_compile_options(daemon_tests PRIVATE ${CONTACT_WARNINGS})
target_compile_definitions(daemon_tests PRIVATE CONTACT_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
gtest_discover_tests(daemon_tests DISCOVERY_TIMEOUT 60 PROPERTIES LABELS daemon TIMEOUT 300)
target_sources(daemon_tests PRIVATE test_replay.cpp test_input.cpp test_log_io.cpp test_parameters.cpp
  test_startup_threads.cpp)

# Log checks for the scripts below.
add_executable(lcmlog_tool lcmlog_tool.cpp)
target_link_libraries(lcmlog_tool PRIVATE contactd_lib)
target_compile_options(lcmlog_tool PRIVATE ${CONTACT_WARNINGS})

add_test(NAME daemon_golden_replay
  COMMAND sh ${CMAKE_CURRENT_SOURCE_DIR}/test_golden.sh $<TARGET_FILE:contactd> $<TARGET_FILE:lcmlog_tool>
          ${PROJECT_SOURCE_DIR} ${CMAKE_CURRENT_BINARY_DIR}/golden)
add_test(NAME daemon_bad_config
  COMMAND sh ${CMAKE_CURRENT_SOURCE_DIR}/test_bad_config.sh $<TARGET_FILE:contactd> ${PROJECT_SOURCE_DIR}
          ${CMAKE_CURRENT_BINARY_DIR}/bad_config)
add_test(NAME daemon_udpm_live
  COMMAND sh ${CMAKE_CURRENT_SOURCE_DIR}/test_udpm.sh $<TARGET_FILE:contactd> $<TARGET_FILE:lcmlog_tool>
          ${PROJECT_SOURCE_DIR} ${CMAKE_CURRENT_BINARY_DIR}/udpm)
# The parameter table against config/lwr4plus.yaml and README.md's configuration table.
add_test(NAME daemon_parameters
  COMMAND sh ${CMAKE_CURRENT_SOURCE_DIR}/test_parameters.sh $<TARGET_FILE:contactd> ${PROJECT_SOURCE_DIR}
          ${CMAKE_CURRENT_BINARY_DIR}/parameters)
set_tests_properties(daemon_golden_replay daemon_bad_config daemon_parameters PROPERTIES LABELS daemon TIMEOUT 120)
set_tests_properties(daemon_udpm_live PROPERTIES LABELS "daemon;udpm" TIMEOUT 120 SKIP_RETURN_CODE 77)

# The fuzz target and its corpus replay live in tests/fuzz.
add_subdirectory(${PROJECT_SOURCE_DIR}/tests/fuzz ${CMAKE_BINARY_DIR}/tests/fuzz)
add_test(NAME daemon_cli
  COMMAND sh ${CMAKE_CURRENT_SOURCE_DIR}/test_cli.sh $<TARGET_FILE:contactd> ${PROJECT_SOURCE_DIR}
          ${CMAKE_CURRENT_BINARY_DIR}/cli)
set_tests_properties(daemon_cli PROPERTIES LABELS daemon TIMEOUT 120)
add_test(NAME daemon_firewall
  COMMAND sh ${CMAKE_CURRENT_SOURCE_DIR}/test_firewall.sh $<TARGET_FILE:contactd> ${PROJECT_SOURCE_DIR}
          ${CMAKE_CURRENT_BINARY_DIR}/firewall)
set_tests_properties(daemon_firewall PROPERTIES LABELS "daemon;net" TIMEOUT 120 SKIP_RETURN_CODE 77 RUN_SERIAL ON)
add_test(NAME daemon_replay_safety
  COMMAND sh ${CMAKE_CURRENT_SOURCE_DIR}/test_replay_safety.sh $<TARGET_FILE:contactd> $<TARGET_FILE:lcmlog_tool>
          ${PROJECT_SOURCE_DIR} ${CMAKE_CURRENT_BINARY_DIR}/replay_safety)
set_tests_properties(daemon_replay_safety PROPERTIES LABELS daemon TIMEOUT 300 SKIP_RETURN_CODE 77)
