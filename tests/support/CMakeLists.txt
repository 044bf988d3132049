# Test support (not part of the product): the one synthetic joint-state
# generator (contact_test_support, core only), and its daemon-side view with
# the encoded messages (contactd_testing: tests/daemon, tests/fuzz, bench/).
add_library(contact_test_support STATIC src/synthetic.cpp)
target_include_directories(contact_test_support PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(contact_test_support PUBLIC contact_core)
target_compile_options(contact_test_support PRIVATE ${CONTACT_WARNINGS})
add_library(contactd_testing STATIC src/synthetic_scenario.cpp)
target_link_libraries(contactd_testing PUBLIC contact_test_support contactd_lib)
target_compile_options(contactd_testing PRIVATE ${CONTACT_WARNINGS})
