find_package(GTest REQUIRED)


# One gtest executable for the core library; tests/core mirrors core/.
file(GLOB CORE_TEST_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/core/*.cpp)
add_executable(core_tests ${CORE_TEST_SOURCES})
target_link_libraries(core_tests PRIVATE contact_test_support GTest::gtest_main PkgConfig::BULLET)  # test_bullet_bvh
target_compile_options(core_tests PRIVATE ${CONTACT_WARNINGS})
target_compile_definitions(core_tests PRIVATE CONTACT_SOURCE_DIR="${PROJECT_SOURCE_DIR}" EIGEN_RUNTIME_NO_MALLOC)
include(GoogleTest)
gtest_discover_tests(core_tests DISCOVERY_TIMEOUT 60 PROPERTIES LABELS core)

# Helper executables that the Python tests drive.
add_executable(dynamics_probe tools/dynamics_probe.cpp)
target_link_libraries(dynamics_probe PRIVATE contact_core)
target_compile_options(dynamics_probe PRIVATE ${CONTACT_WARNINGS})

add_executable(surface_probe tools/surface_probe.cpp)
target_link_libraries(surface_probe PRIVATE contact_core)
target_compile_options(surface_probe PRIVATE ${CONTACT_WARNINGS})

add_executable(regressor_probe tools/regressor_probe.cpp)
target_link_libraries(regressor_probe PRIVATE contactd_lib)
target_compile_options(regressor_probe PRIVATE ${CONTACT_WARNINGS})

add_subdirectory(daemon)

# Python tests (tools and cross-checks against Pinocchio), run by CTest.
if(CONTACT_PYTHON)
  add_test(NAME python_tests
    COMMAND ${CONTACT_PYTHON} -m pytest -q -p no:cacheprovider ${CMAKE_CURRENT_SOURCE_DIR}/python)
  set_tests_properties(python_tests PROPERTIES
    LABELS python TIMEOUT 1800
    ENVIRONMENT "CONTACT_LCM_PY=${CONTACT_LCM_PY_DIR};CONTACT_BUILD_DIR=${CMAKE_BINARY_DIR};MPLBACKEND=Agg")
endif()
