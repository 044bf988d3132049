# contact_core: the pure estimation library.  No LCM, clocks or threads of
# its own (a caller may run the surfaces' start-up tasks on its threads:
# SurfaceOptions::for_each); file reading only in the start-up loaders (URDF,
# meshes).
file(GLOB CONTACT_CORE_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
add_library(contact_core STATIC ${CONTACT_CORE_SOURCES})
target_include_directories(contact_core PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(contact_core
  PUBLIC Eigen3::Eigen
  PRIVATE PkgConfig::URDFDOM PkgConfig::BULLET PkgConfig::ASSIMP)
# Bullet's double-precision define must reach every unit that sees its headers;
# none of core's public headers include Bullet, so PRIVATE is enough.
target_compile_options(contact_core PRIVATE ${CONTACT_WARNINGS})
# No fused multiply-add contraction: the hinted closest-point query
# (closestNear) and the tree walk compute the same triangle's point in
# different inlined copies and must get the same bits, which a -march build
# with FMA could break (GCC contracts by default in its GNU dialects).
# No errno from the math functions (core never reads it): sqrt is then the
# instruction alone, without the test and call for a negative argument; the
# values are the same (the link-6 replay's output bit for bit, 1.5 % fewer
# instructions in its loop).  Not in dynamics.cpp, which is timed against
# Pinocchio built with the main build's flags alone.
if(CMAKE_CXX_COMPILER_ID MATCHES "GNU|Clang")
  target_compile_options(contact_core PRIVATE -ffp-contract=off)
  set(CONTACT_ERRNO_FREE ${CONTACT_CORE_SOURCES})
  list(FILTER CONTACT_ERRNO_FREE EXCLUDE REGEX "/dynamics\\.cpp$")
  set_source_files_properties(${CONTACT_ERRNO_FREE} PROPERTIES COMPILE_OPTIONS -fno-math-errno)
endif()
set_target_properties(contact_core PROPERTIES POSITION_INDEPENDENT_CODE ON)
