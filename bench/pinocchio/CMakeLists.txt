# bench_pinocchio: Pinocchio's dynamics timed with the same harness
# (../dynamics_timing.hpp) as bench_dynamics_loop in the main build, for the
# comparison run by bench/run_dynamics_bench.sh.
#
# A standalone project, not part of the main build: it links the Pinocchio C++
# library shipped in the pin wheel, which bundles its own urdfdom, assimp and
# Boost; they must not be loaded beside Debian's in one process.
#
#   cmake -S bench/pinocchio -B build/bench-pinocchio -DCMAKE_BUILD_TYPE=Release \
#         -DCMAKE_PREFIX_PATH=$(python -c 'import cmeel; print(cmeel.__path__[0])').prefix
#
# (the prefix is site-packages/cmeel.prefix of the venv holding pin).  Eigen
# comes from the prefix if an eigen wheel is installed there, else from the
# system (the same Eigen 3.4 the main build uses).  Flags are the main build's:
# CMake's Release (-O3 -DNDEBUG), no -march=native.
cmake_minimum_required(VERSION 3.22)
project(bench_pinocchio LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

if(NOT CMAKE_PREFIX_PATH)
  message(FATAL_ERROR "Set CMAKE_PREFIX_PATH to the pin wheel's prefix: <venv>/lib/python3.X/site-packages/cmeel.prefix")
endif()
# Boost only from the wheel's prefix, never the system's.
list(GET CMAKE_PREFIX_PATH 0 PIN_PREFIX)
set(BOOST_ROOT "${PIN_PREFIX}")
set(Boost_NO_SYSTEM_PATHS ON)
set(Boost_NO_WARN_NEW_VERSIONS ON)  # FindBoost predates 1.90

find_package(pinocchio 4 REQUIRED)
message(STATUS "pinocchio ${pinocchio_VERSION} from ${pinocchio_DIR}")
message(STATUS "urdfdom from ${urdfdom_DIR}")

# The URDF loader links the wheel's parsers (and through them its urdfdom).
add_library(pin_urdf_model OBJECT urdf_model.cpp)
target_link_libraries(pin_urdf_model PRIVATE pinocchio::pinocchio_default pinocchio::pinocchio_parsers)

# bench_pinocchio: the wheel's compiled algorithms (libpinocchio_default).
add_executable(bench_pinocchio bench_pinocchio.cpp $<TARGET_OBJECTS:pin_urdf_model>)
target_link_libraries(bench_pinocchio PRIVATE pinocchio::pinocchio_default pinocchio::pinocchio_parsers)

# bench_pinocchio_inline: the same source with the algorithms instantiated from
# the headers by our compiler and flags (no PINOCCHIO_ENABLE_TEMPLATE_INSTANTIATION,
# so the wheel's libraries are linked as plain files, without their usage
# requirements).
add_executable(bench_pinocchio_inline bench_pinocchio.cpp $<TARGET_OBJECTS:pin_urdf_model>)
target_link_libraries(bench_pinocchio_inline PRIVATE pinocchio::pinocchio_headers
  $<TARGET_FILE:pinocchio::pinocchio_parsers> $<TARGET_FILE:pinocchio::pinocchio_default>)

foreach(target bench_pinocchio bench_pinocchio_inline)
  target_include_directories(${target} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR} ${CMAKE_CURRENT_SOURCE_DIR}/..)
  target_compile_options(${target} PRIVATE -Wall -Wextra)
  # Find the wheel's libraries at run time without LD_LIBRARY_PATH.
  set_target_properties(${target} PROPERTIES BUILD_RPATH "${PIN_PREFIX}/lib")
endforeach()
