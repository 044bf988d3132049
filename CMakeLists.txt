cmake_minimum_required(VERSION 3.22)
project(contact_estimation VERSION 0.1.0 LANGUAGES C CXX)

# Sensorless contact estimation (momentum residual, pseudoinversion, contact
# particle filter) for serial-chain robots; the KUKA LWR4+ is the reference.

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

option(CONTACT_BUILD_TESTS "Build the tests" ON)
option(CONTACT_BUILD_BENCH "Build the benchmarks" ON)
option(CONTACT_BUILD_FUZZ "Build the libFuzzer target (needs clang)" OFF)
option(CONTACT_SANITIZE "Build everything with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)
set(CONTACT_PYTHON "" CACHE FILEPATH "Python of the tools' virtual environment (for the Python tests)")

find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(PkgConfig REQUIRED)
find_package(Threads REQUIRED)
# Bullet in double precision only: pkg-config's bullet-float64 adds
# -DBT_USE_DOUBLE_PRECISION (Debian's BulletConfig.cmake is unreliable).
pkg_check_modules(BULLET REQUIRED IMPORTED_TARGET bullet-float64)
pkg_check_modules(LCM REQUIRED IMPORTED_TARGET lcm)
pkg_check_modules(URDFDOM REQUIRED IMPORTED_TARGET urdfdom)
# assimp (libassimp-dev): link meshes in STL, OBJ, DAE, glTF/GLB and PLY.
pkg_check_modules(ASSIMP REQUIRED IMPORTED_TARGET assimp)
pkg_check_modules(YAMLCPP REQUIRED IMPORTED_TARGET yaml-cpp)
# libcrypto (libssl-dev): SHA-256 for the input's message authentication.
pkg_check_modules(LIBCRYPTO REQUIRED IMPORTED_TARGET libcrypto)

if(CONTACT_SANITIZE)
  # Every target, so that the whole test suite runs under the sanitizers;
  # UB is fatal (no recovery), so a finding fails its test.
  add_compile_options(-fsanitize=address,undefined -fno-sanitize-recover=all -fno-omit-frame-pointer)
  add_link_options(-fsanitize=address,undefined)
endif()

# Warnings on for project code; third-party headers come in as SYSTEM.
set(CONTACT_WARNINGS -Wall -Wextra -Wpedantic -Wshadow -Wnon-virtual-dtor)

enable_testing()

add_subdirectory(lcm_types)
add_subdirectory(core)
add_subdirectory(daemon)
if(CONTACT_BUILD_TESTS OR CONTACT_BUILD_BENCH)
  add_subdirectory(tests/support)
endif()
if(CONTACT_BUILD_TESTS)
  add_subdirectory(tests)
endif()
if(CONTACT_BUILD_BENCH)
  add_subdirectory(bench)
endif()
