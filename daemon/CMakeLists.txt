# contactd: LCM glue around contact_core.
file(GLOB DAEMON_LIB_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
add_library(contactd_lib STATIC ${DAEMON_LIB_SOURCES})
target_include_directories(contactd_lib PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(contactd_lib PUBLIC contact_core contact_lcm_types PkgConfig::YAMLCPP PkgConfig::LIBCRYPTO
  PRIVATE Threads::Threads)
target_compile_options(contactd_lib PRIVATE ${CONTACT_WARNINGS})

add_executable(contactd main.cpp)
target_link_libraries(contactd PRIVATE contactd_lib)
target_compile_options(contactd PRIVATE ${CONTACT_WARNINGS})
target_compile_definitions(contactd PRIVATE CONTACTD_VERSION="${PROJECT_VERSION}")
